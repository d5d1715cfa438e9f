# usage: leftovers.sh DIR
# Runs after every other test (FIXTURES_CLEANUP of mg_test_tmpdir): DIR was every test's
# $TMPDIR, emptied before the suite. Whatever is in it now was left by a test: list it and fail.
# Then remove DIR.
dir=$1
[ -d "$dir" ] || { echo "FAIL: $dir does not exist (test_tmpdir.setup did not run?)"; exit 1; }
count=$(find "$dir" -mindepth 1 | wc -l)
if [ "$count" -ne 0 ]; then
    echo "FAIL: the tests left $count files in \$TMPDIR ($dir):"
    find "$dir" -mindepth 1 | head -n 40
    exit 1
fi
rm -rf "$dir"
echo "ok: the tests left nothing in \$TMPDIR"
exit 0
