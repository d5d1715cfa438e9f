#!/bin/bash
# Time and peak RSS of each stage against the photon count on the bundled room, with a layer-0
# budget smaller than the photon file (docs/RESULTS.md, "Memory against photon count").
# usage: tools/bench/memory.sh BUILD_BIN WORK_DIR [COUNTS...]   (default counts: 1e6 1e7 1e8)
# Writes docs/bench/memory/memory.csv (run from the repository root) and leaves the files in
# WORK_DIR (1e8 needs ~7.5 GB of disk there and ~25 minutes on 2 cores).
set -eu
bin=$1 work=$2
shift 2
counts=${*:-1e6 1e7 1e8}
scene=scenes/room-spot.gltf
csv=docs/bench/memory/memory.csv
mkdir -p "$work" "$(dirname "$csv")"
j() { python3 -c "import json,sys; d=json.load(open(sys.argv[1])); print(eval(sys.argv[2]))" "$@"; }
echo "# photons,emit_s,emit_peak_MB,layer0_s,layer0_peak_MB,layer0_budget_MB,layer0_loaded_x,render_peak_MB,photon_file_MB,mipmap_MB" >"$csv.tmp"
for n in $counts; do
    # One layer-0 budget for every count, below the photon file from 1e7 on (and below the
    # in-memory build's 330 MB at 1e6).
    budget=256M
    p=$work/p$n.mgph
    "$bin/mg-emit" "$scene" -o "$p" --photons "$n" --quiet --stats "$work/emit$n.json"
    "$bin/mg-layer" "$p" -o "$work/L$n-0.mglayer" --memory $budget --quiet --stats "$work/L$n-0.json"
    layers=$work/L$n-0.mglayer k=0
    while "$bin/mg-layer" "$work/L$n-$k.mglayer" -o "$work/L$n-$((k + 1)).mglayer" --quiet 2>/dev/null; do
        k=$((k + 1)) layers="$layers $work/L$n-$k.mglayer"
    done
    "$bin/mg-render" "$scene" --layers $layers --height 128 --fg-samples 200 --memory 256M \
        -o "$work/r$n.exr" --quiet --stats "$work/r$n.json"
    mipmap=$(cat $layers | wc -c)
    echo "$n,$(j "$work/emit$n.json" "'%.1f' % (d['times']['load_s'] + d['times']['emit_s'])"),$(j "$work/emit$n.json" "'%.1f' % (d['peak_rss_bytes'] / 2**20)"),$(j "$work/L$n-0.json" "'%.1f' % d['times']['total_s']"),$(j "$work/L$n-0.json" "'%.1f' % (d['peak_rss_bytes'] / 2**20)"),$(j "$work/L$n-0.json" "'%.0f' % (d['memory_budget_bytes'] / 2**20)"),$(j "$work/L$n-0.json" "'%.2f' % (d['partition'].get('loaded_photons', 0) / d['counts']['candidates'])"),$(j "$work/r$n.json" "'%.1f' % (d['peak_rss_bytes'] / 2**20)"),$(python3 -c "print('%.1f' % ($(stat -c %s "$p") / 1e6))"),$(python3 -c "print('%.2f' % ($mipmap / 1e6))")" >>"$csv.tmp"
    rm -f "$p"
done
mv "$csv.tmp" "$csv"
cat "$csv"
