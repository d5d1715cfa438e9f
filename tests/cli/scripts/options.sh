# usage: options.sh BIN SCENE INPUTS WORK
# Option errors a user hits (issue 12), each one line naming the option and its limit, exit 2,
# nothing written:
#   --width 1000000 and --height 0 (given 0 is not "the default") to mg-render, and to mg-run
#   before it emits anything; --threads -3 to mg-render, mg-layer and mg-run; a missing
#   positional names what is missing; --memory 1K is reported as 1 KiB, not "0 MiB".
. "$(dirname "$0")/common.sh"
bin=$1 scene=$2 inputs=$3 WORK=$4
new_dir "$WORK"
render=("$bin/mg-render" "$scene" -o "$WORK/x.exr" --gather path --fg-samples 2)
refused() {  # refused PROGRAM REGEX CMD...: exit 2, one line, nothing written
    local program=$1 regex=$2
    shift 2
    run "$@"
    expect_rc 2
    expect_one_error_line "$program" "$regex"
    expect_no_output "$WORK/x.exr"
}
refused mg-render '--width 1000000: out of range \(1\.\.16384\)$' "${render[@]}" --width 1000000
refused mg-render '--height 0: out of range \(1\.\.16384\)$' "${render[@]}" --height 0
refused mg-render '--width 0: out of range \(1\.\.16384\)$' "${render[@]}" --width 0
refused mg-render '--spp 0: out of range \(1\.\.1000000\)$' "${render[@]}" --spp 0
refused mg-render '--threads -3: out of range \(0\.\.4096; 0 = all cores\)$' "${render[@]}" --threads -3
refused mg-render 'missing argument: mg-render needs SCENE' "$bin/mg-render" -o "$WORK/x.exr"
refused mg-layer '--threads -3: out of range' "$bin/mg-layer" "$inputs/L0.mglayer" -o "$WORK/x.exr" --threads -3
refused mg-layer 'missing argument: mg-layer needs PHOTONS or L\(k-1\)' "$bin/mg-layer" -o "$WORK/x.exr"
refused mg-emit 'missing argument: mg-emit needs SCENE' "$bin/mg-emit" -o "$WORK/x.exr"
for bad in "--height 0" "--width 1000000" "--threads -3" "--spp 0" "--max-levels 101"; do
    # shellcheck disable=SC2086
    refused mg-run "${bad%% *} [^ ]+: out of range" "$bin/mg-run" "$scene" -o "$WORK/run" $bad
    [ ! -e "$WORK/run/emit.json" ] || fail "mg-run emitted photons before refusing $bad"
done
# A budget too small to render in is reported in readable units.
run "${render[@]}" --memory 1K --height 4 --quiet
expect_rc 2
expect_one_error_line mg-render 'over the budget of 1 KiB$'
run "$bin/mg-layer" "$inputs/L0.mglayer" -o "$WORK/x.mglayer" --memory 1K --quiet
expect_rc 2
expect_one_error_line mg-layer ', over the budget of 1 KiB$'
expect_no_tmp "$WORK"
exit 0
