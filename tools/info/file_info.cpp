#include "tools/info/file_info.h"

#include <cstdio>
#include <cstring>
#include <memory>

#include "formats/common/content_hash.h"
#include "formats/common/binary_io.h"
#include "formats/common/format_error.h"
#include "formats/photons/photon_file.h"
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
    void Hash(const std::string &label, const std::string &key, uint64_t v) {
        Text(label, key, HashToHex(v));
    }

  private:
    static std::string Format(double v) {
        char s[32];
        std::snprintf(s, sizeof s, "%.9g", v);
        return s;
    }
    FileInfo *info_;
};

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
void DescribeLayer(const std::string &path, bool verify, FileInfo *info) {
    IrradianceLayer layer(path);
    if (verify) layer.Verify();
    const LayerHeader &h = layer.header();
    // The version and flags of the preamble (IrradianceLayer has checked them).
    unsigned char pre[16] = {};
    if (FILE *file = std::fopen(path.c_str(), "rb")) {
        if (std::fread(pre, 1, sizeof pre, file) != sizeof pre) std::memset(pre, 0, sizeof pre);
        std::fclose(file);
    }
    uint16_t major, minor;
    uint32_t flags;
    std::memcpy(&major, pre + 8, 2);
    std::memcpy(&minor, pre + 10, 2);
    std::memcpy(&flags, pre + 12, 4);
    info->format = "layer";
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
    f.Number("spacing", "spacing", h.spacing);
    f.Number("normal threshold", "normal_threshold", h.normalThreshold);
    f.U64("emitted photons", "emitted_photons", h.emittedPhotons);
}
#endif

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
    // "-" can only be read once, so stdin is taken to be a photon stream (the one format that
    // is streamed); PhotonReader names any other magic.
    if (path == "-") {
        DescribePhotons(path, verify, &info);
        return info;
    }
    unsigned char magic[8] = {};
    size_t got = 0;
    {
        std::unique_ptr<FILE, int (*)(FILE *)> file(std::fopen(path.c_str(), "rb"), &std::fclose);
        if (!file)
            throw FormatError(path, FormatError::kNoOffset,
                              "cannot open: " + std::string(std::strerror(errno)));
        got = std::fread(magic, 1, 8, file.get());
    }
    if (got == 0) throw FormatError(path, 0, "empty file");
    if (std::memcmp(magic, kPhotonMagic, got) == 0) {  // a short prefix: the reader says truncated
        DescribePhotons(path, verify, &info);
        return info;
    }
#ifdef MG_INFO_HAS_LAYER
    if (std::memcmp(magic, kLayerMagic, got) == 0) {
        DescribeLayer(path, verify, &info);
        return info;
    }
#endif
    throw FormatError(path, 0,
                      "unknown magic " + PrintableBytes(magic, got) +
                          (InfoSupportsLayers() ? " (not a photon or layer file)"
                                                : " (not a photon file; this mg-info was built "
                                                  "without layer support)"));
}

}  // namespace mg
