#!/bin/bash
# Guided against cosine gather sampling (issue 13), footprint mode, on every scene we have:
# relMSE against a path reference at equal M and at equal render time, and the guide's cost.
#
#   tools/bench/guided.sh BUILD_DIR OUT_DIR [SCENE_NAME ...]
#
# The reference is mg-render --gather path with the same camera samples (--camera-seed 1) as
# the renders it judges, twice with independent gather seeds (A, B): the pixel-sampling noise,
# the same in every render, is then not counted, and the reference's own noise is removed:
#   relMSE = (relMSE(x, A) + relMSE(x, B)) / 2 − relMSE(A, B) / 2
# (E[relMSE(x, A)] = e(x) + σ²_ref and E[relMSE(A, B)] = 2 σ²_ref, independent noise).
# The noise part at M_EQUAL: relMSE between two renders with different gather seeds, halved
# (noise.csv); the rest of the relMSE is the map's bias, the same for both samplings but for
# the footprints' sizes.
# Equal time: each curve (M = $MS, one render each) is interpolated log-log in relMSE against
# render CPU-seconds (times.render_cpu_s) at the guided render's time for M = $M_EQUAL.
# Where the reference's own noise (ref noise column) is not far below the relMSE, the relMSE
# and its ratios say nothing (the modern hall: 2.1e-3 at REF_M 2048, and the curves go
# negative); compare the noise columns there (the bias is the same for both samplings).
# Environment: PHOTONS (1e6), SPP (4), MS ("32 64 128 256"), M_EQUAL (64), REF_M (2048),
# THREADS (2), GUIDED_ARGS (extra mg-render options for the guided renders), TAG (guided: the
# name of the guided variant in the files and the table, so that variants share OUT_DIR; renders
# already in OUT_DIR are reused), SHARED
# (/work/shared/scenes or ../shared/scenes: the living room and the modern hall).
set -euo pipefail
BUILD=${1:?usage: guided.sh BUILD_DIR OUT_DIR [SCENE ...]}
OUT=${2:?usage: guided.sh BUILD_DIR OUT_DIR [SCENE ...]}
shift 2
B=$(cd "$BUILD" && pwd)/bin
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
SHARED=${SHARED:-$( [ -d /work/shared/scenes ] && echo /work/shared/scenes || echo "$ROOT/../shared/scenes")}
PHOTONS=${PHOTONS:-1e6}
SPP=${SPP:-4}
MS=${MS:-"32 64 128 256"}
M_EQUAL=${M_EQUAL:-64}
REF_M=${REF_M:-2048}
THREADS=${THREADS:-2}
GUIDED_ARGS=${GUIDED_ARGS:-}
TAG=${TAG:-guided}
mkdir -p "$OUT"

# name|scene|width|height
ALL="cornell-box|$ROOT/scenes/cornell-box/cornell-box.gltf|96|96
cornell-box-spot|$ROOT/scenes/cornell-box/cornell-box-spot.gltf|96|96
room-area|$ROOT/scenes/room-area.gltf|96|96
room-spot|$ROOT/scenes/room-spot.gltf|96|96
room-slab|$ROOT/scenes/room-slab.gltf|96|96
living-room|$SHARED/living-room/living-room-spot.gltf|160|90
modern-hall|$SHARED/modern-hall/modern-hall.gltf|160|90"

relmse() {  # relMSE of $1 against $2 (R, G, B combined, mg-compare's definition)
    "$B/mg-compare" "$1" "$2" --json |
        python3 -c 'import json,sys; print(json.load(sys.stdin)["combined"]["relmse"])'
}
stat() {  # stat FILE KEY.KEY: a number from a --stats file
    python3 -c 'import json,sys; d=json.load(open(sys.argv[1]))
for k in sys.argv[2].split("."): d=d[k]
print(d)' "$1" "$2"
}

CSV="$OUT/guided.csv"
[ -f "$CSV" ] || echo "scene,sampling,M,render_cpu_s,relmse,guide_build_thread_s,guide_anchors_built,guide_probe_rays,guide_bytes,guide_mix,guide_level,unguided_points" >"$CSV"
while IFS='|' read -r name scene w h; do
    if [ $# -gt 0 ] && [[ " $* " != *" $name "* ]]; then continue; fi
    if [ ! -f "$scene" ]; then echo "guided.sh: $name: $scene not found, skipped" >&2; continue; fi
    dir="$OUT/$name"
    mkdir -p "$dir"
    common=(--width "$w" --height "$h" --spp "$SPP" --camera-seed 1 --threads "$THREADS" --quiet)
    if [ ! -f "$dir/chain/layer00.mglayer" ]; then
        "$B/mg-run" "$scene" -o "$dir/chain" --photons "$PHOTONS" --height 8 --fg-samples 1 \
            --threads "$THREADS" --quiet >/dev/null
    fi
    layers=()
    while IFS= read -r f; do layers+=("$f"); done < <(ls "$dir"/chain/layer*.mglayer | sort -V)
    for s in A B; do
        seed=$([ $s = A ] && echo 101 || echo 102)
        [ -f "$dir/ref$s.exr" ] || "$B/mg-render" "$scene" -o "$dir/ref$s.exr" --gather path \
            --gather-sampling cosine --fg-samples "$REF_M" --seed "$seed" "${common[@]}" \
            --stats "$dir/ref$s.json"
    done
    refnoise=$(relmse "$dir/refA.exr" "$dir/refB.exr")
    for tag in cosine "$TAG"; do
        sampling=$([ "$tag" = cosine ] && echo cosine || echo guided)
        for M in $MS; do
            img="$dir/$tag-$M.exr"
            j="$dir/$tag-$M.json"
            extra=()
            [ $sampling = guided ] && extra=($GUIDED_ARGS)
            grep -q "^$name,$tag,$M," "$CSV" && continue
            "$B/mg-render" "$scene" -o "$img" --gather footprint --layers "${layers[@]}" \
                --gather-sampling $sampling --fg-samples "$M" --seed 7 "${common[@]}" \
                --stats "$j" "${extra[@]}"
            e=$(python3 -c "import sys; a,b,n=map(float,sys.argv[1:]); print((a+b)/2-n/2)" \
                "$(relmse "$img" "$dir/refA.exr")" "$(relmse "$img" "$dir/refB.exr")" "$refnoise")
            # The noise alone at M_EQUAL: a second render with another gather seed (the same
            # camera samples): variance = relMSE(x7, x8) / 2.
            if [ "$M" = "$M_EQUAL" ]; then
                "$B/mg-render" "$scene" -o "$dir/$tag-$M-s8.exr" --gather footprint \
                    --layers "${layers[@]}" --gather-sampling $sampling --fg-samples "$M" --seed 8 \
                    "${common[@]}" "${extra[@]}"
                echo "$name,$tag,$M,$(python3 -c "import sys; print(float(sys.argv[1])/2)" \
                    "$(relmse "$img" "$dir/$tag-$M-s8.exr")")" >>"$OUT/noise.csv"
            fi
            echo "$name,$tag,$M,$(stat "$j" times.render_cpu_s),$e,$(stat "$j" times.guide_build_thread_s),$(stat "$j" counts.guide_anchors_built),$(stat "$j" counts.guide_probe_rays),$(stat "$j" counts.guide_bytes),$(stat "$j" parameters.guide_mix),$(stat "$j" parameters.guide_level),$(stat "$j" counts.unguided_points)" >>"$CSV"
        done
    done
    grep -q "^$name:" "$OUT/reference_noise.txt" 2>/dev/null ||
        echo "$name: reference noise relMSE(A, B)/2 = $(python3 -c "print($refnoise/2)")" >>"$OUT/reference_noise.txt"
done <<<"$ALL"

# The table: equal M and equal time (log-log interpolation along each curve).
python3 - "$CSV" "$M_EQUAL" "$OUT/noise.csv" "$TAG" <<'EOF' | tee "$OUT/$TAG.md"
import csv, math, sys
rows = list(csv.DictReader(open(sys.argv[1])))
m_eq = int(sys.argv[2])
tag = sys.argv[4]
noise, refnoise = {}, {}
import os
rn = os.path.join(os.path.dirname(sys.argv[1]), "reference_noise.txt")
if os.path.exists(rn):
    for line in open(rn):
        name, _, value = line.partition(":")
        refnoise[name] = float(value.split("=")[-1])
for line in open(sys.argv[3]):
    f = line.strip().split(",")
    if len(f) == 4: noise[(f[0], f[1])] = float(f[3])
def curve(scene, s):
    pts = sorted((float(r["render_cpu_s"]), float(r["relmse"]), int(r["M"])) for r in rows
                 if r["scene"] == scene and r["sampling"] == s)
    return pts
def at_time(pts, t):  # log-log interpolation (linear extrapolation at the ends)
    pts = sorted(pts)
    lo, hi = (pts[0], pts[1]) if t <= pts[0][0] else (pts[-2], pts[-1])
    for a, b in zip(pts, pts[1:]):
        if a[0] <= t <= b[0]: lo, hi = a, b
    x0, x1 = math.log(lo[0]), math.log(hi[0])
    y0, y1 = math.log(max(lo[1], 1e-12)), math.log(max(hi[1], 1e-12))
    f = (math.log(t) - x0) / (x1 - x0) if x1 != x0 else 0
    return math.exp(y0 + f * (y1 - y0))
print("| scene | ref noise | cosine relMSE (M=%d) | guided | ratio at equal M | guided render CPU-s | cosine at that time | ratio at equal time | noise: cosine | guided | ratio at equal M | at equal time | guide build (thread-s) | anchors built | probe rays | guide MiB |" % m_eq)
print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
for scene in dict.fromkeys(r["scene"] for r in rows):
    c, g = curve(scene, "cosine"), curve(scene, tag)
    ce = [p for p in c if p[2] == m_eq]; ge = [p for p in g if p[2] == m_eq]
    if not ce or not ge or len(c) < 2: continue
    gr = [r for r in rows if r["scene"] == scene and r["sampling"] == tag and int(r["M"]) == m_eq][0]
    t = ge[0][0]
    ct = at_time(c, t)
    nc, ng = noise.get((scene, "cosine"), float("nan")), noise.get((scene, tag), float("nan"))
    # Noise at equal time: variance x CPU time is constant along a curve (variance ~ 1/M).
    print("| %s | %.2g | %.3g | %.3g | **%.2f** | %.2f | %.3g | **%.2f** | %.3g | %.3g | %.2f | %.2f | %.2f | %s | %s | %.2f |" % (
        scene, refnoise.get(scene, float("nan")), ce[0][1], ge[0][1], ce[0][1] / ge[0][1], t, ct, ct / ge[0][1],
        nc, ng, nc / ng, nc * ce[0][0] / (ng * t),
        float(gr["guide_build_thread_s"]), gr["guide_anchors_built"], gr["guide_probe_rays"],
        int(gr["guide_bytes"]) / 2**20))
EOF
