#include "tools/info/file_info.h"

#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <memory>

#include "formats/common/content_hash.h"
#include "formats/common/binary_io.h"
#include "formats/common/format_error.h"
#include "formats/image/image.h"
#include "formats/photons/photon_file.h"
#include "stages/lights/light_distribution.h"
#include "stages/scene/scene.h"
#ifdef MG_INFO_HAS_LAYER
#include "formats/layer/layer_file.h"
#endif

namespace mg {
namespace {

// Collects each field once for both outputs.
class Fields {
  public:
    explicit Fields(FileInfo *info) : info_(info) {}
    void Text(const std::string &label, const std::string &key, const std::string &v) {
        info_->lines.emplace_back(label, v);
        info_->json.Set(key, v);
    }
    void U64(const std::string &label, const std::string &key, uint64_t v) {
        info_->lines.emplace_back(label, std::to_string(v));
        info_->json.Set(key, v);
    }
    void Number(const std::string &label, const std::string &key, double v) {
        info_->lines.emplace_back(label, Format(v));
        info_->json.Set(key, v);
    }
    void Vector(const std::string &label, const std::string &key, const std::vector<double> &v,
                const std::string &unit = "") {
        std::string s;
        for (double x : v) s += (s.empty() ? "" : " ") + Format(x);
        info_->lines.emplace_back(label, s + unit);
        info_->json.Set(key, v);
    }
    void JsonOnly(const std::string &key, const std::string &v) { info_->json.Set(key, v); }
    void TextOnly(const std::string &label, const std::string &v) {
        info_->lines.emplace_back(label, v);
    }
    void Hash(const std::string &label, const std::string &key, uint64_t v) {
        Text(label, key, HashToHex(v));
    }

    static std::string Format(double v) {
        char s[32];
        std::snprintf(s, sizeof s, "%.9g", v);
        return s;
    }

  private:
    FileInfo *info_;
};

// "x y z" with up to 6 significant digits (the text form of scene quantities).
template <typename V>
std::string Triple(const V &v) {
    char s[96];
    std::snprintf(s, sizeof s, "%.6g %.6g %.6g", double(v.x), double(v.y), double(v.z));
    return s;
}

template <typename V>
std::vector<double> List(const V &v) {
    return {double(v.x), double(v.y), double(v.z)};
}

std::string VersionText(unsigned major, unsigned minor) {
    return std::to_string(major) + "." + std::to_string(minor);
}

std::string FlagsText(uint32_t flags) {
    char s[16];
    std::snprintf(s, sizeof s, "0x%08x", flags);
    return s;
}

void DescribePhotons(const std::string &path, bool verify, FileInfo *info) {
    PhotonHeader h;
    PhotonTrailer t;
    PhotonFileVersion v;
    std::unique_ptr<FILE, int (*)(FILE *)> probe(nullptr, &std::fclose);
    bool seekable = false;
    if (path != "-") {
        probe.reset(std::fopen(path.c_str(), "rb"));
        seekable = probe && fseeko(probe.get(), 0, SEEK_END) == 0 && ftello(probe.get()) > 0;
    }
    if (verify || !seekable) {
        // Streams every chunk: the only way through a pipe, and what --verify means.
        PhotonReader reader(path);
        std::vector<Photon> chunk;
        while (reader.NextChunk(&chunk)) {
        }
        h = reader.header();
        t = reader.trailer();
        v = reader.version();
    } else {
        t = PeekPhotonTrailer(path, &h, &v);
    }
    info->format = "photons";
    info->title = "photon file";
    Fields f(info);
    f.JsonOnly("format", "photons");
    f.Text("version", "version", VersionText(v.major, v.minor));
    f.Text("flags", "flags", FlagsText(v.flags));
    f.Hash("scene hash", "scene_hash", h.sceneHash);
    f.U64("emitted paths", "emitted_count", h.emittedCount);
    f.Vector("total power", "total_power", List(h.totalPower), " W");
    f.Vector("bounds lower", "bounds_lower", List(h.sceneBounds.lower));
    f.Vector("bounds upper", "bounds_upper", List(h.sceneBounds.upper));
    f.Vector("origin", "origin", List(h.origin));
    f.U64("seed", "seed", h.seed);
    if (h.IsShard()) {
        f.Text("shard", "shard", std::to_string(h.shardIndex) + "/" + std::to_string(h.shardCount) +
                                     (h.IsSamplesShard() ? " (the samples)" : ""));
        f.U64("shard first path", "shard_first_path", h.shardFirstPath);
        f.U64("shard paths", "shard_path_count", h.shardPathCount);
    }
    f.U64("max bounces", "max_bounces", h.maxBounces);
    f.U64("chunk paths", "chunk_photons", h.chunkPhotons);
    f.Number("power scale", "power_scale", h.powerScale);
    f.U64("stored photons", "stored_count", t.storedCount);
    f.U64("chunks", "chunk_count", t.chunkCount);
    f.Vector("stored power", "stored_power", List(t.storedPower), " W");
    f.Number("surface area", "surface_area", h.surfaceArea);
    f.Number("sample area", "sample_area", h.sampleArea);
    f.U64("surface samples", "sample_count", t.sampleCount);
    f.U64("sample chunks", "sample_chunk_count", t.sampleChunkCount);
    f.Hash("content hash", "content_hash", t.contentHash);
    f.U64("file size", "file_size", t.fileSize);
}

#ifdef MG_INFO_HAS_LAYER
// pre: the file's first 16 bytes (magic, version, flags), read before the layer (stdin can only
// be read once).
void DescribeLayer(const std::string &path, bool verify, const unsigned char *pre,
                   FileInfo *info) {
    IrradianceLayer layer(path);  // checks the preamble, header and section table
    if (verify) layer.Verify();
    const LayerHeader &h = layer.header();
    uint16_t major, minor;
    uint32_t flags;
    std::memcpy(&major, pre + 8, 2);
    std::memcpy(&minor, pre + 10, 2);
    std::memcpy(&flags, pre + 12, 4);
    info->format = "layer";
    info->title = "layer file";
    Fields f(info);
    f.JsonOnly("format", "layer");
    f.Text("version", "version", VersionText(major, minor));
    f.Text("flags", "flags", FlagsText(flags));
    f.U64("level", "level", h.level);
    f.Number("radius", "radius", h.radius);
    f.U64("estimates", "count", h.count);
    f.Vector("bounds lower", "bounds_lower", List(h.bounds.lower));
    f.Vector("bounds upper", "bounds_upper", List(h.bounds.upper));
    f.Hash("scene hash", "scene_hash", h.sceneHash);
    f.Hash("parent hash", "parent_hash", h.parentHash);
    f.Hash("content hash", "content_hash", h.contentHash);
    f.Vector("origin", "origin", List(h.origin));
    f.Number("scene diagonal", "scene_diagonal", h.sceneDiagonal);
    f.Number("radius 0", "radius0", h.radius0);
    f.Number("factor", "factor", h.factor);
    f.Number("spacing", "spacing", h.spacingFraction);
    f.Number("normal threshold", "normal_threshold", h.normalThreshold);
    f.U64("emitted photons", "emitted_photons", h.emittedPhotons);
}
#endif

// An EXR: its size and channels, and what mg-render recorded in the "mipgather.*" attributes:
// the render's parameters and the hashes of the scene and the layers or photons it read.
void DescribeExr(const std::string &path, FileInfo *info) {
    const Image image = ReadExr(path);  // every pixel: a damaged file does not pass
    info->format = "exr";
    info->title = "EXR image";
    Fields f(info);
    f.JsonOnly("format", "exr");
    f.U64("width", "width", uint64_t(image.width));
    f.U64("height", "height", uint64_t(image.height));
    std::string channels;
    for (const std::string &c : image.channelNames) channels += (channels.empty() ? "" : " ") + c;
    f.Text("channels", "channels", channels);
    static const std::string kPrefix = "mipgather.";
    JsonObject params, hashes, other;
    std::vector<std::pair<std::string, std::string>> paramLines, hashLines;
    for (const auto &[name, value] : image.stringAttributes) {
        if (name.rfind(kPrefix, 0) != 0) {
            other.Set(name, value);
            continue;
        }
        const std::string key = name.substr(kPrefix.size());
        auto endsWith = [&](const std::string &tail) {
            return key.size() >= tail.size() &&
                   key.compare(key.size() - tail.size(), tail.size(), tail) == 0;
        };
        const bool isHash = endsWith("_hash") || endsWith("_hashes");
        (isHash ? hashes : params).Set(key, value);
        (isHash ? hashLines : paramLines).emplace_back(key, value);
    }
    if (paramLines.empty() && hashLines.empty()) {
        f.Text("mipgather", "mipgather", "none (not written by mg-render)");
    } else {
        for (const auto &[k, v] : paramLines) f.TextOnly(k, v);
        for (const auto &[k, v] : hashLines) f.TextOnly(k, v);
        info->json.Set("parameters", params).Set("inputs", hashes);
    }
    info->json.Set("attributes", other);
}

// A glTF scene as the stages see it (stages/scene): lights and their powers, the camera,
// materials as modelled, what the loader dropped, triangles and bounds (world frame).
void DescribeScene(const std::string &path, FileInfo *info) {
    LoadOptions lo;
    lo.quiet = true;  // the dropped features are listed below instead
    const Scene scene = LoadScene(path, lo);
    const LightDistribution lights(scene);
    info->format = "gltf";
    info->title = "glTF scene";
    Fields f(info);
    f.JsonOnly("format", "gltf");
    f.Hash("scene hash", "scene_hash", scene.contentHash);
    f.U64("triangles", "triangles", scene.TriangleCount());
    f.U64("emissive triangles", "emissive_triangles", scene.emissiveTriangles.size());
    const Vec3d o = scene.origin;
    auto world = [&](const Vec3 &p) {
        return std::vector<double>{double(p.x) + o.x, double(p.y) + o.y, double(p.z) + o.z};
    };
    if (!scene.bounds.Empty()) {
        f.Vector("bounds lower", "bounds_lower", world(scene.bounds.lower));
        f.Vector("bounds upper", "bounds_upper", world(scene.bounds.upper));
    }
    f.Number("diagonal", "diagonal", scene.Diagonal());
    f.Vector("total power", "total_power", List(lights.TotalPower()), " W");

    // Lights: punctual ones with their intensity and cone, emissive triangles summed.
    std::vector<JsonObject> lightJson;
    Rgb trianglePower{0, 0, 0};
    for (const LightSource &src : lights.sources()) {
        if (src.kind == LightSource::kTriangle) {
            trianglePower = trianglePower + src.power;
            continue;
        }
        const PunctualLight &l = scene.lights[src.index];
        const bool spot = l.type == LightType::kSpot;
        const double inner = std::acos(double(l.cosInner)) * 180 / M_PI,
                     outer = std::acos(double(l.cosOuter)) * 180 / M_PI;
        char cone[64] = "";
        if (spot) std::snprintf(cone, sizeof cone, ", cone %.4g/%.4g deg", inner, outer);
        const std::vector<double> at = world(l.position);
        f.TextOnly("light " + std::to_string(lightJson.size()),
                   std::string(spot ? "spot" : "point") + " at " + Triple(Vec3d(at[0], at[1], at[2])) +
                       (spot ? ", toward " + Triple(l.direction) : std::string()) + cone +
                       ", intensity " + Triple(l.intensity) + " W/sr, power " + Triple(src.power) +
                       " W");
        JsonObject j;
        j.Set("type", spot ? "spot" : "point").Set("position", at)
            .Set("intensity_w_per_sr", List(l.intensity)).Set("power_w", List(src.power));
        if (spot)
            j.Set("direction", List(l.direction)).Set("inner_cone_deg", inner)
                .Set("outer_cone_deg", outer);
        lightJson.push_back(j);
    }
    info->json.Set("lights", lightJson);
    f.Vector("emitters power", "emissive_power", List(trianglePower), " W");
    if (lights.Empty()) f.TextOnly("lights", "none: the scene is dark");

    const Camera &c = scene.camera;
    f.Vector("camera at", "camera_position", world(c.position));
    f.Vector("camera toward", "camera_forward", List(c.forward));
    f.Vector("camera up", "camera_up", List(c.up));
    f.Number("camera yfov deg", "camera_yfov_deg", double(c.yfov) * 180 / M_PI);
    f.Number("camera aspect", "camera_aspect", c.aspect);
    f.Text("camera from", "camera_from", c.fromFile ? "the file" : "default framing of the bounds");
    // Every camera node, as mg-render --camera N|NAME picks them (0 is the default).
    std::vector<std::string> cameraNames;
    for (size_t i = 0; i < scene.cameras.size(); ++i)
        cameraNames.push_back(std::to_string(i) + " = " + scene.cameras[i].name +
                              (scene.cameras[i].orthographic ? " (orthographic: not rendered)" : ""));
    f.Text("cameras", "cameras", cameraNames.empty() ? std::string("none") : [&] {
        std::string all;
        for (size_t i = 0; i < cameraNames.size(); ++i) all += (i ? "; " : "") + cameraNames[i];
        return all;
    }());

    // Materials as the renderer models them: Lambertian with this albedo (and emission).
    static const char *const kAlpha[] = {"opaque", "mask", "blend"};
    std::vector<JsonObject> materialJson;
    for (size_t i = 0; i < scene.materials.size(); ++i) {
        const Material &m = scene.materials[i];
        std::string texture = "none";
        if (m.baseColorTexture >= 0 && size_t(m.baseColorTexture) < scene.textures.size()) {
            const Texture &t = scene.textures[size_t(m.baseColorTexture)];
            texture = std::to_string(t.width) + "x" + std::to_string(t.height);
        }
        std::string line = "'" + m.name + "': diffuse " + Triple(m.baseColor) + ", texture " +
                           texture + ", " + kAlpha[int(m.alphaMode)];
        if (m.IsEmissive()) line += ", emits " + Triple(m.emission) + " W/(m^2 sr)";
        f.TextOnly("material " + std::to_string(i), line);
        JsonObject j;
        j.Set("name", m.name).Set("base_color", List(m.baseColor)).Set("texture", texture)
            .Set("alpha_mode", kAlpha[int(m.alphaMode)]).Set("emission", List(m.emission))
            .Set("double_sided", m.doubleSided);
        materialJson.push_back(j);
    }
    info->json.Set("materials", materialJson);
    std::string dropped;
    for (const std::string &d : scene.ignored) dropped += (dropped.empty() ? "" : "; ") + d;
    f.TextOnly("dropped", dropped.empty() ? "nothing" : dropped);
    info->json.Set("dropped", scene.ignored);
}

bool LooksLikeGltf(const std::string &path, const unsigned char *magic, size_t got) {
    if (got >= 4 && std::memcmp(magic, "glTF", 4) == 0) return true;  // .glb
    std::string ext = path.substr(path.rfind('.') == std::string::npos ? path.size()
                                                                        : path.rfind('.'));
    for (char &ch : ext) ch = char(std::tolower(static_cast<unsigned char>(ch)));
    if (ext == ".gltf" || ext == ".glb") return true;
    for (size_t i = 0; i < got; ++i)  // JSON text
        if (!std::isspace(magic[i])) return magic[i] == '{';
    return false;
}

}  // namespace

bool InfoSupportsLayers() {
#ifdef MG_INFO_HAS_LAYER
    return true;
#else
    return false;
#endif
}

std::string FileInfo::Text() const {
    std::string s;
    for (const auto &[label, value] : lines) {
        char buf[32];
        std::snprintf(buf, sizeof buf, "  %-17s ", (label + ":").c_str());
        s += buf + value + "\n";
    }
    return s;
}

FileInfo DescribeFile(const std::string &path, bool verify) {
    FileInfo info;
    info.json.Set("file", path);
    // The magic decides, for stdin too: PeekStdin gives the bytes back to the reader.
    unsigned char magic[16] = {};
    size_t got = 0;
    if (path == "-") {
        got = PeekStdin(magic, sizeof magic);
    } else {
        std::unique_ptr<FILE, int (*)(FILE *)> file(std::fopen(path.c_str(), "rb"), &std::fclose);
        if (!file)
            throw FormatError(path, FormatError::kNoOffset,
                              "cannot open: " + std::string(std::strerror(errno)));
        got = std::fread(magic, 1, sizeof magic, file.get());
    }
    if (got == 0) throw FormatError(path, 0, "empty file");
    const size_t m = std::min<size_t>(got, 8);
    if (std::memcmp(magic, kPhotonMagic, m) == 0) {  // a short prefix: the reader says truncated
        DescribePhotons(path, verify, &info);
        return info;
    }
#ifdef MG_INFO_HAS_LAYER
    if (std::memcmp(magic, kLayerMagic, m) == 0) {
        DescribeLayer(path, verify, magic, &info);
        return info;
    }
#endif
    static const unsigned char kExrMagic[4] = {0x76, 0x2f, 0x31, 0x01};
    if (got >= 4 && std::memcmp(magic, kExrMagic, 4) == 0) {
        DescribeExr(path, &info);
        return info;
    }
    if (LooksLikeGltf(path, magic, got)) {
        if (path == "-")
            throw FormatError(path, FormatError::kNoOffset,
                              "a glTF scene cannot come from stdin (it names its buffers and "
                              "images by path); give the file");
        DescribeScene(path, &info);
        return info;
    }
    throw FormatError(path, 0,
                      "unknown magic " + PrintableBytes(magic, m) +
                          (InfoSupportsLayers()
                               ? " (not a photon, layer, EXR or glTF file)"
                               : " (not a photon, EXR or glTF file; this mg-info was built "
                                 "without layer support)"));
}

}  // namespace mg
