# usage: chain.sh BIN WORK
# The chain as a user handles it (issue 12):
#   - mg-run names its layers layer00, layer01, ...: a shell glob lists them in level order;
#   - no layer of the chain is a copy of the one below (no level keeps every estimate of its
#     parent with only itself contributing: "6 estimates from 6"); mg-layer on the top layer
#     builds that copy with a note, and past a layer wider than the scene says the chain is
#     complete with exit status 3 and writes nothing, while a damaged layer is an error (1);
#   - re-running into the same OUTDIR with fewer levels (and with an older run's one-digit
#     names there) leaves exactly the new chain: no stale deeper layer or its stats;
#   - mg-render --layers OUTDIR takes the whole chain;
#   - mg-run --gather path emits no photons and builds no chain, and its summary.json has the
#     photon count as a number (0 here, and 20000 for the chain).
. "$(dirname "$0")/common.sh"
bin=$1 WORK=$2
new_dir "$WORK"
out=$WORK/out
tiny=(--height 12 --fg-samples 6 --memory 256M)
run "$bin/mg-run" -o "$out" --photons 20000 "${tiny[@]}" --quiet
expect_rc 0
python3 - "$out" <<'PY' || fail "layer names, order or copies"
import glob, json, os, re, sys
out = sys.argv[1]
s = json.load(open(out + "/summary.json"))
assert s["photons"] == 20000, ("photons is not the number 20000", s["photons"])
files = sorted(glob.glob(out + "/layer*.mglayer"))  # what a shell glob gives
assert len(files) >= 3, files
assert [os.path.basename(f) for f in files] == ["layer%02d.mglayer" % k for k in range(len(files))], files
assert s["layer_files"] == [out + "/" + os.path.basename(f) for f in files], s["layer_files"]
for k in range(1, len(files)):
    c = json.load(open(out + "/layer%02d.json" % k))["counts"]
    assert not (c["estimates"] == c["candidates"] and c["mean_contributors"] == 1), \
        ("layer %d is a copy of layer %d" % (k, k - 1), c)
PY
# Past the top: mg-layer builds the copy with a note, and beyond a layer wider than the
# scene it writes nothing and exits 3, not 1.
top=$(ls "$out"/layer*.mglayer | tail -n 1)
run "$bin/mg-layer" "$top" -o "$WORK/copy.mglayer"
expect_rc 0
expect_in "$LAST_ERR" "^mg-layer: note: [^ ]*layer[0-9]+\.mglayer: level [0-9]+ will be a copy of level [0-9]+ "
beyond=$WORK/copy.mglayer
for k in 1 2 3 4; do
    run "$bin/mg-layer" "$beyond" -o "$WORK/next$k.mglayer" --quiet
    [ "$rc" -eq 3 ] && break
    expect_rc 0
    beyond=$WORK/next$k.mglayer
done
expect_rc 3
run "$bin/mg-layer" "$beyond" -o "$WORK/beyond.mglayer"
expect_rc 3
expect_in "$LAST_ERR" "^mg-layer: [^ ]*\.mglayer: the chain is complete: radius [^ ]+ already exceeds the scene diagonal"
grep -q "error" "$LAST_ERR" && fail "the complete chain is reported as an error"
expect_no_output "$WORK/beyond.mglayer"
flip_byte "$top" 100 "$WORK/damaged.mglayer"
run "$bin/mg-layer" "$WORK/damaged.mglayer" -o "$WORK/beyond.mglayer"
expect_error_rc

# mg-render takes the directory.
scene=$(python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["scene"])' "$out/summary.json")
run "$bin/mg-render" "$scene" --layers "$out" -o "$WORK/dir.exr" --height 12 --fg-samples 6 \
    --stats "$WORK/dir.json" --quiet
expect_rc 0
n=$(ls "$out"/layer*.mglayer | wc -l)
[ "$(python3 -c 'import json,sys; print(len(json.load(open(sys.argv[1]))["parameters"]["layers"]))' "$WORK/dir.json")" -eq "$n" ] ||
    fail "mg-render --layers DIR did not read all $n layers"

# Again with two levels, and an older run's one-digit name beside them: one chain is left.
cp "$out/layer01.mglayer" "$out/layer1.mglayer"
cp "$out/layer01.json" "$out/layer1.json"
run "$bin/mg-run" -o "$out" --photons 20000 "${tiny[@]}" --max-levels 2 --quiet
expect_rc 0
left=$(cd "$out" && ls layer* | tr '\n' ' ')
[ "$left" = "layer00.json layer00.mglayer layer01.json layer01.mglayer " ] ||
    fail "stale layers left: $left"
expect_in "$out/summary.json" '"layers": 2'

# --gather path reads no map: no photons, no layers.
run "$bin/mg-run" -o "$WORK/path" --gather path "${tiny[@]}"
expect_rc 0
grep -q '/mg-emit \|/mg-layer ' "$LAST_ERR" && fail "--gather path ran mg-emit or mg-layer"
ls "$WORK"/path/layer* "$WORK"/path/photons* "$WORK"/path/emit.json >/dev/null 2>&1 &&
    fail "--gather path left photons or layers"
[ -s "$WORK/path/image.exr" ] || fail "--gather path wrote no image"
expect_in "$WORK/path/summary.json" '"photons": 0,'
expect_in "$WORK/path/summary.json" '"layers": 0'
expect_no_tmp "$WORK"
exit 0
