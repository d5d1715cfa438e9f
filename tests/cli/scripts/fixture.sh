# usage: fixture.sh BIN SCENE WORK
# The inputs the other stage CLI tests share, made once (FIXTURES_SETUP stages_cli_inputs):
#   WORK/photons.mgph  mg-emit SCENE --photons 5000 --chunk 512 (10 chunks)
#   WORK/L0.mglayer    mg-layer photons.mgph;  WORK/L1.mglayer  mg-layer L0.mglayer
# Each is checked with mg-info --verify before any test relies on it. The directory stays until
# the fixture's cleanup test, stages_cli.inputs.cleanup, removes it.
. "$(dirname "$0")/common.sh"
bin=$1 scene=$2 WORK=$3
KEEP_DIR=1  # the other tests read it; stages_cli.inputs.cleanup removes it
new_dir "$WORK"
run "$bin/mg-emit" "$scene" -o "$WORK/photons.mgph" --photons 5000 --chunk 512 --quiet
expect_rc 0
run "$bin/mg-layer" "$WORK/photons.mgph" -o "$WORK/L0.mglayer" --quiet
expect_rc 0
run "$bin/mg-layer" "$WORK/L0.mglayer" -o "$WORK/L1.mglayer" --quiet
expect_rc 0
for f in photons.mgph L0.mglayer L1.mglayer; do
    run "$bin/mg-info" --verify "$WORK/$f"
    expect_rc 0
    expect_in "$LAST_OUT" "$f: OK$"
done
expect_no_tmp "$WORK"
exit 0
