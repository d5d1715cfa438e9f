# usage: readme_pipes.sh BIN SOURCE WORK
# The README's pipeline examples run as written: the ```sh block after the marker
# "<!-- pipelines:" in SOURCE/README.md, line by line in WORK (where scenes/ is the source's),
# with BIN first on PATH and pipefail. Every line must succeed, and what they make must be what
# they claim: verified layers (L1 and L2 built through the pipes, each from its parent), an EXR
# from stdout that
# mg-info reads with its parameters, a PNG. "/dev/null" in a line is replaced by WORK/null, a
# twin made with mknod (as root; the line is left out otherwise): a broken build must not
# replace the machine's /dev/null (special_outputs.sh checks devices).
. "$(dirname "$0")/common.sh"
bin=$1 src=$2 WORK=$3
new_dir "$WORK"
ln -s "$src/scenes" "$WORK/scenes"
block=$(sed -n '/^<!-- pipelines:/,/^```$/p' "$src/README.md" | sed '1,2d;$d')
[ "$(echo "$block" | grep -c .)" -ge 5 ] || fail "no pipeline block found in README.md"
mknod "$WORK/null" c 1 3 2>/dev/null || echo "no mknod here: the /dev/null line is left out"
n=0
while IFS= read -r line; do
    [ -n "$line" ] || continue
    n=$((n + 1))
    if [[ $line == */dev/null* ]]; then
        [ -c "$WORK/null" ] || continue
        twin=$WORK/null
        line=${line//\/dev\/null/$twin}
    fi
    LAST_OUT=$WORK/line$n.out LAST_ERR=$WORK/line$n.err LAST_CMD=$line
    (cd "$WORK" && PATH="$bin:$PATH" bash -o pipefail -c "$line") >"$LAST_OUT" 2>"$LAST_ERR" ||
        fail "README line $n failed: $line"
done <<<"$block"
LAST_OUT=
[ ! -e "$WORK/null" ] || [ -c "$WORK/null" ] || fail "the device in the /dev/null line was replaced"
parent=
for level in 0 1 2; do
    run "$bin/mg-info" --verify "$WORK/L$level.mglayer"
    expect_rc 0
    expect_in "$LAST_OUT" "^  level: +$level$"
    [ -z "$parent" ] || expect_in "$LAST_OUT" "^  parent hash: +$parent$"
    parent=$(sed -n 's/^  content hash: *//p' "$LAST_OUT")
    [ "$level" -eq 0 ] && l0=$parent
done
expect_in "$WORK/line3.out" '^-: layer file$'
expect_in "$WORK/line3.out" '^  level: +2$'
expect_in "$WORK/line4.out" '^-: OK$' 
run "$bin/mg-info" "$WORK/image.exr"
expect_rc 0
expect_in "$LAST_OUT" '^  gather: +footprint$'
expect_in "$LAST_OUT" "^  layer_hashes: +$l0 "
[ "$(od -An -tx1 -N8 "$WORK/preview.png" | tr -d ' ')" = 89504e470d0a1a0a ] ||
    fail "preview.png is not a PNG"
exit 0
