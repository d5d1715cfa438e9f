# usage: special_outputs.sh BIN SCENE INPUTS WORK KIND
# Outputs that are not regular files are written in place, never replaced by a rename:
#   KIND chardev: a character device made with mknod (1,3: a twin of /dev/null) in WORK; needs
#                 root (skipped otherwise). Every output option of every stage (-o, --stats,
#                 --png) is pointed at it: afterwards it is still that device, and nothing
#                 else is in WORK.
#   KIND fifo:    a FIFO in WORK with a reader: each stage's -o (and mg-emit's --stats) goes
#                 through it; the FIFO stays a FIFO, and the bytes read equal those the stage
#                 writes to a regular file (photons, layers: cmp; the EXR: mg-info reads it).
#   KIND symlink: -o a symbolic link to a regular file: the link stays, its target is replaced.
. "$(dirname "$0")/common.sh"
bin=$1 scene=$2 inputs=$3 WORK=$4 kind=$5
new_dir "$WORK"
emit=("$bin/mg-emit" "$scene" --photons 5000 --chunk 512 --quiet)
render=("$bin/mg-render" "$scene" --layers "$inputs/L0.mglayer" --height 16 --fg-samples 8 --quiet)
# only_entries NAME...: WORK holds exactly these names.
only_entries() {
    local got want
    got=$(cd "$WORK" && ls -A | grep -v -E '^last\.(out|err)$' | sort | tr '\n' ' ')
    want=$(printf '%s\n' "$@" | sort | tr '\n' ' ')
    [ "$got" = "$want" ] || fail "WORK holds '$got', expected '$want'"
}
case $kind in
chardev)
    [ "$(id -u)" -eq 0 ] || { echo "not root: mknod is not allowed, skipped"; exit 77; }
    dev=$WORK/null
    mknod "$dev" c 1 3 2>/dev/null || { echo "mknod failed (no device nodes here), skipped"; exit 77; }
    check_dev() {
        [ -c "$dev" ] || fail "$1 replaced the device with a $(stat -c %F "$dev")"
        [ "$(stat -c %t:%T "$dev")" = 1:3 ] || fail "$1: the device changed"
        only_entries null
    }
    run "${emit[@]}" -o "$dev" --stats "$dev"
    expect_rc 0
    check_dev "mg-emit -o/--stats"
    run "$bin/mg-layer" "$inputs/photons.mgph" -o "$dev" --stats "$dev" --quiet
    expect_rc 0
    check_dev "mg-layer -o/--stats (layer 0)"
    run "$bin/mg-layer" "$inputs/L0.mglayer" -o "$dev" --quiet
    expect_rc 0
    check_dev "mg-layer -o (layer 1)"
    run "${render[@]}" -o "$dev" --png "$dev" --stats "$dev"
    expect_rc 0
    check_dev "mg-render -o/--png/--stats"
    ;;
fifo)
    fifo=$WORK/fifo
    mkfifo "$fifo" || fail "mkfifo failed"
    # through NAME CMD...: CMD writes to the FIFO while cat copies it to WORK/NAME.
    through() {
        local name=$1
        shift
        cat "$fifo" >"$WORK/$name" &
        local reader=$!
        run "$@"
        wait $reader
        expect_rc 0
        [ -p "$fifo" ] || fail "$* replaced the FIFO with a $(stat -c %F "$fifo")"
    }
    through photons.got "${emit[@]}" -o "$fifo"
    cmp "$WORK/photons.got" "$inputs/photons.mgph" || fail "mg-emit through a FIFO differs"
    through stats.got "${emit[@]}" -o "$WORK/p.mgph" --stats "$fifo"
    python3 -c 'import json,sys; json.load(open(sys.argv[1]))' "$WORK/stats.got" ||
        fail "--stats through a FIFO is not JSON"
    through L0.got "$bin/mg-layer" "$inputs/photons.mgph" -o "$fifo" --quiet
    cmp "$WORK/L0.got" "$inputs/L0.mglayer" || fail "mg-layer through a FIFO differs"
    through image.got "${render[@]}" -o "$fifo"
    run "$bin/mg-info" "$WORK/image.got"
    expect_rc 0
    expect_in "$LAST_OUT" '^  gather: +footprint$'
    only_entries fifo photons.got stats.got p.mgph L0.got image.got
    ;;
symlink)
    cp "$inputs/L1.mglayer" "$WORK/target.mglayer"
    ln -s target.mglayer "$WORK/link.mglayer"
    run "$bin/mg-layer" "$inputs/photons.mgph" -o "$WORK/link.mglayer" --quiet
    expect_rc 0
    [ -L "$WORK/link.mglayer" ] || fail "the symbolic link was replaced by a file"
    cmp "$WORK/target.mglayer" "$inputs/L0.mglayer" || fail "the link's target was not replaced"
    only_entries target.mglayer link.mglayer
    ;;
*) fail "unknown kind $kind" ;;
esac
exit 0
