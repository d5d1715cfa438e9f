// Progressive passes (passes.h): one pass is the plain render bit for bit, N passes are the mean
// of N renders from the pass seeds, the result does not depend on the thread count, and
// adaptive sampling stops pixels without moving them further from the full render than its
// target allows (the bound is derived beside the test).
#include <gtest/gtest.h>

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
    plan.maxPasses = 8;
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
//    a − f = (1 − k/C)(mean of the k − mean of the other C − k), of variance σ²(1/k − 1/C)
//    < σ²/k: its expected squared relative deviation is below its true relative error at k,
//    σ²/(k μ²). It stopped because the estimate s²/(k μ²) from k ≥ 4 passes was under T²;
//    s² understates σ² by the factor ν/χ²_ν (ν = k − 1 ≥ 3), whose mean is ν/(ν − 2) ≤ 3.
//    So the mean over the stopped pixels of ((a − f)/f)² stays under 3 T² (f ≈ μ: the full
//    render's own relative error is below T/√(C/k)). Measured: 0.35 T² (T = 0.1, 24² px, C 16).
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
    const size_t pixels = size_t(o.width) * o.height;
    size_t stopped = 0;
    double sum2 = 0;
    for (size_t p = 0; p < pixels; ++p) {
        const float k = a.pixelPasses[p];
        ASSERT_GE(k, kNoiseMinPasses);
        const double fy = 0.2126 * f.image.rgb[3 * p] + 0.7152 * f.image.rgb[3 * p + 1] +
                          0.0722 * f.image.rgb[3 * p + 2];
        const double ay = 0.2126 * a.image.rgb[3 * p] + 0.7152 * a.image.rgb[3 * p + 1] +
                          0.0722 * a.image.rgb[3 * p + 2];
        if (k == float(a.passes)) {
            for (int c = 0; c < 3; ++c)
                ASSERT_EQ(a.image.rgb[3 * p + c], f.image.rgb[3 * p + c]) << "pixel " << p;
            continue;
        }
        ++stopped;
        if (fy > 0) sum2 += (ay - fy) * (ay - fy) / (fy * fy);
    }
    // The stats' count also holds the pixels that reached T at the last pass (all passes).
    EXPECT_GE(a.last.stoppedPixels, stopped);
    const double meanSq = stopped ? sum2 / double(stopped) : 0;
    std::printf("noise %.2f: %zu of %zu pixels stopped early, %.2f passes a pixel; mean squared "
                "relative deviation from the full render %.3g = %.2f T^2\n",
                T, stopped, pixels, a.meanPixelPasses, meanSq, meanSq / (T * T));
    EXPECT_GT(stopped, pixels / 10) << "the test needs stopped pixels";
    EXPECT_LT(stopped, pixels) << "the test needs pixels that did not stop";
    EXPECT_LT(a.meanPixelPasses, C);
    EXPECT_LT(meanSq, 3 * T * T);
}

}  // namespace
}  // namespace mg
