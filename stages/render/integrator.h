#pragma once
// The image: camera rays, direct light by shadow rays, indirect light by final gathering
// with one of the lookups (or brute-force path tracing), ALGORITHM.md §0 and §3.
#include <cstdint>
#include <functional>
#include <vector>

#include "stages/core/rng.h"
#include "stages/lights/light_distribution.h"
#include "stages/render/direct_mis.h"
#include "stages/render/gather_directions.h"
#include "stages/render/gather_guide.h"
#include "stages/render/irradiance_lookup.h"
#include "stages/scene/ray_tracer.h"

namespace mg {

// Emissive-area shadow rays per shading point. 16 with the pixel's light samples stratified as
// one set (16 spp x 16 = 256 a pixel): on the Cornell box at 256² (three seeds) relMSE
// 2.1/1.5/3.1e-4 with 4, 1.6/0.99/2.6e-4 with 16, for +1.2 render CPU-s of ~12 (docs/RESULTS.md).
constexpr int kDefaultLightSamples = 16;

struct RenderOptions {
    GatherMode mode = GatherMode::kFootprint;
    int width = 256, height = 256;
    int spp = 1;              // camera samples per pixel (stratified, box filter)
    int gatherSamples = 200;  // M final-gather rays per camera hit
    // Guided gather directions (gather_guide.h) when set, in every mode: the mixture of the
    // guide and the cosine, with weight guide->mix(). Cosine-weighted when null.
    const GatherGuide *guide = nullptr;
    // A guided ray's footprint: from the density it was drawn with (1/(M p), ALGORITHM.md §3)
    // when true; as if it had been drawn by cosine sampling when false (the default: the
    // lookup is then the same function of the direction whichever technique drew it, and the
    // MIS estimate stays unbiased for it; sized by p it measured +0.3 to +0.6 % too bright).
    bool footprintFollowsPdf = false;
    // Footprints sized by the pixel's spp × M gather rays (true: they are one stratified set,
    // so each stands for 1/(spp M p) of the hemisphere; ALGORITHM.md §3) or by the hit's M
    // (false: the paper's rule, one camera sample a pixel).
    bool footprintPerPixel = true;
    int lightSamples = kDefaultLightSamples;  // emissive-area shadow rays per shading point
    // Direct light from emissive triangles by multiple importance sampling (power heuristic,
    // direct_mis.h) of the light samples with the M gather rays, which then count the emission
    // they hit (mg-render's default; --no-direct-mis: light samples alone, the images of
    // earlier versions). Points near a large emitter otherwise get its 1/d² speckle (docs/BIAS.md).
    bool directMis = true;
    // Camera samples of emission alone in the pixels near a visible emitter (EmitterPixels),
    // whose spp shaded samples then add only reflected light (emission_samples.h); 0: the
    // shaded samples' emission everywhere.
    int emissionSamples = 0;
    int maxDepth = 64;        // path mode: a safety cap; Russian roulette ends paths first
    uint64_t seed = 1;
    // The camera samples' positions in each pixel come from their own stream, seeded by this
    // (mg-render: --camera-seed, default --seed): renders that share it share those positions
    // whatever their M, mode or gather sampling.
    uint64_t cameraSeed = 1;
    int threads = 0;
    int crop[4] = {0, 0, 0, 0};  // x0, y0, x1, y1 (exclusive); all zero = whole image
    // Called by the rendering thread after each irradiance lookup when set (mg-render's
    // layer-page guard).
    std::function<void()> afterLookup;
    // Progressive passes (passes.h): pass k draws every stream from PassSeed(seed, k) and
    // PassSeed(cameraSeed, k); pass 0 from the seeds themselves, so one pass is the plain render.
    int pass = 0;
    // When set (width * height entries), only the pixels with a non-zero entry are rendered;
    // the others stay zero (adaptive sampling stops pixels).
    const std::vector<uint8_t> *activePixels = nullptr;
    // Polled before each row when set: once it returns true the remaining rows are skipped and
    // the result is marked incomplete (an interrupt between passes' rows).
    std::function<bool()> stopRequested;
};

// The seed of pass `pass` (RenderOptions::pass): the seed itself for pass 0.
inline uint64_t PassSeed(uint64_t seed, int pass) {
    return pass == 0 ? seed : MixBits(seed ^ MixBits(uint64_t(pass) * 0x9e3779b97f4a7c15ull));
}

// The number of gather rays a footprint's initial differentials are sized by (LookupOptions::
// gatherSamples).
inline int FootprintRayCount(const RenderOptions &o) {
    return o.footprintPerPixel ? o.gatherSamples * o.spp : o.gatherSamples;
}

// Per-pixel outputs, each width*height (x3 for colours), row 0 = top.
struct RenderResult {
    int width = 0, height = 0;
    std::vector<float> rgb, direct, indirect;  // radiance; rgb = emitted + direct + indirect
    // The pixel's lookups (LookupResult): the mean layer credited per gather hit (none counts
    // as 0), the mean estimates averaged per gather hit, the fallbacks.
    std::vector<float> layer, estimates, fallbacks;
    LookupCounters counters;
    uint64_t cameraRays = 0, gatherRays = 0, shadowRays = 0, pathRays = 0;
    uint64_t nonFinite = 0;  // samples that were not finite (replaced by zero)
    // Camera hits that gathered with a guide / without one (no related anchor, or its table is
    // empty: cosine sampling alone). Both zero without a guide.
    uint64_t guidedPoints = 0, unguidedPoints = 0;
    double seconds = 0;
    bool complete = true;  // false: stopRequested ended it before every row was done
};

// Irradiance at p from every light (point, spot, emissive triangles), by shadow rays.
// ng is the geometric normal on the side being lit, ns the shading normal.
// With mis set, each emissive-area sample is weighted against the gather rays of the shading
// point (direct_mis.h); the gather rays then add the emission they hit with the complementary
// weight (Render).
// The emissive-area samples take their points of the unit square from `square` (2 ·
// lightSamples floats: a camera sample's share of its pixel's stratified set) when given, else
// from rng.
Rgb DirectIrradiance(const Scene &scene, const RayTracer &tracer, const LightDistribution &lights,
                     const Vec3 &p, const Vec3 &ng, const Vec3 &ns, Rng &rng, int lightSamples,
                     uint64_t *shadowRays, const DirectMis *mis = nullptr,
                     const float *square = nullptr);

// Radiance leaving the surface point y toward the previous vertex by path tracing (next-event
// estimation at every vertex, Russian roulette on the albedo, at most o.maxDepth vertices, with
// o.lightSamples shadow rays each): path mode's estimate at a gather hit, and mg-bench map's truth.
Rgb PathRadiance(const Scene &scene, const RayTracer &tracer, const LightDistribution &lights,
                 SurfacePoint y, Rng &rng, const RenderOptions &o, uint64_t *shadowRays,
                 uint64_t *pathRays);

// The camera pre-pass of guided gathering: one ray through each pixel's centre (of the crop
// window when set), and for each hit the anchor it will use, credited with spp × M gather rays;
// then GatherGuide::Plan builds those anchors' records, in parallel. Deterministic (no random
// numbers). Returns the number of anchors planned.
uint64_t PlanGuide(const Scene &scene, const RayTracer &tracer, GatherGuide *guide,
                   const RenderOptions &options);

// The image (or its crop window, or its active pixels) of pass options.pass; progressRows is
// called after each row. Same inputs and seeds give the same bytes at any thread count.
RenderResult Render(const Scene &scene, const RayTracer &tracer, const LightDistribution &lights,
                    const IrradianceLookup *lookup, const RenderOptions &options,
                    const std::function<void(uint64_t)> &progressRows = {});

}  // namespace mg
