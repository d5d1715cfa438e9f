# usage: shards.sh BIN SCENE OTHER_SCENE WORK
# Sharded emission (issue 14): mg-emit --shard I/N for the 4 photon shards and the samples
# shard 4/4; mg-layer over the 5 files in any order gives the same bytes as over the whole
# file, in memory and out of core (--memory 40M); with more shards than chunks (empty shards)
# too. Refused with one error line, exit 1 and no output: a missing, a duplicated shard, shards
# of another seed, photon count or scene, a whole file among shards, a shard alone to
# mg-render --gather photons; the samples shard from mismatched photon shards.
. "$(dirname "$0")/common.sh"
bin=$1 scene=$2 other=$3 WORK=$4
new_dir "$WORK"
json() { python3 -c "import json,sys; d=json.load(open(sys.argv[1])); print(eval(sys.argv[2]))" "$@"; }
E() { "$bin/mg-emit" "$@" --quiet || fail "mg-emit $*"; }
L() { "$bin/mg-layer" "$@" --quiet || fail "mg-layer $*"; }
W=$WORK
# emit_shards PREFIX N ARGS...: PREFIX0..PREFIX(N-1) and the samples shard PREFIXN.
emit_shards() {
    local prefix=$1 n=$2 i hits=()
    shift 2
    for ((i = 0; i < n; i++)); do
        E "$scene" -o "$prefix$i.mgph" --shard "$i/$n" "$@"
        hits+=("$prefix$i.mgph")
    done
    E "$scene" -o "$prefix$n.mgph" --shard "$n/$n" --hits-from "${hits[@]}" "$@"
}

E "$scene" -o "$W/whole.mgph" --photons 300000
emit_shards "$W/s" 4 --photons 300000
L "$W/whole.mgph" -o "$W/whole.mglayer"
L "$W/s2.mgph" "$W/s4.mgph" "$W/s0.mgph" "$W/s3.mgph" "$W/s1.mgph" -o "$W/mem.mglayer" \
    --stats "$W/mem.json"
[ "$(json "$W/mem.json" "d['partition']['mode']")" = in-memory ] || fail "not in memory"
cmp "$W/whole.mglayer" "$W/mem.mglayer" || fail "layer 0 over the shards (in memory) differs"
L "$W/s3.mgph" "$W/s1.mgph" "$W/s4.mgph" "$W/s0.mgph" "$W/s2.mgph" -o "$W/ooc.mglayer" \
    --memory 40M --stats "$W/ooc.json"
[ "$(json "$W/ooc.json" "d['partition']['mode']")" = partitioned ] || fail "--memory 40M did not partition"
cmp "$W/whole.mglayer" "$W/ooc.mglayer" || fail "layer 0 over the shards (out of core) differs"
# Layer 1 follows from either the same way.
L "$W/mem.mglayer" -o "$W/mem1.mglayer"
L "$W/whole.mglayer" -o "$W/whole1.mglayer"
cmp "$W/whole1.mglayer" "$W/mem1.mglayer" || fail "layer 1 differs"

# --stop-before-copy: the chain up to where mg-run ends it, then exit 3 and nothing written.
k=1
while :; do
    run "$bin/mg-layer" "$W/whole$k.mglayer" -o "$W/whole$((k + 1)).mglayer" --quiet --stop-before-copy
    [ "$rc" -eq 0 ] || break
    k=$((k + 1))
    [ "$k" -lt 16 ] || fail "--stop-before-copy: no end of the chain by level 16"
done
expect_rc 3
expect_no_output "$W/whole$((k + 1)).mglayer"
run "$bin/mg-layer" "$W/whole.mgph" -o "$W/x.mglayer" --stop-before-copy --quiet
[ "$rc" -eq 2 ] || fail "--stop-before-copy on photons: exit $rc, expected 2"

# More shards than chunks: 3 chunks in 5 shards, two of them empty.
E "$scene" -o "$W/small.mgph" --photons 20000 --chunk 8192
emit_shards "$W/t" 5 --photons 20000 --chunk 8192
L "$W/small.mgph" -o "$W/small.mglayer"
L "$W/t4.mgph" "$W/t3.mgph" "$W/t2.mgph" "$W/t1.mgph" "$W/t0.mgph" "$W/t5.mgph" \
    -o "$W/t.mglayer"
cmp "$W/small.mglayer" "$W/t.mglayer" || fail "layer 0 over 5 shards of 3 chunks differs"

# refused LAYER-ARGS... -- REGEX
refused() {
    local args=() out=$W/refused.mglayer
    while [ "$1" != -- ]; do args+=("$1"); shift; done
    run "$bin/mg-layer" "${args[@]}" -o "$out" --quiet
    expect_error_rc
    expect_one_error_line mg-layer "$2"
    expect_no_output "$out"
}
refused "$W/s0.mgph" "$W/s1.mgph" "$W/s3.mgph" "$W/s4.mgph" -- 's0.mgph: shard 2/4 of this emission is missing'
refused "$W/s0.mgph" "$W/s1.mgph" "$W/s2.mgph" "$W/s3.mgph" -- 'shard 4/4 of this emission is missing'
refused "$W/s0.mgph" "$W/s1.mgph" "$W/s2.mgph" "$W/s3.mgph" "$W/s2.mgph" "$W/s4.mgph" -- \
    'offset 136: shard 2/4 is given twice'
refused "$W/whole.mgph" "$W/s0.mgph" -- 'whole.mgph: offset 12: a whole photon file, not a shard'
refused "$W/s0.mgph" -- 'shard 1/4 of this emission is missing'
E "$scene" -o "$W/seed1.mgph" --photons 300000 --shard 1/4 --seed 2
refused "$W/s0.mgph" "$W/seed1.mgph" "$W/s2.mgph" "$W/s3.mgph" "$W/s4.mgph" -- \
    'seed1.mgph: offset 40: shard 1/4 was emitted with another seed'
E "$scene" -o "$W/count1.mgph" --photons 300001 --shard 1/4
refused "$W/s0.mgph" "$W/count1.mgph" "$W/s2.mgph" "$W/s3.mgph" "$W/s4.mgph" -- \
    'offset 32: shard 1/4 was emitted with another photon count'
"$bin/mg-emit" "$other" -o "$W/scene1.mgph" --photons 300000 --shard 1/4 --quiet --no-scene-notes ||
    fail "mg-emit other scene"
refused "$W/s0.mgph" "$W/scene1.mgph" "$W/s2.mgph" "$W/s3.mgph" "$W/s4.mgph" -- \
    'offset 24: shard 1/4 was emitted for another scene'
E "$scene" -o "$W/of3.mgph" --photons 300000 --shard 1/3
refused "$W/s0.mgph" "$W/of3.mgph" "$W/s2.mgph" "$W/s3.mgph" "$W/s4.mgph" -- 'another sharding'

# A shard is not a whole photon file to the photons gather mode.
run "$bin/mg-render" "$scene" --gather photons --photons "$W/s1.mgph" -o "$W/r.exr" --quiet
expect_error_rc
expect_one_error_line mg-render 's1.mgph: offset 136: is shard 1/4 of a sharded emission'
expect_no_output "$W/r.exr"

# The samples shard only from this run's complete set of photon shards.
run "$bin/mg-emit" "$scene" -o "$W/x4.mgph" --photons 300000 --shard 4/4 --seed 2 \
    --hits-from "$W/s0.mgph" "$W/s1.mgph" "$W/s2.mgph" "$W/s3.mgph" --quiet
expect_error_rc
expect_one_error_line mg-emit 'the photon shards were emitted with another --seed'
expect_no_output "$W/x4.mgph"
run "$bin/mg-emit" "$scene" -o "$W/x4.mgph" --photons 300000 --shard 4/4 \
    --hits-from "$W/s0.mgph" "$W/s1.mgph" "$W/s3.mgph" --quiet
expect_error_rc
expect_one_error_line mg-emit 'shard 2/4 of this emission is missing'
run "$bin/mg-emit" "$scene" -o "$W/x4.mgph" --photons 300000 --shard 4/4 --quiet
[ "$rc" -eq 2 ] || fail "--shard N/N without --hits-from: exit $rc, expected 2"
run "$bin/mg-emit" "$scene" -o "$W/x4.mgph" --shard 5/4 --quiet
[ "$rc" -eq 2 ] || fail "--shard 5/4: exit $rc, expected 2"
exit 0
