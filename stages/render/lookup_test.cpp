// The lookups of ALGORITHM.md §3-§4 on layer files written by hand, so that every answer is
// known: which layer is used, which estimates are averaged, every fallback and its counter,
// grazing hits, and the chain checks of LayerStack (each error names the offending file).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "formats/common/format_error.h"
#include "formats/layer/layer_file.h"
#include "stages/render/irradiance_lookup.h"
#include "stages/core/rng.h"
#include "stages/render/layer_stack.h"
#include "tests/support/test_scenes.h"

namespace mg {
namespace {

constexpr uint64_t kSceneHash = 0xabcdef12345ull;

LayerEstimate Estimate(const Vec3 &p, const Vec3 &n, float value, float radius) {
    LayerEstimate e{};
    e.position[0] = p.x;
    e.position[1] = p.y;
    e.position[2] = p.z;
    EncodeOct16(n, e.normal);
    e.irradiance[0] = value;
    e.irradiance[1] = 2 * value;
    e.irradiance[2] = 3 * value;
    e.area = kPi * radius * radius;
    return e;
}

// Writes layers[k] as level k with radius radii[k], chained by content hashes. The paper's
// estimate unless told: the lookups then follow ALGORITHM.md §3 exactly.
std::vector<std::string> WriteChain(const std::string &tag,
                                    const std::vector<std::vector<LayerEstimate>> &layers,
                                    const std::vector<float> &radii,
                                    LayerEstimateKind kind = LayerEstimateKind::kPaper,
                                    float normalThreshold = 0.9f) {
    std::vector<std::string> paths;
    uint64_t parent = 0x9999;
    for (size_t k = 0; k < layers.size(); ++k) {
        LayerHeader h;
        h.level = uint32_t(k);
        h.radius = radii[k];
        h.radius0 = radii[0];
        h.sceneHash = kSceneHash;
        h.parentHash = parent;
        h.sceneDiagonal = 10;
        h.estimate = kind;
        h.normalThreshold = normalThreshold;
        paths.push_back(testing::TempPath(tag + "_" + std::to_string(k) + ".mglayer"));
        parent = WriteLayerFile(paths.back(), h, layers[k]);
    }
    return paths;
}

Scene HashedScene() {
    Scene s;
    s.path = "<lookup test scene>";
    s.contentHash = kSceneHash;
    return s;
}

// A lookup's irradiance, its result added to *counters (the tallies the tests check).
Rgb Tallied(const LookupResult &result, LookupCounters *counters) {
    counters->Add(result);
    return result.irradiance;
}

LookupOptions Options(int M) {
    LookupOptions o;
    o.gatherSamples = M;
    o.maxFootprint = 10;
    return o;
}

// A gather ray straight down onto the plane z = 0 at p, after travelling t: the transfer does
// not stretch it, so R = t β = t / sqrt(M) (solid-angle formula, cos θ = 1).
GatherHit DownHit(const Vec3 &p, float t) { return GatherHit{p, {0, 0, 1}, {0, 0, -1}, t, 1.0f}; }

float Radius(const LookupOptions &o, const GatherHit &h) {
    return GatherRayFootprint(o.formula, o.gatherSamples, h.direction, h.cosTheta, h.t, h.n,
                              o.maxFootprint)
        .radius;
}

const Vec3 kUp(0, 0, 1), kDown(0, 0, -1);
const std::vector<float> kRadii = {0.1f, 0.2f, 0.4f};

// A grid of estimates on z = 0 with spacing s, value = base + x (so a mean identifies the set).
std::vector<LayerEstimate> Grid(float s, int n, float base, float radius) {
    std::vector<LayerEstimate> out;
    for (int i = -n; i <= n; ++i)
        for (int j = -n; j <= n; ++j)
            out.push_back(Estimate({i * s, j * s, 0}, kUp, base + i * s, radius));
    return out;
}

class LookupTest : public ::testing::Test {
   protected:
    void SetUp() override {
        // Layer k holds a grid with values 10k + x: the tens digit names the layer.
        paths_ = WriteChain(
            "grid", {Grid(0.025f, 40, 0, 0.1f), Grid(0.15f, 6, 10, 0.2f), Grid(0.3f, 3, 20, 0.4f)},
            kRadii);
        stack_ = std::make_unique<LayerStack>(paths_, scene_);
    }
    Scene scene_ = HashedScene();
    std::vector<std::string> paths_;
    std::unique_ptr<LayerStack> stack_;
};

// Footprint Mode
TEST_F(LookupTest, FootprintSmallerThanR0TakesTheNearestEstimate) {
    LookupOptions o = Options(100);
    GatherHit hit = DownHit({0.26f, 0.01f, 0}, 0.5f);  // R = 0.05 < r_0
    ASSERT_LT(Radius(o, hit), kRadii[0]);
    LookupCounters c;
    Rgb e =
        Tallied(MakeLookup(GatherMode::kFootprint, o, stack_.get(), nullptr)->Irradiance(hit), &c);
    EXPECT_FLOAT_EQ(e.x, 0.25f);  // the layer-0 estimate at (0.25, 0)
    EXPECT_FLOAT_EQ(e.z, 0.75f);
    EXPECT_EQ(c.lookups, 1u);
    EXPECT_EQ(c.nearestOnly, 1u);
    EXPECT_EQ(c.fallbacks, 0u);
    EXPECT_EQ(c.estimatesAveraged, 1u);
}

// The mean over the ellipse of the layer one finer than the closest, against a brute-force
// mean over the same layer with the same (separately tested) ellipse.
TEST_F(LookupTest, FootprintAveragesTheEllipseInTheLayerOneFinerThanTheClosest) {
    for (float t : {1.6f, 3.0f, 100.0f}) {  // R = 0.16 (closest 1), 0.3 (closest 2), capped 10
        LookupOptions o = Options(100);
        GatherHit hit = DownHit({0.01f, -0.02f, 0}, t);
        Footprint fp = GatherRayFootprint(o.formula, o.gatherSamples, hit.direction, hit.cosTheta,
                                          hit.t, hit.n, o.maxFootprint);
        LayerChoice choice = ChooseLayer(fp.radius, kRadii);
        ASSERT_FALSE(choice.nearestOnly);
        const IrradianceLayer &layer = (*stack_)[choice.layer];
        FootprintEllipse ellipse(fp);
        double sum = 0;
        uint64_t n = 0;
        for (uint64_t i = 0; i < layer.size(); ++i)
            if (ellipse.Contains(layer[i].Position() - hit.p) &&
                Length(layer[i].Position() - hit.p) <= fp.radius) {
                sum += layer[i].irradiance[0];
                ++n;
            }
        ASSERT_GT(n, 0u);
        LookupCounters c;
        Rgb e = Tallied(
            MakeLookup(GatherMode::kFootprint, o, stack_.get(), nullptr)->Irradiance(hit), &c);
        EXPECT_NEAR(e.x, sum / n, 1e-5) << "t " << t;
        EXPECT_EQ(c.estimatesAveraged, n);
        EXPECT_EQ(c.layerSum, double(choice.layer));
        EXPECT_EQ(c.fallbacks, 0u);
        EXPECT_EQ(int(std::floor(e.x / 10 + 0.5)), choice.layer);  // the tens digit
    }
    // Larger than every layer: closest is the last (2), one finer is layer 1.
    GatherHit huge = DownHit({0, 0, 0}, 1e4f);
    LayerChoice choice = ChooseLayer(Radius(Options(100), huge), kRadii);
    EXPECT_EQ(choice.layer, 1);
}

TEST_F(LookupTest, EmptyEllipseFallsBackToTheNearestFacingEstimateAndIsCounted) {
    // A grazing hit stretches the footprint along x (R = 0.21, so layer 0 is chosen) and leaves
    // it 0.05 wide along y. One layer-0 estimate 0.08 off along y: outside that thin ellipse,
    // inside the fallback's reach (layer 0's own radius, 0.1). Layers 1 and 2 are far away.
    auto paths = WriteChain("sparse",
                            {{Estimate({0, 0.08f, 0}, kUp, 7, 0.1f)},
                             {Estimate({5, 5, 0}, kUp, 8, 0.2f)},
                             {Estimate({5, 5, 0}, kUp, 9, 0.4f)}},
                            kRadii);
    LayerStack stack(paths, scene_);
    LookupOptions o = Options(100);
    GatherHit hit{{0, 0, 0}, kUp, Normalize(Vec3(1, 0, -0.25f)), 0.5f, 1.0f};
    Footprint fp = GatherRayFootprint(o.formula, o.gatherSamples, hit.direction, hit.cosTheta,
                                      hit.t, hit.n, o.maxFootprint);
    LayerChoice choice = ChooseLayer(fp.radius, kRadii);
    ASSERT_FALSE(choice.nearestOnly);
    ASSERT_EQ(choice.layer, 0);
    ASSERT_FALSE(FootprintEllipse(fp).Contains(Vec3(0, 0.08f, 0)));
    LookupCounters c;
    Rgb e = Tallied(MakeLookup(GatherMode::kFootprint, o, &stack, nullptr)->Irradiance(hit), &c);
    EXPECT_FLOAT_EQ(e.x, 7);
    EXPECT_EQ(c.fallbacks, 1u);
    EXPECT_EQ(c.empty, 0u);
    EXPECT_EQ(c.estimatesAveraged, 1u);
    // 0.12 off: beyond layer 0's reach, so nothing stands in (a coarser layer's reach would
    // cross walls): zero, counted as a fallback and empty.
    auto far = WriteChain("sparse_far",
                          {{Estimate({0, 0.12f, 0}, kUp, 7, 0.1f)},
                           {Estimate({5, 5, 0}, kUp, 8, 0.2f)},
                           {Estimate({5, 5, 0}, kUp, 9, 0.4f)}},
                          kRadii);
    LayerStack farStack(far, scene_);
    LookupCounters c1;
    EXPECT_EQ(
        Tallied(MakeLookup(GatherMode::kFootprint, o, &farStack, nullptr)->Irradiance(hit), &c1).x,
        0);
    EXPECT_EQ(c1.fallbacks, 1u);
    EXPECT_EQ(c1.empty, 1u);
    // Beyond every fallback radius: nothing, zero, counted as empty.
    LookupCounters c2;
    for (GatherMode m : {GatherMode::kFootprint, GatherMode::kAtlas, GatherMode::kNearest}) {
        Rgb z =
            Tallied(MakeLookup(m, o, &stack, nullptr)->Irradiance(DownHit({-3, 0, 0}, 1.5f)), &c2);
        EXPECT_EQ(z.x, 0.0f) << GatherModeName(m);
        EXPECT_EQ(z.y, 0.0f);
        EXPECT_EQ(z.z, 0.0f);
    }
    EXPECT_EQ(c2.lookups, 3u);
    EXPECT_EQ(c2.empty, 3u);
    EXPECT_EQ(c2.fallbacks, 3u);
    EXPECT_EQ(c2.estimatesAveraged, 0u);
}

// Two sides of a thin wall at the same place: only the side facing the ray counts.
TEST_F(LookupTest, EstimatesFacingAwayAreIgnored) {
    std::vector<LayerEstimate> two = {Estimate({0, 0, 0}, kUp, 5, 0.1f),
                                      Estimate({0.01f, 0, 0}, kDown, 1000, 0.1f)};
    auto paths = WriteChain("sides", {two, two}, {0.1f, 0.2f});
    LayerStack stack(paths, scene_);
    for (float t : {0.5f, 1.5f, 50.0f})  // nearest-only, ellipse in layer 0, capped
        for (GatherMode m : {GatherMode::kFootprint, GatherMode::kAtlas, GatherMode::kNearest}) {
            LookupCounters c;
            Rgb e = Tallied(
                MakeLookup(m, Options(100), &stack, nullptr)->Irradiance(DownHit({0.01f, 0, 0}, t)),
                &c);
            EXPECT_FLOAT_EQ(e.x, 5) << GatherModeName(m) << " t " << t;
            // From below, the other side: the estimate facing down.
            GatherHit below{{0.01f, 0, 0}, kDown, kUp, t, 1.0f};
            e = Tallied(MakeLookup(m, Options(100), &stack, nullptr)->Irradiance(below), &c);
            EXPECT_FLOAT_EQ(e.x, 1000) << GatherModeName(m) << " t " << t;
        }
}

TEST_F(LookupTest, SingleEstimateLayersAnswerEverywhereWithinReach) {
    auto paths = WriteChain("single", {{Estimate({0, 0, 0}, kUp, 3, 0.1f)}}, {0.1f});
    LayerStack stack(paths, scene_);
    ASSERT_EQ(stack.size(), 1u);
    for (float t : {0.5f, 1.5f, 1e3f})
        for (GatherMode m : {GatherMode::kFootprint, GatherMode::kAtlas, GatherMode::kNearest}) {
            LookupCounters c;
            Rgb e = Tallied(MakeLookup(m, Options(100), &stack, nullptr)
                                ->Irradiance(DownHit({0.05f, 0.05f, 0}, t)),
                            &c);
            EXPECT_FLOAT_EQ(e.x, 3) << GatherModeName(m) << " t " << t;
            EXPECT_EQ(c.empty, 0u);
        }
}

TEST_F(LookupTest, ZeroEstimateLayerGivesZeroCountedAsEmpty) {
    auto paths = WriteChain("none", {{}}, {0.1f});
    LayerStack stack(paths, scene_);
    for (GatherMode m : {GatherMode::kFootprint, GatherMode::kAtlas, GatherMode::kNearest}) {
        LookupCounters c;
        Rgb e = Tallied(
            MakeLookup(m, Options(100), &stack, nullptr)->Irradiance(DownHit({0, 0, 0}, 2)), &c);
        EXPECT_EQ(e.x, 0.0f) << GatherModeName(m);
        EXPECT_EQ(c.empty, 1u) << GatherModeName(m);
    }
    PhotonKnn noPhotons({}, 0.9f);
    LookupCounters c;
    Rgb e = Tallied(MakeLookup(GatherMode::kPhotons, Options(100), nullptr, &noPhotons)
                        ->Irradiance(DownHit({0, 0, 0}, 2)),
                    &c);
    EXPECT_EQ(e.x, 0.0f);
    EXPECT_EQ(c.empty, 1u);
}

// Grazing gather rays (cos θ at the shading point → 0) and grazing hits (D·n_y → 0), far:
// every lookup stays finite and returns a mean of stored values (within their range).
TEST_F(LookupTest, GrazingHitsStayFinite) {
    const float cosines[] = {1e-6f, 0.0f, 1e-3f, 1.0f};
    const float hitCos[] = {1e-6f, 1e-3f, 0.5f};
    const float distances[] = {1e-6f, 1.0f, 1e6f, 1e30f};
    for (GatherMode m : {GatherMode::kFootprint, GatherMode::kAtlas, GatherMode::kNearest})
        for (float ct : cosines)
            for (float hc : hitCos)
                for (float t : distances) {
                    // A ray arriving at angle acos(hc) to the plane's normal.
                    Vec3 d = Normalize(Vec3(std::sqrt(1 - hc * hc), 0, -hc));
                    GatherHit hit{{0.1f, 0.2f, 0}, kUp, d, t, ct};
                    LookupCounters c;
                    Rgb e = Tallied(
                        MakeLookup(m, Options(200), stack_.get(), nullptr)->Irradiance(hit), &c);
                    ASSERT_TRUE(IsFinite(e))
                        << GatherModeName(m) << " " << ct << " " << hc << " " << t;
                    EXPECT_GE(e.x, -1.0f - 1e-4f);  // values span -1 .. 20.9
                    EXPECT_LE(e.x, 20.9f + 1e-4f);
                    EXPECT_EQ(c.empty, 0u);
                }
}

// Nearest and atlas: which layer answers.
TEST_F(LookupTest, NearestUsesLayer0AndAtlasTheClosestLayer) {
    LookupOptions o = Options(100);
    for (float t : {0.5f, 1.6f, 3.0f, 100.0f}) {
        GatherHit hit = DownHit({0.01f, 0.02f, 0}, t);
        LookupCounters c;
        Rgb e = Tallied(MakeLookup(GatherMode::kNearest, o, stack_.get(), nullptr)->Irradiance(hit),
                        &c);
        EXPECT_FLOAT_EQ(e.x, 0.0f);  // layer 0's estimate at the origin
        const float R = Radius(o, hit);
        int closest = 0;
        for (int k = 1; k < 3; ++k)
            if (std::fabs(std::log(R / kRadii[k])) < std::fabs(std::log(R / kRadii[closest])))
                closest = k;
        e = Tallied(MakeLookup(GatherMode::kAtlas, o, stack_.get(), nullptr)->Irradiance(hit), &c);
        EXPECT_FLOAT_EQ(e.x, 10.0f * closest) << "t " << t;  // the estimate at the origin
    }
}

// What a lookup reports it used (Render's layer, estimates and fallbacks channels), per rule.
TEST_F(LookupTest, TheResultSaysWhichLayerHowManyEstimatesAndWhetherItFellBack) {
    LookupOptions o = Options(100);
    // The footprint's ellipse: the layer one finer than the closest, every estimate inside.
    GatherHit hit = DownHit({0.01f, -0.02f, 0}, 3.0f);  // R = 0.3: closest 2, layer 1
    LookupResult r = MakeLookup(GatherMode::kFootprint, o, stack_.get(), nullptr)->Irradiance(hit);
    EXPECT_EQ(r.layer, 1);
    EXPECT_GT(r.estimatesAveraged, 1u);
    EXPECT_GE(r.estimatesScanned, r.estimatesAveraged);
    EXPECT_GT(r.cellsVisited, 0u);
    EXPECT_FALSE(r.fallback || r.empty || r.nearestOnly);
    EXPECT_EQ(int(std::floor(r.irradiance.x / 10 + 0.5)), r.layer);  // the tens digit
    // Smaller than r_0: the nearest estimate, credited to no layer.
    r = MakeLookup(GatherMode::kFootprint, o, stack_.get(), nullptr)
            ->Irradiance(DownHit({0.26f, 0.01f, 0}, 0.5f));
    EXPECT_EQ(r.layer, -1);
    EXPECT_TRUE(r.nearestOnly);
    EXPECT_FALSE(r.fallback);
    EXPECT_EQ(r.estimatesAveraged, 1u);
    // Nearest: layer 0; atlas: the closest layer, one estimate each.
    r = MakeLookup(GatherMode::kNearest, o, stack_.get(), nullptr)->Irradiance(hit);
    EXPECT_EQ(r.layer, 0);
    EXPECT_EQ(r.estimatesAveraged, 1u);
    r = MakeLookup(GatherMode::kAtlas, o, stack_.get(), nullptr)->Irradiance(hit);
    EXPECT_EQ(r.layer, 2);
    EXPECT_EQ(r.estimatesAveraged, 1u);
    EXPECT_FALSE(r.fallback);
    // Atlas with nothing in its layer: the finer layer's estimate, a fallback credited to none.
    auto paths = WriteChain("result_fallback",
                            {{Estimate({0, 0, 0}, kUp, 7, 0.1f)},
                             {Estimate({5, 5, 0}, kUp, 8, 0.2f)},
                             {Estimate({5, 5, 0}, kUp, 9, 0.4f)}},
                            kRadii);
    LayerStack sparse(paths, scene_);
    r = MakeLookup(GatherMode::kAtlas, o, &sparse, nullptr)->Irradiance(DownHit({0, 0, 0}, 1.6f));
    EXPECT_FLOAT_EQ(r.irradiance.x, 7);
    EXPECT_EQ(r.layer, -1);
    EXPECT_TRUE(r.fallback);
    EXPECT_FALSE(r.empty);
    EXPECT_EQ(r.estimatesAveraged, 1u);
    // The sums: one lookup each, layers credited only when set.
    LookupCounters c;
    LookupResult a, b;
    a.layer = 2;
    a.estimatesAveraged = 5;
    b.fallback = b.empty = true;
    c.Add(a);
    c.Add(b);
    EXPECT_EQ(c.lookups, 2u);
    EXPECT_EQ(c.layerSum, 2.0);
    EXPECT_EQ(c.estimatesAveraged, 5u);
    EXPECT_EQ(c.fallbacks, 1u);
    EXPECT_EQ(c.empty, 1u);
}

// LayerStack Chain Checks
void ExpectRefused(const std::vector<std::string> &paths, const Scene &scene,
                   const std::string &offender, const std::string &what) {
    try {
        LayerStack stack(paths, scene);
        ADD_FAILURE() << "accepted a bad chain (" << what << ")";
    } catch (const FormatError &e) {
        EXPECT_EQ(e.path(), offender) << e.what();
        EXPECT_NE(std::string(e.what()).find(offender), std::string::npos) << e.what();
        EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
    }
}

TEST_F(LookupTest, LayerStackRefusesChainsThatDoNotBelongTogether) {
    // Wrong scene: the first file that does not match is named.
    Scene other = scene_;
    other.contentHash = kSceneHash + 1;
    ExpectRefused(paths_, other, paths_[0], "another scene");
    // A gap: levels 0 and 2.
    ExpectRefused({paths_[0], paths_[2]}, scene_, paths_[2], "gap");
    // Wrong parent: layer 1 of another chain at the same radius.
    auto foreign =
        WriteChain("foreign", {Grid(0.1f, 2, 0, 0.1f), Grid(0.2f, 2, 0, 0.2f)}, {0.1f, 0.2f});
    ExpectRefused({paths_[0], foreign[1]}, scene_, foreign[1], "was not built from");
    // Two estimates in one chain: layer 1 of an area chain on a paper layer 0.
    auto areaChain = WriteChain("area_chain", {Grid(0.1f, 2, 0, 0.1f), Grid(0.2f, 2, 0, 0.2f)},
                                {0.1f, 0.2f}, LayerEstimateKind::kArea);
    auto mixed = WriteChain("mixed_paper", {Grid(0.1f, 2, 0, 0.1f)}, {0.1f});
    {
        // Build a paper layer 0 whose content hash is the area layer 1's parent.
        LayerHeader h;
        h.level = 1;
        h.radius = 0.2f;
        h.radius0 = 0.1f;
        h.sceneHash = kSceneHash;
        h.parentHash = IrradianceLayer(mixed[0]).header().contentHash;
        h.sceneDiagonal = 10;
        h.estimate = LayerEstimateKind::kArea;
        mixed.push_back(testing::TempPath("mixed_area_1.mglayer"));
        WriteLayerFile(mixed.back(), h, Grid(0.2f, 2, 0, 0.2f));
    }
    ExpectRefused(mixed, scene_, mixed[1], "one chain, one estimate");
    // The right chains open.
    EXPECT_NO_THROW(LayerStack(paths_, scene_));
    EXPECT_NO_THROW(LayerStack(areaChain, scene_));
}

// Area Layers
// The footprint's mean weights each estimate by its area: a grid whose estimates alternate
// between value 1, area 3 and value 5, area 1 averages to (3 + 5) / 4 = 2, not 3.
TEST_F(LookupTest, AreaFootprintWeightsEachEstimateByItsArea) {
    std::vector<LayerEstimate> grid;
    for (int i = -20; i <= 20; ++i)
        for (int j = -20; j <= 20; ++j) {
            const bool odd = (i + j) & 1;
            grid.push_back(Estimate({i * 0.02f, j * 0.02f, 0}, kUp, odd ? 5 : 1, 0.1f));
            grid.back().area = odd ? 1 : 3;
        }
    for (LayerEstimateKind kind : {LayerEstimateKind::kArea, LayerEstimateKind::kPaper}) {
        auto paths = WriteChain(std::string("weights_") + LayerEstimateKindName(kind), {grid},
                                {0.1f}, kind);
        LayerStack stack(paths, scene_);
        LookupOptions o = Options(100);
        GatherHit hit = DownHit({0.003f, 0.001f, 0}, 2.0f);  // R = 0.2: a disc of ~300 estimates
        Footprint fp = GatherRayFootprint(o.formula, o.gatherSamples, hit.direction, hit.cosTheta,
                                          hit.t, hit.n, o.maxFootprint);
        FootprintEllipse ellipse(fp);
        double sum = 0, weighted = 0, weight = 0;
        uint64_t n = 0;
        for (const LayerEstimate &e : grid)
            if (ellipse.Contains(e.Position() - hit.p) && Length(e.Position() - hit.p) <= fp.radius) {
                sum += e.irradiance[0];
                weighted += e.irradiance[0] * e.area;
                weight += e.area;
                ++n;
            }
        ASSERT_GT(n, 100u);
        LookupCounters c;
        Rgb e =
            Tallied(MakeLookup(GatherMode::kFootprint, o, &stack, nullptr)->Irradiance(hit), &c);
        const double want = kind == LayerEstimateKind::kArea ? weighted / weight : sum / n;
        EXPECT_NEAR(e.x, want, 1e-5) << LayerEstimateKindName(kind);
        EXPECT_NEAR(e.z, 3 * want, 3e-5);
        EXPECT_EQ(c.estimatesAveraged, n);
        EXPECT_EQ(c.unweighted, 0u);
    }
    // Estimates without area: the plain mean, counted.
    for (auto &x : grid) x.area = 0;
    auto paths = WriteChain("weights_zero", {grid}, {0.1f}, LayerEstimateKind::kArea);
    LayerStack stack(paths, scene_);
    LookupCounters c;
    Rgb e = Tallied(MakeLookup(GatherMode::kFootprint, Options(100), &stack, nullptr)
                        ->Irradiance(DownHit({0.003f, 0.001f, 0}, 2.0f)),
                    &c);
    EXPECT_NEAR(e.x, 3, 0.1);
    EXPECT_EQ(c.unweighted, 1u);
}

// Area layers choose the level from the ellipse's minor axis, its anisotropy clamped; the
// paper's from its larger differential. A hit 14 degrees above the plane stretches the
// footprint ~4x along x.
TEST_F(LookupTest, AreaFootprintChoosesTheLevelFromTheClampedMinorAxis) {
    const std::vector<float> radii = {0.025f, 0.05f, 0.1f, 0.2f, 0.4f, 0.8f};
    std::vector<std::vector<LayerEstimate>> layers;
    for (int k = 0; k < 6; ++k) layers.push_back(Grid(radii[k] / 2, 60 >> std::min(k, 3), 10.0f * k, radii[k]));
    const GatherHit hit{{0, 0, 0}, kUp, Normalize(Vec3(1, 0, -0.25f)), 1.2f, 1.0f};
    for (LayerEstimateKind kind : {LayerEstimateKind::kArea, LayerEstimateKind::kPaper}) {
        auto paths = WriteChain(std::string("minor_") + LayerEstimateKindName(kind), layers, radii,
                                kind);
        LayerStack stack(paths, scene_);
        for (float aniso : {16.0f, 2.0f, 0.0f}) {
            LookupOptions o = Options(100);
            o.maxAnisotropy = aniso;
            Footprint fp = GatherRayFootprint(o.formula, o.gatherSamples, hit.direction,
                                              hit.cosTheta, hit.t, hit.n, o.maxFootprint);
            const EllipseAxes axes = FootprintAxes(fp, hit.n);
            ASSERT_GT(axes.majorLength / axes.minorLength, 3.9f);
            int want;
            if (kind == LayerEstimateKind::kArea && aniso > 0) {
                const float minor = std::max(axes.minorLength, axes.majorLength / aniso);
                want = ChooseLayer(minor, radii).layer;
            } else {
                want = ChooseLayer(fp.radius, radii).layer;
            }
            LookupCounters c;
            Tallied(MakeLookup(GatherMode::kFootprint, o, &stack, nullptr)->Irradiance(hit), &c);
            EXPECT_EQ(c.layerSum, double(want))
                << LayerEstimateKindName(kind) << " max anisotropy " << aniso;
            EXPECT_EQ(c.fallbacks, 0u);
        }
    }
    // The three rules pick three different layers here (the test would not tell them apart
    // otherwise): minor 0.03 -> 0, minor widened to major / 2 = 0.06 -> 0 or 1, major -> 2.
    LookupOptions o = Options(100);
    Footprint fp = GatherRayFootprint(o.formula, o.gatherSamples, hit.direction, hit.cosTheta,
                                      hit.t, hit.n, o.maxFootprint);
    const EllipseAxes axes = FootprintAxes(fp, hit.n);
    EXPECT_NE(ChooseLayer(axes.minorLength, radii).layer, ChooseLayer(fp.radius, radii).layer);
    EXPECT_NE(ChooseLayer(axes.majorLength / 2, radii).layer, ChooseLayer(axes.minorLength, radii).layer);
}

// Lookups relate normals with the threshold each layer was built with (the layers' header),
// not a fixed 0.9: an estimate tilted 40 degrees from the hit's normal stands for it in layers
// built with --normal-threshold 0.7, and not in layers built with 0.9.
// The hot loop: a box corner (a floor and two walls) of estimates with jittered positions,
// tilted normals, values and areas, and gather hits of every angle and length on all three
// faces. The footprint average must keep exactly the estimates a brute-force pass over the
// whole layer keeps (so the cells skipped by the ellipse, the slab and the bounding box held
// none of them), and the scalar, SSE2 and AVX2 kernels must give the same bits.
std::vector<LayerEstimate> CornerEstimates(float spacing, int n, uint64_t seed) {
    std::vector<LayerEstimate> out;
    Rng rng(seed, 0);
    const Vec3 normals[3] = {{0, 0, 1}, {1, 0, 0}, {0, 1, 0}};
    for (int face = 0; face < 3; ++face)
        for (int i = 0; i < n; ++i)
            for (int j = 0; j < n; ++j) {
                const float u = (i + 0.8f * rng.Uniform()) * spacing,
                            v = (j + 0.8f * rng.Uniform()) * spacing;
                const Vec3 p = face == 0 ? Vec3(u, v, 0) : face == 1 ? Vec3(0, u, v) : Vec3(u, 0, v);
                const Vec3 tilt(0.3f * (rng.Uniform() - 0.5f), 0.3f * (rng.Uniform() - 0.5f),
                                0.3f * (rng.Uniform() - 0.5f));
                LayerEstimate e = Estimate(p, Normalize(normals[face] + tilt), 1 + rng.Uniform(), 0.1f);
                e.irradiance[1] = 3 * rng.Uniform();
                e.area = rng.Uniform() * 0.01f;
                out.push_back(e);
            }
    return out;
}

// OnHitSurface's tests with EllipseSum's arithmetic (d2 <= R^2 and the ellipse in float):
// the set the lookup must average, summed here in double in index order.
struct BruteForce {
    uint64_t n = 0;
    double weighted = 0, weight = 0;
};
// With hit.originNormal set, only the estimates on the side of the shading point's tangent
// plane it sees (in double, from the shading point p - t dir); *ambiguous counts those within
// 1e-5 of that plane, where float rounding may decide either way.
BruteForce BruteForceFootprint(const IrradianceLayer &layer, const GatherHit &hit,
                               const Footprint &fp, float threshold, int *ambiguous = nullptr) {
    const FootprintEllipse ellipse(fp);
    const Vec3d origin = Vec3d(hit.p) - Vec3d(hit.direction) * double(hit.t),
                m(hit.originNormal);
    BruteForce b;
    for (uint64_t i = 0; i < layer.size(); ++i) {
        const LayerEstimate &e = layer[i];
        const Vec3 d = e.Position() - hit.p;
        if (!(d.x * d.x + d.y * d.y + d.z * d.z <= fp.radius * fp.radius)) continue;
        if (!ellipse.Contains(d) || !OnHitSurface(e, hit, threshold)) continue;
        const double height = Dot(Vec3d(e.Position()) - origin, m);
        if (ambiguous && std::fabs(height) < 1e-5) ++*ambiguous;
        if (height < 0) continue;
        ++b.n;
        b.weighted += double(e.irradiance[0]) * e.area;
        b.weight += e.area;
    }
    return b;
}

TEST_F(LookupTest, FootprintKernelsAndCellBoundsKeepExactlyTheBruteForceSet) {
    const std::vector<float> radii = {0.05f, 0.1f, 0.2f, 0.4f};
    std::vector<std::vector<LayerEstimate>> layers;
    for (size_t k = 0; k < radii.size(); ++k)
        layers.push_back(CornerEstimates(radii[k] * 0.3f, int(1.2f / (radii[k] * 0.3f)), k + 1));
    auto paths = WriteChain("kernels", layers, radii, LayerEstimateKind::kArea);
    LayerStack stack(paths, scene_);
    const FootprintKernel original = ActiveFootprintKernel();
    std::vector<FootprintKernel> kernels;
    for (FootprintKernel k : {FootprintKernel::kScalar, FootprintKernel::kSse2, FootprintKernel::kAvx2})
        if (SetFootprintKernel(k)) kernels.push_back(k);
    ASSERT_GE(kernels.size(), 1u);
    std::printf("footprint kernels on this machine: %zu (best %s)\n", kernels.size(),
                FootprintKernelName(original));
    Rng rng(7, 7);
    uint64_t averaged = 0, compared = 0, cut = 0;
    for (int q = 0; q < 400; ++q) {
        const int face = q % 3;
        const Vec3 n = face == 0 ? kUp : face == 1 ? Vec3(1, 0, 0) : Vec3(0, 1, 0);
        const float u = 0.02f + 0.6f * rng.Uniform(), v = 0.02f + 0.6f * rng.Uniform();
        const Vec3 p = face == 0 ? Vec3(u, v, 0) : face == 1 ? Vec3(0, u, v) : Vec3(u, 0, v);
        // Arrival from above the face, from steep to grazing.
        Vec3 t1, t2;
        OrthonormalBasis(n, &t1, &t2);
        const float cosIn = 0.05f + 0.95f * rng.Uniform(), phi = 2 * kPi * rng.Uniform();
        const float sinIn = std::sqrt(1 - cosIn * cosIn);
        const Vec3 dir = -(n * cosIn + t1 * (sinIn * std::cos(phi)) + t2 * (sinIn * std::sin(phi)));
        GatherHit hit{p, n, dir, 0.2f + 2 * rng.Uniform(), 0.1f + rng.Uniform()};
        // Half the queries know the shading point's normal m (dir leaves above its plane):
        // the horizon then cuts the footprint where the plane crosses it.
        if (q % 2) {
            const Vec3 r(rng.Uniform() - 0.5f, rng.Uniform() - 0.5f, rng.Uniform() - 0.5f);
            Vec3 m = Normalize(dir * 0.3f + r * 2.0f);
            if (Dot(m, dir) < 0) m = -m;
            if (Dot(m, dir) > 0.02f) hit.originNormal = m;
        }
        LookupOptions o = Options(64);
        Footprint fp = ClampAnisotropy(GatherRayFootprint(o.formula, o.gatherSamples, hit.direction,
                                                          hit.cosTheta, hit.t, hit.n, o.maxFootprint),
                                       hit.n, o.maxAnisotropy);
        const LayerChoice choice = ChooseFootprintLayer(fp, radii);
        if (choice.nearestOnly) continue;
        int ambiguous = 0;
        const BruteForce want = BruteForceFootprint(stack[size_t(choice.layer)], hit, fp,
                                                    stack.normalThreshold(0), &ambiguous);
        if (ambiguous) continue;
        if (hit.originNormal.x != 0 || hit.originNormal.y != 0 || hit.originNormal.z != 0) {
            GatherHit open = hit;
            open.originNormal = Vec3(0, 0, 0);
            cut += BruteForceFootprint(stack[size_t(choice.layer)], open, fp,
                                       stack.normalThreshold(0)).n - want.n;
        }
        Rgb first;
        for (size_t k = 0; k < kernels.size(); ++k) {
            ASSERT_TRUE(SetFootprintKernel(kernels[k]));
            LookupCounters c;
            const Rgb e = Tallied(
                MakeLookup(GatherMode::kFootprint, o, &stack, nullptr)->Irradiance(hit), &c);
            if (want.n == 0) {
                EXPECT_EQ(c.fallbacks, 1u) << "query " << q;
                continue;
            }
            ASSERT_EQ(c.estimatesAveraged, want.n) << "query " << q << " kernel "
                                                   << FootprintKernelName(kernels[k]);
            EXPECT_NEAR(e.x, want.weighted / want.weight, 1e-5 * e.x) << "query " << q;
            if (k == 0) first = e;
            // Bit for bit across kernels.
            EXPECT_EQ(std::memcmp(&e, &first, sizeof(Rgb)), 0)
                << "query " << q << " kernel " << FootprintKernelName(kernels[k]);
            ++compared;
        }
        averaged += want.n;
    }
    SetFootprintKernel(original);
    EXPECT_GT(averaged, 4000u);  // the queries did average something
    EXPECT_GT(compared, 300u);
    EXPECT_GT(cut, 500u);  // and the horizons did cut estimates off
    std::printf("estimates averaged %llu, cut by horizons %llu\n", (unsigned long long)averaged,
                (unsigned long long)cut);
}

TEST(FootprintThinning, StrideFollowsTheSpacingRatio) {
    EXPECT_EQ(ThinningStride(0.75f, 0.25f), 9u);
    EXPECT_EQ(ThinningStride(0.75f, 0.75f), 1u);
    EXPECT_EQ(ThinningStride(0.5f, 0.25f), 4u);
    EXPECT_EQ(ThinningStride(0.75f, 1.0f), 1u);  // never below 1
    EXPECT_EQ(ThinningStride(0, 0.25f), 1u);     // off
    EXPECT_EQ(ThinningStride(0.75f, 0), 1u);     // no spacing recorded
}

// With thinning, a layer built at spacing 0.25 r is read at one estimate in 9 of each cell:
// about a ninth scanned and kept, the same mean within the grid's smooth gradient.
TEST_F(LookupTest, ThinningReadsEveryNinthEstimateOfADenseLayer) {
    LookupOptions o = Options(100);
    GatherHit hit = DownHit({0.003f, 0.001f, 0}, 2.0f);  // R = 0.2: layer 0, ~200 estimates
    ASSERT_EQ(ChooseLayer(Radius(o, hit), kRadii).layer, 0);
    LookupCounters full, thin;
    const Rgb a = Tallied(
        MakeLookup(GatherMode::kFootprint, o, stack_.get(), nullptr)->Irradiance(hit), &full);
    o.thinningSpacing = 0.75f;  // the header's spacing is 0.25: stride 9
    const Rgb b = Tallied(
        MakeLookup(GatherMode::kFootprint, o, stack_.get(), nullptr)->Irradiance(hit), &thin);
    ASSERT_GE(full.estimatesAveraged, 150u);
    EXPECT_LE(thin.estimatesScanned, full.estimatesScanned / 9 + full.cellsVisited);
    EXPECT_GE(thin.estimatesScanned, full.estimatesScanned / 9 - full.cellsVisited);
    EXPECT_NEAR(double(thin.estimatesAveraged), full.estimatesAveraged / 9.0,
                0.35 * full.estimatesAveraged / 9.0);
    EXPECT_EQ(thin.cellsVisited, full.cellsVisited);
    EXPECT_NEAR(b.x, a.x, 0.02);  // values 0 + x over |x| < 0.3: the mean stays near 0
}

TEST_F(LookupTest, LookupsUseTheLayersNormalThreshold) {
    const Vec3 tilted = Normalize(Vec3(std::sin(0.7f), 0, std::cos(0.7f)));  // 40 degrees
    for (float threshold : {0.7f, 0.9f}) {
        auto paths = WriteChain("threshold" + std::to_string(threshold),
                                {{Estimate({0.02f, 0, 0.01f}, tilted, 4, 0.1f)}}, {0.1f},
                                LayerEstimateKind::kArea, threshold);
        LayerStack stack(paths, scene_);
        for (GatherMode m : {GatherMode::kFootprint, GatherMode::kAtlas, GatherMode::kNearest})
            for (float t : {0.5f, 1.5f}) {
                LookupCounters c;
                Rgb e = Tallied(
                    MakeLookup(m, Options(100), &stack, nullptr)->Irradiance(DownHit({0, 0, 0}, t)),
                    &c);
                EXPECT_FLOAT_EQ(e.x, threshold < 0.75f ? 4.0f : 0.0f)
                    << GatherModeName(m) << " threshold " << threshold << " t " << t;
            }
    }
}

}  // namespace
}  // namespace mg
