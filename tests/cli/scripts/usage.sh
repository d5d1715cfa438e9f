# usage: usage.sh EXE NAME WORK
# --help: exit 0, a usage line on stdout, nothing on stderr. --version: exit 0, "NAME (mipgather)
# X.Y.Z". An unknown option: exit 2, nothing on stdout, one line "NAME: error: ..." naming it.
. "$(dirname "$0")/common.sh"
exe=$1 name=$2 WORK=$3
new_dir "$WORK"
run "$exe" --help
expect_rc 0
expect_in "$LAST_OUT" "^usage: $name "
expect_empty "$LAST_ERR"
run "$exe" --version
expect_rc 0
expect_in "$LAST_OUT" "^$name \\(mipgather\\) [0-9]+\\.[0-9]+\\.[0-9]+$"
[ "$(wc -l <"$LAST_OUT")" -eq 1 ] || fail "--version prints more than one line"
expect_empty "$LAST_ERR"
run "$exe" --no-such-option
expect_rc 2
expect_one_error_line "$name" "--no-such-option"
expect_empty "$LAST_OUT"
exit 0
