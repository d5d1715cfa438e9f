#pragma once
// Layer file format v1: one level of the irradiance-estimate mipmap, laid out to be
// memory-mapped and queried in place from many threads (layout: README.md here).
// Estimates are sorted by the Morton code of their grid cell (cell size = the layer radius);
// a hashed table of occupied cells gives fixed-radius queries with no parse step.
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "formats/common/mapped_file.h"
#include "stages/core/math.h"

namespace mg {

constexpr char kLayerMagic[8] = {'M', 'G', 'L', 'A', 'Y', 'E', 'R', '\n'};
constexpr uint16_t kLayerVersionMajor = 1;
constexpr uint16_t kLayerVersionMinor = 0;

// 32 bytes on disk, used in place.
struct LayerEstimate {
    float position[3];   // internal frame
    int16_t normal[2];   // octahedral (EncodeOct16)
    float irradiance[3]; // W/m^2 (scene units^-2), RGB
    float radius;        // disc radius the estimate covers
    Vec3 Position() const { return {position[0], position[1], position[2]}; }
    Vec3 Normal() const { return DecodeOct16(normal); }
    Rgb Irradiance() const { return {irradiance[0], irradiance[1], irradiance[2]}; }
};
static_assert(sizeof(LayerEstimate) == 32, "LayerEstimate is 32 bytes on disk");

struct LayerHeader {
    uint32_t level = 0;
    float radius = 0;          // r_k
    uint64_t count = 0;        // estimates
    Bounds3 bounds;            // of estimate positions (internal frame)
    uint64_t sceneHash = 0;
    uint64_t parentHash = 0;   // content hash of the photon file (level 0) or previous layer
    uint64_t contentHash = 0;  // this file's own hash (filled by the writer)
    Vec3d origin;              // world position of the internal origin
    float sceneDiagonal = 0;
    // Parameters used.
    float radius0 = 0;          // r_0
    float factor = 2;           // r_k = r_0 * factor^k
    float spacing = 0.25f;      // site spacing as a fraction of r_k
    float normalThreshold = 0.9f;
    uint64_t emittedPhotons = 0;  // N of the photon file at the root of the chain
};

// Writes a layer atomically. Sorts `estimates` into cell order, builds the cell table,
// checksums each section. Returns the content hash written into the header.
uint64_t WriteLayerFile(const std::string &path, LayerHeader header,
                        std::vector<LayerEstimate> estimates);

// A mapped layer file. Opening checks the header, section table and cell-table checksums
// and bounds (so queries never read outside the file) but does not touch the estimates;
// Verify() checks their checksum too (mg-info --verify).
class IrradianceLayer {
  public:
    explicit IrradianceLayer(const std::string &path);
    ~IrradianceLayer();

    const LayerHeader &header() const { return header_; }
    uint64_t size() const { return header_.count; }
    const LayerEstimate &operator[](uint64_t i) const { return estimates_[i]; }
    const LayerEstimate *data() const { return estimates_; }
    void Verify() const;  // throws FormatError
    const std::string &path() const;

    // Calls f(const LayerEstimate&, uint64_t index) for every estimate within `radius` of p.
    template <typename F>
    void ForEachWithin(const Vec3 &p, float radius, F &&f) const;

  private:
    struct Cell {
        uint64_t key;    // Morton code of the cell + 1 (0 = empty slot)
        uint32_t begin;  // first estimate
        uint32_t count;
    };
    const Cell *FindCell(int64_t cx, int64_t cy, int64_t cz) const;
    std::unique_ptr<MappedFile> file_;
    LayerHeader header_;
    const LayerEstimate *estimates_ = nullptr;
    const Cell *cells_ = nullptr;
    uint64_t cellSlots_ = 0;  // power of two
    Vec3 gridOrigin_;
    float cellSize_ = 1, invCellSize_ = 1;
    int64_t gridDims_[3] = {1, 1, 1};
};

// Morton code of cell coordinates (21 bits each).
uint64_t MortonCode3(uint32_t x, uint32_t y, uint32_t z);

// ---- implementation of the template query ----
template <typename F>
void IrradianceLayer::ForEachWithin(const Vec3 &p, float radius, F &&f) const {
    if (header_.count == 0) return;
    const float r2 = radius * radius;
    Vec3 lo = (p - Vec3(radius, radius, radius) - gridOrigin_) * invCellSize_;
    Vec3 hi = (p + Vec3(radius, radius, radius) - gridOrigin_) * invCellSize_;
    int64_t c0[3], c1[3];
    for (int a = 0; a < 3; ++a) {
        c0[a] = std::max<int64_t>(0, int64_t(std::floor(lo[a])));
        c1[a] = std::min<int64_t>(gridDims_[a] - 1, int64_t(std::floor(hi[a])));
        if (!(std::isfinite(lo[a]) && std::isfinite(hi[a])) || c0[a] > c1[a]) return;
    }
    for (int64_t z = c0[2]; z <= c1[2]; ++z)
        for (int64_t y = c0[1]; y <= c1[1]; ++y)
            for (int64_t x = c0[0]; x <= c1[0]; ++x) {
                const Cell *cell = FindCell(x, y, z);
                if (!cell) continue;
                const LayerEstimate *e = estimates_ + cell->begin;
                for (uint32_t i = 0; i < cell->count; ++i) {
                    Vec3 d = e[i].Position() - p;
                    if (Dot(d, d) <= r2) f(e[i], uint64_t(cell->begin) + i);
                }
            }
}

}  // namespace mg
