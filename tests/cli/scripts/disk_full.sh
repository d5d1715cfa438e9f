# usage: disk_full.sh BIN SCENE INPUTS WORK STAGE
# A full disk (simulated with ulimit -f 64: files capped at 64 KiB; SIGXFSZ ignored so that
# write() fails with EFBIG instead of killing the process) gives exit status 1, one line
# "mg-<stage>: error: OUT: offset 65536: write failed: ..." (mg-render's EXR too: it is
# encoded in memory and written like any output), no file under the final name, no temporary;
# an existing output is left as it was.
#   STAGE  emit (20000 photons, ~1.4 MB), emit-small (5000 photons, 350 KB), emit-replace
#          (over an existing valid file), emit-stdout (-o -: the error names "-"),
#          layer (L0 from the fixture photons, 270 KB), render (EXR of 96 rows, > 64 KiB)
. "$(dirname "$0")/common.sh"
bin=$1 scene=$2 inputs=$3 WORK=$4 stage=$5
new_dir "$WORK"
capped() { (trap '' XFSZ; ulimit -f 64; exec "$@"); }
# The offset is how far the file got: exactly the cap, 64 KiB.
offset='offset 65536: write failed: File too large'
case $stage in
    emit | emit-small | emit-replace)
        n=20000
        [ "$stage" = emit-small ] && n=5000
        out=$WORK/out.mgph
        [ "$stage" = emit-replace ] && cp "$inputs/photons.mgph" "$out"
        run capped "$bin/mg-emit" "$scene" -o "$out" --photons $n --quiet
        expect_error_rc
        expect_one_error_line mg-emit "^mg-emit: error: $out: $offset"
        if [ "$stage" = emit-replace ]; then
            cmp "$out" "$inputs/photons.mgph" || fail "the old output was changed"
        else
            expect_no_output "$out"
        fi ;;
    emit-stdout)
        run capped "$bin/mg-emit" "$scene" -o - --photons 20000 --quiet
        expect_error_rc
        expect_one_error_line mg-emit "^mg-emit: error: -: $offset" ;;
    layer)
        out=$WORK/out.mglayer
        run capped "$bin/mg-layer" "$inputs/photons.mgph" -o "$out" --quiet
        expect_error_rc
        expect_one_error_line mg-layer "^mg-layer: error: $out: $offset"
        expect_no_output "$out" ;;
    render)
        out=$WORK/out
        run capped "$bin/mg-render" "$scene" -o "$out.exr" --png "$out.png" --layers \
            "$inputs/L0.mglayer" --height 96 --fg-samples 1 --quiet
        expect_error_rc
        expect_one_error_line mg-render "^mg-render: error: $out\\.exr: $offset"
        expect_no_output "$out.exr" "$out.png" ;;
    *) fail "unknown stage $stage" ;;
esac
expect_no_tmp "$WORK"
exit 0
