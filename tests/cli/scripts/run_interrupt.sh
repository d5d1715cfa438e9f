# usage: run_interrupt.sh BIN WORK SIG [COMPARE]
# A signal to mg-run alone (what a farm manager sends) while mg-render runs under it:
#   SIG INT, TERM: passed on to the stage; mg-run waits for it and exits with its status
#                  (128 + SIG), saying it was interrupted; the stage's pid is gone (checked by
#                  pid: dead, or a zombie waiting for its new parent to reap it), no temporary
#                  is left. TERM also resumes: run again, mg-run skips mg-emit and every layer,
#                  renders, and the layers, the PNG and the EXR's pixels (mg-compare COMPARE,
#                  when given) equal those of an uninterrupted run.
#   SIG KILL:      mg-run cannot pass it on; the stage gets SIGTERM as its parent dies
#                  (PR_SET_PDEATHSIG): it is gone within 5 s, with no temporary left.
. "$(dirname "$0")/common.sh"
bin=$1 WORK=$2 sig=$3 compare=${4:-}
new_dir "$WORK"
set -m
opts=(--photons 20000 --height 48 --fg-samples 384 --memory 256M)
out=$WORK/out
# One thread: the render lasts seconds (the resumed and reference runs use all cores).
"$bin/mg-run" -o "$out" "${opts[@]}" --threads 1 >"$WORK/run.out" 2>"$WORK/run.err" &
runner=$!
stage=
for _ in $(seq 400); do
    stage=$(pgrep -P $runner -x mg-render)
    [ -n "$stage" ] && break
    kill -0 $runner 2>/dev/null || break
    sleep 0.05
done
LAST_OUT=$WORK/run.out LAST_ERR=$WORK/run.err LAST_CMD="mg-run ${opts[*]}, then kill -$sig"
[ -n "$stage" ] || fail "mg-render never started under mg-run"
sleep 0.5
kill -0 "$stage" 2>/dev/null || fail "mg-render ended before the signal (give it more work)"
kill -"$sig" $runner
wait $runner
rc=$?
# gone PID: not alive, or a zombie (exited, not yet reaped by its new parent).
gone() { [ ! -e /proc/$1 ] || grep -q '^State:.*Z' /proc/$1/status 2>/dev/null; }
for _ in $(seq 100); do
    gone "$stage" && break
    sleep 0.05
done
gone "$stage" || { kill -9 "$stage"; fail "mg-render (pid $stage) is still running after mg-run got SIG$sig"; }
expect_no_tmp "$WORK"
[ ! -e "$out/image.exr" ] || fail "image.exr written by an interrupted render"
if [ "$sig" = KILL ]; then
    [ "$rc" -eq 137 ] || fail "mg-run exit status $rc after SIGKILL, expected 137"
    exit 0
fi
want=$((128 + $(kill -l "$sig")))
[ "$rc" -eq "$want" ] || fail "mg-run exit status $rc after SIG$sig, expected $want"
# (mg-render, once its passes have begun, adds that it kept no pass.)
grep -Eq "^mg-render: interrupted by SIG$sig( before the first pass finished: nothing written)?$" "$WORK/run.err" ||
    fail "mg-render was not interrupted"
tail -n 1 "$WORK/run.err" | grep -Eq "^mg-run: interrupted by SIG$sig while mg-render ran" ||
    fail "mg-run did not say it was interrupted"
[ "$sig" = TERM ] || exit 0

# Resumed: every finished step skipped, the render done, the same bytes as a run in one go.
run "$bin/mg-run" -o "$out" "${opts[@]}"
expect_rc 0
expect_in "$LAST_ERR" '^mg-run: skipped mg-emit: '
expect_in "$LAST_ERR" '^mg-run: skipped mg-layer 0: '
! grep -q 'skipped mg-render' "$LAST_ERR" || fail "the interrupted render was skipped"
grep -q 'mg-run: .*/mg-render ' "$LAST_ERR" || fail "the render was not run again"
! grep -q '/mg-emit \|/mg-layer ' "$LAST_ERR" || fail "a finished step was run again"
cp "$LAST_ERR" "$WORK/resumed.err"
run "$bin/mg-run" -o "$WORK/ref" "${opts[@]}" --quiet
expect_rc 0
for f in "$WORK"/ref/layer*.mglayer "$WORK/ref/image.png"; do
    cmp "$f" "$out/$(basename "$f")" || fail "$(basename "$f") differs from the uninterrupted run's"
done
layers=$(ls "$out"/layer*.mglayer | wc -l)
[ "$(grep -c 'skipped mg-layer' "$WORK/resumed.err")" -eq "$layers" ] ||
    fail "not every one of the $layers layers was skipped"
if [ -n "$compare" ]; then
    run "$compare" --json "$out/image.exr" "$WORK/ref/image.exr"
    expect_rc 0
    expect_in "$LAST_OUT" '"identical": true'
fi
exit 0
