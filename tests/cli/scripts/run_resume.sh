# usage: run_resume.sh BIN WORK
# mg-run again in the same directory reuses exactly the steps whose outputs verify and whose
# options and inputs are unchanged (OUTDIR/steps.json), judged by hashes:
#   - nothing changed: every step skipped, the files untouched;
#   - one byte of layer01.mglayer flipped: mg-layer 1 redone ("does not verify"); the layers after
#     it and the render are still skipped (layer 1 comes out with the same bytes, so their
#     inputs' hashes are unchanged) and layer01.mglayer is the original again;
#   - another --fg-samples: only mg-render redone;
#   - image.png deleted: mg-render redone;
#   - another --photons: everything redone (new photons, new layers, new image);
#   - --force: nothing skipped;
#   - another build of a stage (a copy of the executables, one byte appended to mg-layer or
#     mg-render): that stage redone ("its executable changed"); a layer that comes out with the
#     same bytes leaves the render reused.
. "$(dirname "$0")/common.sh"
bin=$1 WORK=$2
new_dir "$WORK"
out=$WORK/out
opts=(--photons 20000 --height 16 --fg-samples 8 --memory 256M)
ran() { grep -c "^mg-run: [^ ]*/$1" "$LAST_ERR"; }
skipped() { grep -c "^mg-run: skipped $1" "$LAST_ERR"; }
run "$bin/mg-run" -o "$out" "${opts[@]}"
expect_rc 0
[ "$(skipped mg-)" -eq 0 ] || fail "a first run skipped steps"
cp -r "$out" "$WORK/first"
layers=$(ls "$out"/layer*.mglayer | wc -l)
[ "$layers" -ge 3 ] || fail "only $layers layers"

run "$bin/mg-run" -o "$out" "${opts[@]}"
expect_rc 0
[ "$(skipped mg-)" -eq $((layers + 2)) ] || fail "not every step was skipped"
[ "$(ran mg-)" -eq 0 ] || fail "a stage ran although nothing changed"
grep -q '"skipped": \["mg-emit", "mg-layer 0"' "$out/summary.json" || fail "summary.json lists no skipped steps"
for f in "$WORK"/first/*; do
    case $f in */summary.json) continue ;; esac
    cmp "$f" "$out/$(basename "$f")" || fail "$(basename "$f") changed although nothing was redone"
done

flip_byte "$WORK/first/layer01.mglayer" 200 "$out/layer01.mglayer"
run "$bin/mg-run" -o "$out" "${opts[@]}"
expect_rc 0
expect_in "$LAST_ERR" '^mg-run: redoing mg-layer 1: layer01.mglayer does not verify'
[ "$(ran mg-layer)" -eq 1 ] && [ "$(ran mg-render)" -eq 0 ] && [ "$(ran mg-emit)" -eq 0 ] ||
    fail "expected only mg-layer 1 to run"
cmp "$out/layer01.mglayer" "$WORK/first/layer01.mglayer" || fail "layer 1 redone differs"

run "$bin/mg-run" -o "$out" "${opts[@]/#8/12}"
expect_rc 0
expect_in "$LAST_ERR" '^mg-run: redoing mg-render: options changed'
[ "$(ran mg-render)" -eq 1 ] && [ "$(ran mg-layer)" -eq 0 ] || fail "expected only mg-render to run"

rm "$out/image.png"
run "$bin/mg-run" -o "$out" "${opts[@]/#8/12}"
expect_rc 0
expect_in "$LAST_ERR" '^mg-run: redoing mg-render: image.png is missing'
[ "$(ran mg-render)" -eq 1 ] || fail "mg-render did not run for a missing image.png"

run "$bin/mg-run" -o "$out" "${opts[@]/#20000/30000}"
expect_rc 0
[ "$(skipped mg-)" -eq 0 ] || fail "steps skipped after --photons changed"
expect_in "$LAST_ERR" '^mg-run: redoing mg-emit: options changed'
! cmp -s "$out/layer00.mglayer" "$WORK/first/layer00.mglayer" || fail "layer 0 not rebuilt"

run "$bin/mg-run" -o "$out" "${opts[@]/#20000/30000}" --force
expect_rc 0
[ "$(skipped mg-)" -eq 0 ] || fail "--force skipped steps"
[ "$(ran mg-layer)" -eq "$(ls "$out"/layer*.json | wc -l)" ] || fail "--force did not redo every layer"

progs=$WORK/progs
mkdir -p "$progs"
for p in mg-run mg-emit mg-layer mg-render; do cp "$bin/$p" "$progs/"; done
out2=$WORK/out2
run "$progs/mg-run" -o "$out2" "${opts[@]}"
expect_rc 0
printf '\0' >> "$progs/mg-layer"
run "$progs/mg-run" -o "$out2" "${opts[@]}"
expect_rc 0
expect_in "$LAST_ERR" '^mg-run: redoing mg-layer 0: its executable changed'
[ "$(ran mg-layer)" -ge 1 ] && [ "$(ran mg-render)" -eq 0 ] ||
    fail "another mg-layer: expected its layers redone and the render reused"
printf '\0' >> "$progs/mg-render"
run "$progs/mg-run" -o "$out2" "${opts[@]}"
expect_rc 0
expect_in "$LAST_ERR" '^mg-run: redoing mg-render: its executable changed'
[ "$(ran mg-render)" -eq 1 ] && [ "$(ran mg-layer)" -eq 0 ] ||
    fail "another mg-render: expected only the render redone"
expect_no_tmp "$WORK"
exit 0
