// Whole-image tests of the renderer (ALGORITHM.md §0, §3, §4): scenes whose radiance is known in
// closed form, agreement of every gather mode with path tracing on the bundled scene, finite
// output at grazing angles, and thread-count independence. Every tolerance is a multiple of a
// standard error measured in the test itself, plus a bias bound derived in the comment beside
// it; the measured numbers the bounds were checked against are quoted there too.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "formats/layer/layer_file.h"
#include "formats/photons/photon_file.h"
#include "stages/core/sampling.h"
#include "stages/core/stats.h"
#include "stages/emit/photon_emitter.h"
#include "stages/layer/layer_builder.h"
#include "stages/lights/light_distribution.h"
#include "stages/render/integrator.h"
#include "tests/support/render_rig.h"
#include "tests/support/test_chain.h"
#include "tests/support/test_scenes.h"

namespace mg {
namespace {

using testing::BuildChain;
using testing::Chain;

using Rig = testing::RenderRig;

RenderOptions SmallOptions(int size, int M, uint64_t seed = 1) {
    RenderOptions o;
    o.width = o.height = size;
    o.gatherSamples = M;
    o.seed = seed;
    o.threads = 1;
    return o;
}

// Mean and standard error of the mean of one channel over the pixels (pixels draw from
// independent random streams, so for a render whose pixels share one expectation the spread
// across pixels is the per-pixel noise).
struct MeanSe {
    double mean = 0, se = 0;
};
MeanSe ChannelStats(const std::vector<float> &rgb, int channel) {
    const size_t n = rgb.size() / 3;
    double sum = 0, sum2 = 0;
    for (size_t i = 0; i < n; ++i) sum += rgb[3 * i + channel];
    const double mean = sum / n;
    for (size_t i = 0; i < n; ++i)
        sum2 += (rgb[3 * i + channel] - mean) * (rgb[3 * i + channel] - mean);
    return {mean, std::sqrt(sum2 / (n - 1) / n)};
}

double Mean(const std::vector<float> &v) {
    double sum = 0;
    for (float x : v) sum += x;
    return v.empty() ? 0 : sum / v.size();
}

bool AllFinite(const RenderResult &r) {
    for (const auto *v : {&r.rgb, &r.direct, &r.indirect, &r.layer, &r.estimates, &r.fallbacks})
        for (float x : *v)
            if (!std::isfinite(x)) return false;
    return true;
}

// A camera at `position` looking along `forward`, with `upHint` made orthogonal.
Camera LookAlong(const Vec3 &position, const Vec3 &forward, const Vec3 &upHint, float yfov) {
    Camera c;
    c.position = position;
    c.forward = Normalize(forward);
    c.right = Normalize(Cross(c.forward, upHint));
    c.up = Cross(c.right, c.forward);
    c.yfov = yfov;
    c.aspect = 0;
    return c;
}

// The camera ray through image position (x + sx, y + sy), exactly as Render builds it.
Vec3 CameraDirection(const Camera &cam, int w, int h, double px, double py) {
    const float tanY = std::tan(0.5f * cam.yfov), aspect = float(w) / float(h);
    const float ndcX = float((2 * px / w - 1) * tanY * aspect);
    const float ndcY = float((1 - 2 * py / h) * tanY);
    return Normalize(cam.forward + cam.right * ndcX + cam.up * ndcY);
}

// Closed Form: A Point Light Over A Diffuse Plane
// One plane y = 0 (normal +y), a point light above it, the camera looking down. Nothing can
// bounce light back (gather rays leave the plane and escape), so each pixel is exactly
// L(x) = ρ/π · I cosθ / d² at the point x its one jittered camera ray hits.
TEST(PointLightOverPlane, EveryPixelMatchesTheClosedForm) {
    const Rgb rho(0.8f, 0.5f, 0.2f), intensity(2, 3, 4);
    const float half = 4;
    Scene scene;
    testing::AddQuad(&scene, {0, 0, 0}, {half, 0, 0}, {0, 0, -half}, rho, {0, 0, 0});
    testing::FinishScene(&scene);
    scene.contentHash = 0x51a7e;
    PunctualLight light;
    light.type = LightType::kPoint;
    light.position = {0.7f, 1.5f, -0.3f};
    light.intensity = intensity;
    scene.lights.push_back(light);
    scene.camera = LookAlong({0.1f, 3, 0.2f}, {0.05f, -1, 0.1f}, {0, 0, -1}, 1.0f);
    const int w = 64, h = 48;  // not square: the aspect ratio enters the rays
    Rig rig(scene);
    RenderOptions o = SmallOptions(0, 8);
    o.width = w;
    o.height = h;
    const Camera &cam = rig.scene.camera;

    // L at the plane point seen through image position (px, py); 0 when the ray misses.
    auto analytic = [&](double px, double py, int c) {
        Vec3 d = CameraDirection(cam, w, h, px, py);
        if (!(d.y < 0)) return 0.0;
        double t = -double(cam.position.y) / d.y;
        Vec3d x(cam.position.x + t * d.x, 0, cam.position.z + t * d.z);
        if (std::fabs(x.x) > half || std::fabs(x.z) > half) return 0.0;
        Vec3d toLight = Vec3d(light.position) - x;
        double d2 = Dot(toLight, toLight), cosTheta = toLight.y / std::sqrt(d2);
        return double(rho[c]) / kPiD * intensity[c] * cosTheta / d2;
    };
    // The shading origin is lifted by eps along the normal: with E = I h / d³ (h the light's
    // height) that changes E by at most 4 eps / h relatively.
    const double offsetRel = 4 * rig.scene.RayEpsilon() / light.position.y + 1e-5;

    for (GatherMode mode : {GatherMode::kPath, GatherMode::kRaysOnly}) {
        RenderResult r = rig.Run(mode, o);
        ASSERT_EQ(r.nonFinite, 0u);
        int checked = 0;
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x)
                for (int c = 0; c < 3; ++c) {
                    // The jitter is unknown, so bound L over the pixel: its range on a 9x9
                    // grid of positions, widened by the largest step between neighbouring grid
                    // points (every position lies within one step of a grid point).
                    const int g = 9;
                    double lo = INFINITY, hi = -INFINITY, step = 0, prev[g] = {};
                    for (int j = 0; j < g; ++j)
                        for (int i = 0; i < g; ++i) {
                            double v = analytic(x + i / double(g - 1), y + j / double(g - 1), c);
                            lo = std::min(lo, v);
                            hi = std::max(hi, v);
                            if (i > 0) step = std::max(step, std::fabs(v - prev[i - 1]));
                            if (j > 0) step = std::max(step, std::fabs(v - prev[i]));
                            prev[i] = v;
                        }
                    const size_t k = 3 * (size_t(y) * w + x) + c;
                    const double slack = step + offsetRel * hi;
                    EXPECT_GE(r.rgb[k], lo - slack) << GatherModeName(mode) << " " << x << "," << y;
                    EXPECT_LE(r.rgb[k], hi + slack) << GatherModeName(mode) << " " << x << "," << y;
                    EXPECT_EQ(r.indirect[k], 0.0f);
                    EXPECT_EQ(r.direct[k], r.rgb[k]);
                    // The bound must be narrow against the signal, or this checks nothing (the
                    // pixels are ~0.07 wide where L changes by up to ~3 / d per unit length).
                    ASSERT_LT(hi - lo + 2 * slack, 0.15 * hi) << x << "," << y;
                    ++checked;
                }
        EXPECT_EQ(checked, w * h * 3);
    }

    // The same light under the plane lights the side the camera does not see: black.
    scene.lights[0].position.y = -1.5f;
    RenderResult dark = Rig(scene).Run(GatherMode::kPath, o);
    for (float v : dark.rgb) ASSERT_EQ(v, 0.0f);
}

// Closed Form: Emitting Closed Boxes
// In a closed box where every point has L_e(x) = (1 − ρ(x)) L, the radiance is L everywhere
// (L = L_e + ρ L at every point). Colours differ per channel so that Russian roulette's
// ρ / max ρ reweighting (photon emission and path tracing) is exercised.
//
// A caveat found while writing these tests: with area-sampled shadow rays (the only way the
// renderer sees emission), a shading point at distance ε from an edge where an emitting wall
// meets its own gets shadow-ray values up to ~A L_e / ε², and over ε the estimator's tail is
// P(f > t) ~ t^(-3/2): infinite variance. The sample standard error is then meaningless
// (measured on the uniform box, path mode, 32x32, M=32, 16 seeds: the se ranged 0.6 %–6.9 %
// and one seed came out 4.1 se low). So every shading point that sends shadow rays here stays
// away from emitting edges: the camera looks at the middle of a wall, and for path tracing
// (shadow rays at every bounce) the emitters are patches inset from the edges by non-emitting
// ρ = 1 borders, which bounds every shadow-ray value by A L_e / border².
const Rgb kBoxRho(0.6f, 0.5f, 0.3f), kBoxLe(1.0f, 0.8f, 0.5f);
const float kHalf = 1;

double BoxRadiance(int c) { return kBoxLe[c] / (1 - kBoxRho[c]); }

// Looks at the middle of the back wall (z = −1) from z = 0.5: with yfov 0.5 the hits stay
// within 1.5 tan(0.25) = 0.38 of its centre, 0.6 from every edge. The image plane is parallel
// to the wall, so the hits are uniform over that square.
const float kBackWallYfov = 0.5f, kBackWallDistance = 1.5f;
Camera BackWallCamera() {
    return LookAlong({0, 0, kBackWallDistance - kHalf}, {0, 0, -1}, {0, 1, 0}, kBackWallYfov);
}

// The uniform box: every wall ρ, L_e.
Scene UniformBox() {
    Scene box = testing::MakeClosedBox(kHalf, kBoxRho, kBoxLe);
    box.camera = BackWallCamera();
    return box;
}

// The framed box: each wall a central emitting patch (ρ, L_e) inset by `border`, framed by
// four non-emitting ρ = 1 strips. The same L = L_e / (1 − ρ) everywhere.
Scene FramedBox(float border) {
    Scene s;
    s.path = "<framed box>";
    s.contentHash = 0xf4a3ed;
    const Rgb white(1, 1, 1), black(0, 0, 0);
    const float h = kHalf, in = h - border;  // patch half size
    // Each face: centre and two in-plane axes with Cross(u, v) pointing inward.
    const Vec3 faces[6][3] = {
        {{0, -h, 0}, {1, 0, 0}, {0, 0, -1}}, {{0, h, 0}, {1, 0, 0}, {0, 0, 1}},
        {{-h, 0, 0}, {0, 1, 0}, {0, 0, 1}},  {{h, 0, 0}, {0, 0, 1}, {0, 1, 0}},
        {{0, 0, -h}, {1, 0, 0}, {0, 1, 0}},  {{0, 0, h}, {0, 1, 0}, {1, 0, 0}}};
    for (const auto &f : faces) {
        const Vec3 c = f[0], u = f[1], v = f[2];
        testing::AddQuad(&s, c, u * in, v * in, kBoxRho, kBoxLe);
        const float mid = 0.5f * (h + in), half = 0.5f * border;
        // Two full-length strips along v, two shorter ones along u between them.
        testing::AddQuad(&s, c + u * mid, u * half, v * h, white, black);
        testing::AddQuad(&s, c - u * mid, u * half, v * h, white, black);
        testing::AddQuad(&s, c + v * mid, u * in, v * half, white, black);
        testing::AddQuad(&s, c - v * mid, u * in, v * half, white, black);
    }
    testing::FinishScene(&s);
    s.camera = BackWallCamera();
    return s;
}

// Path tracing is unbiased: the image mean is L within 4 standard errors measured across the
// pixels (independent streams, one expectation). Measured: +0.59 %, +0.46 %, +0.26 % at se
// 0.30 %, 0.24 %, 0.17 %; over 12 seeds z had mean +0.57 and |z| < 2 (se stable at 0.28–0.31 %).
TEST(FramedBox, PathTracingIsExactWithinItsMeasuredNoise) {
    Rig rig(FramedBox(0.3f));
    RenderResult r = rig.Run(GatherMode::kPath, SmallOptions(32, 32));
    ASSERT_EQ(r.nonFinite, 0u);
    ASSERT_TRUE(AllFinite(r));
    for (int c = 0; c < 3; ++c) {
        MeanSe s = ChannelStats(r.rgb, c);
        std::printf("framed box path, channel %d: mean %.5f (%+.2f%%), se %.5f\n", c, s.mean,
                    100 * (s.mean / BoxRadiance(c) - 1), s.se);
        EXPECT_NEAR(s.mean, BoxRadiance(c), 4 * s.se) << "channel " << c;
        // The test has power: 4 standard errors are a small fraction of the answer.
        EXPECT_LT(4 * s.se, 0.02 * BoxRadiance(c));
    }
}

// The relative deficit 1 − E[Ê]/E of a density estimate over a disc of radius r, at the
// gather hits of the back-wall camera in the uniform box: the part of the disc that leaves the
// hit's wall holds no photons (the wall round the edge has another normal). An independent
// computation: gather origins uniform on the square the camera sees, cosine-distributed
// directions, the hit found analytically, the disc's area outside the hit's face integrated on
// a polar grid.
double PredictedEdgeDeficit(float r, int samples) {
    const double a = kBackWallDistance * std::tan(0.5 * kBackWallYfov);
    Rng rng(12345, 0);
    const int nr = 24, nphi = 64;
    double sum = 0;
    for (int i = 0; i < samples; ++i) {
        Vec3d x(a * (2 * rng.UniformD() - 1), a * (2 * rng.UniformD() - 1), -kHalf);
        Vec3 local = CosineHemisphere(rng.Uniform(), rng.Uniform());  // about +z
        Vec3d d(local.x, local.y, local.z);
        double t = INFINITY;
        int axis = 0;
        for (int k = 0; k < 3; ++k) {
            if (d[k] == 0) continue;
            double tk = ((d[k] > 0 ? kHalf : -kHalf) - x[k]) / d[k];
            if (tk > 1e-9 && tk < t) {
                t = tk;
                axis = k;
            }
        }
        const Vec3d y = x + d * t;
        const double u = y[(axis + 1) % 3], v = y[(axis + 2) % 3];
        double inside = 0, total = 0;
        for (int ir = 0; ir < nr; ++ir)
            for (int ip = 0; ip < nphi; ++ip) {
                const double rr = r * (ir + 0.5) / nr, phi = 2 * kPiD * (ip + 0.5) / nphi;
                total += rr;  // the polar area element
                if (std::fabs(u + rr * std::cos(phi)) <= kHalf &&
                    std::fabs(v + rr * std::sin(phi)) <= kHalf)
                    inside += rr;
            }
        sum += 1 - inside / total;
    }
    return sum / samples;
}

class UniformBoxTest : public ::testing::Test {
   protected:
    static void SetUpTestSuite() {
        rig_ = new Rig(UniformBox());
        // 100k paths store 1/(1 − max ρ) = 2.5 photons each: 250k on 24 m² of wall, about
        // 350 inside each r_0 = 0.104 disc.
        Chain chain = BuildChain(rig_->scene, 100000, 3, "box");
        storedPhotons_ = chain.photons.size();
        rig_->Attach(chain);
        // The same photons under the paper's estimate (Φ / π r², ALGORITHM.md §2).
        paperRig_ = new Rig(UniformBox());
        paperRig_->Attach(BuildChain(paperRig_->scene, 100000, 3, "box-paper", 0,
                                     EmitOptions().maxBounces, LayerEstimateKind::kPaper));
    }
    static void TearDownTestSuite() {
        delete rig_;
        rig_ = nullptr;
        delete paperRig_;
        paperRig_ = nullptr;
    }
    static Rig *rig_, *paperRig_;
    static size_t storedPhotons_;
};
Rig *UniformBoxTest::rig_ = nullptr;
Rig *UniformBoxTest::paperRig_ = nullptr;
size_t UniformBoxTest::storedPhotons_ = 0;

// Every gather mode against the closed form, part by part, for both layer estimates (the same
// seed gives every mode the same camera hits, shadow rays and gather directions; only the
// lookups differ):
//  - direct = ρ L_e exactly in expectation (shadow rays from the back wall's middle only:
//    bounded variance), within 4 se;
//  - indirect = ρ · ρ L (the gather hits reflect ρ L), with the lookup's bias:
//    area estimate (the default): the surface samples lose the same share of the disc off the
//      wall as the photons do, so no layer mode has a deficit: 0 for nearest, footprint and
//      atlas. Measured −0.09 %..+0.34 % (100k paths; the photon map's spread σ_map below).
//    paper estimate: D0 = PredictedEdgeDeficit(r_0) = 2.46 % (independent, above) is the
//      layer-0 deficit.
//    nearest: D0, give or take 15 % of it (layer-0 sites are chosen greedily, so the edge strip
//      holds ~10 % more of them than its area share: measured 11.4 % vs 10.4 %). Measured
//      2.29 % ± 0.15 % over five photon seeds.
//    footprint, atlas: coarser layers average layer-0 values (so their deficit is D0's), but
//      their sites crowd the edges (within r_0/2 of an edge: 22.5 % of layer-1 sites for a
//      10.4 % area share) and carry the edge's low values: between 0 and 2.5 D0. Measured
//      footprint 3.99 % ± 0.23 %, atlas 3.78 % ± 0.34 % over five photon seeds.
//    photons: the k-nearest estimate Σ_k Φ / (π r_k²) is high by 1/(k − 1) (r_k² π λ is
//      Gamma(k) distributed, E[1/Gamma(k)] = 1/(k − 1)) and low by the edge deficit of its
//      disc, D0 · r_k / r_0 with r_k = sqrt(k / (π λ)), λ = stored photons / wall area: here
//      +2.04 % − 0.92 % = +1.1 %, give or take 25 % of the edge part (r_k varies). Measured
//      +1.00 % ± 0.09 %.
//  σ = sqrt(se² + σ_map²): se across pixels, σ_map = 0.35 % the largest photon-map spread
//  measured above (a different photon seed moves the whole image together).
void CheckUniformBox(const Rig &rig, bool paper, size_t storedPhotons);

TEST_F(UniformBoxTest, EveryModeMatchesTheClosedFormWithinItsBias) {
    for (bool paper : {false, true}) {
        SCOPED_TRACE(paper ? "paper estimate" : "area estimate");
        CheckUniformBox(paper ? *paperRig_ : *rig_, paper, storedPhotons_);
    }
}

void CheckUniformBox(const Rig &rig, bool paper, size_t storedPhotons) {
    const float r0 = (*rig.layers)[0].header().radius;
    const double d0 = PredictedEdgeDeficit(r0, 20000), sigmaMap = 0.0035;
    EXPECT_NEAR(d0, 0.0246, 0.001);  // the prediction itself (20k samples: se ~ 0.03 %)
    const int k = LookupOptions().knn;
    const double lambda = storedPhotons / (6 * 4 * kHalf * kHalf);
    const double rk = std::sqrt(k / (kPiD * lambda));
    RenderOptions o = SmallOptions(24, 16);
    o.lightSamples = 16;
    for (GatherMode m :
         {GatherMode::kFootprint, GatherMode::kAtlas, GatherMode::kNearest, GatherMode::kPhotons}) {
        RenderResult r = rig.Run(m, o);
        ASSERT_EQ(r.nonFinite, 0u);
        ASSERT_TRUE(AllFinite(r));
        EXPECT_EQ(r.counters.empty, 0u);  // every wall is lit: a lookup always finds something
        // The deficit −δ expected and its allowed spread, both relative to the indirect part.
        double lo = 0, hi = 0;
        switch (m) {
            case GatherMode::kNearest:
                if (paper) lo = 0.85 * d0, hi = 1.15 * d0;
                break;
            case GatherMode::kPhotons: {
                // The rim photon left out (photon_knn.h): no k / (k - 1) excess, the disc's
                // edge loss alone.
                const double edge = d0 * rk / r0;
                lo = edge * 0.75, hi = edge * 1.25;
                break;
            }
            default:
                if (paper) hi = 2.5 * d0;
        }
        for (int c = 0; c < 3; ++c) {
            const double direct = kBoxRho[c] * kBoxLe[c],
                         indirect = kBoxRho[c] * kBoxRho[c] * BoxRadiance(c);
            MeanSe sd = ChannelStats(r.direct, c), si = ChannelStats(r.indirect, c);
            EXPECT_NEAR(sd.mean, direct, 4 * sd.se) << GatherModeName(m) << " " << c;
            EXPECT_LT(4 * sd.se, 0.05 * direct);
            const double deficit = 1 - si.mean / indirect;
            const double sigma = std::hypot(si.se / indirect, sigmaMap);
            std::printf(
                "box %s %-9s channel %d: indirect deficit %+.2f%% (allowed %+.2f%%..%+.2f%%), "
                "se %.2f%%\n",
                paper ? "paper" : "area ", GatherModeName(m), c, 100 * deficit, 100 * (lo - 4 * sigma), 100 * (hi + 4 * sigma),
                100 * si.se / indirect);
            EXPECT_GE(deficit, lo - 4 * sigma) << GatherModeName(m) << " channel " << c;
            EXPECT_LE(deficit, hi + 4 * sigma) << GatherModeName(m) << " channel " << c;
        }
    }
}

// Direct light by MIS of the light samples with the gather rays (--direct-mis): the emitter is
// then found by both techniques, weighted by the power heuristic, so the direct part keeps
// its closed form (ρ L_e, as above) within 4 se, and its noise falls (se 9× lower here).
TEST_F(UniformBoxTest, DirectMisKeepsTheClosedFormDirectLight) {
    RenderOptions o = SmallOptions(24, 16);
    o.lightSamples = 4;
    o.directMis = false;
    RenderResult plain = rig_->Run(GatherMode::kNearest, o);
    o.directMis = true;
    RenderResult mis = rig_->Run(GatherMode::kNearest, o);
    ASSERT_EQ(mis.nonFinite, 0u);
    for (int c = 0; c < 3; ++c) {
        const double direct = kBoxRho[c] * kBoxLe[c];
        const MeanSe p = ChannelStats(plain.direct, c), m = ChannelStats(mis.direct, c);
        std::printf("box direct channel %d: closed form %.5f, light samples %.5f (se %.5f), "
                    "MIS %.5f (se %.5f)\n", c, direct, p.mean, p.se, m.mean, m.se);
        EXPECT_NEAR(m.mean, direct, 4 * m.se) << "channel " << c;
        EXPECT_LT(4 * m.se, 0.05 * direct);
        // Measured 0.106 (the back wall's points near the emitter: 1/d² without MIS).
        EXPECT_LT(m.se, 0.5 * p.se) << "MIS did not lower the direct light's noise";
    }
    EXPECT_NE(Mean(mis.direct), Mean(plain.direct));
}

// Grazing Cases
// Cameras skimming a wall and sitting in a corner: grazing camera rays, gather rays from
// points a hair off the walls, grazing gather hits (cos → 0, footprints stretched to the cap).
// Nothing may be non-finite, in any channel, in any mode.
TEST_F(UniformBoxTest, GrazingViewsStayFinite) {
    const Camera cams[] = {
        LookAlong({-kHalf + 1e-4f, 0, 0.9f}, {0, 0, -1}, {0, 1, 0}, 2.5f),   // along a wall
        LookAlong({0, -kHalf + 1e-6f, 0.9f}, {0, 0, -1}, {0, 1, 0}, 1.0f),   // along the floor
        LookAlong({0.999f, 0.999f, 0.999f}, {-1, -1, -1}, {0, 1, 0}, 3.0f),  // from a corner
    };
    const Camera saved = rig_->scene.camera;
    for (const Camera &cam : cams) {
        rig_->scene.camera = cam;  // the tracer and the lights do not depend on it
        for (GatherMode m : {GatherMode::kFootprint, GatherMode::kAtlas, GatherMode::kNearest,
                             GatherMode::kPhotons, GatherMode::kPath}) {
            RenderResult r = rig_->Run(m, SmallOptions(16, 16));
            EXPECT_EQ(r.nonFinite, 0u) << GatherModeName(m);
            EXPECT_TRUE(AllFinite(r)) << GatherModeName(m);
            EXPECT_GT(ChannelStats(r.rgb, 0).mean, 0) << GatherModeName(m);
        }
    }
    rig_->scene.camera = saved;
}

// Agreement On The Bundled Scene
// scenes/room-spot.gltf, 200k photons, every mode at 24x24, M = 64, two render seeds, against
// path tracing. The direct part is the same in every mode (a spot light: no random shadow
// rays; same camera jitter per seed), so the modes are compared on the indirect part, pixel by
// pixel: D = mean(indirect_mode − indirect_path), with its se from the spread of the
// per-pixel differences over both seeds (conservative: the spread includes the bias's
// variation over the image). Photon-map noise moves a whole image together and is not in that
// se; its spread over six photon seeds was measured (relative to the path indirect mean):
// footprint 0.40 %, atlas 0.87 %, nearest 0.15 %, photons 0.15 %.
// Bias: with the paper's estimate every disc estimate lost the part of its disc that leaves its
// face (to first order 2 r P / (3 pi A) = 6.25 % here, D0); layer modes were allowed -2.5 D0
// and measured footprint -4.79 %, atlas -4.09 %, nearest -3.27 % (six photon seeds). The area
// estimate (mg-layer's default) divides by the area that passes the same tests, so no mode is
// allowed more than 1.5 % (issue 11) plus 4 sigma; the mapSpread values are the paper
// estimate's, measured over six photon seeds.
TEST(BundledScene, EveryModeAgreesWithPathTracing) {
    Rig rig(LoadScene(MG_SOURCE_DIR "/scenes/room-spot.gltf", LoadOptions{true}));
    rig.Attach(BuildChain(rig.scene, 200000, 1, "spot"));
    const int M = 64, size = 24;
    const uint64_t seeds[2] = {1, 2};
    RenderResult path[2];
    double pathMean = 0;
    for (int s = 0; s < 2; ++s) {
        path[s] = rig.Run(GatherMode::kPath, SmallOptions(size, M, seeds[s]));
        ASSERT_EQ(path[s].nonFinite, 0u);
        pathMean += Mean(path[s].indirect) / 2;
    }
    ASSERT_GT(pathMean, 0);
    std::printf("bundled path: direct %.5f, indirect %.5f\n", Mean(path[0].direct), pathMean);
    // Issue 11: no mode may be allowed more than 1.5 % (plus 4 sigma of noise). The paper's
    // estimate needed -2.5 D0 = -15.6 % here (D0 below); the area estimate needs none of it.
    const double kAllowed = 0.015;
    struct Expect {
        GatherMode mode;
        double mapSpread, lo, hi;  // relative to the path indirect mean
    } expects[] = {{GatherMode::kFootprint, 0.0040, -kAllowed, kAllowed},
                   {GatherMode::kAtlas, 0.0087, -kAllowed, kAllowed},
                   {GatherMode::kNearest, 0.0015, -kAllowed, kAllowed},
                   {GatherMode::kPhotons, 0.0015, -kAllowed, kAllowed}};
    for (const Expect &e : expects) {
        std::vector<double> diff;
        for (int s = 0; s < 2; ++s) {
            RenderResult r = rig.Run(e.mode, SmallOptions(size, M, seeds[s]));
            ASSERT_EQ(r.nonFinite, 0u);
            ASSERT_TRUE(AllFinite(r));
            EXPECT_TRUE(r.direct == path[s].direct) << GatherModeName(e.mode);
            for (size_t i = 0; i < r.indirect.size(); i += 3)
                diff.push_back((r.indirect[i] + r.indirect[i + 1] + r.indirect[i + 2] -
                                path[s].indirect[i] - path[s].indirect[i + 1] -
                                path[s].indirect[i + 2]) /
                               3);
        }
        double d = 0, v = 0;
        for (double x : diff) d += x;
        d /= diff.size();
        for (double x : diff) v += (x - d) * (x - d);
        const double se = std::sqrt(v / (diff.size() - 1) / diff.size());
        const double sigma = std::hypot(se, e.mapSpread * pathMean);
        std::printf(
            "bundled %-9s indirect %.5f: %+.2f%% of path, se %.2f%% (allowed %+.2f%%..%+.2f%%)\n",
            GatherModeName(e.mode), pathMean + d, 100 * d / pathMean, 100 * se / pathMean,
            100 * (e.lo - 4 * sigma / pathMean), 100 * (e.hi + 4 * sigma / pathMean));
        EXPECT_GE(d, e.lo * pathMean - 4 * sigma) << GatherModeName(e.mode);
        EXPECT_LE(d, e.hi * pathMean + 4 * sigma) << GatherModeName(e.mode);
    }
}

// Determinism
// Pixel p draws from stream (seed, p) whatever thread renders it: the bytes of every output
// do not depend on the thread count.
TEST_F(UniformBoxTest, SameBytesForOneAndTwoThreads) {
    for (GatherMode m : {GatherMode::kFootprint, GatherMode::kPhotons, GatherMode::kPath}) {
        RenderOptions o = SmallOptions(32, 32, 5);
        RenderResult one = rig_->Run(m, o);
        o.threads = 2;
        RenderResult two = rig_->Run(m, o);
        EXPECT_GT(ChannelStats(one.rgb, 0).mean, 0);
        EXPECT_TRUE(one.rgb == two.rgb) << GatherModeName(m);
        EXPECT_TRUE(one.direct == two.direct) << GatherModeName(m);
        EXPECT_TRUE(one.indirect == two.indirect) << GatherModeName(m);
        EXPECT_TRUE(one.estimates == two.estimates) << GatherModeName(m);
        EXPECT_TRUE(one.fallbacks == two.fallbacks) << GatherModeName(m);
        EXPECT_EQ(one.counters.lookups, two.counters.lookups);
        EXPECT_EQ(one.counters.fallbacks, two.counters.fallbacks);
        EXPECT_EQ(one.gatherRays, two.gatherRays);
    }
}

}  // namespace
}  // namespace mg
