#pragma once
// Internals of the layer-0 build shared by the in-memory and the partitioned (out-of-core) paths:
// both run this very code, so the partitioned result is bit-identical to the in-memory one.
#include <tbb/task_arena.h>

#include <cstdint>
#include <vector>

#include "formats/layer/layer_file.h"
#include "formats/photons/photon_file.h"
#include "stages/layer/layer_builder.h"
#include "stages/layer/morton_point_grid.h"

namespace mg {
namespace layer0 {

// The fine grid every photon is ordered on: fixed by the bounds of all photons, r_0 and the
// options, whichever subset of the photons is in memory.
struct Grid {
    Vec3 origin;
    float fine = 1;  // fine cell edge
    float spacing = 0, radius0 = 0, thr = 0;
    int pruneLevel = 0, gatherLevel = 0;  // MortonPointGrid levels whose cell >= spacing, r_0
    bool edgeCorrection = false;          // LayerOptions::edgeCorrection
};
Grid MakeGrid(const Bounds3 &photonBounds, float radius0, const LayerOptions &options);

// Photons in the visiting order (fine-cell Morton code, input order within a cell), as arrays.
struct SortedPhotons {
    std::vector<Vec3> positions, normals, dirs;
    std::vector<Rgb> power;
    MortonPointGrid index;
    size_t size() const { return positions.size(); }
};
// Sorts `in` (given in input order); returns the permutation: sorted i came from in[order[i]].
std::vector<uint32_t> SortPhotons(const std::vector<Photon> &in, const Grid &grid,
                                  SortedPhotons *out);

// Site `site` marks the related photons within the spacing (what a site does in PruneSites).
void MarkAround(const SortedPhotons &set, const Grid &grid, uint32_t site,
                std::vector<uint8_t> *marked);
// Visits [begin, end) in order: an unmarked photon becomes a site (appended) and marks around.
void VisitRange(const SortedPhotons &set, const Grid &grid, size_t begin, size_t end,
                std::vector<uint8_t> *marked, std::vector<uint32_t> *sites);
// Fraction of a site's disc covered by its accepted photons, from their offsets to the site x
// with normal n (README.md, "Edge correction"): 1 when their in-plane centroid is within
// 1e-3 r_0 of x, else the disc minus the segment beyond their largest extent toward the side
// the centroid leans away from, floored at 0.25.
double CoveredFraction(const Vec3 *positions, const uint32_t *accepted, size_t count, const Vec3 &x,
                       const Vec3 &n, float radius0);
// Christensen's estimate at each site into out[0..sites.size()); returns the contributor count.
// With grid.edgeCorrection each estimate is divided by CoveredFraction.
uint64_t EstimateSites(const SortedPhotons &set, const Grid &grid,
                       const std::vector<uint32_t> &sites, LayerEstimate *out,
                       tbb::task_arena &arena, const ProgressFn &progress);

}  // namespace layer0
}  // namespace mg
