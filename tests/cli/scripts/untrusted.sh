# usage: untrusted.sh BIN SCENE WORK MODE
# Scenes and sizes that must be refused before any work, and notes that must appear once. Each
# MODE edits a copy of the bundled scene (SCENE, beside its .bin) with python3:
#   huge-output      mg-emit --photons 1e12: exit 1, one line with the size estimate in TB and
#                    the free space, no output and no temporary
#   required-ext     extensionsRequired KHR_texture_transform: mg-emit exits 1 with one line
#                    "extensionsRequired: KHR_texture_transform is not implemented"
#   missing-texture  the white material textured with a tex.png that does not exist: mg-emit
#                    exits 1 with one line naming images[0] 'tex.png'; with
#                    --allow-missing-textures it succeeds and notes the material once
#   albedo           a base colour of 1.5: mg-emit exits 1 with one line naming the material
#   notes-once       the red material made metallic: mg-run prints the note naming it exactly
#                    once (mg-emit's; mg-render is given --no-scene-notes), mg-emit alone once
. "$(dirname "$0")/common.sh"
bin=$1 scene=$2 WORK=$3 mode=$4
new_dir "$WORK"
cp "$scene" "${scene%.gltf}.bin" "$WORK/" || fail "cannot copy the scene"
s=$WORK/$(basename "$scene")
# edit PYTHON: runs PYTHON with the scene's JSON as j, then writes it back.
edit() {
    python3 - "$s" "$1" <<'PY' || fail "cannot edit the scene"
import json, sys
path, code = sys.argv[1], sys.argv[2]
j = json.load(open(path))
exec(code)
json.dump(j, open(path, "w"))
PY
}
out=$WORK/p.mgph
case $mode in
huge-output)
    run "$bin/mg-emit" "$s" -o "$out" --photons 1e12
    expect_error_rc
    expect_one_error_line mg-emit \
        "p\.mgph: the photon file would take about [0-9.]+ TB \(1000000000000 paths x [0-9.]+ stored photons per path, measured on the first 16384 paths\), more than the .* free"
    expect_no_output "$out"
    ;;
required-ext)
    edit 'j["extensionsUsed"].append("KHR_texture_transform"); j["extensionsRequired"] = ["KHR_texture_transform"]'
    run "$bin/mg-emit" "$s" -o "$out" --photons 1000
    expect_error_rc
    expect_one_error_line mg-emit "extensionsRequired: KHR_texture_transform is not implemented"
    expect_no_output "$out"
    ;;
missing-texture)
    edit 'j["images"] = [{"uri": "tex.png"}]; j["textures"] = [{"source": 0}]; j["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"] = {"index": 0}'
    run "$bin/mg-emit" "$s" -o "$out" --photons 1000
    expect_error_rc
    expect_one_error_line mg-emit "images\[0\] 'tex\.png': cannot read the file"
    expect_no_output "$out"
    run "$bin/mg-emit" "$s" -o "$out" --photons 1000 --allow-missing-textures
    expect_rc 0
    [ "$(grep -c "note: .*material 'white' (materials\[0\]): baseColorTexture images\[0\] missing" "$LAST_ERR")" -eq 1 ] ||
        fail "the missing texture is not noted exactly once"
    ;;
albedo)
    edit 'j["materials"][1]["pbrMetallicRoughness"]["baseColorFactor"] = [1.5, 0.2, 0.2, 1]'
    run "$bin/mg-emit" "$s" -o "$out" --photons 1000
    expect_error_rc
    expect_one_error_line mg-emit "material 'red' \(materials\[1\]\): baseColorFactor \(1\.5, 0\.2, 0\.2\) is above 1"
    expect_no_output "$out"
    ;;
notes-once)
    edit 'j["materials"][1]["pbrMetallicRoughness"]["metallicFactor"] = 1'
    note="note: .*material 'red' \(materials\[1\]\): metallic 1 \(diffuse with the base colour used\)"
    run "$bin/mg-emit" "$s" -o "$out" --photons 1000
    expect_rc 0
    [ "$(grep -Ec "$note" "$LAST_ERR")" -eq 1 ] || fail "mg-emit: the note is not printed exactly once"
    run "$bin/mg-run" "$s" -o "$WORK/run" --photons 2000 --height 8 --fg-samples 4
    expect_rc 0
    [ "$(grep -Ec "$note" "$LAST_ERR")" -eq 1 ] || fail "mg-run: the note is not printed exactly once"
    ;;
*) fail "unknown mode $mode" ;;
esac
exit 0
