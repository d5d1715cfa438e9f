# usage: progress.sh BIN SCENE INPUTS WORK STAGE
# Progress goes to stderr only when it is a terminal: under a pseudo-terminal (script(1)) the
# stage draws its bar and finishes it at "100.0%"; with stderr redirected to a file there is no
# bar (no '\r', no percentage); with --quiet stderr is empty. STAGE: emit | layer0 (from the
# photons, in memory) | layer0-ooc (out of core: --memory) | layer1 (from L0) | render.
# mg-layer draws one bar per pass, "layer N: <pass>": each pass is named, in order, each
# bar's percentage never falls, its ETA does not jump up (at most 2x + 1 s from one redraw to
# the next) and its last redraw is 100.0% with ETA 0.0s. Layer 0 runs on photons of its own
# (1e5 paths, ~300k stored: several redraws per pass). Skipped (exit 77) without script(1).
. "$(dirname "$0")/common.sh"
bin=$1 scene=$2 inputs=$3 WORK=$4 stage=$5
new_dir "$WORK"
command -v script >/dev/null || { echo "script(1) not found: skipped"; exit 77; }
photons=$inputs/photons.mgph
passes=""
case $stage in
    layer0|layer0-ooc)
        run "$bin/mg-emit" "$scene" --photons 1e5 -o "$WORK/p.mgph" --quiet
        expect_rc 0
        photons=$WORK/p.mgph ;;
esac
case $stage in
    emit) cmd=("$bin/mg-emit" "$scene" --photons 5000 -o "$WORK/p.mgph") ;;
    layer0) cmd=("$bin/mg-layer" "$photons" -o "$WORK/L0.mglayer" --stats "$WORK/stats.json")
            passes="reading,sorting,pruning,estimates,areas,writing" ;;
    layer0-ooc) cmd=("$bin/mg-layer" "$photons" -o "$WORK/L0.mglayer" --memory 32M
                     --temp-dir "$WORK" --stats "$WORK/stats.json")
                passes="extent,runs,pruning,site lists,estimates,writing" ;;
    layer1) cmd=("$bin/mg-layer" "$inputs/L0.mglayer" -o "$WORK/L1.mglayer")
            passes="pruning,estimates,areas,writing" ;;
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
if [ -n "$passes" ]; then
    case $stage in
        layer0) mode=in-memory ;;
        layer0-ooc) mode=partitioned ;;
        *) mode="" ;;
    esac
    if [ -n "$mode" ]; then
        got=$(python3 -c "import json,sys; print(json.load(open(sys.argv[1]))['partition']['mode'])" \
              "$WORK/stats.json") || fail "no --stats"
        [ "$got" = "$mode" ] || fail "built $got, expected $mode"
    fi
    level=${stage#layer}; level=${level%-ooc}
    python3 - "$LAST_OUT" "layer $level" "$passes" <<'PY' || fail "the passes' bars are wrong"
import re, sys
text = open(sys.argv[1], 'rb').read().decode(errors='replace')
stage, expected = sys.argv[2], sys.argv[3].split(',')
bar = re.compile(r'^' + re.escape(stage) + r': (.+?) \[[#.]+\] +([0-9.]+)% +([0-9.]+)s +ETA +(\?|[0-9.]+s)$')
passes = {}  # name -> [(percent, elapsed, eta or None)]
order = []
for seg in re.split(r'[\r\n]', text):
    seg = seg.rstrip()
    if not seg.startswith(stage + ':'):
        continue
    m = bar.match(seg)
    if not m:
        sys.exit("not a bar: %r" % seg)
    name = m.group(1)
    if name not in passes:
        order.append(name)
        passes[name] = []
    elif order[-1] != name:
        sys.exit("pass %r drawn again after %r" % (name, order[-1]))
    eta = None if m.group(4) == '?' else float(m.group(4)[:-1])
    passes[name].append((float(m.group(2)), float(m.group(3)), eta))
if order != expected:
    sys.exit("passes %s, expected %s" % (order, expected))
for name in order:
    draws = passes[name]
    pct, _, eta = draws[-1]
    if pct != 100.0 or eta != 0.0:
        sys.exit("%s: the last bar is %.1f%% ETA %s, not 100.0%% ETA 0.0s" % (name, pct, eta))
    for (p0, t0, e0), (p1, t1, e1) in zip(draws, draws[1:]):
        if p1 < p0:
            sys.exit("%s: the percentage falls from %.1f to %.1f" % (name, p0, p1))
        if e0 is not None and e1 is not None and e1 > 2 * e0 + 1:
            sys.exit("%s: the ETA jumps from %.1fs to %.1fs" % (name, e0, e1))
    print("%-12s %3d redraws, ETAs %s" % (name, len(draws),
          ' '.join('?' if e is None else '%.1f' % e for _, _, e in draws[:8])))
PY
    # The redirected and quiet runs below need no large input.
    case $stage in layer0|layer0-ooc) cmd[1]=$inputs/photons.mgph ;; esac
fi

run "${cmd[@]}"
expect_rc 0
! grep -aq $'\r' "$LAST_ERR" || fail "a carriage return on a redirected stderr"
! grep -aq '%' "$LAST_ERR" || fail "a progress bar on a redirected stderr"
run "${cmd[@]}" --quiet
expect_rc 0
expect_empty "$LAST_ERR"
exit 0
