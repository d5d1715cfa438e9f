# usage: atomic_kill.sh BIN SCENE INPUTS WORK MODE
# SIGKILL in the middle of writing leaves the old output or none, never a partial file under
# the final name. mg-emit (2M photons, one thread: seconds of work) writes OUT; once its
# temporary OUT.tmp.<pid> holds data we wait ~0.3 s more and kill -9 it. Then
#   MODE replace: OUT was a valid photon file before: it is byte for byte the old one and
#                 mg-info --verify passes;
#   MODE new:     OUT did not exist: it still does not.
# The only other file may be the killed process's stale OUT.tmp.<pid>, which must itself be
# incomplete (mg-info --verify fails on it): that proves the kill came mid-write. The next
# mg-emit into OUT removes it (its pid is dead), not a temporary of a live pid.
. "$(dirname "$0")/common.sh"
bin=$1 scene=$2 inputs=$3 WORK=$4 mode=$5
new_dir "$WORK"
out=$WORK/out.mgph
[ "$mode" = replace ] && cp "$inputs/photons.mgph" "$out"
"$bin/mg-emit" "$scene" -o "$out" --photons 2000000 --threads 1 --quiet &
pid=$!
tmp=$out.tmp.$pid
state() { stat -c %s "$out" 2>/dev/null || echo none; }
before=$(state)
# Up to 10 s for the first bytes to reach the temporary (or, were the writer not atomic, for
# the final name to change).
for _ in $(seq 200); do
    [ -s "$tmp" ] || [ "$(state)" != "$before" ] && break
    kill -0 $pid 2>/dev/null || break
    sleep 0.05
done
sleep 0.3
kill -0 $pid 2>/dev/null || fail "mg-emit ended before it could be killed (raise --photons)"
kill -9 $pid
wait $pid 2>/dev/null
if [ "$mode" = replace ]; then
    cmp "$out" "$inputs/photons.mgph" || fail "the old $out was replaced by a partial file"
    run "$bin/mg-info" --verify "$out"
    expect_rc 0
else
    [ ! -e "$out" ] || fail "$out exists after the writer was killed"
fi
[ -s "$tmp" ] || fail "mg-emit wrote nothing to $tmp before the kill"
run "$bin/mg-info" --verify "$tmp"
[ "$rc" -ne 0 ] || fail "the temporary is a complete file: the kill did not come mid-write"
left=$(cd "$WORK" && ls | grep -v -e '^out\.mgph$' -e "^out\\.mgph\\.tmp\\.$pid\$" -e '^last\.')
[ -z "$left" ] || fail "unexpected files: $left"
# The next run into the same place removes the dead writer's temporary (and keeps a live one's:
# this shell's pid).
live=$out.tmp.$$
echo partial >"$live"
run "$bin/mg-emit" "$scene" -o "$out" --photons 1000 --quiet
expect_rc 0
[ ! -e "$tmp" ] || fail "the next mg-emit into $out left the stale $tmp"
[ -e "$live" ] || fail "the next mg-emit removed $live, whose pid is alive"
rm -f "$live"
exit 0
