// Whole-image tests of guided gathering (gather_guide.h, ALGORITHM.md §3): a closed-form
// sphere with a light off its centre, a uniform closed box, the footprints' coverage and the
// estimator's weights through a lookup that records what it is asked, and thread-count
// independence. Tolerances are multiples of standard errors measured in the tests, plus the
// bias bounds derived beside them.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "stages/core/cli.h"
#include "stages/core/math.h"
#include "stages/render/gather_guide.h"
#include "stages/render/integrator.h"
#include "tests/support/render_rig.h"
#include "tests/support/test_chain.h"
#include "tests/support/test_scenes.h"

namespace mg {
namespace {

using testing::BuildChain;
using Rig = testing::RenderRig;

struct MeanSe {
    double mean = 0, se = 0;
};
// Mean and standard error over the pixels of R + G + B of one output.
MeanSe PixelStats(const std::vector<float> &rgb) {
    const size_t n = rgb.size() / 3;
    double sum = 0, sum2 = 0;
    for (size_t i = 0; i < n; ++i) sum += rgb[3 * i] + rgb[3 * i + 1] + rgb[3 * i + 2];
    const double mean = sum / n;
    for (size_t i = 0; i < n; ++i) {
        const double d = rgb[3 * i] + rgb[3 * i + 1] + rgb[3 * i + 2] - mean;
        sum2 += d * d;
    }
    return {mean, std::sqrt(sum2 / (n - 1) / n)};
}
// The same for the per-pixel difference a − b (paired renders: same camera samples).
MeanSe DifferenceStats(const std::vector<float> &a, const std::vector<float> &b) {
    std::vector<float> d(a.size());
    for (size_t i = 0; i < a.size(); ++i) d[i] = a[i] - b[i];
    return PixelStats(d);
}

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

RenderOptions Options(int size, int M, uint64_t seed = 1) {
    RenderOptions o;
    o.width = o.height = size;
    o.gatherSamples = M;
    o.seed = seed;
    o.threads = 1;
    return o;
}

// A guide over the rig's layers with a fixed mixture weight, or (autoMix) each anchor's fitted
// within mg-render's cap.
std::unique_ptr<GatherGuide> MakeGuide(const Rig &rig, float mix = GuideOptions().mix,
                                       bool autoMix = false) {
    GuideOptions go;
    go.mix = autoMix ? kAutoMixMax : mix;
    go.autoMix = autoMix;
    return std::make_unique<GatherGuide>(rig.scene, rig.tracer, *rig.layers, go);
}

// Closed Form: The Inside Of A Sphere
// A point light of intensity I at distance c from the centre of a sphere of radius R, albedo ρ.
// Between two points x, y of a sphere cos θ_x cos θ_y / |x − y|² = 1 / (4R²): the form factor
// from any point to a patch of area A is A / (4πR²), wherever the point is. So all of the
// power Φ = 4πI lands on the sphere, each bounce spreads ρ times its power evenly over it, and
// the indirect irradiance is the same everywhere:
//   E_ind = ρ Φ / (4π R²) · (1 + ρ + ρ² + …) = ρ I / (R² (1 − ρ)).
// The direct light is not uniform (I cos θ / d², 9× brighter on the near side than on the far
// side with c = R/2), so neither is the guide: the test exercises directions that follow it.
// The layers are nearly exact here too: the sphere's area within distance r of one of its
// points is exactly π r² (Archimedes), so a disc estimate loses nothing to curvature, and
// there are no edges. What remains is the blur of the non-uniform direct part by the
// footprints, second order in R_footprint / R (derived bound below), the tessellation (level 4:
// 5120 facets, sagitta 0.1 % of R) and the photon noise of the map.
constexpr float kSphereR = 1, kLightOffset = 0.5f;
const Rgb kSphereRho(0.6f, 0.5f, 0.3f), kSphereI(1.0f, 1.5f, 2.0f);

double SphereIndirectRadiance() {  // R + G + B of ρ/π · E_ind
    double sum = 0;
    for (int c = 0; c < 3; ++c)
        sum += kSphereRho[c] / kPiD * kSphereRho[c] * kSphereI[c] /
               (double(kSphereR) * kSphereR * (1 - kSphereRho[c]));
    return sum;
}

class SphereTest : public ::testing::Test {
   protected:
    static void SetUpTestSuite() {
        Scene s = testing::MakeSphereInterior(kSphereR, 4, kSphereRho);
        PunctualLight light;
        light.type = LightType::kPoint;
        light.position = {0, 0, kLightOffset};
        light.intensity = kSphereI;
        s.lights.push_back(light);
        s.camera = LookAlong({0, 0, 0}, {0, 0, 1}, {0, 1, 0}, 0.8f);
        rig_ = new Rig(s);
        rig_->Attach(BuildChain(rig_->scene, 200000, 7, "sphere"));
    }
    static void TearDownTestSuite() {
        delete rig_;
        rig_ = nullptr;
    }
    static Rig *rig_;
};
Rig *SphereTest::rig_ = nullptr;

// Measured (200k photons, 24×24, M = 64; path 32×32): footprint −0.17 % / −0.12 % (cosine /
// guided) front, +0.28 % / +0.46 % back; nearest +0.33 % / +0.09 % front, +0.08 % / +0.15 %
// back; path (no map: exact in expectation) within 1.5 se. The bound: 1 % for the map modes,
// with 4 se under 0.5 % so that the test can see a 1 % error; path within 4 se.
TEST_F(SphereTest, GuidedKeepsTheClosedFormFrontAndBack) {
    const double truth = SphereIndirectRadiance();
    auto guide = MakeGuide(*rig_), autoGuide = MakeGuide(*rig_, 0, true);
    const Camera saved = rig_->scene.camera;
    for (int view = 0; view < 2; ++view) {
        // Front: the camera at the centre looks at the lit near side; back: at the far side.
        rig_->scene.camera =
            LookAlong({0, 0, 0}, {0, 0, view == 0 ? 1.0f : -1.0f}, {0, 1, 0}, 0.8f);
        for (GatherMode mode : {GatherMode::kFootprint, GatherMode::kNearest, GatherMode::kPath}) {
            for (int sampling = 0; sampling < 3; ++sampling) {  // cosine, guided, guided auto α
                const bool guided = sampling > 0;
                RenderOptions o = Options(mode == GatherMode::kPath ? 32 : 24, 64);
                o.guide = sampling == 1 ? guide.get() : sampling == 2 ? autoGuide.get() : nullptr;
                RenderResult r = rig_->Run(mode, o);
                ASSERT_EQ(r.nonFinite, 0u);
                const MeanSe s = PixelStats(r.indirect);
                const char *name = view == 0 ? "front" : "back";
                std::printf("sphere %s %-9s %-6s: indirect %.5f (closed form %.5f): %+.2f%%, se %.2f%%\n",
                            name, GatherModeName(mode),
                            sampling == 0 ? "cosine" : sampling == 1 ? "guided" : "auto", s.mean,
                            truth, 100 * (s.mean / truth - 1), 100 * s.se / truth);
                if (sampling == 2 && mode == GatherMode::kFootprint)
                    std::printf("sphere %s: auto mean α %.3f\n", name, autoGuide->MeanMix());
                if (sampling == 1) {
                    EXPECT_EQ(r.unguidedPoints, 0u) << name;  // every wall point has an anchor
                    EXPECT_EQ(r.guidedPoints, r.cameraRays) << name;
                } else if (sampling == 2) {
                    // Auto α: an anchor whose table would cut the variance by less than a
                    // tenth samples cosine (the sphere's light is nearly uniform).
                    EXPECT_EQ(r.guidedPoints + r.unguidedPoints, r.cameraRays) << name;
                }
                if (mode == GatherMode::kPath) {
                    EXPECT_NEAR(s.mean, truth, 4 * s.se) << name << " " << guided;
                    EXPECT_LT(4 * s.se, 0.015 * truth);
                } else {
                    EXPECT_NEAR(s.mean, truth, 0.01 * truth) << name << " "
                                                             << GatherModeName(mode) << " "
                                                             << guided;
                    EXPECT_LT(4 * s.se, 0.005 * truth);
                }
            }
        }
    }
    rig_->scene.camera = saved;
}

// Footprints And Weights Seen By The Lookup
// A lookup that answers a constant irradiance E0 = 1 and records the solid angle π β² that
// each gather ray's initial differentials (sized as the real lookups size them, from the
// GatherHit) stand for. On the sphere every gather ray hits, and the shading point is known
// from the hit (x = y − t d, normal −x/R), so per camera hit:
//   - the footprints of the rays within θ ≤ 78.5° (cos θ ≥ 0.2) cover that cap:
//     E[Σ_j π β_j² 1{cos θ_j ≥ 0.2}] = 2π (1 − 0.2), guided or not (the footprint of a ray of
//     density p is 1/(M p), an importance-sampling estimate of the cap's solid angle; the
//     horizon is left out because there 1/p has a heavy tail and the clamp on c acts);
//   - the indirect radiance is ρ/π · ρ E0 exactly in expectation (the weights cos/(π p)
//     average to 1 over the hemisphere).
// The guide there is far from cosine (the light's near side is 9× brighter), so footprints
// sized by cos θ instead of the density, or weights left at 1, would show.
class RecordingLookup : public IrradianceLookup {
   public:
    explicit RecordingLookup(int M) : M_(M) {}
    LookupResult Irradiance(const GatherHit &hit) const override {
        const RayDifferential rd = InitialGatherDifferential(FootprintFormula::kSolidAngle, M_,
                                                             hit.direction, hit.cosTheta);
        const Vec3 x = hit.p - hit.direction * hit.t;
        const float cosTheta = -Dot(hit.direction, Normalize(x));
        std::lock_guard<std::mutex> lock(mutex_);
        if (!(Length(x - last_) < 1e-6f)) Flush();  // a new shading point
        last_ = x;
        if (cosTheta >= 0.2f) current_ += kPiD * Length(Cross(Vec3d(rd.dDdu), Vec3d(rd.dDdv)));
        LookupResult result;
        result.irradiance = Rgb(1, 1, 1);
        return result;
    }
    // Mean and standard error over the shading points of their cap coverage.
    MeanSe Coverage() const {
        Flush();
        const double mean = sum_ / n_;
        return {mean, std::sqrt((sum2_ / n_ - mean * mean) / (n_ - 1))};
    }

   private:
    void Flush() const {
        if (current_ > 0) {
            sum_ += current_;
            sum2_ += current_ * current_;
            ++n_;
        }
        current_ = 0;
    }
    int M_;
    mutable std::mutex mutex_;
    mutable Vec3 last_;
    mutable double current_ = 0, sum_ = 0, sum2_ = 0;
    mutable uint64_t n_ = 0;
};

TEST_F(SphereTest, FootprintsCoverTheHemisphereAndWeightsAverageToOne) {
    auto guide = MakeGuide(*rig_);
    const int M = 32;
    const double cap = 2 * kPiD * (1 - 0.2);
    for (int view = 0; view < 2; ++view) {
        rig_->scene.camera =
            LookAlong({0, 0, 0}, {0, 0, view == 0 ? 1.0f : -1.0f}, {0, 1, 0}, 0.8f);
        for (bool guided : {false, true}) {
            RenderOptions o = Options(32, M);
            o.mode = GatherMode::kFootprint;
            o.guide = guided ? guide.get() : nullptr;
            o.footprintFollowsPdf = true;  // the footprints' tiling holds for the pdf's sizes
            RecordingLookup lookup(M);
            RenderResult r = Render(rig_->scene, rig_->tracer, rig_->lights, &lookup, o);
            ASSERT_EQ(r.cameraRays, uint64_t(32 * 32));
            const MeanSe cover = lookup.Coverage();
            double truth = 0;  // ρ/π · ρ · E0 per channel, summed
            for (int c = 0; c < 3; ++c) truth += kSphereRho[c] * kSphereRho[c] / kPiD;
            const MeanSe s = PixelStats(r.indirect);
            std::printf(
                "%s %s: footprints cover %.4f of the cap per camera hit (se %.4f); indirect "
                "%.5f (exact %.5f, %+.3f%%, se %.3f%%)\n",
                view == 0 ? "front" : "back", guided ? "guided" : "cosine", cover.mean / cap,
                cover.se / cap, s.mean, truth, 100 * (s.mean / truth - 1), 100 * s.se / truth);
            EXPECT_NEAR(s.mean, truth, 4 * s.se + 1e-5 * truth) << guided;
            EXPECT_LT(4 * s.se, 0.01 * truth);
            EXPECT_NEAR(cover.mean, cap, 4 * cover.se) << guided;
            EXPECT_LT(4 * cover.se, 0.02 * cap);
        }
    }
    rig_->scene.camera = LookAlong({0, 0, 0}, {0, 0, 1}, {0, 1, 0}, 0.8f);
}

// Determinism
// Guide records are built on first use from the anchor's own stream: the same bytes for one
// and two threads, in every mode that takes a guide. A mixture weight of 0 is cosine sampling,
// bit for bit.
TEST_F(SphereTest, GuidedSameBytesForOneAndTwoThreadsAndMixZeroIsCosine) {
    for (GatherMode m : {GatherMode::kFootprint, GatherMode::kPhotons, GatherMode::kPath}) {
        auto guide1 = MakeGuide(*rig_), guide2 = MakeGuide(*rig_);
        RenderOptions o = Options(16, 16, 5);
        o.spp = 2;
        o.guide = guide1.get();
        RenderResult one = rig_->Run(m, o);
        o.threads = 2;
        o.guide = guide2.get();
        RenderResult two = rig_->Run(m, o);
        EXPECT_GT(PixelStats(one.indirect).mean, 0);
        EXPECT_TRUE(one.rgb == two.rgb) << GatherModeName(m);
        EXPECT_TRUE(one.indirect == two.indirect) << GatherModeName(m);
        EXPECT_TRUE(one.estimates == two.estimates) << GatherModeName(m);
        EXPECT_EQ(one.gatherRays, two.gatherRays) << GatherModeName(m);
        EXPECT_EQ(guide1->probeRays(), guide2->probeRays()) << GatherModeName(m);
    }
    // Planned records (the camera pre-pass, built in parallel) too, and each anchor's α.
    for (bool autoMix : {false, true}) {
        auto guide1 = MakeGuide(*rig_, GuideOptions().mix, autoMix),
             guide2 = MakeGuide(*rig_, GuideOptions().mix, autoMix);
        RenderOptions o = Options(16, 16, 5);
        o.spp = 2;
        EXPECT_GT(PlanGuide(rig_->scene, rig_->tracer, guide1.get(), o), 0u);
        o.guide = guide1.get();
        RenderResult one = rig_->Run(GatherMode::kFootprint, o);
        o.threads = 2;
        PlanGuide(rig_->scene, rig_->tracer, guide2.get(), o);
        o.guide = guide2.get();
        RenderResult two = rig_->Run(GatherMode::kFootprint, o);
        EXPECT_TRUE(one.rgb == two.rgb) << autoMix;
        EXPECT_EQ(guide1->MeanMix(), guide2->MeanMix()) << autoMix;
        EXPECT_EQ(guide1->records(), guide2->records());
        EXPECT_EQ(guide1->probeRays(), guide2->probeRays());
    }
    auto zero = MakeGuide(*rig_, 0.0f);
    RenderOptions o = Options(16, 16, 5);
    o.spp = 2;
    RenderResult cosine = rig_->Run(GatherMode::kFootprint, o);
    o.guide = zero.get();
    RenderResult mixZero = rig_->Run(GatherMode::kFootprint, o);
    EXPECT_TRUE(cosine.rgb == mixZero.rgb);
    EXPECT_TRUE(cosine.layer == mixZero.layer);
}

// The memory share (--memory) never moves the anchor layer: it caps the probes per anchor, so
// a render whose plan stays under the cap gives the same bytes whatever the budget, and the
// records never exceed the share. Too small a share for kMinProbes each is refused.
TEST_F(SphereTest, MemoryShareNeverMovesTheAnchorLayer) {
    const uint64_t perRecord = sizeof(GuideRecord),
                   overhead = sizeof(std::vector<GuideRecord>) + sizeof(std::once_flag);
    GuideOptions big;
    const uint64_t anchors = GatherGuide(rig_->scene, rig_->tracer, *rig_->layers, big).anchors();
    // A plan asking for kMinProbes everywhere (a tiny render), and a share with room for that
    // and the lazy reservations but far less than kMaxProbes an anchor.
    GuideOptions small;
    small.maxBytes = anchors * (overhead + uint64_t(big.unplannedProbes + kMinProbes) * perRecord);
    ASSERT_LT(small.maxBytes, anchors * (overhead + kMaxProbes * perRecord));
    GatherGuide a(rig_->scene, rig_->tracer, *rig_->layers, big),
        b(rig_->scene, rig_->tracer, *rig_->layers, small);
    EXPECT_EQ(a.anchorLevel(), b.anchorLevel());
    EXPECT_EQ(b.unplannedProbes(), big.unplannedProbes);
    RenderOptions o = Options(16, 4, 5);
    PlanGuide(rig_->scene, rig_->tracer, &a, o);
    PlanGuide(rig_->scene, rig_->tracer, &b, o);
    o.guide = &a;
    RenderResult ra = rig_->Run(GatherMode::kFootprint, o);
    o.guide = &b;
    RenderResult rb = rig_->Run(GatherMode::kFootprint, o);
    EXPECT_TRUE(ra.rgb == rb.rgb);
    EXPECT_EQ(a.records(), b.records());
    // A plan asking for kMaxProbes everywhere under a share with room for 2.5 kMinProbes: moved
    // toward kMinProbes, within the share, and the share used.
    GuideOptions tight;
    tight.maxBytes = anchors * (overhead + (5 * kMinProbes / 2) * perRecord);
    GatherGuide c(rig_->scene, rig_->tracer, *rig_->layers, tight);
    EXPECT_EQ(c.anchorLevel(), a.anchorLevel());
    EXPECT_LE(c.maxBytes(), tight.maxBytes);
    c.Plan(std::vector<double>(c.anchors(), 1e9));
    EXPECT_EQ(c.built(), c.anchors());
    EXPECT_LE(c.maxBytes(), tight.maxBytes);
    EXPECT_LE(c.bytes(), tight.maxBytes);
    EXPECT_GT(c.records(), c.anchors() * uint64_t(2 * kMinProbes));  // more than the minimum
    // Too small for kMinProbes each: refused, naming the share.
    GuideOptions tiny;
    tiny.maxBytes = anchors * (overhead + kMinProbes * perRecord) - 1;
    EXPECT_THROW(GatherGuide(rig_->scene, rig_->tracer, *rig_->layers, tiny), UsageError);
}

// Uniform Closed Box
// Every wall emits L_e and reflects ρ: L = L_e / (1 − ρ) everywhere, and the guide has nothing
// to prefer (its records all carry the same radiance). Cosine and guided sampling must give the
// same mean (paired renders, same camera samples and shadow rays: the difference's se comes
// from the per-pixel differences), and the direct parts must be identical.
TEST(UniformBox, GuidedAndCosineGiveTheSameMean) {
    const Rgb rho(0.6f, 0.5f, 0.3f), le(1.0f, 0.8f, 0.5f);
    Scene box = testing::MakeClosedBox(1, rho, le);
    box.camera = LookAlong({0, 0, 0.5f}, {0, 0, -1}, {0, 1, 0}, 0.5f);
    Rig rig(box);
    rig.Attach(BuildChain(rig.scene, 100000, 3, "guide_box"));
    auto guide = MakeGuide(rig);
    double truth = 0;  // R + G + B of ρ/π · E_ind with E_ind = π ρ L
    for (int c = 0; c < 3; ++c) truth += rho[c] * rho[c] * le[c] / (1 - rho[c]);
    for (GatherMode m : {GatherMode::kFootprint, GatherMode::kNearest, GatherMode::kPhotons}) {
        RenderOptions o = Options(24, 32);
        o.lightSamples = 16;
        // Light samples alone: with MIS the direct part follows the gather directions too.
        o.directMis = false;
        RenderResult cosine = rig.Run(m, o);
        o.guide = guide.get();
        RenderResult guided = rig.Run(m, o);
        EXPECT_TRUE(cosine.direct == guided.direct) << GatherModeName(m);
        const MeanSe c = PixelStats(cosine.indirect), g = PixelStats(guided.indirect);
        const MeanSe d = DifferenceStats(guided.indirect, cosine.indirect);
        std::printf("box %-9s: indirect cosine %.5f, guided %.5f (closed form %.5f): guided − "
                    "cosine %+.3f%% (se %.3f%%)\n",
                    GatherModeName(m), c.mean, g.mean, truth, 100 * d.mean / truth,
                    100 * d.se / truth);
        EXPECT_NEAR(d.mean, 0, 4 * d.se) << GatherModeName(m);
        EXPECT_LT(4 * d.se, 0.01 * truth);
    }
}

// Emitters In The Guide
// With direct MIS the gather rays carry a share of the emitters' light (direct_mis.h), so a
// guide may count the emission its probes hit (GuideOptions::emission). A grey closed box lit
// by a small black emitter under its ceiling, one light sample per point: the direct part keeps
// its mean (paired with cosine, same camera samples) with the emitter counted whole, by the
// rule (GuideOptions::lights: only where the gather rays carry most of it) or not at all. Its
// noise (two gather seeds, the same camera samples) shows why the rule exists: under the power
// heuristic a guide aiming at an emitter that the light samples carry better raises the gather
// rays' weight there, and the direct noise with it; the rule keeps the blind guide's noise.
// The records reach the emitter only when it is counted.
constexpr float kEmitterHeight = 0.98f;
Scene MakeEmitterBox() {
    Scene box = testing::MakeClosedBox(1, Rgb(0.5f, 0.5f, 0.5f));
    testing::AddQuad(&box, {0, kEmitterHeight, 0}, {0.2f, 0, 0}, {0, 0, 0.2f}, Rgb(0, 0, 0),
                     Rgb(20, 20, 20));  // facing down
    testing::FinishScene(&box);
    box.camera = LookAlong({0, 0, 0.9f}, {0, -0.3f, -1}, {0, 1, 0}, 1.0f);
    return box;
}

TEST(EmitterBox, EmissionInTheGuideKeepsTheDirectMeanAndTheRuleItsNoise) {
    const float ceiling = kEmitterHeight;
    Rig rig(MakeEmitterBox());
    rig.Attach(BuildChain(rig.scene, 100000, 5, "guide_emitter_box"));
    ASSERT_TRUE(rig.lights.HasEmissiveTriangles());
    auto onEmitter = [&](const GatherGuide &g) {
        uint64_t n = 0;
        for (uint64_t a = 0; a < g.anchors(); ++a)
            for (const GuideRecord &r : g.AnchorRecords(a))
                n += std::fabs(r.p[1] - ceiling) < 1e-3f && std::fabs(r.p[0]) <= 0.2f &&
                     std::fabs(r.p[2]) <= 0.2f;
        return n;
    };
    enum { kBlind, kWhole, kRule };
    const char *names[] = {"blind", "whole", "rule "};
    double noise[3];
    uint64_t records[3];
    for (int mode : {kBlind, kWhole, kRule}) {
        RenderOptions o = Options(32, 32, 11);
        o.spp = 4;
        o.lightSamples = 1;
        GuideOptions go;
        go.emission = mode != kBlind;
        if (mode == kRule) {
            go.lights = &rig.lights;
            go.lightSamples = o.lightSamples;
            go.gatherRays = o.gatherSamples;
        }
        GatherGuide guide(rig.scene, rig.tracer, *rig.layers, go);
        RenderResult cosine = rig.Run(GatherMode::kFootprint, o);
        o.guide = &guide;
        RenderResult a = rig.Run(GatherMode::kFootprint, o);
        o.seed = 12;
        RenderResult b = rig.Run(GatherMode::kFootprint, o);
        const MeanSe m = PixelStats(a.direct), d = DifferenceStats(a.direct, cosine.direct),
                     n = DifferenceStats(a.direct, b.direct);
        const size_t pixels = a.direct.size() / 3;
        noise[mode] = n.se * n.se * double(pixels) / 2;  // per-pixel variance of R + G + B
        records[mode] = onEmitter(guide);
        std::printf("emitter box, emission %s: direct %.5f, guided − cosine %+.3f%% (se %.3f%%), "
                    "noise variance %.4g, records on the emitter %llu\n",
                    names[mode], m.mean, 100 * d.mean / m.mean, 100 * d.se / m.mean, noise[mode],
                    (unsigned long long)records[mode]);
        EXPECT_NEAR(d.mean, 0, 4 * d.se) << names[mode];
        EXPECT_LT(4 * d.se, 0.04 * m.mean) << names[mode];
    }
    EXPECT_EQ(records[kBlind], 0u);
    EXPECT_GT(records[kWhole], 0u);
    // One light sample against 32 gather rays: they carry less than half of the emitter's
    // light everywhere here (measured: no record on it); against 1024 they carry most of it
    // below, and the rule counts it there.
    EXPECT_LT(records[kRule], records[kWhole]);
    GuideOptions many;
    many.emission = true;
    many.lights = &rig.lights;
    many.lightSamples = 1;
    many.gatherRays = 1024;
    EXPECT_GT(onEmitter(GatherGuide(rig.scene, rig.tracer, *rig.layers, many)), 0u);
    // Measured: whole 5.1× the blind guide's noise variance; the rule's the same as blind.
    EXPECT_GT(noise[kWhole], 2 * noise[kBlind]);
    EXPECT_LT(noise[kRule], 1.25 * noise[kBlind]);
}

// Auto Mixture Weights
// `--guide-mix auto` fits each anchor's α where its records are used (FitMix): a guide that
// knows nothing a cosine does not (the uniform box: every probe sees the same radiance, the
// table is flat up to the probes' noise) gets α near 0, and one whose light comes from a small
// emitter (seen by the probes, GuideOptions::emission) gets most of the rays, within the cap.
TEST(AutoMix, NothingForAUniformGuideMuchForASmallEmitter) {
    auto meanMix = [](const Rig &rig) {
        GuideOptions go;
        go.autoMix = true;
        go.mix = kAutoMixMax;
        go.emission = true;
        go.minPredictedCut = 0;  // every anchor built (the judgement: the next test)
        GatherGuide guide(rig.scene, rig.tracer, *rig.layers, go);
        guide.Plan(std::vector<double>(guide.anchors(), 4 * kMaxProbes));  // kMaxProbes each
        EXPECT_EQ(guide.built(), guide.anchors());
        return guide.MeanMix();
    };
    Rig uniform(testing::MakeClosedBox(1, Rgb(0.6f, 0.5f, 0.3f), Rgb(1.0f, 0.8f, 0.5f)));
    uniform.Attach(BuildChain(uniform.scene, 100000, 3, "guide_box"));
    Rig emitter(MakeEmitterBox());
    emitter.Attach(BuildChain(emitter.scene, 100000, 5, "guide_emitter_box"));
    const double u = meanMix(uniform), e = meanMix(emitter);
    std::printf("mean α: uniform box %.3f, emitter box %.3f (cap %.2f)\n", u, e, kAutoMixMax);
    EXPECT_LE(u, 0.1);
    EXPECT_GE(e, 0.5);
    EXPECT_LE(e, kAutoMixMax);
}

// Plan judges the guide on kJudgedAnchors of the planned anchors first (their fits' cuts,
// weighted by use) and drops it when they promise too little: the uniform box's guide is
// dropped with only that sample built, the small emitter's kept with all its anchors; and
// with minPredictedCut 0 nothing is dropped.
TEST(AutoMix, PlanDropsAGuideThatPromisesTooLittle) {
    auto plan = [](const Rig &rig, float minCut, double *cut, uint64_t *built) {
        GuideOptions go;
        go.autoMix = true;
        go.mix = kAutoMixMax;
        go.emission = true;
        go.minPredictedCut = minCut;
        GatherGuide guide(rig.scene, rig.tracer, *rig.layers, go);
        guide.Plan(std::vector<double>(guide.anchors(), 4 * kMaxProbes));
        *cut = guide.predictedCut();
        *built = guide.built();
        EXPECT_GT(guide.anchors(), 2 * kJudgedAnchors);  // a sample, not all of them
        return guide.dropped();
    };
    Rig uniform(testing::MakeClosedBox(1, Rgb(0.6f, 0.5f, 0.3f), Rgb(1.0f, 0.8f, 0.5f)));
    uniform.Attach(BuildChain(uniform.scene, 100000, 3, "guide_box"));
    Rig emitter(MakeEmitterBox());
    emitter.Attach(BuildChain(emitter.scene, 100000, 5, "guide_emitter_box"));
    double cu, ce, c0;
    uint64_t bu, be, b0;
    const bool du = plan(uniform, kMinPredictedCut, &cu, &bu),
               de = plan(emitter, kMinPredictedCut, &ce, &be),
               d0 = plan(uniform, 0, &c0, &b0);
    std::printf("predicted cut: uniform box %.3f (dropped %d, %llu built), emitter box %.3f "
                "(dropped %d, %llu built)\n",
                cu, du, (unsigned long long)bu, ce, de, (unsigned long long)be);
    EXPECT_TRUE(du);
    EXPECT_LT(cu, kMinPredictedCut);
    EXPECT_LE(bu, 2 * kJudgedAnchors);
    EXPECT_FALSE(de);
    EXPECT_GE(ce, 0.5);
    EXPECT_FALSE(d0);
    EXPECT_EQ(c0, 0.0);  // not judged
}

}  // namespace
}  // namespace mg
