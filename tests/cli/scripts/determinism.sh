# usage: determinism.sh BIN SCENE WORK PART
# Output bytes do not depend on --threads (each main.cpp promises it):
#   emit    mg-emit --threads 1 and 2 (10 chunks, so both threads get work): identical bytes;
#   layer   mg-layer --threads 1 and 2 on the same photons, then on the same L0: identical;
#   render  mg-render --threads 1 and 2: identical EXR bytes (no timing in the image: issue 12),
#           and mg-compare --json finds rmse 0 ("identical": true).
# Each part also checks that a different --seed does change the output, so the comparison
# would see a difference if there were one.
. "$(dirname "$0")/common.sh"
bin=$1 scene=$2 WORK=$3 part=$4
new_dir "$WORK"
emit() { "$bin/mg-emit" "$scene" --photons 5000 --chunk 512 --quiet "$@" || fail "mg-emit $*"; }

case $part in
    emit)
        emit -o "$WORK/t1.mgph" --threads 1
        emit -o "$WORK/t2.mgph" --threads 2
        cmp "$WORK/t1.mgph" "$WORK/t2.mgph" || fail "mg-emit --threads 1 and 2 differ"
        emit -o "$WORK/seed2.mgph" --threads 2 --seed 2
        ! cmp -s "$WORK/t1.mgph" "$WORK/seed2.mgph" || fail "--seed 2 gave the same photons" ;;
    layer)
        emit -o "$WORK/p.mgph" --threads 2
        emit -o "$WORK/p2.mgph" --threads 2 --seed 2
        for t in 1 2; do
            "$bin/mg-layer" "$WORK/p.mgph" -o "$WORK/L0-t$t.mglayer" --threads $t --quiet &&
                "$bin/mg-layer" "$WORK/L0-t$t.mglayer" -o "$WORK/L1-t$t.mglayer" --threads $t \
                    --quiet || fail "mg-layer --threads $t"
        done
        cmp "$WORK/L0-t1.mglayer" "$WORK/L0-t2.mglayer" || fail "L0: --threads 1 and 2 differ"
        cmp "$WORK/L1-t1.mglayer" "$WORK/L1-t2.mglayer" || fail "L1: --threads 1 and 2 differ"
        "$bin/mg-layer" "$WORK/p2.mgph" -o "$WORK/L0-seed2.mglayer" --quiet || fail "mg-layer"
        ! cmp -s "$WORK/L0-t1.mglayer" "$WORK/L0-seed2.mglayer" ||
            fail "L0 from other photons is identical" ;;
    render)
        compare=$5
        emit -o "$WORK/p.mgph"
        "$bin/mg-layer" "$WORK/p.mgph" -o "$WORK/L0.mglayer" --quiet &&
            "$bin/mg-layer" "$WORK/L0.mglayer" -o "$WORK/L1.mglayer" --quiet || fail "mg-layer"
        render() {
            "$bin/mg-render" "$scene" --layers "$WORK/L0.mglayer" "$WORK/L1.mglayer" \
                --height 16 --fg-samples 8 --quiet "$@" || fail "mg-render $*"
        }
        render -o "$WORK/t1.exr" --threads 1
        render -o "$WORK/t2.exr" --threads 2
        render -o "$WORK/seed2.exr" --threads 2 --seed 2
        cmp "$WORK/t1.exr" "$WORK/t2.exr" || fail "the EXRs of --threads 1 and 2 differ as files"
        run "$compare" "$WORK/t2.exr" "$WORK/t1.exr" --json
        expect_rc 0
        expect_in "$LAST_OUT" '"identical": true'
        tr -d '\n' <"$LAST_OUT" | grep -Eq '"combined": \{ *"rmse": 0,' ||
            fail "combined rmse is not 0"
        run "$compare" "$WORK/seed2.exr" "$WORK/t1.exr" --json
        expect_rc 0
        expect_in "$LAST_OUT" '"identical": false'
        ;;
    *) fail "unknown part $part" ;;
esac
expect_no_tmp "$WORK"
exit 0
