// The mipmap's bias on the hard case it exists for (issue 11): scenes/room-slab.gltf, a closed
// room lit only indirectly (a spot aimed at the ceiling, the ceiling out of view), with a
// table whose top (0.012) and legs (0.02) are thinner than r_0 = 0.052, a thin panel and a
// shelf against a wall: edges, corners, contacts and thin objects everywhere. Every layer mode,
// with the chain mg-run builds by default, must agree with path tracing to 1 % in the mean.
//
// How it is judged: the direct part is the same in every mode (a spot light: no random shadow
// rays; same camera jitter per seed), so modes are compared on the indirect part, pixel by
// pixel, with the same gather rays (same seed and M: the first gather bounce is shared, which
// removes most of the noise): D = mean(indirect_mode - indirect_path) over two render seeds,
// se from the spread of the per-pixel differences. Photon-map noise moves a whole image
// together and is not in that se: its spread over photon seeds (kMapSpread) is added in
// quadrature. The test asserts the noise
// is small enough to judge 1 % (3 sigma below it), then that |D| <= 1 % of the path indirect.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <vector>

#include "stages/core/math.h"
#include "stages/render/integrator.h"
#include "stages/scene/scene.h"
#include "tests/support/render_rig.h"
#include "tests/support/test_chain.h"

namespace mg {
namespace {

using testing::BuildChain;
using RigT = testing::RenderRig;

constexpr int kSize = 48, kM = 256;
constexpr uint64_t kPhotons = 2000000, kPhotonSeed = 7;
// Photon-map noise: the spread (standard deviation over six photon seeds, relative to the path
// indirect mean) of each mode's image mean, measured on the bundled room-spot with 200k photons
// (render_test's BundledScene: footprint 0.40 %, atlas 0.87 %, nearest 0.15 %), scaled by
// sqrt(200k / kPhotons) as photon noise scales. room-slab is the same room and light.
struct ModeNoise {
    GatherMode mode;
    double mapSpread;
};
const double kScale = std::sqrt(200000.0 / double(kPhotons));
const ModeNoise kMapSpread[] = {{GatherMode::kFootprint, 0.0040 * kScale},
                                {GatherMode::kAtlas, 0.0087 * kScale},
                                {GatherMode::kNearest, 0.0015 * kScale}};
constexpr double kTolerance = 0.01;

RenderOptions Options(uint64_t seed) {
    RenderOptions o;
    o.width = o.height = kSize;
    o.gatherSamples = kM;
    o.seed = seed;
    o.threads = 0;
    return o;
}

// Mean of R+G+B over 3 per pixel: the indirect channel's luminance-free average.
std::vector<double> Grey(const std::vector<float> &rgb) {
    std::vector<double> g(rgb.size() / 3);
    for (size_t i = 0; i < g.size(); ++i)
        g[i] = (double(rgb[3 * i]) + rgb[3 * i + 1] + rgb[3 * i + 2]) / 3;
    return g;
}

TEST(SlabRoom, EveryLayerModeWithinOnePercentOfPathTracing) {
    RigT rig(LoadScene(MG_SOURCE_DIR "/scenes/room-slab.gltf", LoadOptions{true}));
    rig.Attach(BuildChain(rig.scene, kPhotons, kPhotonSeed, "slab"));
    const uint64_t seeds[2] = {1, 2};
    std::vector<double> path[2];
    RenderResult pathRender[2];
    double pathMean = 0;
    for (int s = 0; s < 2; ++s) {
        pathRender[s] = rig.Run(GatherMode::kPath, Options(seeds[s]));
        ASSERT_EQ(pathRender[s].nonFinite, 0u);
        path[s] = Grey(pathRender[s].indirect);
        for (double v : path[s]) pathMean += v / (2.0 * path[s].size());
    }
    ASSERT_GT(pathMean, 0);
    for (const ModeNoise &e : kMapSpread) {
        std::vector<double> diff;
        for (int s = 0; s < 2; ++s) {
            RenderResult r = rig.Run(e.mode, Options(seeds[s]));
            ASSERT_EQ(r.nonFinite, 0u);
            EXPECT_TRUE(r.direct == pathRender[s].direct) << GatherModeName(e.mode);
            const std::vector<double> g = Grey(r.indirect);
            for (size_t i = 0; i < g.size(); ++i) diff.push_back(g[i] - path[s][i]);
        }
        double d = 0, v = 0;
        for (double x : diff) d += x;
        d /= diff.size();
        for (double x : diff) v += (x - d) * (x - d);
        const double se = std::sqrt(v / (diff.size() - 1) / diff.size()) / pathMean;
        const double sigma = std::hypot(se, e.mapSpread), rel = d / pathMean;
        std::printf("slab room %-9s indirect %+.2f%% of path (se %.2f%%, map spread %.2f%%)\n",
                    GatherModeName(e.mode), 100 * rel, 100 * se, 100 * e.mapSpread);
        ASSERT_LE(3 * sigma, kTolerance) << "too noisy to judge 1 %: " << GatherModeName(e.mode);
        EXPECT_LE(std::abs(rel), kTolerance) << GatherModeName(e.mode);
    }
}

}  // namespace
}  // namespace mg
