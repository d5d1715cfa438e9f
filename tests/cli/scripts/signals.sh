# usage: signals.sh BIN SCENE INPUTS WORK STAGE SIG
# SIG (INT, TERM or HUP) to a stage in the middle of its work: exit status 128 + SIG, one line
# "mg-<stage>: interrupted by SIG<SIG>" on stderr, no output and no temporary left. Each case
# waits until the stage holds a temporary before it sends the signal, so a handler that forgot
# one fails:
#   STAGE emit:  mg-emit --photons 3000000 --threads 1 writing OUT.tmp.<pid> (streamed chunks);
#   STAGE layer: mg-layer - reading photons from a pipe that stays open: its scratch copy of
#                stdin (in --temp-dir) exists until the build starts;
#   STAGE render: mg-render 64 px at M = 512, one thread (seconds), interrupted 0.5 s into the
#                render (its outputs are written at the end: none may appear; with no pass
#                finished it writes nothing and says so).
# Background jobs of a non-interactive shell ignore SIGINT; job control (set -m) keeps it.
. "$(dirname "$0")/common.sh"
bin=$1 scene=$2 inputs=$3 WORK=$4 stage=$5 sig=$6
new_dir "$WORK"
set -m
mkdir "$WORK/tmp"
case $stage in
emit)
    out=$WORK/out.mgph
    "$bin/mg-emit" "$scene" -o "$out" --photons 3000000 --threads 1 --quiet 2>"$WORK/err" &
    pid=$!
    ready() { [ -s "$out.tmp.$pid" ]; }
    ;;
layer)
    out=$WORK/L0.mglayer
    mkfifo "$WORK/in"
    "$bin/mg-layer" - -o "$out" --temp-dir "$WORK/tmp" --quiet <"$WORK/in" 2>"$WORK/err" &
    pid=$!
    exec 3>"$WORK/in"  # held open: the stage waits for the rest of stdin
    cat "$inputs/photons.mgph" >&3
    ready() { [ -n "$(ls -A "$WORK/tmp")" ]; }
    ;;
render)
    out=$WORK/image.exr
    "$bin/mg-render" "$scene" --layers "$inputs/L0.mglayer" --height 64 --fg-samples 512 \
        --threads 1 -o "$out" --png "$WORK/image.png" --stats "$WORK/render.json" --quiet \
        2>"$WORK/err" &
    pid=$!
    ready() { sleep 0.5; }  # its outputs are written at the end: this is mid-render
    ;;
*) fail "unknown stage $stage" ;;
esac
for _ in $(seq 200); do
    ready && break
    kill -0 $pid 2>/dev/null || break
    sleep 0.05
done
kill -0 $pid 2>/dev/null || fail "mg-$stage ended before the signal (give it more work)"
ready || fail "mg-$stage held no temporary within 10 s"
kill -"$sig" $pid
wait $pid
rc=$?
exec 3>&- 2>/dev/null
LAST_OUT=/dev/null LAST_ERR=$WORK/err LAST_CMD="mg-$stage, then kill -$sig"
want=$((128 + $(kill -l "$sig")))
[ "$rc" -eq "$want" ] || fail "exit status $rc after SIG$sig, expected $want"
line="mg-$stage: interrupted by SIG$sig"
# mg-render, once its passes have begun (after the guide's pre-pass), ends the pass under way at
# its next row and says that no pass was kept; before that it ends at once, as the others.
err=$(cat "$WORK/err")
[ "$stage" = render ] && [ "$err" = "$line before the first pass finished: nothing written" ] ||
    [ "$err" = "$line" ] || fail "stderr is not the one line '$line[ before the first pass...]'"
expect_no_output "$out" "$WORK/image.png" "$WORK/render.json"
expect_no_tmp "$WORK"
[ -z "$(ls -A "$WORK/tmp")" ] || fail "scratch files left in --temp-dir: $(ls "$WORK/tmp")"
exit 0
