#!/bin/bash
# Render cost of each lookup mode against rays-only, for two builds side by side (issue 15):
#   tools/bench/lookup_cost.sh OLD_BIN NEW_BIN SCENE LAYER_DIR
# One thread, 4 spp x M (M=32) cosine gathers. LAYER_DIR: an mg-run OUTDIR of the scene (its
# layer chain). Prints "mode build cost".
#   default: the cost is the best of three `times.render_cpu_s` at 128 rows, the builds
#            interleaved so that both see the same load;
#   MG_COUNT=instructions: the instructions the whole run executes (valgrind's callgrind, one
#            run at 64 rows, ~40x slower), with the lookups' share per lookup beyond rays-only.
#            Counts do not depend on the machine's load, so they compare two builds on a shared
#            machine to the instruction; they are not time (memory stalls do not count).
set -euo pipefail
OLD=${1:?usage: lookup_cost.sh OLD_BIN NEW_BIN SCENE LAYER_DIR}
NEW=${2:?}; SCENE=${3:?}; LAYERS=${4:?}
M=${M:-32}
COUNT=${MG_COUNT:-time}
case $COUNT in time|instructions) ;; *) echo "MG_COUNT: time or instructions" >&2; exit 2 ;; esac
if [ "$COUNT" = instructions ] && ! command -v valgrind >/dev/null; then
    echo "MG_COUNT=instructions needs valgrind (apt-get install valgrind)" >&2
    exit 2
fi
TMP=$(mktemp -d)
trap 'rm -rf "$TMP"' EXIT
json() { python3 -c "import json,sys;d=json.load(open(sys.argv[1]));print($1)" "$TMP/s.json"; }
declare -A raysOnly
for mode in rays-only footprint atlas nearest; do
    for bin in "$OLD" "$NEW"; do
        layerArgs=(--layers "$LAYERS")
        [ "$mode" = rays-only ] && layerArgs=()
        if [ "$COUNT" = instructions ]; then
            valgrind --tool=callgrind --callgrind-out-file="$TMP/cg.out" "$bin/mg-render" "$SCENE" \
                -o "$TMP/x.exr" --gather "$mode" "${layerArgs[@]}" --height 64 --spp 4 \
                --fg-samples "$M" --threads 1 --gather-sampling cosine --stats "$TMP/s.json" \
                --quiet >/dev/null 2>"$TMP/vg.log"
            ir=$(sed -n 's/^==[0-9]*== Collected : \([0-9]*\)$/\1/p' "$TMP/vg.log")
            [ -n "$ir" ] || { cat "$TMP/vg.log" >&2; exit 1; }
            lookups=$(json "d['counts']['lookups']")
            if [ "$mode" = rays-only ]; then
                raysOnly[$bin]=$ir
                echo "$mode $bin $ir instructions"
            else
                echo "$mode $bin $ir instructions, $(( (ir - ${raysOnly[$bin]}) / lookups )) a lookup" \
                     "beyond rays-only ($lookups lookups), $(python3 -c \
                     "print('%.3f' % ($ir / ${raysOnly[$bin]}))")x rays-only"
            fi
            continue
        fi
        best=
        for run in 1 2 3; do
            "$bin/mg-render" "$SCENE" -o "$TMP/x.exr" --gather "$mode" "${layerArgs[@]}" --height 128 \
                --spp 4 --fg-samples "$M" --threads 1 --gather-sampling cosine --stats "$TMP/s.json" \
                >/dev/null 2>&1
            t=$(json "d['times']['render_cpu_s']")
            best=$(python3 -c "import sys;print(min(float(a) for a in sys.argv[1:]))" $t $best)
        done
        echo "$mode $bin $best"
    done
done
