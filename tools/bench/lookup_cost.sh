#!/bin/bash
# Render CPU-s of each lookup mode against rays-only, for two builds side by side (issue 15):
#   tools/bench/lookup_cost.sh OLD_BIN NEW_BIN SCENE LAYER_DIR
# One thread, 128², 4 spp x M (M=32) cosine gathers; per mode and build the best of three
# `times.render_cpu_s`, the builds interleaved so that both see the same load. LAYER_DIR: an
# mg-run OUTDIR of the scene (its layer chain). Prints "mode build seconds".
set -euo pipefail
OLD=${1:?usage: lookup_cost.sh OLD_BIN NEW_BIN SCENE LAYER_DIR}
NEW=${2:?}; SCENE=${3:?}; LAYERS=${4:?}
M=${M:-32}
TMP=$(mktemp -d)
trap 'rm -rf "$TMP"' EXIT
for mode in rays-only footprint atlas nearest; do
    for bin in "$OLD" "$NEW"; do
        layerArgs=(--layers "$LAYERS")
        [ "$mode" = rays-only ] && layerArgs=()
        best=
        for run in 1 2 3; do
            "$bin/mg-render" "$SCENE" -o "$TMP/x.exr" --gather "$mode" "${layerArgs[@]}" --height 128 \
                --spp 4 --fg-samples "$M" --threads 1 --gather-sampling cosine --stats "$TMP/s.json" \
                >/dev/null 2>&1
            t=$(python3 -c "import json,sys;print(json.load(open(sys.argv[1]))['times']['render_cpu_s'])" "$TMP/s.json")
            best=$(python3 -c "import sys;print(min(float(a) for a in sys.argv[1:]))" $t $best)
        done
        echo "$mode $bin $best"
    done
done
