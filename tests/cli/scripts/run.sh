# usage: run.sh BIN WORK MODE
# mg-run on the bundled scene with tiny settings leaves image.exr, image.png, summary.json and
# the layer chain it lists, every layer verified; the photon file is deleted (MODE default) or
# kept and valid (MODE keep: --keep-photons). No temporaries anywhere.
# MODE bad-scene: a scene that is not glTF (a photon file): mg-run exits 1, its stderr holds
# mg-emit's own error line naming the scene, then mg-run's "mg-run: error: stage failed ..."
# as the last line, and nothing is left in the output directory.
. "$(dirname "$0")/common.sh"
bin=$1 WORK=$2 mode=$3
new_dir "$WORK"
out=$WORK/out
if [ "$mode" = bad-scene ]; then
    head -c 4000 /dev/zero | tr '\0' x >"$WORK/bad.gltf"
    run "$bin/mg-run" "$WORK/bad.gltf" -o "$out" --photons 20000 --height 16 --quiet
    expect_error_rc
    grep -Eq "^mg-emit: error: ([^ ]*/)?bad\.gltf: " "$LAST_ERR" ||
        fail "no mg-emit error line naming bad.gltf"
    tail -n 1 "$LAST_ERR" | grep -Eq '^mg-run: error: stage failed' ||
        fail "the last line is not mg-run's 'stage failed'"
    left=$(ls -A "$out" 2>/dev/null)
    [ -z "$left" ] || fail "left in $out: $left"
    exit 0
fi
extra=()
[ "$mode" = keep ] && extra=(--keep-photons)
run "$bin/mg-run" -o "$out" --photons 20000 --height 16 --fg-samples 8 --memory 256M --quiet \
    "${extra[@]}"
expect_rc 0
expect_empty "$LAST_ERR"
for f in image.exr image.png summary.json; do
    [ -s "$out/$f" ] || fail "$out/$f is missing or empty"
done
[ "$(od -An -tx1 -N4 "$out/image.exr" | tr -d ' ')" = 762f3101 ] || fail "image.exr is not an EXR"
[ "$(od -An -tx1 -N8 "$out/image.png" | tr -d ' ')" = 89504e470d0a1a0a ] || fail "image.png is not a PNG"
expect_in "$out/summary.json" '"layers": [1-9][0-9]*'
# Every stage's peak RSS is recorded and under the budget mg-run passed on.
python3 - "$out/summary.json" <<'PY' || fail "summary.json: stage peaks missing or over the budget"
import json, sys
d = json.load(open(sys.argv[1]))
peaks, budget = d["peak_rss_bytes"], d["memory_budget_bytes"]
assert budget == 256 << 20, budget
assert {"mg-emit", "mg-layer 0", "mg-render"} <= set(peaks), peaks
assert all(0 < p <= budget for p in peaks.values()), peaks
PY
# Every layer the summary lists exists, verifies, and the levels are 0, 1, 2, ... in order.
layers=$(tr -d '\n' <"$out/summary.json" | sed -n 's/.*"layer_files": \[\([^]]*\)\].*/\1/p' |
    tr -d '" ' | tr ',' ' ')
[ -n "$layers" ] || fail "summary.json lists no layer_files"
level=0
for l in $layers; do
    run "$bin/mg-info" --verify "$l"
    expect_rc 0
    expect_in "$LAST_OUT" "^  level: +$level$"
    level=$((level + 1))
done
count=$(sed -n 's/.*"layers": \([0-9]*\).*/\1/p' "$out/summary.json")
[ "$count" -eq "$level" ] || fail "summary.json says $count layers but lists $level"
if [ "$mode" = keep ]; then
    run "$bin/mg-info" --verify "$out/photons.mgph"
    expect_rc 0
else
    [ ! -e "$out/photons.mgph" ] || fail "photons.mgph was left without --keep-photons"
fi
expect_no_tmp "$WORK"
exit 0
