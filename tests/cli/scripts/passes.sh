# usage: passes.sh BIN SCENE INPUTS WORK CASE [MG-COMPARE]
# Progressive passes of mg-render (issue 12), over the fixture's layers at 32 rows, 1 spp, M 4:
#   CASE time:  --time 1 runs passes until its budget (stats: passes.done N, budget_stopped);
#               --passes N with the same options (and another --threads) gives the same EXR
#               and PNG bytes (cmp); the EXR's mipgather.passes is N.
#   CASE noise: --noise 0.1 --passes 16 against the full render (--passes 16): the stats count
#               stopped pixels (some, not all), the EXR has a "passes" channel, and mg-compare's
#               relMSE to the full render is above 0 and below the uniform 8-pass render's. Why:
#               every pixel gets at least 8 passes (kNoiseMinPasses), the first ones of the full
#               render's; one stopped after k >= 8 is off it by a variance sigma^2 (1/k - 1/16)
#               <= sigma^2 (1/8 - 1/16), the 8-pass render's, and one that did not stop is the
#               full render's exactly (measured 4.7e-4 against 9.9e-4; passes_test.cpp checks
#               the per-pixel bound against T).
#   CASE run:   mg-run passes --passes, --noise, --time and --max-anisotropy to mg-render (its
#               stats show them);
#               a changed --passes redoes the render alone (the layers are skipped).
#   CASE INT, TERM: --passes 100000 in the background, the signal once "pass 1 ... done" is on
#               stderr: exit status 128 + signal, the EXR opens (mg-info --verify) with
#               mipgather.partial naming the signal, the stats say partial and the passes
#               done, the last line names what was kept; no temporaries.
. "$(dirname "$0")/common.sh"
bin=$1 scene=$2 inputs=$3 WORK=$4 case=$5 compare=${6:-}
new_dir "$WORK"
small=(--layers "$inputs/L0.mglayer" "$inputs/L1.mglayer" --height 32 --spp 1 --fg-samples 4)
json() { python3 -c 'import json,sys; v=json.load(open(sys.argv[1]))
for k in sys.argv[2].split("."): v=v[k]
print(str(v).lower() if isinstance(v, bool) else v)' "$1" "$2"; }
exr_attr() {
    "$bin/mg-info" --json "$1" | python3 -c 'import json,sys; print(json.load(sys.stdin)[0]["parameters"].get(sys.argv[1], "absent"))' "$2"
}
case $case in
time)
    run "$bin/mg-render" "$scene" "${small[@]}" --time 1 --threads 2 -o "$WORK/t.exr" \
        --png "$WORK/t.png" --stats "$WORK/t.json" --quiet
    expect_rc 0
    n=$(json "$WORK/t.json" passes.done)
    [ "$n" -ge 1 ] || fail "the stats record $n passes"
    [ "$(json "$WORK/t.json" passes.budget_stopped)" = true ] || [ "$n" -eq 1000000 ] ||
        fail "the time budget did not stop the passes (stopped_by $(json "$WORK/t.json" passes.stopped_by))"
    [ "$(exr_attr "$WORK/t.exr" passes)" = "$n" ] || fail "mipgather.passes is not $n"
    echo "--time 1: $n passes"
    run "$bin/mg-render" "$scene" "${small[@]}" --passes "$n" --threads 1 -o "$WORK/p.exr" \
        --png "$WORK/p.png" --stats "$WORK/p.json" --quiet
    expect_rc 0
    cmp "$WORK/t.exr" "$WORK/p.exr" || fail "--passes $n differs from the --time run of $n passes"
    cmp "$WORK/t.png" "$WORK/p.png" || fail "the previews differ"
    [ "$(json "$WORK/p.json" passes.stopped_by)" = passes ] || fail "--passes did not stop by count"
    # The plain render writes no pass attribute (its bytes are the pre-pass renderer's).
    run "$bin/mg-render" "$scene" "${small[@]}" -o "$WORK/plain.exr" --quiet
    expect_rc 0
    [ "$(exr_attr "$WORK/plain.exr" passes)" = absent ] || fail "the plain render records passes"
    ;;
noise)
    [ -n "$compare" ] || exit 77
    for n in 16 8; do
        run "$bin/mg-render" "$scene" "${small[@]}" --passes $n -o "$WORK/full$n.exr" --quiet
        expect_rc 0
    done
    run "$bin/mg-render" "$scene" "${small[@]}" --passes 16 --noise 0.1 -o "$WORK/a.exr" \
        --stats "$WORK/a.json" --quiet
    expect_rc 0
    stopped=$(json "$WORK/a.json" passes.stopped_pixels)
    pixels=$(json "$WORK/a.json" passes.window_pixels)
    echo "--noise 0.1: $stopped of $pixels pixels stopped, $(json "$WORK/a.json" passes.mean_pixel_passes) passes a pixel"
    [ "$stopped" -gt 0 ] && [ "$stopped" -lt "$pixels" ] || fail "$stopped of $pixels pixels stopped"
    "$bin/mg-info" --json "$WORK/a.exr" | grep -q '"channels": "[^"]*\bpasses\b' ||
        fail "no passes channel in the adaptive EXR"
    relmse() {
        run "$compare" "$1" "$WORK/full16.exr" --json
        expect_rc 0
        python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["combined"]["relmse"])' "$LAST_OUT"
    }
    rel=$(relmse "$WORK/a.exr") rel8=$(relmse "$WORK/full8.exr")
    echo "relMSE against the full render: adaptive $rel, 8 passes $rel8"
    python3 -c 'import sys; sys.exit(0 if 0 < float(sys.argv[1]) < float(sys.argv[2]) else 1)' "$rel" "$rel8" ||
        fail "relMSE $rel against the full render, outside (0, the 8-pass render's $rel8)"
    ;;
INT | TERM)
    set -m
    "$bin/mg-render" "$scene" "${small[@]}" --passes 100000 --threads 1 -o "$WORK/i.exr" \
        --stats "$WORK/i.json" 2>"$WORK/err" &
    pid=$!
    for _ in $(seq 600); do
        grep -q "pass 1 of 100000 done" "$WORK/err" && break
        kill -0 $pid 2>/dev/null || break
        sleep 0.05
    done
    grep -q "pass 1 of 100000 done" "$WORK/err" || fail "no pass reported within 30 s: $(cat "$WORK/err")"
    kill -"$case" $pid
    wait $pid
    rc=$?
    LAST_OUT=/dev/null LAST_ERR=$WORK/err LAST_CMD="mg-render --passes 100000, then kill -$case"
    want=$((128 + $(kill -l "$case")))
    [ "$rc" -eq "$want" ] || fail "exit status $rc after SIG$case, expected $want"
    run "$bin/mg-info" --verify "$WORK/i.exr"
    expect_rc 0
    partial=$(exr_attr "$WORK/i.exr" partial)
    n=$(json "$WORK/i.json" passes.done)
    [ "$partial" = "interrupted by SIG$case after $n passes" ] || fail "mipgather.partial is '$partial'"
    [ "$(json "$WORK/i.json" passes.partial)" = true ] || fail "the stats do not say partial"
    [ "$(json "$WORK/i.json" passes.signal)" = "SIG$case" ] || fail "the stats do not name SIG$case"
    [ "$(exr_attr "$WORK/i.exr" passes)" = "$n" ] || fail "mipgather.passes is not $n"
    tail -n 1 "$WORK/err" | grep -q "^mg-render: interrupted by SIG$case: .*i.exr holds the $n passes finished, marked partial$" ||
        fail "the last line does not say what was kept: $(tail -n 1 "$WORK/err")"
    echo "SIG$case after $n passes: partial image kept"
    expect_no_tmp "$WORK"
    ;;
run)
    # mg-run passes --passes/--time/--noise to mg-render; for resuming they are render options.
    opts=(-o "$WORK/out" --photons 20000 --height 16 --spp 1 --fg-samples 4)
    run "$bin/mg-run" "${opts[@]}" --passes 2 --noise 0.5
    expect_rc 0
    [ "$(json "$WORK/out/render.json" passes.done)" = 2 ] || fail "mg-render did not do --passes 2"
    [ "$(json "$WORK/out/render.json" parameters.noise_target)" = 0.5 ] || fail "--noise not passed"
    run "$bin/mg-run" "${opts[@]}" --passes 3 --noise 0.5
    expect_rc 0
    expect_in "$LAST_ERR" "redoing mg-render: options changed"
    grep -Eq "redoing mg-(emit|layer)" "$LAST_ERR" && fail "a pass option redid more than the render"
    expect_in "$LAST_ERR" "skipped mg-layer 0"
    [ "$(json "$WORK/out/render.json" passes.done)" = 3 ] || fail "the rerun did not do 3 passes"
    run "$bin/mg-run" "${opts[@]}" --time 30 --passes 1
    expect_rc 0
    [ "$(json "$WORK/out/render.json" parameters.time_budget_s)" = 30 ] || fail "--time not passed"
    # A footprint option the same way (the render redone, the layers kept).
    run "$bin/mg-run" "${opts[@]}" --time 30 --passes 1 --max-anisotropy 2
    expect_rc 0
    expect_in "$LAST_ERR" "redoing mg-render: options changed"
    [ "$(json "$WORK/out/render.json" parameters.max_anisotropy)" = 2 ] ||
        fail "--max-anisotropy not passed"
    ;;
*) fail "unknown case $case" ;;
esac
exit 0
