#pragma once
// Internals of the layer-0 build shared by the in-memory and the partitioned (out-of-core) paths:
// both run this very code, so the partitioned result is bit-identical to the in-memory one.
#include <tbb/task_arena.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include "formats/layer/layer_file.h"
#include "formats/photons/photon_file.h"
#include "stages/layer/layer_builder.h"
#include "stages/layer/morton_point_grid.h"

namespace mg {
namespace layer0 {

// What layer 0 needs to know of all photons before it orders any: their bounds (the grid), the
// largest power channel and the count (the fixed-point units of the sums).
struct PhotonExtent {
    Bounds3 bounds;
    float maxPower = 0;
    uint64_t count = 0;
    void Add(const Photon &p) {
        bounds.Extend(p.position);
        maxPower = std::max(maxPower, MaxComponent(p.power));
        ++count;
    }
};

// The fine grid every photon is ordered on: fixed by the extent of all photons, r_0 and the
// options, whichever subset of the photons is in memory.
struct Grid {
    Vec3 origin;
    float fine = 1;  // fine cell edge
    float spacing = 0, radius0 = 0, thr = 0;
    float sheetTolerance = 0;  // kSheetTolerance x r_0 (OnSameSheet)
    // Candidate searches for the estimate use r_0 plus a margin above the float rounding of
    // any cell coordinate or distance (MakeGrid): both builds then see every photon that passes
    // the exact distance test, whatever index they search.
    float gatherQuery = 0;
    int pruneLevel = 0, gatherLevel = 0;  // MortonPointGrid levels whose cell >= spacing, r_0
    bool edgeCorrection = false;          // LayerOptions::edgeCorrection
    LayerEstimateKind estimate = LayerEstimateKind::kArea;
    double sampleArea = 0;  // a_s of the photon file's surface samples (the area estimate)
    // The area estimate's adaptive radius (FinishEstimate): inner discs of r_0 / 2 and r_0 / 4
    // (their radii², 0 when off) whose sums are kept beside the r_0 disc's.
    float innerRadius2[kInnerDiscs] = {0, 0};
    float confidence = 0;  // LayerOptions::adaptiveConfidence
    bool Adaptive() const { return innerRadius2[0] > 0; }
    // Fixed-point units (powers of two) of the sums: power and in-plane offsets are rounded to
    // integers once per photon, so a sum of any number of them (up to the photon count) is exact
    // in int64 and does not depend on the order of its terms.
    double powerUnit = 1, offsetUnit = 1;
};
Grid MakeGrid(const PhotonExtent &extent, float radius0, const LayerOptions &options,
              double sampleArea);

// Photons in the visiting order (fine-cell Morton code, input order within a cell), as arrays.
struct SortedPhotons {
    std::vector<Vec3> positions, normals, dirs;
    std::vector<Rgb> power;
    MortonPointGrid index;
    size_t size() const { return positions.size(); }
};
// Sorts `in` (given in input order) into `out`: Morton order of the grid's fine cells, input
// order within a cell. Adds kSortUnits per photon to `progress`: kSortIndexUnits over the
// Morton sort, the rest over the reordering (their shares of the time, measured on room-spot).
constexpr uint64_t kSortUnits = 28, kSortIndexUnits = 16;
void SortPhotons(const std::vector<Photon> &in, const Grid &grid, SortedPhotons *out,
                 PassProgress *progress = nullptr);
// What the out-of-core pruning spills and loads of a photon: all that pruning reads.
struct PrunePoint {
    Vec3 position, normal;
};
// The same order for pruning only: dirs and power stay empty.
void SortPrunePoints(const std::vector<PrunePoint> &in, const Grid &grid, SortedPhotons *out,
                     PassProgress *progress = nullptr);

// Site `site` marks the related photons within the spacing (what a site does in PruneSites).
void MarkAround(const SortedPhotons &set, const Grid &grid, uint32_t site,
                std::vector<uint8_t> *marked);
// Visits [begin, end) in order: an unmarked photon becomes a site (appended) and marks around.
void VisitRange(const SortedPhotons &set, const Grid &grid, size_t begin, size_t end,
                std::vector<uint8_t> *marked, std::vector<uint32_t> *sites);
// The same visits in slices of kVisitSlice, adding each slice's size to `progress`.
constexpr size_t kVisitSlice = size_t(1) << 14;
void VisitRange(const SortedPhotons &set, const Grid &grid, size_t begin, size_t end,
                std::vector<uint8_t> *marked, std::vector<uint32_t> *sites,
                PassProgress &progress);
// Whether a point at offset d from site x, with normal m, lies on x's own sheet of surface (normal
// n): its height above x's tangent plane is at most twice what a surface bending from n to m
// gives (|d| tan(theta / 2) on a circle, theta the angle between the normals; twice, for facets)
// plus sheetTolerance. A parallel sheet nearer than r_0 (a picture on a wall and the wall behind
// it, in its shadow; a pane behind its frame) fails: it is another surface, whose light and area
// are not this one's (docs/BIAS.md, cause 7: the living room's pictures and window frames read
// 0.70-0.93 of their irradiance without it).
inline bool OnSameSheet(const Grid &g, const Vec3 &d, const Vec3 &m, const Vec3 &n) {
    const float bend = Length(Cross(m, n)) / (1 + Dot(m, n));  // tan(theta / 2)
    return std::fabs(Dot(d, n)) <= 2 * Length(d) * bend + g.sheetTolerance;
}

// ---- The estimate: the same terms for the in-memory gather and the out-of-core scatter ----
// Whether a photon adds to the estimate of site x with normal n: within r_0, related normal,
// arriving on the front side (Christensen's estimate, ALGORITHM.md §2), on x's own sheet (the
// area estimate's; the paper's grid has an infinite tolerance).
inline bool Contributes(const Grid &g, const Vec3 &photon, const Vec3 &photonNormal,
                        const Vec3 &photonDir, const Vec3 &x, const Vec3 &n) {
    const Vec3 d = photon - x;
    return LengthSquared(d) <= g.radius0 * g.radius0 && Dot(photonNormal, n) >= g.thr &&
           Dot(photonDir, n) < 0 && OnSameSheet(g, d, photonNormal, n);
}

// A site's sums in the units of Grid: integers, so any order of the photons gives the same bits.
struct SiteSums {
    int64_t power[3] = {0, 0, 0};
    int64_t offset[3] = {0, 0, 0};  // in-plane offsets from the site (edge correction only)
    uint64_t count = 0;
    // The same power and count over the inner discs (Grid::innerRadius2; area estimate only).
    int64_t innerPower[kInnerDiscs][3] = {{0, 0, 0}, {0, 0, 0}};
    uint64_t innerCount[kInnerDiscs] = {0, 0};
    void Add(const SiteSums &o) {
        for (int a = 0; a < 3; ++a) {
            power[a] += o.power[a];
            offset[a] += o.offset[a];
            for (int i = 0; i < kInnerDiscs; ++i) innerPower[i][a] += o.innerPower[i][a];
        }
        count += o.count;
        for (int i = 0; i < kInnerDiscs; ++i) innerCount[i] += o.innerCount[i];
    }
};
// A photon's power in the grid's fixed-point unit (rounded once: the same integers whichever
// build, and however many sites it adds to).
struct FixedPower {
    int64_t c[3];
};
FixedPower ToFixed(const Grid &g, const Rgb &power);
void AddPhoton(const Grid &g, const Vec3 &photon, const FixedPower &power, const Vec3 &x,
               const Vec3 &n, SiteSums *sums);

// Edge correction (README.md here): the direction toward the part of the disc its photons miss,
// from their in-plane centroid; zero when the centroid is within 1e-3 r_0 of x (no correction).
Vec3d MissingSide(const Grid &g, const SiteSums &sums);
// A photon's extent toward u, the quantity whose maximum over the site's photons is needed.
inline double ExtentToward(const Vec3 &photon, const Vec3 &x, const Vec3d &u) {
    return Dot(Vec3d(photon) - Vec3d(x), u);
}
// The covered fraction from the largest extent toward u (the disc minus the segment beyond it),
// floored at 0.25; 1 when u is zero.
double CoveredFraction(const Vec3d &u, double maxExtent, float radius0);
// ---- The area estimate (README.md here, "The area estimate") ----
// Whether a surface sample counts toward the area of site x with normal n: the photons' tests
// but the direction (a sample has none): within r_0, related normal, on x's own sheet. Sets *d2
// to the distance².
inline bool SampleAccepted(const Grid &g, const SurfaceSample &s, const Vec3 &x, const Vec3 &n,
                           float *d2) {
    const Vec3 d = s.position - x;
    *d2 = LengthSquared(d);
    return *d2 <= g.radius0 * g.radius0 && Dot(s.normal, n) >= g.thr &&
           OnSameSheet(g, d, s.normal, n);
}

// Per site: the samples its tests accept (its area is accepted x a_s) and the samples whose
// nearest accepting site it is (its Voronoi cell, cell x a_s). Integers: any order, same sums.
struct SampleCounts {
    std::vector<uint32_t> accepted, cell;
    // Accepted within the inner discs (Grid::innerRadius2; empty when the radius is fixed).
    std::vector<uint32_t> innerAccepted[kInnerDiscs];
    uint64_t unassigned = 0;  // samples no site accepts (farther than r_0 from related sites)
    explicit SampleCounts(size_t sites = 0, bool inner = false)
        : accepted(sites, 0), cell(sites, 0) {
        if (inner)
            for (auto &v : innerAccepted) v.assign(sites, 0);
    }
    void Add(const SampleCounts &o) {
        for (size_t j = 0; j < accepted.size(); ++j) {
            accepted[j] += o.accepted[j];
            cell[j] += o.cell[j];
        }
        for (int i = 0; i < kInnerDiscs; ++i)
            for (size_t j = 0; j < innerAccepted[i].size(); ++j)
                innerAccepted[i][j] += o.innerAccepted[i][j];
        unassigned += o.unassigned;
    }
};

// The sites (in visiting order) indexed on the photons' grid at the gather level, so both
// builds find the same candidates for a sample; the nearest accepting site breaks distance
// ties by the lower visiting index.
class SiteIndex {
   public:
    SiteIndex(const Grid &grid, const std::vector<Vec3> &positions,
              const std::vector<Vec3> &normals);
    void AddSample(const SurfaceSample &s, SampleCounts *counts) const;
    size_t size() const { return x_.size(); }
    const Grid &grid() const { return grid_; }

   private:
    const Grid &grid_;
    MortonPointGrid index_;
    std::vector<uint32_t> order_;  // index order -> visiting order
    std::vector<Vec3> x_, n_;      // in index order
};
// Counts every sample into per-thread copies and adds them (the thread count cannot matter).
SampleCounts CountSamples(const SiteIndex &index, const std::vector<SurfaceSample> &samples,
                          tbb::task_arena &arena, PassProgress &progress);

// The layer estimate at site x. Paper: E = sum / (pi r_0^2), divided by the covered fraction
// when the edge correction is on (maxExtent is then the largest ExtentToward(MissingSide)),
// area pi r_0^2. Area: E = sum / (accepted x a_s), area cell x a_s; a site that accepts no
// sample (an island smaller than a sample's share) divides by min(a_s, pi r_0^2) instead.
// With the adaptive radius (Grid::innerRadius2 set), the area estimate is that of the largest of
// the discs r_0 / 4, r_0 / 2, r_0 whose confidence interval meets those of all smaller ones
// (the intersection of confidence intervals rule; README.md here, "Adaptive radius"):
// `innerAccepted` holds the inner discs' accepted samples (null when the radius is fixed).
LayerEstimate FinishEstimate(const Grid &g, const Vec3 &x, const Vec3 &n, const SiteSums &sums,
                             double maxExtent, uint32_t acceptedSamples, uint32_t cellSamples,
                             const uint32_t *innerAccepted = nullptr);
// The disc the adaptive radius chooses: 0 = r_0 / 4, 1 = r_0 / 2, 2 = r_0 (kInnerDiscs = r_0).
int ChooseDisc(const Grid &g, const SiteSums &sums, uint32_t acceptedSamples,
               const uint32_t *innerAccepted);

// The candidates SumSites will visit: its progress units (binary searches only).
uint64_t CountSiteCandidates(const SortedPhotons &set, const Grid &grid,
                             const std::vector<uint32_t> &sites, tbb::task_arena &arena);
// The photon sums (and, with the edge correction, the largest extents) of each site,
// gathering from `set`; returns the contributor count. Adds each visited candidate to `progress`.
uint64_t SumSites(const SortedPhotons &set, const Grid &grid, const std::vector<uint32_t> &sites,
                  SiteSums *sums, double *maxExtent, tbb::task_arena &arena,
                  PassProgress &progress);

// The estimates from the sums and the sample counts (both builds), in visiting order; fills
// the sample statistics of *stats.
std::vector<LayerEstimate> FinishSites(const Grid &grid, const std::vector<Vec3> &positions,
                                       const std::vector<Vec3> &normals,
                                       const std::vector<SiteSums> &sums,
                                       const std::vector<double> &maxExtent,
                                       const SampleCounts &counts, uint64_t samples,
                                       LayerBuildStats *stats);

}  // namespace layer0
}  // namespace mg
