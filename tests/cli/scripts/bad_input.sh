# usage: bad_input.sh BIN SCENE INPUTS WORK TOOL FORMAT CASE
# Feeds one damaged copy of a fixture file to one reader and checks the contract: exit status 1,
# exactly one line on stderr, "mg-<tool>: error: <file>: offset N: ..." with the offset the
# format README gives for that damage, and no output file (nor a temporary) left behind.
#   TOOL    layer (mg-layer BAD -o out.mglayer), info (mg-info --verify BAD),
#           render (mg-render --layers L0 BAD -o out.exr --png out.png; the second layer is the
#           bad one, so the message must name it), render-photons (--gather photons --photons BAD)
#   FORMAT  photons (from INPUTS/photons.mgph) or layer (INPUTS/L0.mglayer; L1.mglayer for render)
#   CASE    truncated | flip (a byte of the first chunk payload / of the estimates) |
#           cells (layer: a byte of the cell table) | magic | empty | newer (major version 3) |
#           missing (no such file: the message names it, no offset)
. "$(dirname "$0")/common.sh"
bin=$1 scene=$2 inputs=$3 WORK=$4 tool=$5 format=$6 case=$7
new_dir "$WORK"

if [ "$format" = photons ]; then
    src=$inputs/photons.mgph ext=mgph
elif [ "$tool" = render ]; then
    src=$inputs/L1.mglayer ext=mglayer
else
    src=$inputs/L0.mglayer ext=mglayer
fi
bad=$WORK/bad-$case.$ext
size=$(file_size "$src")

# The damage, and the offset the README says the reader reports for it.
case $case in
    truncated)
        cut=$((size / 2))
        head -c "$cut" "$src" >"$bad"
        if [ "$format" = photons ]; then
            # At the end of the file: where the stream ends ("truncated"), or the trailer's
            # last 8 bytes that a reader seeking to the end checks first.
            want="offset ($cut|$((cut - 8))): .*truncated"
        else
            # The trailer (last 16 bytes) is checked first: a cut file fails there.
            want="offset $((cut - 16)): .*(truncated|trailer)"
        fi ;;
    flip)
        if [ "$format" = photons ]; then
            # Chunk 0's payload starts at 16 + 8 + 112 + 40 = 176; the error names that start.
            [ "$(od -An -tu4 -j140 -N4 "$src" | tr -d ' ')" -gt 40 ] || fail "chunk 0 too small"
            flip_byte "$src" 1000 "$bad"
            want="offset 176: .*payload"
        else
            # Section table at 208: entries of 32 bytes from 216 (kind u32, offset u64 at +8).
            [ "$(od -An -tu4 -j216 -N4 "$src" | tr -d ' ')" -eq 1 ] || fail "entry 0 is not the estimates"
            est=$(read_u64 "$src" 224)
            flip_byte "$src" $((est + 32 * 10 + 20)) "$bad"  # estimate 10's irradiance
            want="offset $est: "
        fi ;;
    cells)
        [ "$format" = layer ] || fail "cells applies to layer files"
        [ "$(od -An -tu4 -j248 -N4 "$src" | tr -d ' ')" -eq 2 ] || fail "entry 1 is not the cell table"
        cells=$(read_u64 "$src" 256)
        flip_byte "$src" $((cells + 3)) "$bad"
        want="offset $cells: " ;;
    magic)
        flip_byte "$src" 0 "$bad"
        want="offset 0: " ;;
    empty)
        : >"$bad"
        want="offset 0: " ;;
    newer)
        cp "$src" "$bad" && chmod u+w "$bad"
        patch_u16 "$bad" 8 3
        [ "$(od -An -tu2 -j8 -N2 "$bad" | tr -d ' ')" -eq 3 ] || fail "could not patch the version"
        want="offset 8: .*version 3\\.[0-9]+ is newer" ;;
    missing)
        want="" ;;
    *) fail "unknown case $case" ;;
esac

name=$(basename "$bad" | sed 's/\./\\./g')
out=$WORK/out
case $tool in
    layer)
        run "$bin/mg-layer" "$bad" -o "$out.mglayer" --quiet
        stage=mg-layer outputs=("$out.mglayer") ;;
    info)
        run "$bin/mg-info" --verify "$bad"
        stage=mg-info outputs=()
        ! grep -q ': OK$' "$LAST_OUT" || fail "mg-info printed OK for a damaged file" ;;
    render)
        run "$bin/mg-render" "$scene" -o "$out.exr" --png "$out.png" --stats "$out.json" \
            --layers "$inputs/L0.mglayer" "$bad" --height 16 --fg-samples 8 --quiet
        stage=mg-render outputs=("$out.exr" "$out.png" "$out.json") ;;
    render-photons)
        run "$bin/mg-render" "$scene" -o "$out.exr" --png "$out.png" --stats "$out.json" \
            --gather photons --photons "$bad" --height 16 --fg-samples 8 --quiet
        stage=mg-render outputs=("$out.exr" "$out.png" "$out.json") ;;
    *) fail "unknown tool $tool" ;;
esac

expect_error_rc
if [ "$case" = missing ]; then
    expect_one_error_line "$stage" "^$stage: error: ([^ ]*/)?$name: "
else
    expect_one_error_line "$stage" "^$stage: error: ([^ ]*/)?$name: $want"
fi
[ ${#outputs[@]} -eq 0 ] || expect_no_output "${outputs[@]}"
expect_no_tmp "$WORK"
exit 0
