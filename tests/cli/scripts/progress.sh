# usage: progress.sh BIN SCENE INPUTS WORK STAGE
# Progress goes to stderr only when it is a terminal: under a pseudo-terminal (script(1)) the
# stage draws its bar and finishes it at "100.0%"; with stderr redirected to a file there is no
# bar (no '\r', no percentage); with --quiet stderr is empty. STAGE: emit | layer0 (from the
# photons) | layer1 (from L0) | render. Skipped (exit 77) where script(1) is missing.
. "$(dirname "$0")/common.sh"
bin=$1 scene=$2 inputs=$3 WORK=$4 stage=$5
new_dir "$WORK"
command -v script >/dev/null || { echo "script(1) not found: skipped"; exit 77; }
case $stage in
    emit) cmd=("$bin/mg-emit" "$scene" --photons 5000 -o "$WORK/p.mgph") ;;
    layer0) cmd=("$bin/mg-layer" "$inputs/photons.mgph" -o "$WORK/L0.mglayer") ;;
    layer1) cmd=("$bin/mg-layer" "$inputs/L0.mglayer" -o "$WORK/L1.mglayer") ;;
    render) cmd=("$bin/mg-render" "$scene" --layers "$inputs/L0.mglayer" --height 16
                 --fg-samples 8 -o "$WORK/i.exr") ;;
    *) fail "unknown stage $stage" ;;
esac
line=$(printf '%q ' "${cmd[@]}")
LAST_OUT=$WORK/tty.out LAST_ERR=/dev/null LAST_CMD="script -qec '$line' /dev/null"
script -qec "$line" /dev/null </dev/null >"$LAST_OUT" 2>&1 || fail "failed on a terminal"
grep -aq '%' "$LAST_OUT" || fail "no progress bar on a terminal"
# The last bar drawn (the text after the last '\r' before the final newline of the bar).
last=$(tr '\r' '\n' <"$LAST_OUT" | grep -a '%' | tail -n 1)
case $last in
    *"100.0%"*) ;;
    *) fail "the progress bar ends at '$last', not at 100.0%" ;;
esac

run "${cmd[@]}"
expect_rc 0
! grep -aq $'\r' "$LAST_ERR" || fail "a carriage return on a redirected stderr"
! grep -aq '%' "$LAST_ERR" || fail "a progress bar on a redirected stderr"
run "${cmd[@]}" --quiet
expect_rc 0
expect_empty "$LAST_ERR"
exit 0
