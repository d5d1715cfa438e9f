# usage: memory.sh BIN SCENE WORK PART
# The --memory contract (issue 7): a stage given a budget keeps its peak RSS (its own --stats
# peak_rss_bytes, VmHWM) under it, and the budget never changes the output bytes.
#   layer   300k photon paths (~890k stored; in memory the build peaks near 100 MB) with
#           --memory 40M: built out of core, peak under 40 MiB, the file identical to the
#           in-memory build's, also with --threads 1, from stdin, and with --edge-correction;
#           no scratch file left in --temp-dir. Level 1 with --memory 1M: one error line, exit 2.
#   render  a chain from layer 0 at r_0 = 0.003 (~30 MB of layers, more than the budget) rendered
#           with --memory 28M: peak under 28 MiB with the page guard on, and the image identical
#           to the unbudgeted render, whose peak is above 28 MiB (so the budget had to bite).
. "$(dirname "$0")/common.sh"
bin=$1 scene=$2 WORK=$3 part=$4
new_dir "$WORK"
json() { python3 -c "import json,sys; d=json.load(open(sys.argv[1])); print(eval(sys.argv[2]))" "$@"; }
under_budget() {  # STATS: peak_rss_bytes <= memory_budget_bytes
    local peak budget
    peak=$(json "$1" "d['peak_rss_bytes']") budget=$(json "$1" "d['memory_budget_bytes']")
    [ "$peak" -le "$budget" ] || fail "$1: peak RSS $peak bytes over the budget $budget"
}
"$bin/mg-emit" "$scene" --photons 300000 -o "$WORK/p.mgph" --quiet || fail "mg-emit"

case $part in
    layer)
        L() { "$bin/mg-layer" "$@" --quiet || fail "mg-layer $*"; }
        L "$WORK/p.mgph" -o "$WORK/mem.mglayer" --stats "$WORK/mem.json"
        [ "$(json "$WORK/mem.json" "d['partition']['mode']")" = in-memory ] || fail "not in memory"
        mkdir -p "$WORK/tmp"
        for t in 1 2; do
            L "$WORK/p.mgph" -o "$WORK/ooc$t.mglayer" --memory 40M --threads $t \
                --temp-dir "$WORK/tmp" --stats "$WORK/ooc$t.json"
            [ "$(json "$WORK/ooc$t.json" "d['partition']['mode']")" = partitioned ] ||
                fail "--memory 40M did not partition"
            under_budget "$WORK/ooc$t.json"
            cmp "$WORK/mem.mglayer" "$WORK/ooc$t.mglayer" || fail "out of core (--threads $t) differs"
        done
        [ -z "$(ls -A "$WORK/tmp")" ] || fail "scratch files left in --temp-dir: $(ls "$WORK/tmp")"
        "$bin/mg-layer" - -o "$WORK/pipe.mglayer" --memory 40M --quiet --stats "$WORK/pipe.json" \
            <"$WORK/p.mgph" || fail "mg-layer - (stdin)"
        under_budget "$WORK/pipe.json"
        cmp "$WORK/mem.mglayer" "$WORK/pipe.mglayer" || fail "out of core from stdin differs"
        L "$WORK/p.mgph" -o "$WORK/ec-mem.mglayer" --edge-correction
        L "$WORK/p.mgph" -o "$WORK/ec-ooc.mglayer" --edge-correction --memory 40M \
            --stats "$WORK/ec.json"
        under_budget "$WORK/ec.json"
        cmp "$WORK/ec-mem.mglayer" "$WORK/ec-ooc.mglayer" || fail "edge correction out of core differs"
        ! cmp -s "$WORK/mem.mglayer" "$WORK/ec-mem.mglayer" || fail "edge correction changed nothing"
        run "$bin/mg-layer" "$WORK/mem.mglayer" -o "$WORK/L1.mglayer" --memory 1M
        expect_rc 2
        expect_one_error_line mg-layer -- '--memory: level 1 from [0-9]+ estimates needs about'
        expect_no_output "$WORK/L1.mglayer" ;;
    render)
        "$bin/mg-layer" "$WORK/p.mgph" -o "$WORK/L0.mglayer" --radius 0.003 --quiet ||
            fail "mg-layer L0"
        layers="$WORK/L0.mglayer" k=0
        while "$bin/mg-layer" "$WORK/L$k.mglayer" -o "$WORK/L$((k + 1)).mglayer" --quiet \
            2>/dev/null; do
            k=$((k + 1)) layers="$layers $WORK/L$k.mglayer"
        done
        [ "$k" -ge 5 ] || fail "the chain stopped at level $k"
        R() { "$bin/mg-render" "$scene" --layers $layers --height 48 --spp 1 --fg-samples 64 --quiet "$@" ||
            fail "mg-render $*"; }
        R -o "$WORK/free.exr" --stats "$WORK/free.json"
        R -o "$WORK/budget.exr" --stats "$WORK/budget.json" --memory 28M
        [ "$(json "$WORK/free.json" "d['peak_rss_bytes'] > 28 << 20")" = True ] ||
            fail "the unbudgeted render peaks under 28 MiB: the test would not show the guard"
        [ "$(json "$WORK/budget.json" "d['counts']['layer_page_guard']")" = True ] ||
            fail "the page guard is off"
        under_budget "$WORK/budget.json"
        run "$bin/mg-compare" "$WORK/budget.exr" "$WORK/free.exr" --json
        expect_in "$LAST_OUT" '"identical": true' ;;
esac
exit 0
