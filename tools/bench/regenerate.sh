#!/bin/sh
# Regenerates every benchmark result under docs/bench (the numbers docs/RESULTS.md quotes):
#   tools/bench/regenerate.sh [BUILD_DIR]        (default build; about 30 min on 2 cores)
# Builds mg-bench and the stages (Release), then runs, with --threads ${MG_BENCH_THREADS:-0}:
#   sweep    speed against error on scenes/room-area.gltf: footprint (solid-angle, paper),
#            atlas, nearest, photons x M 50..1800 x 5e5, 1e6 photons x r0 0.05, 0.1 (scene
#            units; the room is 1 unit wide), height 48, path-traced reference M 32768 cached
#            in docs/bench/reference (reused while the scene and command match)
#   paper    the paper's section 5 table, rows taken from the sweep (no extra renders)
#   cornell  scenes/cornell-box against Tungsten's reference, 256x256, 1e6 photons, M 200
#   emit, layers, render   the stage benchmarks (render without its old paper part)
#   bias     mg-run's defaults on every scene against two-half path references (cached in
#            docs/bench/reference), the area estimate and the paper's (docs/bench/bias)
#   defaults the spp x gathers allocation at equal time, living room and Cornell box
#            (docs/bench/defaults; the living room's is also footprint against path mode)
#   cycles   mg-run's defaults against Blender's Cycles at equal time on both Cornell boxes,
#            the living room and the modern hall (docs/bench/cycles; says it skips and goes
#            on when blender is not installed)
# MG_BENCH_PARTS="sweep paper cornell emit layers render bias defaults cycles" picks parts (default
# all), in order.
set -eu
root=$(cd "$(dirname "$0")/../.." && pwd)
build=${1:-$root/build}
threads=${MG_BENCH_THREADS:-0}
parts=${MG_BENCH_PARTS:-"sweep paper cornell emit layers render bias defaults cycles"}
out=$root/docs/bench
cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$build" --target mg-bench mg-emit mg-layer mg-render mg-run mg-compare -j2 >/dev/null
bench=$build/bin/mg-bench
mkdir -p "$out"
for part in $parts; do
    echo "== mg-bench $part ($(date -u +%H:%M:%S))"
    case $part in
    sweep)
        "$bench" sweep --scene "$root/scenes/room-area.gltf" --photons 5e5,1e6 \
            --radii-scene 0.05,0.1 --samples 50,100,200,400,800,1800 --height 48 \
            --ref-samples 32768 --ref-cache "$out/reference" --threads "$threads" \
            --out "$out/sweep" ;;
    paper)
        "$bench" paper --scene "$root/scenes/room-area.gltf" --from-sweep "$out/sweep/sweep.csv" \
            --configs 1e6:0.05,5e5:0.05,5e5:0.1 --samples 200,800,1800 --out "$out" ;;
    cornell)
        "$bench" cornell --photons 1e6 --fg-samples 200 --height 256 \
            --modes footprint,photons,path --path-samples 256 --threads "$threads" \
            --out "$out/cornell" ;;
    emit) "$bench" emit --threads "$threads" --out "$out" ;;
    layers) "$bench" layers --threads "$threads" --out "$out" ;;
    render) "$bench" render --skip paper --threads "$threads" --out "$out" ;;
    bias)
        "$bench" bias --scenes room-spot,room-slab,cornell-box,cornell-box-spot,living-room,modern-hall \
            --ref-cache "$out/reference" --threads "$threads" --tag area --out "$out/bias/area"
        "$bench" bias --scenes room-spot,room-slab,cornell-box,cornell-box-spot,living-room,modern-hall \
            --run-args "--estimate paper" --ref-cache "$out/reference" --threads "$threads" \
            --tag paper --out "$out/bias/paper" ;;
    defaults)
        "$bench" equal-time --scene living-room \
            --configs 1e6:1:200,1e6:4:64,1e6:16:16,1e6:32:8,3e6:32:16,3e6:64:16,1e7:64:32,1e7:128:32 \
            --path-spp 64,256,1024,4096,8192,16384 --budgets 30,120 --ref-cache "$out/reference" \
            --threads "$threads" --out "$out/defaults"
        "$bench" equal-time --scene cornell-box --configs 1e6:1:200,1e6:4:64,1e6:16:16,1e6:32:8,3e5:16:16 \
            --path-spp 16,64 --ref-cache "$out/reference" --threads "$threads" --out "$out/defaults" ;;
    cycles)
        "$bench" cycles --ref-cache "$out/reference" --threads "$threads" --out "$out/cycles" ;;
    *) echo "regenerate.sh: unknown part '$part'" >&2; exit 2 ;;
    esac
done
echo "== done ($(date -u +%H:%M:%S)); results under $out"
