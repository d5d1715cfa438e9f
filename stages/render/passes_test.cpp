// Progressive passes (passes.h): one pass is the plain render bit for bit, N passes are the mean
// of N renders from the pass seeds, the result does not depend on the thread count, and
// adaptive sampling stops pixels without moving them further from the full render than its
// target allows (the bound is derived beside the test).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include "stages/render/passes.h"
#include "tests/support/render_rig.h"
#include "tests/support/test_scenes.h"

namespace mg {
namespace {

using Rig = testing::RenderRig;

// A grey room (walls rho 0.5) lit by an emitting square under the ceiling, a box on the floor,
// seen from inside: pixels of every noise level, from the emitter's none (it reflects nothing)
// to the box's shadowed faces.
Scene LitRoom() {
    Scene s = testing::MakeClosedBox(1.0f, Rgb(0.5f, 0.5f, 0.5f));
    testing::AddQuad(&s, {0, 0.95f, 0}, {0.3f, 0, 0}, {0, 0, 0.3f}, Rgb(0, 0, 0),
                     Rgb(8, 8, 8), true);
    testing::AddBox(&s, {0.2f, -0.7f, -0.3f}, {0.3f, 0.3f, 0.3f}, Rgb(0.7f, 0.4f, 0.3f));
    testing::FinishScene(&s);
    Camera c;
    c.position = {0, 0, 0.95f};
    c.forward = {0, 0, -1};
    c.right = {1, 0, 0};
    c.up = {0, 1, 0};
    c.yfov = 1.2f;
    s.camera = c;
    return s;
}

RenderOptions PathOptions(int size) {
    RenderOptions o;
    o.mode = GatherMode::kPath;
    o.width = o.height = size;
    o.spp = 1;
    o.gatherSamples = 4;
    o.lightSamples = 1;
    // The stopping rule's thresholds below were measured with this noise (light samples alone;
    // with MIS the median deviation of the noise test measured 0.69 T: issue 12's note).
    o.directMis = false;
    o.maxDepth = 4;
    o.seed = 7;
    o.threads = 1;
    return o;
}

PassesResult RunPasses(const Rig &rig, const RenderOptions &o, const PassPlan &plan) {
    return RenderPasses(rig.scene, rig.tracer, rig.lights, nullptr, o, plan, {}, {}, {});
}

TEST(Passes, OnePassIsThePlainRender) {
    Rig rig(LitRoom());
    const RenderOptions o = PathOptions(16);
    const RenderResult plain = rig.Run(GatherMode::kPath, o);
    PassPlan plan;
    const PassesResult one = RunPasses(rig, o, plan);
    EXPECT_EQ(one.passes, 1);
    EXPECT_EQ(PassStopName(one.stop), std::string("passes"));
    EXPECT_TRUE(one.image.rgb == plain.rgb);
    EXPECT_TRUE(one.image.direct == plain.direct);
    EXPECT_TRUE(one.image.indirect == plain.indirect);
    EXPECT_TRUE(one.image.fallbacks == plain.fallbacks);
    EXPECT_EQ(one.image.gatherRays, plain.gatherRays);
}

TEST(Passes, PassesAreTheMeanOfRendersFromThePassSeeds) {
    Rig rig(LitRoom());
    RenderOptions o = PathOptions(12);
    PassPlan plan;
    plan.maxPasses = 3;
    const PassesResult three = RunPasses(rig, o, plan);
    ASSERT_EQ(three.passes, 3);
    std::vector<RenderResult> each;
    for (int k = 0; k < 3; ++k) {
        o.pass = k;
        each.push_back(rig.Run(GatherMode::kPath, o));
    }
    EXPECT_FALSE(each[0].rgb == each[1].rgb) << "pass 1 repeats pass 0's samples";
    uint64_t rays = 0;
    for (const RenderResult &r : each) rays += r.gatherRays;
    EXPECT_EQ(three.image.gatherRays, rays);
    for (size_t i = 0; i < three.image.rgb.size(); ++i) {
        const double sum = double(each[0].rgb[i]) + each[1].rgb[i] + each[2].rgb[i];
        ASSERT_EQ(three.image.rgb[i], float(sum / 3)) << "value " << i;
    }
    for (float p : three.pixelPasses) ASSERT_EQ(p, 3.0f);
}

TEST(Passes, AdaptivePassesGiveTheSameBytesForOneAndTwoThreads) {
    Rig rig(LitRoom());
    RenderOptions o = PathOptions(16);
    PassPlan plan;
    plan.maxPasses = 12;
    plan.noiseTarget = 0.1;
    const PassesResult one = RunPasses(rig, o, plan);
    o.threads = 2;
    const PassesResult two = RunPasses(rig, o, plan);
    EXPECT_GT(one.last.stoppedPixels, 0u);
    EXPECT_EQ(one.last.stoppedPixels, two.last.stoppedPixels);
    EXPECT_TRUE(one.image.rgb == two.image.rgb);
    EXPECT_TRUE(one.pixelPasses == two.pixelPasses);
}

// Adaptive sampling against the full render (every pixel all C passes, the same seeds):
//  - a pixel that never stopped received the full render's passes: the same value, bit for bit;
//  - a pixel stopped after k passes is the mean of the first k of the full render's C, so
//    d = a − f = (1 − k/C)(mean of the k − mean of the other C − k), of variance
//    σ²(1/k − 1/C) < σ²/k, its true squared error at k. It stopped because its estimate of
//    that error from k ≥ kNoiseMinPasses passes was under T. So |d| / (μ sqrt(1 − k/C)) is
//    a deviate of standard deviation ≤ T were the estimate exact: beyond 3T for at most 1/9 of
//    the stopped pixels whatever the distribution (Chebyshev), and under 0.674 T at the median
//    for Gaussian passes. The test asserts both (f ≈ μ: the full render's own error is
//    smaller). Measured (deterministic, seed 7): median 0.59 T, 3.9 % beyond 3T; a stopping
//    rule 3× too loose (3T) gives 0.74 T and fails. Raw |d| / f over six seeds at T = 0.1:
//    median 0.37–0.46 T, 1.1–2.0 % beyond 3T; from 4 passes at the least up to 8.8 % at
//    T = 0.05, hence kNoiseMinPasses = 8.
TEST(Passes, NoiseStopsPixelsWithinTheTargetOfTheFullRender) {
    Rig rig(LitRoom());
    const RenderOptions o = PathOptions(24);
    const double T = 0.1;
    const int C = 16;
    PassPlan full;
    full.maxPasses = C;
    PassPlan adaptive = full;
    adaptive.noiseTarget = T;
    const PassesResult f = RunPasses(rig, o, full);
    const PassesResult a = RunPasses(rig, o, adaptive);
    ASSERT_EQ(f.passes, C);
    auto luminance = [](const std::vector<float> &rgb, size_t p) {
        return 0.2126 * rgb[3 * p] + 0.7152 * rgb[3 * p + 1] + 0.0722 * rgb[3 * p + 2];
    };
    const size_t pixels = size_t(o.width) * o.height;
    std::vector<double> deviations;  // |a − f| / f of the pixels stopped early
    for (size_t p = 0; p < pixels; ++p) {
        const float k = a.pixelPasses[p];
        ASSERT_GE(k, kNoiseMinPasses);
        if (k == float(a.passes)) {
            for (int c = 0; c < 3; ++c)
                ASSERT_EQ(a.image.rgb[3 * p + c], f.image.rgb[3 * p + c]) << "pixel " << p;
            continue;
        }
        const double fy = luminance(f.image.rgb, p), ay = luminance(a.image.rgb, p);
        // Scaled to the error at k: d's deviation is sqrt(1 − k/C) of it.
        const double scale = std::sqrt(1 - double(k) / C);
        deviations.push_back(fy > 0 ? std::fabs(ay - fy) / (fy * scale)
                                    : (ay == fy ? 0.0 : 1e30));
    }
    const size_t stopped = deviations.size();
    ASSERT_GT(stopped, pixels / 10) << "the test needs pixels stopped early";
    EXPECT_LT(stopped, pixels) << "the test needs pixels that did not stop";
    // The stats' count also holds the pixels that reached T at the last pass (all passes).
    EXPECT_GE(a.last.stoppedPixels, stopped);
    EXPECT_LT(a.meanPixelPasses, C);
    std::sort(deviations.begin(), deviations.end());
    const double median = deviations[stopped / 2];
    const size_t beyond = size_t(
        deviations.end() - std::upper_bound(deviations.begin(), deviations.end(), 3 * T));
    std::printf("noise %.2f: %zu of %zu pixels stopped early, %.2f passes a pixel; deviation "
                "from the full render: median %.2f T, %.1f %% beyond 3T\n",
                T, stopped, pixels, a.meanPixelPasses, median / T, 100.0 * beyond / stopped);
    EXPECT_LT(median, 0.674 * T);
    EXPECT_LE(9 * beyond, stopped);
}

}  // namespace
}  // namespace mg
