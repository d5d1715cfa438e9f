#pragma once
// What a final-gather ray finds where it lands: the irradiance estimate E(y) for the modes of
// ALGORITHM.md §4. They share everything else (rays, differentials, shading).
#include <cstdint>
#include <memory>
#include <string>

#include "stages/render/differentials.h"
#include "stages/render/layer_stack.h"
#include "stages/render/photon_knn.h"

namespace mg {

enum class GatherMode { kFootprint, kAtlas, kNearest, kPhotons, kPath, kRaysOnly };
const char *GatherModeName(GatherMode mode);
bool ParseGatherMode(const std::string &name, GatherMode *out);

// A final-gather ray's hit.
struct GatherHit {
    Vec3 p;
    Vec3 n;          // unit geometric normal, facing the ray
    Vec3 direction;  // unit gather direction
    float t = 0;     // distance travelled
    float cosTheta;  // of the gather ray at the shading point (sizes the differentials)
    // The shading point's geometric normal (zero: unknown). The footprint average keeps to the
    // half-space above the shading point's tangent plane, the only part of the footprint it sees.
    Vec3 originNormal = Vec3(0, 0, 0);
};

// What one lookup found and what it used: Render's per-pixel channels (layer, estimates,
// fallbacks) read it, and LookupCounters sums it for the stats.
struct LookupResult {
    Rgb irradiance;
    // The layer the lookup is credited with (-1: none): the footprint mode's ellipse layer, also
    // when it fell back; nearest's and atlas's layer when their own search found the estimate
    // (not when a finer layer's was used); none for photons, rays-only and empty layers.
    int layer = -1;
    uint64_t estimatesAveraged = 0;
    // Footprint lookups: the estimates whose tests ran (those of the cells visited) and the
    // cells visited; what a lookup costs next to what it keeps.
    uint64_t estimatesScanned = 0;
    uint64_t cellsVisited = 0;
    bool fallback = false;     // the primary rule found nothing; a nearer/other estimate was used
    bool empty = false;        // nothing at all: contribution zero
    bool nearestOnly = false;  // footprint smaller than r_0
    bool unweighted = false;   // area layers: an ellipse whose estimates all had zero area
};

// Sums of lookups' results (LookupResult): a pixel's, a thread's, the image's.
struct LookupCounters {
    uint64_t lookups = 0;
    uint64_t estimatesAveraged = 0;
    uint64_t estimatesScanned = 0;
    uint64_t cellsVisited = 0;
    uint64_t fallbacks = 0;
    uint64_t empty = 0;
    uint64_t nearestOnly = 0;
    uint64_t unweighted = 0;
    double layerSum = 0;  // sum of the layers credited (LookupResult::layer; none adds nothing)
    void Add(const LookupResult &r) {
        ++lookups;
        estimatesAveraged += r.estimatesAveraged;
        estimatesScanned += r.estimatesScanned;
        cellsVisited += r.cellsVisited;
        fallbacks += r.fallback;
        empty += r.empty;
        nearestOnly += r.nearestOnly;
        unweighted += r.unweighted;
        if (r.layer >= 0) layerSum += r.layer;
    }
    void Add(const LookupCounters &o) {
        lookups += o.lookups;
        estimatesAveraged += o.estimatesAveraged;
        estimatesScanned += o.estimatesScanned;
        cellsVisited += o.cellsVisited;
        fallbacks += o.fallbacks;
        empty += o.empty;
        nearestOnly += o.nearestOnly;
        unweighted += o.unweighted;
        layerSum += o.layerSum;
    }
};

class IrradianceLookup {
   public:
    virtual ~IrradianceLookup() = default;
    virtual LookupResult Irradiance(const GatherHit &hit) const = 0;
};

// Area layers: the largest major / minor ratio of a footprint ellipse; beyond it the minor axis
// is widened (pbrt's EWA rule). Why the minor axis: docs/BIAS.md, cause 3; caps of 1, 2 and 4
// measured against 8 in docs/RESULTS.md (issue 15's section): faster renders, more tiles off.
constexpr float kDefaultMaxAnisotropy = 8;

// mg-render's default thinning of dense layers (LookupOptions::thinningSpacing): every layer is
// read at the coarser layers' spacing at most, so layer 0 at one estimate in 9. Measured at the
// 16 x 16 defaults on six scenes (stages/render/README.md "Thinning"): render 1.5-2.6x faster,
// means within 0.24 % of the unthinned, the same tiles; `--footprint-thinning 0` reads every one.
constexpr float kDefaultThinningSpacing = 0.75f;

struct LookupOptions {
    FootprintFormula formula = FootprintFormula::kSolidAngle;
    int gatherSamples = 200;  // M, sizes the initial differentials
    // Photons mode's; the layer modes use each layer's recorded threshold (LayerStack).
    float normalThreshold = 0.9f;
    // Area layers choose the level from the footprint's minor axis, clamped to this anisotropy
    // (0: the paper's rule, R = the larger differential, as for paper layers).
    float maxAnisotropy = kDefaultMaxAnisotropy;
    // Footprint mode: a layer built denser than this fraction of its radius (layer 0's spacing
    // is 0.25 r_0, the coarser layers' 0.75 r_k) is read at one estimate in s,
    // s = ThinningStride(thinningSpacing, the layer's spacing), so that an ellipse averages
    // about as many estimates in layer 0 as in the others; 0 reads every estimate.
    float thinningSpacing = 0;
    float maxFootprint = 1;  // cap on R: the scene diagonal
    int knn = 50;            // photons mode
    float knnRadius = 0;     // photons mode cap
};

// footprint, atlas and nearest need `layers`; photons needs `photons`; rays-only neither.
std::unique_ptr<IrradianceLookup> MakeLookup(GatherMode mode, const LookupOptions &options,
                                             const LayerStack *layers, const PhotonKnn *photons);

// The footprint average's inner loop (the ellipse, cone, facing and normal tests over a cell's
// estimates): chosen at run time from what the CPU has (AVX2, else SSE2). Every kernel does the
// same float operations in the same order and adds only the estimates that pass, in index
// order, so the images are bit-identical whichever runs. Set* is for tests and benchmarks; it
// returns false (and changes nothing) when the CPU or the build lacks the kernel.
enum class FootprintKernel { kScalar, kSse2, kAvx2 };
const char *FootprintKernelName(FootprintKernel kernel);  // "scalar", "sse2", "avx2"
FootprintKernel ActiveFootprintKernel();
bool SetFootprintKernel(FootprintKernel kernel);

// floor((thinning / layer spacing)^2), at least 1 (1 when either is not > 0): the footprint
// average of a layer built at `layerSpacing` (a fraction of its radius) reads one estimate in
// s of each cell (those whose index in the cell is a phase hashed from the hit, mod s), as if
// the layer had been built at `thinning`.
uint32_t ThinningStride(float thinningSpacing, float layerSpacing);

// Whether an estimate can stand for the irradiance at a gather hit ("related to the hit"): its
// offset d from the hit lies within the cone of the hit's tangent plane (h^2 <= (1 - t^2)|d|^2,
// h = n.d), it faces the ray and its normal is related to the hit's (n.v >= t, as RelatedOct16
// tests it), so it lies on the hit's surface, not across a corner, a thin wall or a nearby
// parallel surface. The one definition: OnHitSurface (nearest, atlas, fallbacks) and the
// footprint kernels (SSE2 and AVX2 do these float operations lane by lane) all use it.
struct HitSurface {
    HitSurface(const GatherHit &hit, float normalThreshold)
        : p(hit.p), n(hit.n), dir(hit.direction), cone(1 - normalThreshold * normalThreshold),
          related2(normalThreshold * normalThreshold) {}
    // d = position - p, d2 = its squared length (d.x^2 + d.y^2 + d.z^2 in that order) and
    // v = DecodeOct16Unnormalized(normal).
    bool Accepts(const Vec3 &d, float d2, const Vec3 &v) const {
        const float h = n.x * d.x + n.y * d.y + n.z * d.z;
        if (!(h * h <= cone * d2)) return false;
        if (!(dir.x * v.x + dir.y * v.y + dir.z * v.z < 0)) return false;
        const float nv = n.x * v.x + n.y * v.y + n.z * v.z, vv = v.x * v.x + v.y * v.y + v.z * v.z;
        return nv >= 0 && nv * nv >= related2 * vv;
    }
    bool Accepts(const LayerEstimate &e) const {
        const Vec3 d(e.position[0] - p.x, e.position[1] - p.y, e.position[2] - p.z);
        return Accepts(d, d.x * d.x + d.y * d.y + d.z * d.z, DecodeOct16Unnormalized(e.normal));
    }
    Vec3 p, n, dir;
    float cone;      // 1 - t^2
    float related2;  // t^2
};
inline bool OnHitSurface(const LayerEstimate &e, const GatherHit &hit, float normalThreshold) {
    return HitSurface(hit, normalThreshold).Accepts(e);
}

// The nearest estimate on the hit's surface (OnHitSurface, with each layer's own normal
// threshold) within r_k, searching layer `first` and then the finer ones (never coarser: their
// reach crosses walls); nullptr when there is none. Exposed for tests.
const LayerEstimate *NearestFacing(const LayerStack &layers, int first, const GatherHit &hit);

}  // namespace mg
