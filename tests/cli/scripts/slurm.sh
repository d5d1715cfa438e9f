# usage: slurm.sh BIN SCENE WORK
# mg-slurm against a real single-node Slurm (issue 14), started here by tools/slurm/cluster.sh
# (munged, slurmctld -D, slurmd -D under a private directory) and stopped by its PIDs at the end.
# Skipped (77) when Slurm is not installed (apt-get install slurm-wlm munge), not root, or the
# cluster does not come up. Checks, on the bundled room with 4 shards and 4 tiles:
#   - image.exr, image.png and every layer file equal mg-run's with the same options (cmp; they
#     include --max-anisotropy 4 and --passes 2, which change this image, so a render option
#     mg-slurm drops fails the test); --time is refused with what to give instead;
#     summary.json has each stage's time, the scheduler's overhead and every stage's peak RSS;
#   - a rerun submits nothing;
#   - tile 2 killed by Slurm mid-run (MG_SLURM_TEST_KILL, tasks.sh): mg-slurm exits 1 naming the
#     task and its log; run again it submits only tile 2 and the assembly, and the image is still
#     mg-run's.
. "$(dirname "$0")/common.sh"
bin=$1 scene=$2 WORK=$3
new_dir "$WORK"
cluster=$(mktemp -d "${TMPDIR:-/tmp}/mg-slurm-cluster.XXXXXX") || fail "mktemp"
stop_cluster() {  # then remove_scratch_dirs, with the script's status
    local rc=$?
    "$bin/cluster.sh" stop "$cluster" >/dev/null 2>&1
    rm -rf "$cluster"
    (exit $rc)
    remove_scratch_dirs
}
trap stop_cluster EXIT
run "$bin/cluster.sh" start "$cluster"
if [ "$rc" -eq 77 ]; then
    echo "SKIP: $(cat "$LAST_ERR")"
    exit 77
fi
expect_rc 0
eval "$(cat "$LAST_OUT")"
[ -n "${SLURM_CONF:-}" ] || fail "cluster.sh printed no SLURM_CONF"

opts=(--photons 200000 --height 48 --spp 2 --fg-samples 8 --max-anisotropy 4 --passes 2)
"$bin/mg-run" "$scene" -o "$WORK/run" "${opts[@]}" --quiet >/dev/null || fail "mg-run"
S() { run "$bin/mg-slurm" "$scene" "$@" "${opts[@]}"; }
S -o "$WORK/timed" --shards 4 --tiles 4 --time 5
expect_rc 2
expect_in "$LAST_ERR" "^mg-slurm: error: --time: .*give --passes N"
S -o "$WORK/slurm" --shards 4 --tiles 4
expect_rc 0
for f in image.exr image.png "$WORK"/run/layer*.mglayer; do
    f=$(basename "$f")
    cmp "$WORK/run/$f" "$WORK/slurm/$f" || fail "$f differs from mg-run's"
done
python3 - "$WORK/slurm/summary.json" <<'PY' || fail "summary.json"
import json, sys
d = json.load(open(sys.argv[1]))
for k in ("emit_s", "layers_s", "render_s", "assemble_s", "total_s"):
    assert d["times"][k] > 0, k
assert d["scheduler"]["overhead_s"] >= 0
assert len([k for k in d["peak_rss_bytes"] if k.startswith("mg-render tile")]) == 4
assert d["shards"] == 4 and d["tiles"] == 4
PY
S -o "$WORK/slurm" --shards 4 --tiles 4
expect_rc 0
expect_in "$LAST_ERR" "nothing to submit"

export MG_SLURM_TEST_KILL=tile.2
S -o "$WORK/killed" --shards 4 --tiles 4
unset MG_SLURM_TEST_KILL
expect_error_rc
expect_in "$LAST_ERR" "^mg-slurm: error: task tile\.2 \(job [0-9]+\) ended [A-Z]+.*log: $WORK/killed/slurm/tile\.2\.log"
[ ! -e "$WORK/killed/image.exr" ] || fail "an image after a killed tile"
S -o "$WORK/killed" --shards 4 --tiles 4
expect_rc 0
expect_in "$LAST_ERR" "emit valid or not needed, chain valid, tiles \[2\] job [0-9]+, assemble job"
cmp "$WORK/run/image.exr" "$WORK/killed/image.exr" || fail "the image after the rerun differs"
exit 0
