#pragma once
// Progressive passes: mg-render --passes N, --time SECONDS, --noise T (stages/render/README.md,
// "Passes").
//
// A pass is one whole render at the options' spp and M: each pixel's spp x M gather directions
// stay one stratified set within it (PixelGatherStrata), and pass k draws every stream from
// PassSeed(seed, k) (integrator.h), pass 0 from the seeds themselves, so a one-pass render is
// the plain render bit for bit. A pixel's value is the mean of the passes it received. Each
// pixel's passes depend only on (seed, pass, pixel), and every decision between passes on the
// finished passes alone, so the result does not depend on the thread count; a time budget
// only decides how many passes run, which --stats records, and --passes N reproduces it.
#include <cstdint>
#include <functional>
#include <vector>

#include "stages/render/integrator.h"

namespace mg {

// --passes accepts 1 .. kMaxPasses; --time without --passes stops at kMaxPasses at the latest.
constexpr int kMaxPasses = 1000000;
// --noise judges a pixel only after this many passes: the pass-to-pass variance of fewer is too
// unsure (for Gaussian passes an estimate under half the true standard deviation has
// probability 0.03 from 8 passes, 0.14 from 4, 0.38 from 2; path noise is heavier-tailed:
// passes_test measured up to 8.8 % of the pixels stopped from 4 passes more than 3 T off the
// full render, at most 3.9 % from 8).
constexpr int kNoiseMinPasses = 8;
// --noise without --passes: at most this many passes (16 x --spp camera samples a pixel).
constexpr int kDefaultNoisePassCap = 16;

struct PassPlan {
    int maxPasses = 1;        // passes to render; the cap under a time budget or noise target
    double timeBudget = 0;    // seconds from clockStart (NowSeconds()); 0 = no budget
    double clockStart = 0;
    double noiseTarget = 0;   // relative standard error at which a pixel stops; 0 = none
    // Polled between rows and between passes: true ends the render; the pass it cut short is
    // dropped.
    std::function<bool()> interrupted;
};

enum class PassStop { kPasses, kTime, kNoise, kInterrupt };
// "passes" (the count was reached), "time", "noise" (every pixel under the target), "interrupt".
const char *PassStopName(PassStop stop);

// The state after a finished pass.
struct PassReport {
    int passes = 0;            // finished so far
    double seconds = 0;        // of this pass
    double elapsed = 0;        // since the plan's clockStart
    // Mean over the window's pixels of the relative standard error of their means (luminance),
    // from the pass-to-pass variance; < 0 before two passes.
    double meanRelativeError = -1;
    uint64_t windowPixels = 0;
    uint64_t stoppedPixels = 0;  // --noise: pixels under the target, no longer rendered
};

struct PassesResult {
    // Per pixel: rgb, direct, indirect, layer and estimates are means over the pixel's passes,
    // fallbacks their sum; counters, rays and seconds are summed over the finished passes.
    RenderResult image;
    int passes = 0;  // finished (a cut-short pass is not counted)
    PassStop stop = PassStop::kPasses;
    std::vector<double> passSeconds;
    PassReport last;         // the report of the last finished pass
    std::vector<float> pixelPasses;  // width * height: the passes each pixel received
    double meanPixelPasses = 0;      // over the window
};

// Renders passes 0, 1, ... of `options` until the plan stops them: --passes reached, the time
// budget would be overrun by another pass as long as the last one (at least one pass always
// runs), every pixel under the noise target, or interrupted. passStarted(k) and passDone(report)
// are called around each pass, progressRows as Render's.
PassesResult RenderPasses(const Scene &scene, const RayTracer &tracer,
                          const LightDistribution &lights, const IrradianceLookup *lookup,
                          const RenderOptions &options, const PassPlan &plan,
                          const std::function<void(int)> &passStarted,
                          const std::function<void(uint64_t)> &progressRows,
                          const std::function<void(const PassReport &)> &passDone);

// The relative standard error of the mean of n values with the given mean and sum of squared
// deviations (Welford's M2): 0 for one value or no spread, infinite for spread around mean 0.
double RelativeStandardError(uint32_t n, double mean, double m2);

}  // namespace mg
