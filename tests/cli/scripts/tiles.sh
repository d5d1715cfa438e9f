# usage: tiles.sh BIN SCENE INPUTS WORK
# Tiled rendering (issue 14): mg-render --tile I/N for N = 3 and 5 bands, joined by
# mg-render --assemble in any order, gives the bytes of the untiled render (guided footprint
# gathering, whose guide is planned over the whole image in every tile; and path mode). Refused
# with one error line, exit 1 and no output: a missing tile, one given twice (overlap), a tile of
# another seed, of another tiling, a file that is no tile. Usage errors (exit 2): --tile with
# --crop, more tiles than rows, --assemble with a render option.
. "$(dirname "$0")/common.sh"
bin=$1 scene=$2 INPUTS=$3 WORK=$4
new_dir "$WORK"
W=$WORK
R() { "$bin/mg-render" "$scene" --height 24 --spp 2 --fg-samples 8 --quiet --no-scene-notes "$@" ||
    fail "mg-render $*"; }
layers=(--layers "$INPUTS/L0.mglayer" "$INPUTS/L1.mglayer")
R "${layers[@]}" -o "$W/full.exr" --png "$W/full.png"
for n in 3 5; do
    tiles=()
    for ((i = n - 1; i >= 0; i--)); do
        R "${layers[@]}" --tile "$i/$n" -o "$W/t$i-$n.exr"
        tiles+=("$W/t$i-$n.exr")
    done
    "$bin/mg-render" --assemble "${tiles[@]}" -o "$W/joined$n.exr" --png "$W/joined$n.png" \
        --quiet || fail "mg-render --assemble ($n tiles)"
    cmp "$W/full.exr" "$W/joined$n.exr" || fail "$n tiles joined differ from the untiled render"
    cmp "$W/full.png" "$W/joined$n.png" || fail "$n tiles' preview differs"
done
R --gather path --max-depth 3 -o "$W/path.exr"
R --gather path --max-depth 3 --tile 1/2 -o "$W/p1.exr"
R --gather path --max-depth 3 --tile 0/2 -o "$W/p0.exr"
"$bin/mg-render" --assemble "$W/p1.exr" "$W/p0.exr" -o "$W/pj.exr" --quiet || fail "assemble path"
cmp "$W/path.exr" "$W/pj.exr" || fail "path mode: tiles joined differ"

refused() {  # TILES... -- REGEX
    local args=() out=$W/refused.exr
    while [ "$1" != -- ]; do args+=("$1"); shift; done
    run "$bin/mg-render" --assemble "${args[@]}" -o "$out" --quiet
    expect_error_rc
    expect_one_error_line mg-render "$2"
    expect_no_output "$out"
}
refused "$W/t0-3.exr" "$W/t2-3.exr" -- 't0-3.exr: tile 1/3 is missing'
refused "$W/t0-3.exr" "$W/t1-3.exr" "$W/t1-3.exr" "$W/t2-3.exr" -- 'tile 1/3 is given twice .*overlap'
refused "$W/t0-3.exr" "$W/t1-5.exr" "$W/t2-3.exr" -- 't1-5.exr: a tile of 5, not 3 tiles'
R "${layers[@]}" --tile 1/3 --seed 7 -o "$W/seed.exr"
refused "$W/t0-3.exr" "$W/seed.exr" "$W/t2-3.exr" -- 'seed.exr: rendered with another mipgather\.'
refused "$W/full.exr" -- 'full.exr: not a tile'
refused "$W/t0-3.exr" "$W/p1.exr" "$W/t2-3.exr" -- 'a tile of 2, not 3'

usage() {  # ARGS...: exit 2
    run "$bin/mg-render" "$@" --quiet
    [ "$rc" -eq 2 ] || fail "mg-render $*: exit $rc, expected 2"
}
usage "$scene" "${layers[@]}" --tile 0/2 --crop 0,0,4,4 -o "$W/u.exr"
usage "$scene" "${layers[@]}" --height 24 --tile 0/25 -o "$W/u.exr"
usage "$scene" "${layers[@]}" --tile 2/2 -o "$W/u.exr"
usage --assemble "$W/t0-3.exr" --spp 4 -o "$W/u.exr"
usage "$scene" --assemble "$W/t0-3.exr" -o "$W/u.exr"
exit 0
