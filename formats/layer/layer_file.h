#pragma once
// Layer file format v2: one level of the irradiance-estimate mipmap, laid out to be
// memory-mapped and queried in place from many threads (layout: README.md here).
// Estimates are sorted by the Morton code of their grid cell (cell size: kLayerCellSizeFactor
// times the layer radius, measured in README.md); a hashed table of occupied cells gives
// fixed-radius and nearest-neighbour queries with no parse step.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "formats/common/cpu_features.h"
#include "formats/common/mapped_file.h"
#include "formats/common/math.h"
#include "formats/common/morton.h"
#include "formats/layer/layer_distance.h"
#include "formats/layer/layer_estimate.h"

namespace mg {

constexpr char kLayerMagic[8] = {'M', 'G', 'L', 'A', 'Y', 'E', 'R', '\n'};
constexpr uint16_t kLayerVersionMajor = 2;
constexpr uint16_t kLayerVersionMinor = 0;
// The last major whose estimates carried a disc radius instead of an area: refused, with what
// to do instead.
constexpr uint16_t kLayerVersionWithRadii = 1;
// Cell edge = this × the layer radius (unless the grid would exceed 2^21 cells per axis).
constexpr float kLayerCellSizeFactor = 2.0f;

// How a layer's estimates were made (stages/layer/README.md), recorded in its header.
enum class LayerEstimateKind : uint32_t {
    kPaper = 1,  // ALGORITHM.md §2: E = sum / (pi r_0^2), layer k the plain mean of its parents
    kArea = 2,   // E = sum / (sampled area passing the same tests), area-weighted means
};
const char *LayerEstimateKindName(LayerEstimateKind kind);  // "paper", "area"
bool ParseLayerEstimateKind(const std::string &name, LayerEstimateKind *out);


struct LayerHeader {
    uint32_t level = 0;
    float radius = 0;    // r_k
    uint64_t count = 0;  // estimates
    Bounds3 bounds;      // of estimate positions (internal frame; computed by the writer)
    uint64_t sceneHash = 0;
    uint64_t parentHash = 0;   // content hash of the photon file (level 0) or previous layer
    uint64_t contentHash = 0;  // this file's own hash (filled by the writer)
    Vec3d origin;              // world position of the internal origin
    float sceneDiagonal = 0;
    // Parameters used.
    float radius0 = 0;      // r_0
    float factor = 2;       // r_k = r_{k-1} * factor (NextLayerRadius)
    float spacingFraction = 0.25f;  // site spacing as a fraction of r_k (a distance: s_k r_k)
    float normalThreshold = 0.9f;
    uint64_t emittedPhotons = 0;  // N of the photon file at the root of the chain
    LayerEstimateKind estimate = LayerEstimateKind::kArea;
};

// The radius of the level after one of radius `parentRadius`: the one rule every user of r_k
// follows (the builder's headers, the renderer's test chains), r_k = r_0 factor^k step by step.
inline float NextLayerRadius(float parentRadius, float factor) { return parentRadius * factor; }

// Writes a layer atomically ("-" = stdout). Sorts `estimates` into cell order, builds the cell
// table, checksums each section. Returns the content hash written into the header. Throws
// FormatError on bad input (radius not > 0, non-finite positions, > 2^32-1 estimates).
uint64_t WriteLayerFile(const std::string &path, LayerHeader header,
                        std::vector<LayerEstimate> estimates);

// Cells are ordered by MortonCode3 (formats/common/morton.h; 21 bits each, x in bit 0) of
// their coordinates, layer_detail::CellCoord.

// A mapped layer file. Opening checks the header, section table and cell-table checksums
// and bounds (so queries never read outside the file) but does not touch the estimates;
// Verify() checks their checksum too (mg-info --verify). Queries are const, thread-safe and
// allocation-free.
class IrradianceLayer {
   public:
    explicit IrradianceLayer(const std::string &path);
    ~IrradianceLayer();

    const LayerHeader &header() const { return header_; }
    uint64_t size() const { return header_.count; }
    const LayerEstimate &operator[](uint64_t i) const { return estimates_[i]; }
    const LayerEstimate *data() const { return estimates_; }
    void Verify() const;  // throws FormatError
    // Drops this file's resident pages from the process (madvise DONTNEED): they are clean, and
    // queries fault them back in from the page cache. Bounds RSS after Verify().
    void ReleasePages() const;
    const std::string &path() const;

    // Grid parameters from the header (for tools and tests).
    double cellSize() const { return cellSize_; }
    uint64_t occupiedCells() const { return occupiedCells_; }
    uint64_t cellSlots() const { return slotMask_ + 1; }

    // Calls f(const LayerEstimate&, uint64_t index) for every estimate within `radius` of p
    // (squared distance <= radius^2 in float). p must be finite.
    template <typename F>
    void ForEachWithin(const Vec3 &p, float radius, F &&f) const;

    // The occupied cells ForEachWithin scans, in the same order, for callers that test the
    // estimates themselves (several at a time): f(const CellRange&) per cell whose box may hold
    // an estimate within `radius` of p.
    struct CellRange {
        const LayerEstimate *estimates;
        uint32_t begin, count;  // index of the first estimate, estimates in the cell
    };
    template <typename F>
    void ForEachCellWithin(const Vec3 &p, float radius, F &&f) const;
    // The occupied cells of the inclusive box of cell coordinates lo..hi (clamped to the grid),
    // z, then y, then x ascending (a table scan, in slot order, when the box holds more cells
    // than the table has slots): for callers that bound their own region (the renderer's
    // footprint) and test every estimate themselves.
    template <typename F>
    void ForEachCellInBox(const int64_t lo[3], const int64_t hi[3], F &&f) const;
    // The box of cell (x, y, z) is gridOrigin + [x, x + 1] * cellSize (internal frame).
    const double *gridOrigin() const { return gridOrigin_; }

    // Index of the closest estimate within maxRadius of p for which pred(const LayerEstimate&)
    // is true, or -1. Ties go to the lowest index, so the answer is deterministic.
    template <typename Pred>
    int64_t Nearest(const Vec3 &p, float maxRadius, Pred pred) const;

   private:
    struct Cell {
        uint64_t key;    // Morton code of the cell + 1 (0 = empty slot)
        uint32_t begin;  // first estimate
        uint32_t count;
    };
    // Query box in cell coordinates, inclusive, clipped to the grid.
    struct CellBox {
        double g[3];  // p in grid units
        double rg;    // padded radius in grid units
        double pad;   // absolute part of the padding (grid units)
        int64_t lo[3], hi[3];
    };
    bool MakeBox(const Vec3 &p, float radius, CellBox *box) const;
    static double SearchRadius(float r2);
    const Cell *FindCell(uint64_t morton) const;
    template <typename V>
    void ScanAllCells(const CellBox &box, V &&visit) const;
    static double BoxDist2(const double g[3], int64_t x, int64_t y, int64_t z);

    std::unique_ptr<MappedFile> file_;
    LayerHeader header_;
    const LayerEstimate *estimates_ = nullptr;
    const Cell *cells_ = nullptr;
    uint64_t slotMask_ = 0;  // slots - 1 (slots a power of two)
    int hashShift_ = 64;     // 64 - log2(slots)
    uint64_t occupiedCells_ = 0;
    uint64_t estimatesOffset_ = 0, cellsOffset_ = 0;
    uint32_t estimatesCrc_ = 0;
    double gridOrigin_[3] = {0, 0, 0};
    double cellSize_ = 1, invCellSize_ = 1;
    int64_t gridDims_[3] = {1, 1, 1};
};

// ---- grid helpers shared by the writer and the inline queries ----
namespace layer_detail {

constexpr uint32_t kMaxGridDim = 1u << 21;
constexpr uint64_t kHashMultiplier = 0x9E3779B97F4A7C15ull;

using mg::CompactBits3;
using mg::SpreadBits3;

// Slot of a key in a table of 2^(64 - shift) slots (Fibonacci hashing; shift 64 = one slot).
inline uint64_t HashSlot(uint64_t key, int shift) {
    return shift >= 64 ? 0 : (key * kHashMultiplier) >> shift;
}
// The cell of a coordinate: computed in double by writer and reader alike (the layer file's
// convention; the builder's photon grids use FineCellCode, stages/layer/morton_point_grid.h).
inline int64_t CellCoord(float v, double origin, double invCellSize, int64_t dims) {
    double g = std::floor((double(v) - origin) * invCellSize);
    return g < 0 ? 0 : (g >= double(dims) ? dims - 1 : int64_t(g));
}

}  // namespace layer_detail


// ---- implementation of the template queries ----
namespace layer_detail {
// Nearest's chunk: the squared distances of up to this many estimates of a cell at once.
constexpr uint32_t kNearestChunk = 128;
// Nearest's refused tries, nearest first, in a chunk before it tries the rest in index order.
constexpr uint32_t kNearestTries = 4;
}  // namespace layer_detail

inline const IrradianceLayer::Cell *IrradianceLayer::FindCell(uint64_t morton) const {
    // Open() checked that at least half the slots are empty, so this loop ends.
    const uint64_t key = morton + 1;
    for (uint64_t s = layer_detail::HashSlot(key, hashShift_);; s = (s + 1) & slotMask_) {
        const Cell &c = cells_[s];
        if (c.key == key) return &c;
        if (c.key == 0) return nullptr;
    }
}

inline double IrradianceLayer::BoxDist2(const double g[3], int64_t x, int64_t y, int64_t z) {
    auto axis = [](double v, int64_t c) {
        double d = std::max(double(c) - v, v - double(c + 1));
        return d > 0 ? d * d : 0.0;
    };
    return axis(g[0], x) + axis(g[1], y) + axis(g[2], z);
}

// The distance (double) beyond which no estimate can pass the float test d2 <= r2 that the
// queries and their callers apply: rounding (the 1e-6) and underflow, since near zero a float
// square loses up to FLT_MIN (with flush-to-zero; half a denormal without) per term. Radius 0,
// or a denormal radius, therefore still reaches the points whose float d2 underflows to 0.
inline double IrradianceLayer::SearchRadius(float r2) {
    return std::sqrt(double(r2) + 3 * double(std::numeric_limits<float>::min())) * (1 + 1e-6);
}

inline bool IrradianceLayer::MakeBox(const Vec3 &p, float radius, CellBox *box) const {
    // The pad keeps float rounding in the caller's distance test from losing an estimate that
    // sits on a cell face; it costs at most one extra row of cells in rare cases.
    double rg = SearchRadius(radius * radius) * invCellSize_;
    for (int a = 0; a < 3; ++a) {
        double g = (double(p[a]) - gridOrigin_[a]) * invCellSize_;
        box->g[a] = g;
        double pad = rg + 1e-9 * (std::fabs(g) + 1);
        double lo = std::clamp(g - pad, -1.0, double(gridDims_[a]));
        double hi = std::clamp(g + pad, -1.0, double(gridDims_[a]));
        if (!(lo <= hi)) return false;  // NaN
        box->lo[a] = std::max<int64_t>(0, FloorToInt(lo));
        box->hi[a] = std::min<int64_t>(gridDims_[a] - 1, FloorToInt(hi));
        if (box->lo[a] > box->hi[a]) return false;
    }
    box->pad = 1e-9 * (std::fabs(box->g[0]) + std::fabs(box->g[1]) + std::fabs(box->g[2]) + 1);
    box->rg = rg + box->pad;
    return true;
}

// Visits every occupied cell intersecting the box: the fallback when the box holds more cells
// than the table has slots (radius far above the cell size), so a query is O(slots) at worst.
template <typename V>
void IrradianceLayer::ScanAllCells(const CellBox &box, V &&visit) const {
    for (uint64_t s = 0; s <= slotMask_; ++s) {
        const Cell &c = cells_[s];
        if (c.key == 0) continue;
        uint64_t m = c.key - 1;
        int64_t x = layer_detail::CompactBits3(m), y = layer_detail::CompactBits3(m >> 1),
                z = layer_detail::CompactBits3(m >> 2);
        if (x < box.lo[0] || x > box.hi[0] || y < box.lo[1] || y > box.hi[1] || z < box.lo[2] ||
            z > box.hi[2])
            continue;
        if (BoxDist2(box.g, x, y, z) > box.rg * box.rg) continue;
        visit(c);
    }
}

template <typename F>
void IrradianceLayer::ForEachCellWithin(const Vec3 &p, float radius, F &&f) const {
    CellBox box;
    if (header_.count == 0 || !(radius >= 0) || !MakeBox(p, radius, &box)) return;
    auto visit = [&](const Cell &cell) {
        f(CellRange{estimates_ + cell.begin, cell.begin, cell.count});
    };
    const uint64_t n = uint64_t(box.hi[0] - box.lo[0] + 1) * uint64_t(box.hi[1] - box.lo[1] + 1) *
                       uint64_t(box.hi[2] - box.lo[2] + 1);
    if (n > slotMask_ + 1) return ScanAllCells(box, visit);
    const double rg2 = box.rg * box.rg;
    // Distance from g to the cell [c, c + 1] along one axis (0 inside).
    auto gap = [](double g, int64_t c) {
        double lo = double(c) - g, hi = g - double(c + 1);
        return lo > 0 ? lo : (hi > 0 ? hi : 0.0);
    };
    for (int64_t z = box.lo[2]; z <= box.hi[2]; ++z) {
        const double dz = gap(box.g[2], z);
        const uint64_t mz = layer_detail::SpreadBits3(uint32_t(z)) << 2;
        for (int64_t y = box.lo[1]; y <= box.hi[1]; ++y) {
            const double dy = gap(box.g[1], y);
            const double dyz2 = dy * dy + dz * dz;
            if (dyz2 > rg2) continue;
            const int64_t xlo = box.lo[0], xhi = box.hi[0];
            const uint64_t myz = mz | layer_detail::SpreadBits3(uint32_t(y)) << 1;
            // x's spread bits, stepped: filling the gaps with ones carries the +1 across them.
            constexpr uint64_t kXBits = 0x1249249249249249ull;
            uint64_t mx = xlo <= xhi ? layer_detail::SpreadBits3(uint32_t(xlo)) : 0;
            for (int64_t x = xlo; x <= xhi; ++x, mx = ((mx | ~kXBits) + 1) & kXBits) {
                const double dx = gap(box.g[0], x);
                if (dx * dx + dyz2 > rg2) continue;  // cell misses the sphere
                if (const Cell *cell = FindCell(myz | mx))
                    f(CellRange{estimates_ + cell->begin, cell->begin, cell->count});
            }
        }
    }
}

template <typename F>
void IrradianceLayer::ForEachCellInBox(const int64_t lo[3], const int64_t hi[3], F &&f) const {
    if (header_.count == 0) return;
    int64_t l[3], h[3];
    for (int a = 0; a < 3; ++a) {
        l[a] = std::max<int64_t>(lo[a], 0);
        h[a] = std::min<int64_t>(hi[a], gridDims_[a] - 1);
        if (l[a] > h[a]) return;
    }
    const uint64_t n = uint64_t(h[0] - l[0] + 1) * uint64_t(h[1] - l[1] + 1) *
                       uint64_t(h[2] - l[2] + 1);
    if (n > slotMask_ + 1) {
        for (uint64_t s = 0; s <= slotMask_; ++s) {
            const Cell &c = cells_[s];
            if (c.key == 0) continue;
            const uint64_t m = c.key - 1;
            const uint32_t x = layer_detail::CompactBits3(m), y = layer_detail::CompactBits3(m >> 1),
                           z = layer_detail::CompactBits3(m >> 2);
            if (x < l[0] || x > h[0] || y < l[1] || y > h[1] || z < l[2] || z > h[2]) continue;
            f(CellRange{estimates_ + c.begin, c.begin, c.count});
        }
        return;
    }
    constexpr uint64_t kXBits = 0x1249249249249249ull;
    const uint64_t mx0 = layer_detail::SpreadBits3(uint32_t(l[0]));
    for (int64_t z = l[2]; z <= h[2]; ++z) {
        const uint64_t mz = layer_detail::SpreadBits3(uint32_t(z)) << 2;
        for (int64_t y = l[1]; y <= h[1]; ++y) {
            const uint64_t myz = mz | layer_detail::SpreadBits3(uint32_t(y)) << 1;
            // x's spread bits, stepped: filling the gaps with ones carries the +1 across them.
            uint64_t mx = mx0;
            for (int64_t x = l[0]; x <= h[0]; ++x, mx = ((mx | ~kXBits) + 1) & kXBits)
                if (const Cell *cell = FindCell(myz | mx))
                    f(CellRange{estimates_ + cell->begin, cell->begin, cell->count});
        }
    }
}

template <typename F>
void IrradianceLayer::ForEachWithin(const Vec3 &p, float radius, F &&f) const {
    const float r2 = radius * radius;
    ForEachCellWithin(p, radius, [&](const CellRange &cell) {
        const LayerEstimate *e = cell.estimates;
        for (uint32_t i = 0; i < cell.count; ++i) {
            float dx = e[i].position[0] - p.x, dy = e[i].position[1] - p.y,
                  dz = e[i].position[2] - p.z;
            if (dx * dx + dy * dy + dz * dz <= r2) f(e[i], uint64_t(cell.begin) + i);
        }
    });
}

template <typename Pred>
int64_t IrradianceLayer::Nearest(const Vec3 &p, float maxRadius, Pred pred) const {
    CellBox box;
    if (header_.count == 0 || !(maxRadius >= 0) || !MakeBox(p, maxRadius, &box)) return -1;
    int64_t best = -1;
    float bestD2 = maxRadius * maxRadius;
    // A cell's squared distances first (layer_detail::Distances, up to kNearestChunk at a
    // time), then its estimates nearest first (ties: lowest index) until one passes pred: that
    // one is the cell's best, and no other in the chunk can beat it. Usually one pred call per
    // cell, and no branch per estimate. The same answer as one at a time in index order: the
    // lowest (d2, index) among those within the radius that pass pred (pred is pure).
    float d2[layer_detail::kNearestChunk];
    // Lane j of the chunk at `first` (index first + j) becomes the best if it beats it: nearer,
    // or as near with a lower index, and pred accepts it.
    auto take = [&](uint64_t first, uint32_t j) {
        const int64_t idx = int64_t(first) + j;
        if (!((d2[j] < bestD2 || best < 0 || idx < best) && pred(estimates_[idx]))) return false;
        best = idx;
        bestD2 = d2[j];
        return true;
    };
    auto scan = [&](const Cell &cell) {
        const LayerEstimate *e = estimates_ + cell.begin;
        for (uint32_t start = 0; start < cell.count; start += layer_detail::kNearestChunk) {
            const uint32_t n = std::min(layer_detail::kNearestChunk, cell.count - start);
            layer_detail::Distances(e + start, n, p, d2);
            // Each refused try costs another pass over the chunk; after a few (a cell mostly of
            // another surface, behind a thin wall or across a corner) the rest are tried once
            // each in index order instead, so a chunk costs O(n) at worst. Same answer.
            const uint64_t first = uint64_t(cell.begin) + start;
            uint32_t refused = 0;
            for (uint32_t j;
                 refused < layer_detail::kNearestTries && layer_detail::LowestDistance(d2, n, &j);
                 ++refused) {
                if (!(d2[j] <= bestD2) || take(first, j)) break;  // farther still, or the best
                d2[j] = NAN;  // tried: LowestDistance skips it
            }
            if (refused < layer_detail::kNearestTries) continue;
            for (uint32_t j = 0; j < n; ++j)
                if (d2[j] <= bestD2) take(first, j);  // NaN: tried
        }
    };
    // The search radius shrinks to the best distance found (grid units, padded as in MakeBox).
    auto searchRg2 = [&] {
        double rg = SearchRadius(bestD2) * invCellSize_ + box.pad;
        return rg * rg;
    };
    // Rings of cells at growing Chebyshev distance k from p's cell (clamped into the grid).
    int64_t cc[3];
    for (int a = 0; a < 3; ++a)
        cc[a] = std::clamp(FloorToInt(std::clamp(box.g[a], -1.0, double(gridDims_[a]))),
                           box.lo[a], box.hi[a]);
    for (int64_t k = 0;; ++k) {
        int64_t lo[3], hi[3];
        for (int a = 0; a < 3; ++a) {
            lo[a] = std::max(box.lo[a], cc[a] - k);
            hi[a] = std::min(box.hi[a], cc[a] + k);
        }
        // Cells visited so far ~ the cube's volume: past the table size a full scan is cheaper.
        if (uint64_t(hi[0] - lo[0] + 1) * uint64_t(hi[1] - lo[1] + 1) *
                uint64_t(hi[2] - lo[2] + 1) >
            2 * (slotMask_ + 1)) {
            ScanAllCells(box, scan);
            return best;
        }
        const double rg2 = searchRg2();
        for (int64_t z = lo[2]; z <= hi[2]; ++z) {
            const bool zFace = z == cc[2] - k || z == cc[2] + k;
            for (int64_t y = lo[1]; y <= hi[1]; ++y) {
                // Inside the cube's faces only x = cc - k and cc + k are new in this ring.
                const bool face = zFace || y == cc[1] - k || y == cc[1] + k;
                const int64_t step = face ? 1 : 2 * k;
                for (int64_t x = face ? lo[0] : cc[0] - k; x <= hi[0]; x += step) {
                    if (x < lo[0] || BoxDist2(box.g, x, y, z) > rg2) continue;
                    if (const Cell *c =
                            FindCell(MortonCode3(uint32_t(x), uint32_t(y), uint32_t(z))))
                        scan(*c);
                }
            }
        }
        // Every unvisited cell lies outside the cube; stop once the cube's nearest open face
        // is farther than the best so far (or the cube covers the whole query box).
        double bound = INFINITY;
        for (int a = 0; a < 3; ++a) {
            if (cc[a] - k > box.lo[a]) bound = std::min(bound, box.g[a] - double(cc[a] - k));
            if (cc[a] + k < box.hi[a]) bound = std::min(bound, double(cc[a] + k + 1) - box.g[a]);
        }
        if (bound == INFINITY || (bound > 0 && bound * bound > searchRg2())) return best;
    }
}

}  // namespace mg
