// mg-bench's library: the log-log curve comparison on synthetic power laws with closed-form
// answers, the in-memory indexes and the layer-query measurement against brute force, the raw
// ray caster in a closed box, the stats JSON reader, count lists and CSV.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "formats/layer/layer_file.h"
#include "stages/core/cli.h"
#include "stages/core/stats.h"
#include "tests/support/test_scenes.h"
#include "tools/bench/bench_util.h"
#include "tools/bench/curve_compare.h"
#include "tools/bench/layer_query_rate.h"
#include "tools/bench/point_index.h"
#include "tools/bench/ray_cast_rate.h"

namespace mg::bench {
namespace {

Curve PowerLaw(double c, double k, const std::vector<double> &xs) {
    Curve out;
    for (double x : xs) out.push_back({x, c * std::pow(x, k)});
    return out;
}

// Curves ------------------------------------------------------------------------------------

TEST(CurveCompare, LogLogIsExactOnPowerLawsBetweenPoints) {
    Curve c = PowerLaw(3, -1.5, {1, 10, 100});
    for (double x : {1.0, 2.0, 3.3, 10.0, 42.0, 100.0})
        EXPECT_NEAR(*LogLogAt(c, x), 3 * std::pow(x, -1.5), 1e-12 * 3 * std::pow(x, -1.5));
    // (1,1)-(10,100): the log-log midpoint sqrt(10) maps to 10 (linear would give 34.4).
    EXPECT_NEAR(*LogLogAt({{1, 1}, {10, 100}}, std::sqrt(10.0)), 10.0, 1e-12);
}

TEST(CurveCompare, OutsideAndNonPositiveGiveNothing) {
    Curve c = PowerLaw(1, -1, {2, 4, 8});
    EXPECT_FALSE(LogLogAt(c, 1.99));
    EXPECT_FALSE(LogLogAt(c, 8.01));
    EXPECT_FALSE(LogLogAt(c, 0));
    EXPECT_FALSE(LogLogAt({{1, 0}, {2, 1}}, 1.5));  // log of zero error
    EXPECT_FALSE(OverlapMiddle(PowerLaw(1, -1, {1, 2}), PowerLaw(1, -1, {3, 4})));
    EXPECT_FALSE(EqualTimeErrorRatio(PowerLaw(1, -1, {1, 2}), PowerLaw(1, -1, {3, 4})));
}

TEST(CurveCompare, FirstCrossingOnANonMonotonicCurve) {
    // x goes 1 -> 4 -> 2 (a noisy timing): x = 3 lies on the first segment only.
    Curve c = {{1, 1}, {4, 16}, {2, 1}};
    EXPECT_NEAR(*LogLogAt(c, 3), 9, 1e-12);  // y = x^2 on the first segment
    EXPECT_NEAR(*LogLogAt(c, 1.5), 2.25, 1e-12);
}

TEST(CurveCompare, ParallelPowerLawsRatioIsTheirConstant) {
    // e_a = 2/t, e_b = 8/t: b needs 4x the error at equal time and 4x the time at equal error.
    Curve a = PowerLaw(2, -1, {1, 2, 4, 8}), b = PowerLaw(8, -1, {1, 2, 4, 8});
    auto et = EqualTimeErrorRatio(a, b);
    ASSERT_TRUE(et);
    EXPECT_NEAR(et->at, std::sqrt(8.0), 1e-12);
    EXPECT_NEAR(et->ratio, 4, 1e-12);
    auto ee = EqualErrorTimeRatio(a, b);
    ASSERT_TRUE(ee);
    EXPECT_NEAR(ee->at, std::sqrt(2.0), 1e-12);  // error overlap [1, 2]
    EXPECT_NEAR(ee->ratio, 4, 1e-12);
}

TEST(CurveCompare, DifferentSlopesMatchClosedForm) {
    // e_a = t^-1/2 on t in [1, 64], e_b = 3/t on t in [2, 32].
    Curve a = PowerLaw(1, -0.5, {1, 4, 16, 64}), b = PowerLaw(3, -1, {2, 8, 32});
    auto et = EqualTimeErrorRatio(a, b);
    ASSERT_TRUE(et);
    EXPECT_NEAR(et->at, 8, 1e-12);                                   // sqrt(2 * 32)
    EXPECT_NEAR(et->ratio, (3.0 / 8) / std::pow(8.0, -0.5), 1e-12);  // 3 / sqrt(8)
    // Errors: a in [1/8, 1], b in [3/32, 3/2]; middle e = sqrt(1/8). t_a = e^-2, t_b = 3/e.
    auto ee = EqualErrorTimeRatio(a, b);
    ASSERT_TRUE(ee);
    const double e = std::sqrt(0.125);
    EXPECT_NEAR(ee->at, e, 1e-12);
    EXPECT_NEAR(ee->ratio, (3 / e) / (1 / (e * e)), 1e-12);
    // Swapping the curves inverts both ratios.
    EXPECT_NEAR(EqualTimeErrorRatio(b, a)->ratio, 1 / et->ratio, 1e-12);
    EXPECT_NEAR(EqualErrorTimeRatio(b, a)->ratio, 1 / ee->ratio, 1e-12);
}

// Point indexes and layer queries -------------------------------------------------------------

size_t BruteCount(const std::vector<Vec3> &pts, const Vec3 &q, float r) {
    size_t n = 0;
    for (const Vec3 &p : pts) {
        float dx = p.x - q.x, dy = p.y - q.y, dz = p.z - q.z;
        n += dx * dx + dy * dy + dz * dz <= r * r;
    }
    return n;
}

TEST(PointIndex, KdTreeAndHashGridMatchBruteForce) {
    std::mt19937 rng(3);
    std::uniform_real_distribution<float> u(-1, 1);
    std::vector<Vec3> pts(3000);
    Bounds3 b;
    for (Vec3 &p : pts) b.Extend(p = Vec3(u(rng), u(rng), 0.1f * u(rng)));
    ImplicitKdTree kd(pts);
    HashGrid grid(pts, 0.2f, b);
    size_t total = 0;
    for (int i = 0; i < 300; ++i) {
        Vec3 q(u(rng), u(rng), 0.1f * u(rng));
        float r = 0.02f + 0.2f * (i % 5);
        size_t want = BruteCount(pts, q, r);
        total += want;
        EXPECT_EQ(kd.ForEachWithin(q, r, [](const Vec3 &) {}), want);
        EXPECT_EQ(grid.ForEachWithin(q, r, [](const Vec3 &) {}), want);
    }
    EXPECT_GT(total, 1000u);  // the queries do find points
}

TEST(LayerQueryRate, AgreesWithBruteForceOnAWrittenLayer) {
    // Estimates on the floor z = 0 of a unit square, normal +z.
    std::mt19937 rng(5);
    std::uniform_real_distribution<float> u(0, 1);
    std::vector<LayerEstimate> est(5000);
    std::vector<Vec3> pts;
    const float r = 0.03f;
    for (LayerEstimate &e : est) {
        e.position[0] = u(rng), e.position[1] = u(rng), e.position[2] = 0;
        EncodeOct16(Vec3(0, 0, 1), e.normal);
        e.irradiance[0] = e.irradiance[1] = e.irradiance[2] = 1;
        e.area = r * r;
        pts.push_back(e.Position());
    }
    LayerHeader h;
    h.radius = r;
    h.sceneDiagonal = 1.5f;
    const std::string path = testing::TempPath("bench_query.mglayer");
    WriteLayerFile(path, h, est);
    IrradianceLayer layer(path);
    std::vector<Vec3> q = QueryPointsOnLayer(layer, 2000, 1);
    ASSERT_EQ(q.size(), 2000u);
    double want = 0;
    for (const Vec3 &p : q) {
        EXPECT_EQ(p.z, 0.0f);  // on the estimates' plane
        want += BruteCount(pts, p, r);
    }
    QueryRates rates = MeasureQueryRates(layer, q, r, 1);
    EXPECT_TRUE(rates.agree);
    EXPECT_DOUBLE_EQ(rates.hitsPerQuery, want / q.size());
    // Density 5000 per unit area: about pi r^2 * 5000 = 14 hits, fewer near the edges.
    EXPECT_GT(rates.hitsPerQuery, 8);
    EXPECT_GT(rates.layerPerS, 0);
    std::remove(path.c_str());
}

// Raw rays ------------------------------------------------------------------------------------

TEST(RayCastRate, EveryRayInAClosedBoxHits) {
    Scene box = testing::MakeClosedBox(1.0f, Rgb(0.5f, 0.5f, 0.5f));
    RayTracer tracer(box);
    for (RaySource s : {RaySource::kInterior, RaySource::kSurface}) {
        RayCastRate one = CastRandomRays(box, tracer, s, 20000, 1);
        RayCastRate two = CastRandomRays(box, tracer, s, 20000, 2);
        EXPECT_EQ(one.rays, 20000u);
        EXPECT_EQ(one.hits, 20000u);
        EXPECT_EQ(two.hits, 20000u);
        EXPECT_GT(one.RaysPerSecond(), 0);
    }
}

// JSON, options, tables -------------------------------------------------------------------------

TEST(BenchJson, ReadsWhatTheStagesWrite) {
    JsonObject inner, root;
    inner.Set("emit_s", 1.25).Set("bad", double(NAN));
    root.Set("stage", "mg-emit")
        .Set("times", inner)
        .Set("peak_rss_bytes", uint64_t(123456789))
        .Set("list", std::vector<std::string>{"a", "b\"c"});
    JsonValue v = ParseJson(root.ToString());
    EXPECT_EQ(v.String("stage"), "mg-emit");
    EXPECT_EQ(v.Number("times.emit_s"), 1.25);
    EXPECT_TRUE(std::isnan(v.Number("times.bad")));
    EXPECT_EQ(v.Number("peak_rss_bytes"), 123456789.0);
    ASSERT_NE(v.Find("list"), nullptr);
    EXPECT_EQ(v.Find("list")->array.at(1).string, "b\"c");
    EXPECT_THROW(v.Number("times.missing"), std::runtime_error);
    EXPECT_THROW(v.Number("stage"), std::runtime_error);
    EXPECT_THROW(ParseJson("{\"a\": 1,}"), std::runtime_error);
    EXPECT_THROW(ParseJson("{\"a\": 1} x"), std::runtime_error);
}

TEST(BenchOptions, CountsAndLabels) {
    EXPECT_EQ(ParseCounts("1e5,2.5e6,7", "--counts"), (std::vector<uint64_t>{100000, 2500000, 7}));
    EXPECT_THROW(ParseCounts("1.5", "--counts"), UsageError);
    EXPECT_THROW(ParseCounts("1e5,,1e6", "--counts"), UsageError);
    EXPECT_THROW(ParseCounts("-3", "--counts"), UsageError);
    EXPECT_EQ(CountLabel(1000000), "1e6");
    EXPECT_EQ(CountLabel(500000), "5e5");
    EXPECT_EQ(CountLabel(123), "123");
    EXPECT_EQ(CountLabel(2500000), "2500000");
}

TEST(BenchTable, CsvQuotesAndPadsRows) {
    Table t({"a", "b"});
    t.AddRow({"x,y", "say \"hi\""});
    t.AddRow({"1"});
    const std::string path = testing::TempPath("bench_table.csv");
    t.WriteCsv(path);
    EXPECT_EQ(ReadTextFile(path), "a,b\n\"x,y\",\"say \"\"hi\"\"\"\n1,\n");
    std::remove(path.c_str());
}

}  // namespace
}  // namespace mg::bench
