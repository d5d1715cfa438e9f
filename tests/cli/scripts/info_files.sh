# usage: info_files.sh BIN SCENE INPUTS WORK KIND
# mg-info on the files a user holds besides ours, checked against independent sources:
#   KIND gltf: the scene as the stages load it, against its JSON read here by python: the
#              triangle count (index accessors / 3), the spot's power in closed form
#              (2 pi I ((1 - cos a_in) + (cos a_in - cos a_out) / 3), ALGORITHM.md 1), its cone,
#              the camera's vertical field of view, every material's name and base colour; the
#              scene hash equals the one mg-emit put in the photon file; a glTF with an unknown
#              material extension lists it under "dropped".
#   KIND exr:  an image mg-render wrote: its size, the parameters it was given, and the hashes of
#              its inputs equal the scene's (from the photon file) and the layer's (mg-info of
#              L0); --json carries the same in "parameters" and "inputs".
. "$(dirname "$0")/common.sh"
bin=$1 scene=$2 inputs=$3 WORK=$4 kind=$5
new_dir "$WORK"
field() { sed -n "s/^  $1: *//p" "$LAST_OUT"; }
run "$bin/mg-info" "$inputs/photons.mgph"
expect_rc 0
sceneHash=$(field "scene hash")
run "$bin/mg-info" "$inputs/L0.mglayer"
expect_rc 0
layerHash=$(field "content hash")
case $kind in
gltf)
    run "$bin/mg-info" "$scene"
    expect_rc 0
    expect_in "$LAST_OUT" ': glTF scene$'
    [ "$(field "scene hash")" = "$sceneHash" ] || fail "scene hash differs from the photon file's"
    cp "$LAST_OUT" "$WORK/info.txt"
    python3 - "$scene" "$WORK/info.txt" <<'PY' || fail "mg-info disagrees with the glTF"
import json, math, re, sys
gltf = json.load(open(sys.argv[1]))
info = {}
for line in open(sys.argv[2]):
    m = re.match(r"  ([^:]+): +(.*)$", line)
    if m: info[m.group(1)] = m.group(2)
tris = sum(gltf["accessors"][p["indices"]]["count"] // 3
           for mesh in gltf["meshes"] for p in mesh["primitives"])
assert int(info["triangles"]) == tris, (info["triangles"], tris)
light = gltf["extensions"]["KHR_lights_punctual"]["lights"][0]
ci, co = math.cos(light["spot"]["innerConeAngle"]), math.cos(light["spot"]["outerConeAngle"])
power = 2 * math.pi * light["intensity"] * ((1 - ci) + (ci - co) / 3)
m = re.search(r"cone ([\d.]+)/([\d.]+) deg, .*power ([\d.e+-]+) ", info["light 0"])
assert m, info["light 0"]
assert abs(float(m.group(3)) / power - 1) < 1e-5, (m.group(3), power)
assert abs(float(m.group(1)) - math.degrees(light["spot"]["innerConeAngle"])) < 0.01
assert abs(float(m.group(2)) - math.degrees(light["spot"]["outerConeAngle"])) < 0.01
yfov = math.degrees(gltf["cameras"][0]["perspective"]["yfov"])
assert abs(float(info["camera yfov deg"]) - yfov) < 1e-4, (info["camera yfov deg"], yfov)
for i, mat in enumerate(gltf["materials"]):
    c = mat["pbrMetallicRoughness"]["baseColorFactor"][:3]
    want = "'%s': diffuse %s" % (mat["name"], " ".join("%.6g" % x for x in c))
    assert info["material %d" % i].startswith(want), (info["material %d" % i], want)
assert info["dropped"] == "nothing", info["dropped"]
PY
    # The same scene with a material extension the renderer does not model.
    sed 's/"doubleSided": *true/"doubleSided": true, "extensions": {"KHR_materials_sheen": {}}/' \
        "$scene" >"$WORK/sheen.gltf"
    cp "$(dirname "$scene")/$(basename "$scene" .gltf).bin" "$WORK/"
    run "$bin/mg-info" "$WORK/sheen.gltf"
    expect_rc 0
    expect_in "$LAST_OUT" '^  dropped: +.*KHR_materials_sheen'
    ;;
exr)
    run "$bin/mg-render" "$scene" --layers "$inputs/L0.mglayer" --height 12 --fg-samples 6 \
        --spp 2 --seed 7 -o "$WORK/image.exr" --quiet
    expect_rc 0
    run "$bin/mg-info" "$WORK/image.exr"
    expect_rc 0
    expect_in "$LAST_OUT" 'image.exr: EXR image$'
    expect_in "$LAST_OUT" '^  height: +12$'
    expect_in "$LAST_OUT" '^  fg_samples: +6$'
    expect_in "$LAST_OUT" '^  spp: +2$'
    expect_in "$LAST_OUT" '^  seed: +7$'
    expect_in "$LAST_OUT" '^  gather: +footprint$'
    [ "$(field scene_hash)" = "$sceneHash" ] || fail "scene_hash is not the scene's"
    [ "$(field layer_hashes)" = "$layerHash" ] || fail "layer_hashes is not L0's content hash"
    run "$bin/mg-info" --json "$WORK/image.exr"
    expect_rc 0
    python3 - "$LAST_OUT" "$sceneHash" "$layerHash" <<'PY' || fail "--json lacks the parameters or inputs"
import json, sys
d = json.load(open(sys.argv[1]))[0]
assert d["format"] == "exr" and d["height"] == 12, d
assert d["parameters"]["fg_samples"] == "6", d["parameters"]
assert d["inputs"] == {"layer_hashes": sys.argv[3], "photon_hash": "none",
                       "scene_hash": sys.argv[2]}, d["inputs"]
PY
    ;;
*) fail "unknown kind $kind" ;;
esac
exit 0
