# usage: pipe.sh BIN SCENE INPUTS WORK
# "-" means stdout/stdin: mg-emit -o - | mg-layer - -o L0 gives the same bytes as through files
# (INPUTS holds the fixture's photons.mgph and L0.mglayer, made with the same options), and
# each stage's stdout equals its file output. A photon stream cut short is an error at the
# byte where it ends.
. "$(dirname "$0")/common.sh"
bin=$1 scene=$2 inputs=$3 WORK=$4
new_dir "$WORK"
set -o pipefail
emit=("$bin/mg-emit" "$scene" --photons 5000 --chunk 512 --quiet)

"${emit[@]}" -o - 2>"$WORK/emit.err" | "$bin/mg-layer" - -o "$WORK/L0.mglayer" --quiet ||
    fail "mg-emit -o - | mg-layer - failed: $(cat "$WORK/emit.err")"
cmp "$WORK/L0.mglayer" "$inputs/L0.mglayer" || fail "L0 through a pipe differs from L0 through a file"

run "${emit[@]}" -o -
expect_rc 0
expect_empty "$LAST_ERR"
cmp "$LAST_OUT" "$inputs/photons.mgph" || fail "mg-emit -o - differs from mg-emit -o FILE"

run "$bin/mg-layer" "$inputs/photons.mgph" -o - --quiet
expect_rc 0
cmp "$LAST_OUT" "$inputs/L0.mglayer" || fail "mg-layer -o - differs from mg-layer -o FILE"

run "$bin/mg-layer" "$inputs/L0.mglayer" -o - --quiet
expect_rc 0
cmp "$LAST_OUT" "$inputs/L1.mglayer" || fail "mg-layer L0 -o - differs from mg-layer L0 -o FILE"

# mg-info reads a photon stream from stdin.
"$bin/mg-info" --verify - <"$inputs/photons.mgph" >"$WORK/info.out" 2>&1 ||
    fail "mg-info --verify - failed: $(cat "$WORK/info.out")"
grep -q '^-: OK$' "$WORK/info.out" || fail "mg-info --verify - did not print '-: OK'"

# A stream cut at byte 1000 (inside chunk 0's payload): an error at the end of the stream (where
# it ends, or the trailer's last 8 bytes), naming "-" (what the user gave, not a scratch copy);
# nothing is written and no scratch file is left.
LAST_OUT=$WORK/cut.out LAST_ERR=$WORK/cut.err LAST_CMD="head -c 1000 photons | mg-layer -"
head -c 1000 "$inputs/photons.mgph" | "$bin/mg-layer" - -o "$WORK/cut.mglayer" --quiet \
    >"$LAST_OUT" 2>"$LAST_ERR"
rc=$?
expect_error_rc
expect_one_error_line mg-layer '^mg-layer: error: -: offset (1000|992): .*truncated'
expect_no_output "$WORK/cut.mglayer"
left=$(cd "$WORK" && ls | grep -v -E '^(L0\.mglayer|info\.out|emit\.err|last\.(out|err)|cut\.(out|err))$')
[ -z "$left" ] || fail "files left behind: $left"
exit 0
