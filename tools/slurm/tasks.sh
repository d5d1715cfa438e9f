#!/usr/bin/env bash
# One mg-slurm task (sbatch runs it; mg-slurm's header describes the jobs): tasks.sh emit|chain|
# tile|assemble OUTDIR, the array index in SLURM_ARRAY_TASK_ID. Reads OUTDIR/slurm/params; on
# success records the SHA-256 of its outputs in OUTDIR/slurm/done/<task> (what a rerun trusts).
set -euo pipefail
task=$1 out=$2
# shellcheck disable=SC1091
. "$out/slurm/params"
# shellcheck disable=SC1091
. "$out/slurm/stage-options"
i=${SLURM_ARRAY_TASK_ID:-0}
done_dir=$out/slurm/done
record() {  # NAME FILE...: the done record, written last and atomically
    local name=$1
    shift
    (cd "$out" && sha256sum "$@") >"$done_dir/$name.tmp"
    mv "$done_dir/$name.tmp" "$done_dir/$name"
}
shard() { echo "$out/shards/photons.$1.mgph"; }
rel() { echo "${1#"$out"/}"; }
# The scene path as the user gave it, from where mg-slurm ran: it is in the image's attributes.
cd "$submitDir"
echo "mg-slurm task $task ${SLURM_ARRAY_TASK_ID:-} on $(hostname) (job ${SLURM_JOB_ID:-none})"
taskName=$task
[ "$task" = emit ] || [ "$task" = tile ] && taskName=$task.$i
mkdir -p "$out/slurm/times"
start=$(date +%s.%N)
# The task's own wall time (the scheduler's clock has 1 s steps), for summary.json.
trap 'echo "$start $(date +%s.%N) ${SLURM_JOB_ID:-}" >"$out/slurm/times/$taskName"' EXIT
case $task in
    emit)
        rm -f "$done_dir/emit.$i"
        "$bin/mg-emit" "$scene" -o "$(shard "$i")" --photons "$photons" --seed "$seed" \
            --shard "$i/$shards" --stats "$out/shards/emit.$i.json" --quiet "${emitOpts[@]}" \
            "${stageOpts[@]}"
        record "emit.$i" "$(rel "$(shard "$i")")" ;;
    chain)
        rm -f "$done_dir/chain"
        all=()
        for ((k = 0; k < shards; k++)); do all+=("$(shard "$k")"); done
        "$bin/mg-emit" "$scene" -o "$(shard "$shards")" --photons "$photons" --seed "$seed" \
            --shard "$shards/$shards" --hits-from "${all[@]}" --stats "$out/shards/emit.$shards.json" \
            --quiet "${emitOpts[@]}" "${stageOpts[@]}"
        all+=("$(shard "$shards")")
        rm -f "$out"/layer[0-9]*.mglayer "$out"/layer[0-9]*.json
        "$bin/mg-layer" "${all[@]}" -o "$out/layer00.mglayer" --stats "$out/layer00.json" \
            --quiet "${layerOpts[@]}" "${stageOpts[@]}"
        layers=(layer00.mglayer)
        for ((level = 1; level < maxLevels; level++)); do
            name=$(printf 'layer%02d' "$level")
            rc=0
            "$bin/mg-layer" "$out/${layers[-1]}" -o "$out/$name.mglayer" --stats "$out/$name.json" --quiet \
                --stop-before-copy "${stageOpts[@]}" || rc=$?
            [ "$rc" -eq 3 ] && break  # the chain is complete, as mg-run ends it
            [ "$rc" -eq 0 ] || exit "$rc"
            layers+=("$name.mglayer")
        done
        [ "$keep" = 1 ] || rm -f "$out"/shards/photons.*.mgph
        record chain "${layers[@]}" ;;
    tile)
        rm -f "$done_dir/tile.$i"
        mapfile -t layers < <(awk -v o="$out" '{print o "/" $2}' "$done_dir/chain")
        render=("$bin/mg-render" "$scene" -o "$out/tiles/image.$i.exr" --tile "$i/$tiles"
                --gather "$gather" --height "$height" --seed "$seed"
                --stats "$out/tiles/render.$i.json" --no-scene-notes
                --quiet "${renderOpts[@]}" "${stageOpts[@]}" --layers "${layers[@]}")
        if [ "${MG_SLURM_TEST_KILL:-}" = "tile.$i" ]; then
            # Tests only (tests/cli/scripts/slurm.sh): this task is killed by Slurm mid-run.
            "${render[@]}" &
            sleep 0.1
            scancel --signal=KILL --full "$SLURM_JOB_ID"
            wait
            exit 1
        fi
        "${render[@]}"
        record "tile.$i" "tiles/image.$i.exr" ;;
    assemble)
        rm -f "$done_dir/image"
        parts=()
        for ((k = 0; k < tiles; k++)); do parts+=("$out/tiles/image.$k.exr"); done
        "$bin/mg-render" --assemble "${parts[@]}" -o "$out/image.exr" --png "$out/image.png" \
            --stats "$out/render.json" --quiet
        record image image.exr image.png ;;
    *) echo "tasks.sh: unknown task $task" >&2; exit 2 ;;
esac
