# Helpers sourced by the stage CLI test scripts (tests/cli/stages.cmake). Each script gets the
# bin directory and its own scratch directory; a failing check prints FAIL and what the
# program printed, and exits 1.
set -u

# fail MESSAGE: print the message, the captured output of the last run, and exit 1.
fail() {
    echo "FAIL: $*"
    if [ -n "${LAST_OUT:-}" ]; then
        echo "--- stdout of: ${LAST_CMD:-}"; head -c 4000 "$LAST_OUT"
        echo "--- stderr:"; head -c 4000 "$LAST_ERR"
    fi
    exit 1
}

# new_dir DIR: an empty scratch directory, removed when the script ends in success (0) or a
# skip (77) and kept for inspection after a failure. KEEP_DIR=1 keeps it in any case (the
# fixture's shared inputs, removed by their own cleanup test).
new_dir() {
    rm -rf "$1" && mkdir -p "$1" || fail "cannot create $1"
    SCRATCH_DIRS+=("$1")
    trap remove_scratch_dirs EXIT
}
SCRATCH_DIRS=()
remove_scratch_dirs() {
    local rc=$?
    if [ "${KEEP_DIR:-0}" != 1 ] && { [ $rc -eq 0 ] || [ $rc -eq 77 ]; }; then
        rm -rf "${SCRATCH_DIRS[@]}"
    elif [ $rc -ne 0 ] && [ $rc -ne 77 ]; then
        echo "(scratch files kept in ${SCRATCH_DIRS[*]})"
    fi
    exit $rc
}

# run CMD...: runs CMD with stdout and stderr captured in $WORK/last.{out,err}; sets $rc.
run() {
    LAST_OUT=$WORK/last.out LAST_ERR=$WORK/last.err LAST_CMD="$*"
    "$@" >"$LAST_OUT" 2>"$LAST_ERR"
    rc=$?
}

expect_rc() { [ "$rc" -eq "$1" ] || fail "exit status $rc, expected $1"; }
# A failure reported by the program itself: 1, not a usage error (2) nor a signal (>128).
expect_error_rc() { [ "$rc" -eq 1 ] || fail "exit status $rc, expected 1 (an error, not a crash)"; }

# expect_one_error_line STAGE REGEX: stderr is exactly one line, "STAGE: error: ...", and it
# matches the extended regex REGEX.
expect_one_error_line() {
    local lines
    lines=$(wc -l <"$LAST_ERR")
    [ "$lines" -eq 1 ] || fail "stderr has $lines lines, expected exactly one"
    [ "$(tail -c 1 "$LAST_ERR" | od -An -c | tr -d ' ')" = '\n' ] || fail "stderr does not end in a newline"
    grep -Eq "^$1: error: " "$LAST_ERR" || fail "stderr does not start with '$1: error: '"
    grep -Eq -- "$2" "$LAST_ERR" || fail "stderr does not match /$2/"
}

expect_empty() { [ ! -s "$1" ] || fail "$1 is not empty"; }
expect_in() { grep -Eq -- "$2" "$1" || fail "$1 has no match for /$2/"; }

# expect_no_output PATH...: neither PATH nor any PATH.tmp.* exists.
expect_no_output() {
    local p t
    for p in "$@"; do
        [ ! -e "$p" ] || fail "$p was left behind"
        for t in "$p".tmp.*; do
            [ ! -e "$t" ] || fail "temporary $t was left behind"
        done
    done
}

# expect_no_tmp DIR: no *.tmp.* file anywhere in DIR.
expect_no_tmp() {
    local left
    left=$(find "$1" -name '*.tmp.*' | head -n 5)
    [ -z "$left" ] || fail "temporaries left in $1: $left"
}

# flip_byte SRC OFFSET DST: DST = SRC with the byte at OFFSET XORed with 0x10 (checked by cmp).
flip_byte() {
    cp "$1" "$3" && chmod u+w "$3" || fail "cannot copy $1"
    local b
    b=$(od -An -tu1 -j"$2" -N1 "$1" | tr -d ' ')
    [ -n "$b" ] || fail "$1 has no byte $2"
    printf "\\$(printf %03o $((b ^ 16)))" | dd of="$3" bs=1 seek="$2" conv=notrunc status=none
    [ "$(cmp -l "$1" "$3" | wc -l)" -eq 1 ] || fail "could not flip byte $2 of $3"
}

# patch_u16 FILE OFFSET VALUE: writes VALUE little-endian at OFFSET.
patch_u16() {
    printf "\\$(printf %03o $(($3 & 255)))\\$(printf %03o $(($3 >> 8)))" |
        dd of="$1" bs=1 seek="$2" conv=notrunc status=none
}

# read_u64 FILE OFFSET: the little-endian u64 at OFFSET (od prints it in host order; the
# tests run on little-endian machines only, as do the formats' readers).
read_u64() { od -An -tu8 -j"$2" -N8 "$1" | tr -d ' '; }

file_size() { wc -c <"$1" | tr -d ' '; }
