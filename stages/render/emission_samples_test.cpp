// Emission sampled apart (emission_samples.h): an emitting quad's slanted edge seen by the
// camera, against its coverage of each pixel computed from the quad itself.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <vector>

#include "stages/render/emission_samples.h"
#include "stages/render/integrator.h"
#include "tests/support/render_rig.h"
#include "tests/support/test_scenes.h"

namespace mg {
namespace {

// A black, emitting square in the plane z = 0 (front +z), turned 0.3 rad so its edges cross
// the pixels at a slant, seen from z = 3 down -z; nothing else. Each pixel is then exactly
// L_e times the share of its area that sees the square.
struct EdgeScene {
    EdgeScene() {
        const float a = 0.6f, c = std::cos(0.3f), s = std::sin(0.3f);
        testing::AddQuad(&scene, {0.35f, 0.2f, 0}, {a * c, a * s, 0}, {-a * s, a * c, 0},
                         Rgb(0, 0, 0), emission);
        testing::FinishScene(&scene);
        scene.contentHash = 0xed9e;
        scene.camera.position = {0, 0, 3};
        scene.camera.forward = {0, 0, -1};
        scene.camera.right = {1, 0, 0};
        scene.camera.up = {0, 1, 0};
        scene.camera.yfov = 0.6f;
        scene.camera.aspect = 0;
    }
    // The share of pixel (x, y) whose rays (a 64 x 64 grid of positions) hit the square.
    double Coverage(int x, int y) const {
        const CameraRays rays(scene.camera, kSize, kSize);
        const float a = 0.6f, c = std::cos(0.3f), s = std::sin(0.3f);
        const int g = 64;
        int in = 0;
        for (int j = 0; j < g; ++j)
            for (int i = 0; i < g; ++i) {
                const Vec3 d = rays.Direction(x + (i + 0.5f) / g, y + (j + 0.5f) / g);
                const double t = -3.0 / d.z, px = t * d.x - 0.35, py = t * d.y - 0.2;
                // Coordinates along the square's turned axes.
                const double u = px * c + py * s, v = -px * s + py * c;
                in += std::fabs(u) <= a && std::fabs(v) <= a;
            }
        return double(in) / (g * g);
    }
    static constexpr int kSize = 48;
    const Rgb emission{1, 2, 3};
    Scene scene;
};

RenderOptions EdgeOptions(int emissionSamples, uint64_t seed) {
    RenderOptions o;
    o.width = o.height = EdgeScene::kSize;
    o.spp = 4;
    o.gatherSamples = 1;
    o.emissionSamples = emissionSamples;
    o.seed = o.cameraSeed = seed;
    o.threads = 1;
    return o;
}

TEST(EmissionSamples, EdgePixelsAreFlaggedAndTheInsideIsNot) {
    EdgeScene e;
    testing::RenderRig rig(e.scene);
    const int n = EdgeScene::kSize;
    const std::vector<uint8_t> flags = EmitterPixels(rig.scene, rig.tracer, n, n, 0, 0, n, n, 1);
    ASSERT_EQ(flags.size(), size_t(n * n));
    int edges = 0, flaggedEdges = 0, flaggedFar = 0;
    for (int y = 0; y < n; ++y)
        for (int x = 0; x < n; ++x) {
            const double c = e.Coverage(x, y);
            const bool flagged = flags[size_t(y) * n + x];
            if (c > 0.02 && c < 0.98) {
                ++edges;
                flaggedEdges += flagged;
            }
            // Far from any edge: the pixel and its neighbours entirely in or out.
            bool uniform = true;
            for (int j = std::max(0, y - 2); j <= std::min(n - 1, y + 2); ++j)
                for (int i = std::max(0, x - 2); i <= std::min(n - 1, x + 2); ++i) {
                    const double ci = e.Coverage(i, j);
                    uniform &= ci == 0 || ci == 1;
                }
            if (uniform) flaggedFar += flagged;
        }
    EXPECT_GT(edges, 40);
    // Every pixel an edge crosses by more than 2 %, but for the square's four corner tips,
    // which can poke into a pixel between the centres of its block (measured: 105 of 107).
    EXPECT_GE(flaggedEdges, edges - 4);
    EXPECT_EQ(flaggedFar, 0);
    // A scene without emission flags nothing (and traces nothing).
    Scene dark = e.scene;
    dark.materials[0].emission = Rgb(0, 0, 0);
    testing::RenderRig darkRig(dark);
    EXPECT_TRUE(EmitterPixels(darkRig.scene, darkRig.tracer, n, n, 0, 0, n, n, 1).empty());
}

// Both estimates of a pixel's emission are unbiased; sampled apart, an edge pixel's error is
// far smaller at the same spp. The error of the edge pixels against L_e x coverage, over 8
// seeds: the mean error within 4 standard errors of 0 for both, and the RMS error with 256
// emission samples at least 4x below the 4 shaded samples' (measured: 11x; stratified 2 x 2
// against 16 x 16 samples of an edge).
TEST(EmissionSamples, EdgePixelsStayUnbiasedWithFarLessNoise) {
    EdgeScene e;
    testing::RenderRig rig(e.scene);
    const int n = EdgeScene::kSize;
    std::vector<double> coverage(size_t(n) * n);
    for (int y = 0; y < n; ++y)
        for (int x = 0; x < n; ++x) coverage[size_t(y) * n + x] = e.Coverage(x, y);
    double rms[2];
    for (int k = 0; k < 2; ++k) {
        double sum = 0, sum2 = 0;
        int count = 0;
        for (uint64_t seed = 1; seed <= 8; ++seed) {
            const RenderResult r = rig.Run(GatherMode::kRaysOnly, EdgeOptions(k ? 256 : 0, seed));
            for (size_t p = 0; p < coverage.size(); ++p) {
                const double c = coverage[p];
                if (c == 0 || c == 1) {
                    // Wholly in or out: exact either way.
                    for (int ch = 0; ch < 3; ++ch)
                        ASSERT_NEAR(r.rgb[3 * p + ch], c * e.emission[ch], 1e-5 * (ch + 1)) << p;
                    continue;
                }
                // Green channel, L_e = 2; the 64 x 64 coverage grid is within ~1/128 of exact.
                const double err = r.rgb[3 * p + 1] / 2.0 - c;
                sum += err;
                sum2 += err * err;
                ++count;
            }
        }
        ASSERT_GT(count, 8 * 40);
        const double mean = sum / count, var = sum2 / count - mean * mean;
        rms[k] = std::sqrt(sum2 / count);
        EXPECT_LT(std::fabs(mean), 4 * std::sqrt(var / count) + 1.0 / 128) << "emission samples " << (k ? 256 : 0);
    }
    EXPECT_LT(rms[1] * 4, rms[0]) << rms[1] << " vs " << rms[0];
    std::printf("edge pixels' RMS error: %.4f with 256 emission samples, %.4f without\n", rms[1],
                rms[0]);
}

TEST(EmissionSamples, SameBytesForOneAndTwoThreads) {
    EdgeScene e;
    testing::RenderRig rig(e.scene);
    RenderOptions o = EdgeOptions(256, 3);
    const RenderResult one = rig.Run(GatherMode::kRaysOnly, o);
    o.threads = 2;
    const RenderResult two = rig.Run(GatherMode::kRaysOnly, o);
    EXPECT_EQ(one.rgb, two.rgb);
}

}  // namespace
}  // namespace mg
