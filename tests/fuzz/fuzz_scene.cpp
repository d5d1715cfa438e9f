// Fuzz target: glTF scene loading (tinygltf through LoadScene), buffers included, then the
// Embree ray tracer over whatever loaded. Input: glTF JSON, optionally followed by a NUL byte
// and binary buffer data. Each input is loaded up to three ways:
//   - as .gltf, with every "@BIN@" in the JSON replaced by a base64 data URI of the binary part;
//   - as .glb, the JSON (its ',"uri":"@BIN@"' removed, so buffer 0 is the BIN chunk) plus the
//     binary part as the BIN chunk;
//   - as .glb verbatim when the input itself starts with the GLB magic "glTF".
// Invariants beyond "no crash": a loaded scene is internally consistent (indices, materials,
// textures in range, finite positions), and rays cast into it return hits on real triangles
// with finite surface data.
#include <cmath>
#include <cstdint>
#include <cstring>
#include <string>

#include "formats/common/format_error.h"
#include "stages/scene/ray_tracer.h"
#include "stages/scene/scene.h"
#include "tests/fuzz/fuzz_util.h"

namespace {

using namespace mg;
using namespace mg::fuzz;

std::string Base64(const uint8_t *p, size_t n) {
    static const char kDigits[] =
        "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    std::string out;
    for (size_t i = 0; i < n; i += 3) {
        uint32_t v = uint32_t(p[i]) << 16;
        if (i + 1 < n) v |= uint32_t(p[i + 1]) << 8;
        if (i + 2 < n) v |= p[i + 2];
        out += kDigits[v >> 18 & 63];
        out += kDigits[v >> 12 & 63];
        out += i + 1 < n ? kDigits[v >> 6 & 63] : '=';
        out += i + 2 < n ? kDigits[v & 63] : '=';
    }
    return out;
}

std::string ReplaceAll(std::string s, const std::string &from, const std::string &to) {
    for (size_t at = s.find(from); at != std::string::npos; at = s.find(from, at + to.size()))
        s.replace(at, from.size(), to);
    return s;
}

void AppendU32(Bytes *b, uint32_t v) {
    uint8_t le[4];
    std::memcpy(le, &v, 4);
    b->insert(b->end(), le, le + 4);
}

Bytes MakeGlb(const std::string &json, const uint8_t *bin, size_t binSize) {
    std::string j = json;
    while (j.size() % 4) j += ' ';
    Bytes out;
    out.insert(out.end(), {'g', 'l', 'T', 'F'});
    AppendU32(&out, 2);
    const size_t binPadded = (binSize + 3) / 4 * 4;
    AppendU32(&out, uint32_t(12 + 8 + j.size() + (binSize ? 8 + binPadded : 0)));
    AppendU32(&out, uint32_t(j.size()));
    AppendU32(&out, 0x4E4F534A);  // "JSON"
    out.insert(out.end(), j.begin(), j.end());
    if (binSize) {
        AppendU32(&out, uint32_t(binPadded));
        AppendU32(&out, 0x004E4942);  // "BIN\0"
        out.insert(out.end(), bin, bin + binSize);
        out.resize(out.size() + binPadded - binSize, 0);
    }
    return out;
}

void CheckScene(const Scene &s) {
    const size_t v = s.positions.size();
    FUZZ_CHECK(s.normals.size() == v && s.uvs.size() == 2 * v);
    FUZZ_CHECK(s.indices.size() % 3 == 0);
    FUZZ_CHECK(s.triangleMaterial.size() == s.TriangleCount());
    FUZZ_CHECK(s.triangleSmooth.size() == s.TriangleCount());
    FUZZ_CHECK(!s.materials.empty());
    for (uint32_t i : s.indices) FUZZ_CHECK(i < v);
    for (uint32_t m : s.triangleMaterial) FUZZ_CHECK(m < s.materials.size());
    for (const Vec3 &p : s.positions) FUZZ_CHECK(IsFinite(p));
    for (const Material &m : s.materials) {
        FUZZ_CHECK(m.baseColorTexture >= -1 && m.baseColorTexture < int(s.textures.size()));
        FUZZ_CHECK(IsFinite(m.baseColor) && IsFinite(m.emission));
    }
    for (const Texture &t : s.textures)
        FUZZ_CHECK(t.width > 0 && t.height > 0 &&
                   t.rgba.size() == size_t(t.width) * size_t(t.height) * 4);
    for (uint32_t t : s.emissiveTriangles) FUZZ_CHECK(t < s.TriangleCount());
    auto unit = [](const Vec3 &v) { return IsFinite(v) && std::fabs(Length(v) - 1) < 1e-3f; };
    for (const PunctualLight &l : s.lights)
        FUZZ_CHECK(IsFinite(l.position) && unit(l.direction) && IsFinite(l.intensity));
    const Camera &c = s.camera;
    FUZZ_CHECK(IsFinite(c.position) && unit(c.forward) && unit(c.up) && unit(c.right));
}

void CastRays(const Scene &scene) {
    RayTracer tracer(scene);
    const Camera &c = scene.camera;
    Vec3 target = scene.bounds.Empty() ? Vec3() : scene.bounds.Center();
    const Vec3 origins[] = {c.position, target, target + Vec3(0.1f, 0.2f, 0.3f)};
    const Vec3 dirs[] = {c.forward,
                         Normalize(target - c.position),
                         Vec3(1, 0, 0),
                         Vec3(0, -1, 0),
                         Normalize(Vec3(0.3f, 0.4f, -0.5f)),
                         Normalize(c.forward + c.right * 0.3f + c.up * 0.2f)};
    for (const Vec3 &o : origins)
        for (const Vec3 &d : dirs) {
            if (!IsFinite(o) || !IsFinite(d) || !(Length(d) > 0.5f)) continue;
            RayHit hit;
            const float tmax = INFINITY;
            if (tracer.Intersect(o, d, 0, tmax, &hit)) {
                FUZZ_CHECK(hit.triangle < scene.TriangleCount());
                FUZZ_CHECK(hit.t >= 0 && hit.t < tmax);
                SurfacePoint sp =
                    MakeSurfacePoint(scene, hit.triangle, hit.u, hit.v, d, o + d * hit.t);
                FUZZ_CHECK(IsFinite(sp.ng) && IsFinite(sp.ns));
                FUZZ_CHECK(sp.material < scene.materials.size());
                FUZZ_CHECK(IsFinite(sp.albedo) && IsFinite(sp.emission));
            }
            tracer.Occluded(o, d, 0, 1e3f * std::max(scene.Diagonal(), 1.0f));
        }
}

void LoadAndTrace(const std::string &path) {
    Scene scene;
    try {
        LoadOptions options;
        options.quiet = true;
        scene = LoadScene(path, options);
    } catch (const FormatError &) {
        return;
    }
    CheckScene(scene);
    CastRays(scene);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
    if (size >= 4 && std::memcmp(data, "glTF", 4) == 0) {
        LoadAndTrace(WriteTemp("raw.glb", data, size));
        return 0;
    }
    const uint8_t *nul = static_cast<const uint8_t *>(std::memchr(data, 0, size));
    const std::string json(reinterpret_cast<const char *>(data), nul ? nul - data : size);
    const uint8_t *bin = nul ? nul + 1 : data + size;
    const size_t binSize = data + size - bin;

    const std::string uri = "data:application/octet-stream;base64," + Base64(bin, binSize);
    const std::string text = ReplaceAll(json, "@BIN@", uri);
    LoadAndTrace(WriteTemp("scene.gltf", text.data(), text.size()));
    LoadAndTrace(
        WriteTemp("scene.glb", MakeGlb(ReplaceAll(json, ",\"uri\":\"@BIN@\"", ""), bin, binSize)));
    return 0;
}
