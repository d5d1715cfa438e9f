# usage: stdio.sh BIN SCENE INPUTS WORK [COMPARE]
# "-" where the README promises it, and one-line refusals where a stream cannot work:
#   - a layer from stdin, told apart by its magic: cat L0 | mg-layer - -o L1 gives the fixture's
#     L1; mg-info - < L1 describes level 1; mg-info - < photons, too;
#   - mg-render -o - streams the EXR: same pixels as -o FILE (mg-compare COMPARE); mg-info reads
#     it from stdin;
#   - mg-render -o x.png writes the PNG the --png preview is (cmp); -o x.jpg, --png x.exr, two
#     outputs on stdout, a scene or --photons from stdin, mg-run -o - and a glTF into mg-info's
#     stdin: exit 2 (1 for mg-info) with one line "<program>: error: ...", nothing written.
. "$(dirname "$0")/common.sh"
bin=$1 scene=$2 inputs=$3 WORK=$4 compare=${5:-}
new_dir "$WORK"
set -o pipefail
render=("$bin/mg-render" "$scene" --layers "$inputs/L0.mglayer" --height 16 --fg-samples 8 --quiet)

cat "$inputs/L0.mglayer" | "$bin/mg-layer" - -o "$WORK/L1.mglayer" --quiet 2>"$WORK/l1.err" ||
    fail "cat L0 | mg-layer - failed: $(cat "$WORK/l1.err")"
cmp "$WORK/L1.mglayer" "$inputs/L1.mglayer" || fail "L1 from a layer on stdin differs"
run bash -c '"$1" - <"$2"' _ "$bin/mg-info" "$inputs/L1.mglayer"
expect_rc 0
expect_in "$LAST_OUT" '^-: layer file$'
expect_in "$LAST_OUT" '^  level: +1$'
run bash -c '"$1" --verify - <"$2"' _ "$bin/mg-info" "$inputs/L1.mglayer"
expect_rc 0
expect_in "$LAST_OUT" '^-: OK$'

run "${render[@]}" -o "$WORK/file.exr" --png "$WORK/preview.png"
expect_rc 0
run "${render[@]}" -o -
expect_rc 0
cp "$LAST_OUT" "$WORK/stdout.exr"
[ "$(od -An -tx1 -N4 "$WORK/stdout.exr" | tr -d ' ')" = 762f3101 ] || fail "-o - is not an EXR"
[ ! -e "$WORK/-" ] || fail "mg-render -o - wrote a file named '-'"
if [ -n "$compare" ]; then
    run "$compare" --json "$WORK/stdout.exr" "$WORK/file.exr"
    expect_rc 0
    expect_in "$LAST_OUT" '"identical": true'
fi
run bash -c '"$1" - <"$2"' _ "$bin/mg-info" "$WORK/stdout.exr"
expect_rc 0
expect_in "$LAST_OUT" '^-: EXR image$'
expect_in "$LAST_OUT" '^  fg_samples: +8$'

run "${render[@]}" -o "$WORK/out.png"
expect_rc 0
cmp "$WORK/out.png" "$WORK/preview.png" || fail "-o out.png differs from the --png preview"

refused() {  # refused STATUS PROGRAM REGEX CMD...
    local status=$1 program=$2 regex=$3
    shift 3
    run "$@"
    expect_rc "$status"
    expect_one_error_line "$program" "$regex"
    expect_empty "$LAST_OUT"
}
refused 2 mg-render "unknown image extension '\.jpg'" "${render[@]}" -o "$WORK/x.jpg"
refused 2 mg-render "--png .*x\.exr: the preview is a PNG, not '\.exr'" "${render[@]}" -o "$WORK/y.exr" --png "$WORK/x.exr"
refused 2 mg-render '-o - and --png - would both write to stdout' "${render[@]}" -o - --png -
refused 2 mg-render '^mg-render: error: -: the scene cannot come from stdin' \
    "$bin/mg-render" - -o "$WORK/z.exr" --gather path --height 8 --quiet
refused 2 mg-render '^mg-render: error: -: --photons cannot come from stdin' \
    "$bin/mg-render" "$scene" -o "$WORK/z.exr" --gather photons --photons - --height 8 --quiet
refused 2 mg-emit '^mg-emit: error: -: the scene cannot come from stdin' \
    "$bin/mg-emit" - -o "$WORK/p.mgph" --photons 100
refused 2 mg-emit '-o - and --stats - would both write' "$bin/mg-emit" "$scene" -o - --stats - --photons 100
refused 2 mg-layer '-o - and --stats - would both write' "$bin/mg-layer" "$inputs/L0.mglayer" -o - --stats -
refused 2 mg-run 'mg-run writes a directory' "$bin/mg-run" -o -
refused 1 mg-info 'a glTF scene cannot come from stdin' bash -c '"$1" - <"$2"' _ "$bin/mg-info" "$scene"
left=$(cd "$WORK" && ls | grep -v -E '^(L1\.mglayer|l1\.err|file\.exr|preview\.png|stdout\.exr|out\.png|last\.(out|err))$')
[ -z "$left" ] || fail "files left behind: $left"
exit 0
