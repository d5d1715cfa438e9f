#pragma once
// The irradiance-estimate mipmap (ALGORITHM.md §2): pruning and the values of layer 0 (from
// photons) and of layer k (from layer k-1 only).
#include <cstdint>
#include <functional>
#include <vector>

#include "formats/layer/layer_file.h"
#include "formats/photons/photon_file.h"

namespace mg {

// r_0 defaults to this fraction of the scene's bounding-box diagonal, so a scene at any
// scale behaves the same (about the paper's 0.05 in a unit room: 0.03 * sqrt(3) = 0.052).
constexpr float kDefaultRadiusFraction = 0.03f;
constexpr float kDefaultSpacing0 = 0.25f;  // s_0 = r_0 / 4
constexpr float kDefaultSpacingK = 0.75f;  // s_k = 0.75 r_k
constexpr float kDefaultFactor = 2.0f;
constexpr float kDefaultNormalThreshold = 0.9f;

struct LayerOptions {
    float radius0 = 0;  // 0: kDefaultRadiusFraction * diagonal
    float spacing = -1; // fraction of r_k; <0: the default of the level
    float factor = kDefaultFactor;
    float normalThreshold = kDefaultNormalThreshold;
    int threads = 0;
};

struct LayerBuildStats {
    uint64_t candidates = 0, sites = 0;
    double pruneSeconds = 0, estimateSeconds = 0;
    double meanContributors = 0;  // photons (layer 0) or parent estimates per site
};

using ProgressFn = std::function<void(uint64_t)>;

// Prunes candidates visited in the given order: an unmarked one becomes a site and marks
// every related candidate within `spacing`. Returns site indices in visiting order.
// `neighbours(i, f)` must call f(j) for every j within `spacing` of i (a superset is fine,
// distance is tested here).
std::vector<uint32_t> PruneSites(
    const std::vector<Vec3> &positions, const std::vector<Vec3> &normals, float spacing,
    float normalThreshold,
    const std::function<void(uint32_t, const std::function<void(uint32_t)> &)> &neighbours);

// Layer 0 from photons (all in memory). Returns the estimates; fills header fields
// level/radius/params and stats.
std::vector<LayerEstimate> BuildLayer0(const std::vector<Photon> &photons, float radius0,
                                       const LayerOptions &options, LayerBuildStats *stats,
                                       const ProgressFn &progress = {});

// Layer k from layer k-1 only.
std::vector<LayerEstimate> BuildNextLayer(const IrradianceLayer &parent, float radius,
                                          const LayerOptions &options, LayerBuildStats *stats,
                                          const ProgressFn &progress = {});

}  // namespace mg
