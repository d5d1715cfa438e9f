# usage: views.sh BIN SCENES WORK
# Maps are view-independent (issue 12): one chain, built once by mg-run for a copy of
# scenes/room-area.gltf with a second camera added, serves
#   - both cameras (mg-render --camera 0 and --camera side, --layers DIR): two different images,
#     each naming its camera in the stats, the EXR and the summary line;
#   - the original scene (one camera: the same geometry, materials and lights);
#   - a whitespace-only re-export (the JSON re-serialised with another indentation);
#   - mg-run --layers-from: renders with no emission and no layers of its own;
# and is refused, with one error line naming the layer file, for a changed albedo, a changed
# light intensity and a moved vertex (a changed .bin), by mg-render and by mg-run --layers-from.
. "$(dirname "$0")/common.sh"
bin=$1 scenes=$2 WORK=$3
new_dir "$WORK"
cp "$scenes/room-area.gltf" "$scenes/room-area.bin" "$WORK/" || fail "cannot copy the scene"
python3 - "$WORK" <<'PY' || fail "cannot write the scene variants"
import json, struct, sys
w = sys.argv[1]
d = json.load(open(w + "/room-area.gltf"))
def save(name, doc, indent=None):
    json.dump(doc, open(w + "/" + name, "w"), indent=indent)
two = json.loads(json.dumps(d))
two["cameras"].append({"name": "side", "type": "perspective",
                       "perspective": {"yfov": 0.6, "aspectRatio": 1.0, "znear": 0.001}})
two["nodes"].append({"name": "side", "camera": len(two["cameras"]) - 1,
                     "translation": [0.1, 0.25, 0.2]})
two["scenes"][two.get("scene", 0)]["nodes"].append(len(two["nodes"]) - 1)
save("two.gltf", two)
save("spaced.gltf", two, indent=7)  # the same content, other bytes
albedo = json.loads(json.dumps(two))
m = albedo["materials"][0]["pbrMetallicRoughness"]
m["baseColorFactor"] = [min(1.0, c * 0.9 + 0.01) for c in m.get("baseColorFactor", [1, 1, 1, 1])]
save("albedo.gltf", albedo)
light = json.loads(json.dumps(two))
emitters = [x for x in light["materials"] if "emissiveFactor" in x]
assert emitters, "room-area has an emissive material"
strength = emitters[0]["extensions"]["KHR_materials_emissive_strength"]
strength["emissiveStrength"] *= 1.5
save("light.gltf", light)
# A moved vertex: the first POSITION float of mesh 0 in a copy of the buffer.
moved = json.loads(json.dumps(two))
acc = moved["accessors"][moved["meshes"][0]["primitives"][0]["attributes"]["POSITION"]]
view = moved["bufferViews"][acc["bufferView"]]
at = view.get("byteOffset", 0) + acc.get("byteOffset", 0)
b = bytearray(open(w + "/room-area.bin", "rb").read())
b[at:at + 4] = struct.pack("<f", struct.unpack("<f", b[at:at + 4])[0] + 0.05)
open(w + "/moved.bin", "wb").write(b)
moved["buffers"][0]["uri"] = "moved.bin"
save("moved.gltf", moved)
PY
tiny=(--height 12 --fg-samples 6 --quiet)
run "$bin/mg-run" "$WORK/two.gltf" -o "$WORK/chain" --photons 20000 "${tiny[@]}"
expect_rc 0
ls "$WORK"/chain/layer*.mglayer >/dev/null 2>&1 || fail "mg-run made no layers"

# Both cameras from the one chain (--layers DIR).
for cam in 0 side; do
    run "$bin/mg-render" "$WORK/two.gltf" --layers "$WORK/chain" --camera "$cam" \
        -o "$WORK/view_$cam.exr" --stats "$WORK/view_$cam.json" --height 12 --fg-samples 6
    expect_rc 0
done
expect_in "$WORK/view_0.json" '"camera": "'"'"'camera'"'"' \(cameras\[0\], nodes\[[0-9]+\]\)"'
expect_in "$WORK/view_side.json" '"camera": "'"'"'side'"'"' \(cameras\[1\]'
expect_in "$LAST_ERR" "^mg-render: footprint, camera 'side' \(cameras\[1\]"
cmp -s "$WORK/view_0.exr" "$WORK/view_side.exr" && fail "the two cameras gave the same image"
run "$bin/mg-info" "$WORK/view_side.exr"
expect_rc 0
expect_in "$LAST_OUT" "camera.*'side'"
run "$bin/mg-render" "$WORK/two.gltf" --layers "$WORK/chain" --camera back -o "$WORK/x.exr" \
    "${tiny[@]}"
expect_rc 2
expect_one_error_line mg-render "--camera 'back': no camera of that name \(cameras: 0 = 'camera'"
expect_no_output "$WORK/x.exr"

# The same maps for the original (one camera) and the re-indented scene.
for s in "$scenes/room-area.gltf" "$WORK/spaced.gltf"; do
    run "$bin/mg-render" "$s" --layers "$WORK/chain" -o "$WORK/ok.exr" "${tiny[@]}"
    expect_rc 0
done

# mg-run from the chain: the render only.
run "$bin/mg-run" "$WORK/two.gltf" --layers-from "$WORK/chain" -o "$WORK/second" \
    --camera side --height 12 --fg-samples 6
expect_rc 0
grep -q '^mg-run: .*/mg-emit' "$LAST_ERR" && fail "mg-run --layers-from emitted photons"
grep -q '^mg-run: .*/mg-layer' "$LAST_ERR" && fail "mg-run --layers-from built layers"
ls "$WORK"/second/layer* "$WORK"/second/photons* "$WORK"/second/emit.json >/dev/null 2>&1 &&
    fail "mg-run --layers-from wrote layers or photons"
[ -s "$WORK/second/image.exr" ] || fail "mg-run --layers-from wrote no image"
cmp "$WORK/second/image.exr" "$WORK/view_side.exr" ||
    fail "mg-run --layers-from --camera side differs from mg-render --camera side"

# Content changes are refused, naming the layer file, in one line.
for v in albedo light moved; do
    run "$bin/mg-render" "$WORK/$v.gltf" --layers "$WORK/chain" -o "$WORK/$v.exr" "${tiny[@]}"
    expect_error_rc
    expect_one_error_line mg-render "layer00\.mglayer: built for another scene \(scene hash"
    expect_no_output "$WORK/$v.exr"
    run "$bin/mg-run" "$WORK/$v.gltf" --layers-from "$WORK/chain" -o "$WORK/run_$v" "${tiny[@]}"
    expect_error_rc
    expect_one_error_line mg-run "layer00\.mglayer: built for another scene"
    [ ! -e "$WORK/run_$v" ] || fail "the refused mg-run --layers-from left run_$v"
done
# A closed room without a camera: framed from inside (said on stderr), not black.
cp "$scenes/room-spot.bin" "$WORK/" || fail "cannot copy room-spot.bin"
python3 - "$scenes/room-spot.gltf" "$WORK/nocam.gltf" <<'PY' || fail "cannot write nocam.gltf"
import json, os, sys
d = json.load(open(sys.argv[1]))
d.pop("cameras", None)
for n in d["nodes"]:
    n.pop("camera", None)
json.dump(d, open(sys.argv[2], "w"))
PY
run "$bin/mg-render" "$WORK/nocam.gltf" --gather path -o "$WORK/nocam.png" --height 16 --fg-samples 4
expect_rc 0
expect_in "$LAST_ERR" "^mg-render: note: [^ ]*nocam\.gltf: no perspective camera: the scene encloses its centre, so it is seen from inside"
python3 - "$WORK/nocam.png" <<'PY' || fail "the camera-less closed room rendered black"
import struct, sys, zlib
b = open(sys.argv[1], "rb").read()
pos, data, height = 8, b"", 1
while pos < len(b):
    n, kind = struct.unpack(">I4s", b[pos:pos + 8])
    if kind == b"IHDR": height = struct.unpack(">I", b[pos + 12:pos + 16])[0]
    if kind == b"IDAT": data += b[pos + 8:pos + 8 + n]
    pos += 12 + n
raw = zlib.decompress(data)
row = len(raw) // height  # a filter byte, then the row's samples
assert any(raw[i] for i in range(len(raw)) if i % row), "every pixel is black"
PY
expect_no_tmp "$WORK"
exit 0
