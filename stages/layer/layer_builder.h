#pragma once
// The irradiance-estimate mipmap (ALGORITHM.md §2): pruning and the values of layer 0 (from
// photons) and of layer k (from layer k-1 only).
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "formats/layer/layer_file.h"
#include "formats/photons/photon_file.h"
#include "stages/core/defaults.h"
#include "stages/core/progress.h"

namespace mg {

// r_0 defaults to kDefaultRadiusFraction (stages/core/defaults.h) of the scene diagonal.
constexpr float kDefaultSpacing0 = 0.25f;  // s_0 = r_0 / 4
constexpr float kDefaultSpacingK = 0.75f;  // s_k = 0.75 r_k
constexpr float kDefaultFactor = 2.0f;
constexpr float kDefaultNormalThreshold = 0.9f;
// The area estimate keeps photons and samples on the site's own sheet of surface: within this
// fraction of r_0 of its tangent plane, beyond what the normals' bend allows (layer0_common.h,
// OnSameSheet). The paper estimate has no such test. 0.02 r_0: the living room's map at its
// camera hits went from 0.973 to 0.989 of the path-traced irradiance (0.05 r_0: 0.987; 0.008:
// 0.990), docs/BIAS.md cause 7.
constexpr float kSheetTolerance = 0.02f;
// The area estimate's adaptive radius: discs of r_0 / 2 and r_0 / 4 inside the r_0 one, and the
// count of standard deviations off an even share at which a radius halves (README.md here,
// "Adaptive radius").
constexpr int kInnerDiscs = 2;
constexpr float kDefaultAdaptiveConfidence = 3.0f;

struct LayerOptions {
    // kArea (default): layer 0 divides by the sampled area that passes the photons' tests and
    // records each site's Voronoi area; layer k and the renderer average by area (README.md
    // here, "The area estimate"). kPaper: ALGORITHM.md §2 exactly (disc area, plain means).
    LayerEstimateKind estimate = LayerEstimateKind::kArea;
    float radius0 = 0;   // 0: kDefaultRadiusFraction * diagonal
    float spacingFraction = -1;  // site spacing / r_k; <0: the default of the level
    float factor = kDefaultFactor;
    float normalThreshold = kDefaultNormalThreshold;
    int threads = 0;
    // Layer 0 of the paper estimate only, off by default: divide each estimate by the fraction
    // of its disc that photons cover, found from the photons' extent toward the side their
    // centroid leans away from (README.md here, "Edge correction").
    bool edgeCorrection = false;
    // The area estimate: the number of standard deviations off an even share at which the
    // adaptive radius halves (ChooseDisc); 0 = the fixed radius r_0.
    float adaptiveConfidence = kDefaultAdaptiveConfidence;

    // The spacing fraction level `level` is built with (spacingFraction, or the level's default);
    // the site spacing is this times r_k, a distance.
    float SpacingFractionFor(uint32_t level) const {
        return spacingFraction >= 0 ? spacingFraction
                                    : (level == 0 ? kDefaultSpacing0 : kDefaultSpacingK);
    }
};

struct LayerBuildStats {
    uint64_t candidates = 0, sites = 0;
    double pruneSeconds = 0, estimateSeconds = 0;
    double meanContributors = 0;  // photons (layer 0) or parent estimates per site
    // The area estimate. Layer 0: samples read, mean accepted per site, sites that accepted
    // none (their fallback divisor, FinishEstimate), samples no site accepted (outside every
    // cell). Layer k: parents not within the spacing of a related site (no cell; none by
    // construction), sites whose contributing parents all have zero area (plain mean instead).
    uint64_t samples = 0, sitesWithoutArea = 0, unassignedSamples = 0;
    double meanAcceptedSamples = 0;
    uint64_t unassignedParents = 0, zeroAreaSites = 0;
    // What every builder reports (BuildLayer0, BuildLayer0Partitioned, BuildNextLayer): the
    // candidates read, the sites kept, the contributions summed over them, the two phases' times.
    void SetTotals(uint64_t candidateCount, uint64_t siteCount, uint64_t contributions,
                   double pruneS, double estimateS) {
        candidates = candidateCount;
        sites = siteCount;
        pruneSeconds = pruneS;
        estimateSeconds = estimateS;
        meanContributors = siteCount ? double(contributions) / double(siteCount) : 0;
    }
};

// The surface samples layer 0 divides by (from the photon file) and the area each stands for.
struct SampleSet {
    std::vector<SurfaceSample> samples;
    double area = 0;  // PhotonHeader::sampleArea
};

// The pruning loop of ALGORITHM.md §2 over candidates [begin, end), shared by PruneSites, layer
// 0 and layer k: an unmarked candidate becomes a site (appended to `sites`) and marks every
// related candidate within `spacing` (a distance). Sequential by nature: whether a candidate
// is a site depends on every earlier site. `neighbours(i, f)` must call f(j) for every j
// within `spacing` of i (a superset is fine, distance is tested here).
template <typename Neighbours>
void PruneLoop(const std::vector<Vec3> &positions, const std::vector<Vec3> &normals, float spacing,
               float normalThreshold, size_t begin, size_t end, std::vector<uint8_t> *marked,
               std::vector<uint32_t> *sites, Neighbours &&neighbours) {
    const float s2 = spacing * spacing;
    std::vector<uint8_t> &m = *marked;
    for (size_t i = begin; i < end; ++i) {
        if (m[i]) continue;
        sites->push_back(uint32_t(i));
        m[i] = 1;
        const Vec3 p = positions[i], n = normals[i];
        neighbours(uint32_t(i), [&](uint32_t j) {
            if (m[j]) return;
            if (LengthSquared(positions[j] - p) <= s2 && Dot(normals[j], n) >= normalThreshold)
                m[j] = 1;
        });
    }
}

// Prunes all candidates visited in the given order (PruneLoop over every one). Returns site
// indices in visiting order.
template <typename Neighbours>
std::vector<uint32_t> PruneSites(const std::vector<Vec3> &positions,
                                 const std::vector<Vec3> &normals, float spacing,
                                 float normalThreshold, Neighbours &&neighbours) {
    std::vector<uint8_t> marked(positions.size(), 0);
    std::vector<uint32_t> sites;
    PruneLoop(positions, normals, spacing, normalThreshold, 0, positions.size(), &marked, &sites,
              neighbours);
    return sites;
}

// The header of layer 0 built from a photon file (radius0 <= 0: the default fraction of the
// scene diagonal), and of the layer after `parent`: every parameter the build will use.
LayerHeader Layer0Header(const PhotonHeader &photons, const PhotonTrailer &trailer,
                         float radius0, const LayerOptions &options);
LayerHeader NextLayerHeader(const LayerHeader &parent, const LayerOptions &options);

// Layer 0 from photons and surface samples (all in memory). Returns the estimates (in
// visiting order); fills stats. The area estimate throws std::invalid_argument without samples.
// Progress: the passes "sorting", "pruning", "estimates" and (area estimate) "areas"; the
// caller reports reading before and writing after.
std::vector<LayerEstimate> BuildLayer0(const std::vector<Photon> &photons, const SampleSet &samples,
                                       float radius0, const LayerOptions &options,
                                       LayerBuildStats *stats, PassProgress *progress = nullptr);

// ---- Layer 0 out of core ----
// Peak bytes per stored photon of the in-memory layer-0 build (ReadAllPhotons, then the sorted
// arrays and the index): measured 111 on room-spot (README.md here); rounded up.
constexpr uint64_t kInMemoryBytesPerPhoton = 120;
// Bytes per photon the partitioned build holds while sorting a run (24-byte record, bucket code,
// permutation) and while pruning a range (records and their bucket-order indices while sorting;
// then the sorted positions, normals, codes, marks) -- counted in layer0_partitioned.cpp,
// rounded up; the measured peaks are in README.md here.
constexpr uint64_t kRunBytesPerPhoton = 48;
constexpr uint64_t kRangeBytesPerPhoton = 96;
// Bytes per site pass 4 holds besides the per-thread sums: position, normal, index, the
// combined sums, the largest extents and directions (edge correction), the sample index
// (positions, normals, order, codes) and counts, the estimate.
constexpr uint64_t kSiteBytes = 216;
// Bytes per surface sample of the in-memory build (decoded, 24).
constexpr uint64_t kInMemoryBytesPerSample = 24;

struct PartitionOptions {
    uint64_t runPhotons = 1u << 20;    // photons per sorted run spilled to disk in pass 2
    uint64_t rangePhotons = 1u << 20;  // target photons (own + halo) in memory per range
    uint64_t siteBytes = uint64_t(1) << 40;  // for the sites' sums in pass 4 (threads share it)
    std::string spillDirectory = ".";  // scratch files, unlinked as soon as created
};
// Sizes runs and ranges so that the build stays under `budgetBytes`, given what the process
// already holds (`baselineBytes`) and the photon count (the site bitmap and the estimates).
PartitionOptions PartitionOptionsForBudget(uint64_t budgetBytes, uint64_t baselineBytes,
                                           uint64_t photons);

struct PartitionStats {
    uint64_t runs = 0, buckets = 0, ranges = 0;
    uint64_t loadedPhotons = 0;    // photons read back from the scratch files (= the photon count)
    uint64_t haloSites = 0;        // earlier sites added to ranges for their marks (from memory)
    uint64_t maxRangePhotons = 0;  // the largest range in memory (own photons + halo sites)
    uint64_t oversizedRanges = 0;  // ranges of one bucket over rangePhotons
    uint64_t spillBytes = 0;
    int scatterThreads = 0;        // threads of pass 4 (each holds a copy of the sums)
    int scatterListLevel = 0;      // pass 4's candidate lists are per cell of 2^level buckets
    uint64_t scatterListBytes = 0;
    double boundsSeconds = 0, partitionSeconds = 0, loadSeconds = 0, pruneSeconds = 0,
           scatterSeconds = 0;
    // The photon file's content hash as read in pass 1 (a shard set's: the whole file's), the
    // layer's parent hash.
    uint64_t photonContentHash = 0;
};

// Layer 0 from a photon file (a regular file: it is read three or four times) without holding
// the photons in memory. "extent" reads the photons' extent (so the grid is the in-memory
// build's); "runs" reads them again and spills sorted runs of (position, normal) bucketed by a
// coarse Morton cell; "pruning" prunes in ranges of buckets in Morton order, each with a halo of
// the buckets within the spacing; "site lists" files the sites by cell; "estimates" streams
// the photon file a third time and scatters each photon into the sums of the sites within r_0;
// with the edge correction, "extents" reads it a fourth time for each site's extents. The estimates are
// bit-identical to BuildLayer0 on the same photons (ALGORITHM.md §2; README.md here explains why).
// Progress: the passes "extent", "runs", "pruning", "estimates" and (edge correction)
// "extents"; the caller reports writing after.
// photonPaths: one whole photon file or the shards of one emission (photon_set.h), read as one.
std::vector<LayerEstimate> BuildLayer0Partitioned(const std::vector<std::string> &photonPaths,
                                                  float radius0,
                                                  const LayerOptions &options,
                                                  const PartitionOptions &partition,
                                                  LayerBuildStats *stats,
                                                  PartitionStats *partitionStats = nullptr,
                                                  PassProgress *progress = nullptr);

// Peak bytes per parent estimate of a layer-k build: the parent's mapped 32, positions and
// normals 24, the new estimates and the writer's sort (at most 32 + 80 per parent).
constexpr uint64_t kNextLayerBytesPerParent = 168;

// True when the layer after `parent` (radius factor x parent's) would be a copy of it: no
// estimate has another with a related normal within the new radius (or the pruning spacing,
// if larger), so the new level would keep every site with its own value. The chain is then
// complete at `parent` (mg-run stops there; mg-layer notes it). Stops at the first pair found.
bool NextLayerIsCopy(const IrradianceLayer &parent, const LayerOptions &options);

// Layer k from layer k-1 only. Progress: the passes "pruning", "estimates" and (area
// estimate) "areas"; the caller reports writing after.
std::vector<LayerEstimate> BuildNextLayer(const IrradianceLayer &parent, float radius,
                                          const LayerOptions &options, LayerBuildStats *stats,
                                          PassProgress *progress = nullptr);

}  // namespace mg
