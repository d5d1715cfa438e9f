// Layer building against closed-form answers and brute-force references.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <fstream>
#include <iterator>

#include "formats/layer/layer_file.h"
#include <functional>
#include "stages/core/rng.h"
#include "stages/layer/layer_builder.h"
#include "tests/support/test_scenes.h"

namespace mg {
namespace {

// n photons uniform on the square [0, side]^2 in the plane z = 0, arriving from above.
std::vector<Photon> UniformPlane(uint64_t n, float side, float totalPower, uint64_t seed) {
    Rng rng(seed, 0);
    std::vector<Photon> out(n);
    for (auto &p : out) {
        p.position = {rng.Uniform() * side, rng.Uniform() * side, 0};
        p.normal = {0, 0, 1};
        p.direction = Normalize(Vec3(rng.Uniform() - 0.5f, rng.Uniform() - 0.5f, -1));
        float w = totalPower / float(n);
        p.power = {w, w, w};
    }
    return out;
}

// Surface samples on the parallelogram o + [0,1) u + [0,1) v, facing n, as mg-emit places
// them: round(area / sampleArea) points of the R2 low-discrepancy sequence, randomly shifted.
std::vector<SurfaceSample> GridSamples(const Vec3 &o, const Vec3 &u, const Vec3 &v, const Vec3 &n,
                                       double sampleArea, uint64_t seed) {
    const double area = Length(Cross(Vec3d(u), Vec3d(v)));
    const int64_t count = std::llround(area / sampleArea);
    constexpr double g = 1.32471795724474602596;  // the plastic number
    Rng rng(seed, 1);
    const double sx = rng.UniformD(), sy = rng.UniformD();
    std::vector<SurfaceSample> out;
    for (int64_t k = 1; k <= count; ++k) {
        double x = sx + k / g, y = sy + k / (g * g);
        x -= std::floor(x);
        y -= std::floor(y);
        out.push_back({o + u * float(x) + v * float(y), n});
    }
    return out;
}

// The samples of a whole square [0, side]^2 facing up, with the area each stands for.
SampleSet SquareSamples(float side, double sampleArea, uint64_t seed) {
    SampleSet s;
    s.samples = GridSamples({0, 0, 0}, {side, 0, 0}, {0, side, 0}, {0, 0, 1}, sampleArea, seed);
    s.area = sampleArea;
    return s;
}

LayerOptions Paper() {
    LayerOptions o;
    o.estimate = LayerEstimateKind::kPaper;
    return o;
}

LayerHeader HeaderFor(float radius, uint32_t level,
                      LayerEstimateKind kind = LayerEstimateKind::kArea) {
    LayerHeader h;
    h.level = level;
    h.radius = radius;
    h.radius0 = radius / std::pow(2.0f, float(level));
    h.sceneDiagonal = 10;
    h.estimate = kind;
    return h;
}

bool Interior(const Vec3 &p, float side, float margin) {
    return p.x > margin && p.y > margin && p.x < side - margin && p.y < side - margin;
}

TEST(Layer0, DefaultRadiusShrinksWithThePhotonsAbove1e6) {
    // r_0 = 0.03 diagonal up to 1e6 emitted paths, then x sqrt(1e6 / N): the photons per disc
    // stay those of 1e6 paths (stages/core/defaults.h).
    PhotonHeader ph;
    ph.sceneBounds.Extend({0, 0, 0});
    ph.sceneBounds.Extend({3, 4, 12});  // diagonal 13
    PhotonTrailer pt;
    for (const auto &[paths, radius] : std::vector<std::pair<uint64_t, double>>{
             {1000, 0.39}, {1000000, 0.39}, {4000000, 0.195}, {100000000, 0.039}}) {
        ph.emittedCount = paths;
        EXPECT_NEAR(Layer0Header(ph, pt, 0, LayerOptions()).radius, radius, 1e-5) << paths;
    }
    ph.emittedCount = 4000000;
    EXPECT_FLOAT_EQ(Layer0Header(ph, pt, 0.5f, LayerOptions()).radius, 0.5f) << "--radius wins";
}

TEST(Layer0, UniformPlaneGivesAnalyticIrradiance) {
    const uint64_t n = 400000;
    const float side = 1, power = 8, r0 = 0.05f;
    auto photons = UniformPlane(n, side, power, 3);
    // Photons claiming the front normal but travelling away from it must not count.
    auto wrongSide = UniformPlane(20000, side, 1000, 4);
    for (auto &p : wrongSide) p.direction = -p.direction;
    photons.insert(photons.end(), wrongSide.begin(), wrongSide.end());
    LayerOptions opt = Paper();
    LayerBuildStats stats;
    auto est = BuildLayer0(photons, SampleSet(), r0, opt, &stats);
    const double e = power / (side * side);
    // The count in a disc is binomial: lambda = n * pi r^2 / A, relative sigma 1/sqrt(lambda).
    const double lambda = n * kPiD * r0 * r0 / (side * side), rel = 1 / std::sqrt(lambda);
    int checked = 0;
    double worst = 0;
    for (const auto &x : est) {
        if (!Interior(x.Position(), side, r0)) continue;
        worst = std::max(worst, std::fabs(x.irradiance[0] / e - 1) / rel);
        ++checked;
    }
    EXPECT_GT(checked, 100);
    EXPECT_LT(worst, 5.0) << "worst deviation in standard errors";
    EXPECT_EQ(stats.candidates, photons.size());
}

// Fraction of a disc of radius 1 on the side of a straight chord at distance t from its centre.
double DiscFraction(double t) { return (kPiD - std::acos(t) + t * std::sqrt(1 - t * t)) / kPiD; }

struct EdgePair {
    std::vector<LayerEstimate> plain, corrected;  // same photons, same sites (pruning is shared)
};
EdgePair BuildBoth(const std::vector<Photon> &photons, float r0) {
    EdgePair p;
    LayerOptions opt = Paper();
    p.plain = BuildLayer0(photons, SampleSet(), r0, opt, nullptr);
    opt.edgeCorrection = true;
    p.corrected = BuildLayer0(photons, SampleSet(), r0, opt, nullptr);
    return p;
}

TEST(Layer0EdgeCorrection, StraightEdgeGivesAnalyticIrradiance) {
    // Uniform square: a site at distance h < r_0 from one edge (and >= r_0 from the others) sees
    // the fraction f = DiscFraction(h / r_0) of its disc, 1/2 at the edge. The plain estimate is
    // e f, the corrected one e, within the count noise of the covered part -- less a known
    // shortfall: the direction u comes from the noisy centroid, off by an angle theta, and the
    // extent along a tilted u reaches the chord's end, t + |theta| sqrt(1 - t^2), so f is
    // overestimated by f'(t) |theta| sqrt(1 - t^2) = (2/pi) (1 - t^2) |theta|.
    const uint64_t n = 400000;
    const float side = 1, power = 8, r0 = 0.05f;
    const EdgePair est = BuildBoth(UniformPlane(n, side, power, 3), r0);
    ASSERT_EQ(est.plain.size(), est.corrected.size());
    const double e = power / (side * side), lambda = n * kPiD * r0 * r0 / (side * side);
    int checked = 0, atEdge = 0;
    double worstPlain = 0, worstCorrected = 0, meanPlain = 0, meanCorrected = 0, meanShortfall = 0;
    for (size_t k = 0; k < est.plain.size(); ++k) {
        const Vec3 p = est.plain[k].Position();
        ASSERT_EQ(p, est.corrected[k].Position());
        const float d[4] = {p.x, p.y, side - p.x, side - p.y};
        int nearEdges = 0;
        float h = r0;
        for (float di : d)
            if (di < r0) ++nearEdges, h = di;
        if (nearEdges != 1) continue;  // interior, or a corner (two edges)
        const double t = h / r0, f = DiscFraction(t), covered = lambda * f;
        const double rel = 1 / std::sqrt(covered);  // relative sigma of the covered count
        // Centroid of the covered part, |c| / r_0 = (2/3)(1 - t^2)^(3/2) / (pi f); its noise
        // across u, (1/2) / sqrt(covered) (the covered part's spread along the edge is ~r_0/2).
        const double c = 2.0 / 3 * std::pow(1 - t * t, 1.5) / (kPiD * f);
        const double sigmaTheta = 0.5 / std::sqrt(covered) / c;
        // Shortfall at 4 sigma of theta; never more than no correction at all.
        const double shortfall4 = std::min(2 / kPiD * (1 - t * t) * 4 * sigmaTheta / f, 1 - f);
        meanShortfall +=
            std::min(2 / kPiD * (1 - t * t) * std::sqrt(2 / kPiD) * sigmaTheta / f, 1 - f);
        const double plain = est.plain[k].irradiance[0] / e,
                     corrected = est.corrected[k].irradiance[0] / e;
        worstPlain = std::max(worstPlain, std::fabs(plain / f - 1) / rel);
        const double dev = corrected - 1;
        worstCorrected =
            std::max(worstCorrected, dev > 0 ? dev / rel : -dev / (rel + shortfall4 / 5));
        meanPlain += plain;
        meanCorrected += corrected;
        ++checked;
        if (h < 0.05f * r0) {
            ++atEdge;
            EXPECT_NEAR(plain, 0.5, 0.03 + 5 * rel) << "a site at the edge: about half";
            EXPECT_NEAR(corrected, 1, 5 * rel + shortfall4) << "at " << p.x << " " << p.y;
        }
    }
    ASSERT_GT(checked, 200);
    EXPECT_GT(atEdge, 3);
    meanPlain /= checked, meanCorrected /= checked, meanShortfall /= checked;
    EXPECT_LT(worstPlain, 5.0) << "plain = e x covered fraction, in standard errors";
    EXPECT_LT(worstCorrected, 5.0) << "corrected = e (less the direction shortfall), in sigmas";
    // On average: the plain estimate is ~0.8 e over the edge band; the corrected one is short by
    // the predicted mean shortfall (E|theta| = sqrt(2/pi) sigma), give or take half of it
    // (linearised, and the covered part's spread taken as r_0 / 2) and the mean's noise.
    EXPECT_LT(meanPlain, 0.85);
    EXPECT_NEAR(meanCorrected, 1 - meanShortfall, 0.5 * meanShortfall + 0.005);
    std::printf(
        "edge sites %d (%d at the edge): mean plain / e %.4f, corrected / e %.4f, "
        "predicted shortfall %.4f\n",
        checked, atEdge, meanPlain, meanCorrected, meanShortfall);
}

// Per interior site, (corrected / plain - 1) x its photon count. For a full disc of N uniform
// photons the part beyond the largest extent toward any fixed direction, 1 - f, is what no
// photon fell in, so P(N (1 - f) > g) = (1 - g / N)^N ~ exp(-g): the correction is ~1/N per
// site on average (the extent 1 - t ~ N^(-2/3), the area beyond it ~ (1 - t)^(3/2)).
struct InteriorExcess {
    int sites = 0;
    double meanScaled = 0, maxScaled = 0, maxRel = 0;
};
InteriorExcess MeasureInterior(const EdgePair &est, float side, float r0, double photonPower) {
    InteriorExcess x;
    for (size_t k = 0; k < est.plain.size(); ++k) {
        if (!Interior(est.plain[k].Position(), side, r0)) continue;
        const double plain = est.plain[k].irradiance[0], corr = est.corrected[k].irradiance[0];
        const double count = plain * kPiD * r0 * r0 / photonPower;
        const double rel = corr / plain - 1;
        EXPECT_GE(rel, -1e-6) << "the correction only adds missing area";
        x.meanScaled += rel * count;
        x.maxScaled = std::max(x.maxScaled, rel * count);
        x.maxRel = std::max(x.maxRel, rel);
        ++x.sites;
    }
    x.meanScaled /= std::max(x.sites, 1);
    return x;
}

TEST(Layer0EdgeCorrection, InteriorStaysWithinNoise) {
    const uint64_t n = 400000;
    const float side = 1, power = 8, r0 = 0.05f;
    const EdgePair est = BuildBoth(UniformPlane(n, side, power, 3), r0);
    const InteriorExcess x = MeasureInterior(est, side, r0, power / double(n));
    ASSERT_GT(x.sites, 1000);
    // Exp(1) per site: the mean of S sites is 1 +- 1/sqrt(S) (allow 2 for the direction being
    // chosen from the same photons); the largest of S is ~ln S, P(one > ln S + 12) < 1e-5.
    EXPECT_LT(x.meanScaled, 2.0);
    EXPECT_LT(x.maxScaled, std::log(double(x.sites)) + 12);
    std::printf("interior sites %d: mean N x excess %.3f, max %.2f, max excess %.2e\n", x.sites,
                x.meanScaled, x.maxScaled, x.maxRel);
    // And the corrected interior still matches the analytic irradiance.
    const double e = power / (side * side);
    const double rel = 1 / std::sqrt(n * kPiD * r0 * r0 / (side * side));
    for (const auto &c : est.corrected) {
        if (!Interior(c.Position(), side, r0)) continue;
        EXPECT_NEAR(c.irradiance[0] / e, 1, 5 * rel);
    }
}

TEST(Layer0EdgeCorrection, GradientIsNotAnEdge) {
    // Photon density a + x on the square [0, L]^2, a = r_0: across the disc of the sparsest
    // interior site (x = r_0) the density goes from 1/2 to 3/2 of its value at the centre, so
    // the centroid leans by r_0 / 8 (100x its 1e-3 r_0 threshold): a centroid-only estimate would
    // read an edge at ~0.6 r_0 and raise the estimate by ~15 %. The photons still reach the far
    // side, so 1 - f is ~1 / (count on the sparse side), as in the interior test: below 1 %.
    const uint64_t n = 400000;
    const float side = 0.5f, r0 = 0.05f, power = 8;
    const double a = r0, mass = a * side + 0.5 * side * side;  // integral of (a + x) over [0, L]
    Rng rng(17, 0);
    std::vector<Photon> photons(n);
    for (auto &p : photons) {
        // Inverse CDF of (a + x) on [0, L].
        const double x = -a + std::sqrt(a * a + 2 * mass * rng.Uniform());
        p.position = {float(x), rng.Uniform() * side, 0};
        p.normal = {0, 0, 1};
        p.direction = Normalize(Vec3(rng.Uniform() - 0.5f, rng.Uniform() - 0.5f, -1));
        p.power = Rgb(power / n, power / n, power / n);
    }
    const EdgePair est = BuildBoth(photons, r0);
    const InteriorExcess x = MeasureInterior(est, side, r0, power / double(n));
    ASSERT_GT(x.sites, 300);
    EXPECT_LT(x.maxRel, 0.01);
    std::printf("gradient: interior sites %d, max excess %.2e, mean N x excess %.3f\n", x.sites,
                x.maxRel, x.meanScaled);
    // The disc estimate of a linear density is unbiased; the corrected one must stay so.
    double worst = 0;
    for (const auto &c : est.corrected) {
        const Vec3 p = c.Position();
        if (!Interior(p, side, r0)) continue;
        const double expected = power * (a + p.x) / (mass * side);
        const double rel = 1 / std::sqrt(n * kPiD * r0 * r0 * (a + p.x) / (mass * side));
        worst = std::max(worst, std::fabs(c.irradiance[0] / expected - 1) / rel);
    }
    EXPECT_LT(worst, 5.0) << "worst deviation in standard errors";
}

LayerEstimate Estimate(const Vec3 &p, float e, float radius, const Vec3 &n = {0, 0, 1}) {
    LayerEstimate x;
    for (int a = 0; a < 3; ++a) x.position[a] = p[a];
    EncodeOct16(n, x.normal);
    x.irradiance[0] = x.irradiance[1] = x.irradiance[2] = e;
    x.area = kPi * radius * radius;
    return x;
}

// ---- The area estimate: closed forms on shapes that cut the disc ----

// Photons of irradiance e on the quad o + [0,1] u + [0,1] v, facing n, arriving against it.
std::vector<Photon> QuadPhotons(const Vec3 &o, const Vec3 &u, const Vec3 &v, const Vec3 &n,
                                double e, uint64_t count, uint64_t seed) {
    const double area = Length(Cross(Vec3d(u), Vec3d(v)));
    const float w = float(e * area / double(count));
    Rng rng(seed, 0);
    Vec3 t1, t2;
    OrthonormalBasis(n, &t1, &t2);
    std::vector<Photon> out(count);
    for (auto &p : out) {
        p.position = o + u * rng.Uniform() + v * rng.Uniform();
        p.normal = n;
        p.direction = Normalize(t1 * (rng.Uniform() - 0.5f) + t2 * (rng.Uniform() - 0.5f) - n);
        p.power = {w, w, w};
    }
    return out;
}

// Each site's deviation from the exact e in standard errors of its photon count: the photons
// a site accepts are Poisson with mean (photons per area) x (the area it accepts, from its
// samples); the sample count adds ~2 samples of its own (stratified).
struct Deviation {
    double worst = 0, mean = 0;
    int sites = 0;
};
Deviation MeasureExact(const std::vector<LayerEstimate> &est, double e, double photonsPerArea,
                       double sampleArea, float r0, const std::function<bool(const Vec3 &)> &pick) {
    Deviation d;
    for (const auto &x : est) {
        if (!pick(x.Position())) continue;
        // The accepted area is unknown to the estimate's bytes; the disc's on-surface part is
        // at least a quarter (a right-angle corner) of pi r_0^2 here.
        const double covered = 0.25 * kPiD * r0 * r0;
        const double rel = std::sqrt(1 / (photonsPerArea * covered)) + 2 * sampleArea / covered;
        d.worst = std::max(d.worst, std::fabs(x.irradiance[0] / e - 1) / rel);
        d.mean += x.irradiance[0] / e;
        ++d.sites;
    }
    d.mean /= std::max(d.sites, 1);
    return d;
}

TEST(Layer0Area, UniformSquareIsExactAtEdgesAndCorners) {
    // 400k photons on the unit square, e = 8; samples at 512 per disc of r_0 = 0.05. Every site,
    // in the interior, along the edges and in the corners, is e within its noise; the paper's
    // disc estimate is e times the covered fraction (1/2 at an edge, 1/4 in a corner).
    const uint64_t n = 400000;
    const float r0 = 0.05f;
    const double e = 8, as = kPiD * r0 * r0 / 512;
    const auto photons = QuadPhotons({0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}, e, n, 3);
    const SampleSet samples = SquareSamples(1, as, 3);
    LayerBuildStats stats;
    const auto area = BuildLayer0(photons, samples, r0, LayerOptions(), &stats);
    const auto paper = BuildLayer0(photons, SampleSet(), r0, Paper(), nullptr);
    ASSERT_EQ(area.size(), paper.size());
    auto corner = [&](const Vec3 &p) {
        return std::min(p.x, 1 - p.x) < r0 / 2 && std::min(p.y, 1 - p.y) < r0 / 2;
    };
    auto edge = [&](const Vec3 &p) { return !Interior(p, 1, r0 / 2) && !corner(p); };
    auto all = [](const Vec3 &) { return true; };
    const Deviation dAll = MeasureExact(area, e, double(n), samples.area, r0, all);
    const Deviation dCorner = MeasureExact(area, e, double(n), samples.area, r0, corner);
    const Deviation dEdge = MeasureExact(area, e, double(n), samples.area, r0, edge);
    const Deviation pCorner = MeasureExact(paper, e, double(n), samples.area, r0, corner);
    const Deviation pEdge = MeasureExact(paper, e, double(n), samples.area, r0, edge);
    std::printf("area: worst %.2f sigma over %d sites; mean at edges %.4f, in corners %.4f (%d)\n"
                "paper: mean at edges %.4f, in corners %.4f, worst %.1f sigma\n",
                dAll.worst, dAll.sites, dEdge.mean, dCorner.mean, dCorner.sites, pEdge.mean,
                pCorner.mean, pCorner.worst);
    for (float lo : {0.0f, 0.1f, 0.2f, 0.3f, 0.5f, 0.75f, 1.0f}) {
        const float hi = lo < 0.75f ? lo + 0.1f + (lo >= 0.3f ? 0.1f : 0) : (lo < 1 ? 1.0f : 10.0f);
        auto band = [&](const Vec3 &p) {
            const float d = std::min({p.x, 1 - p.x, p.y, 1 - p.y}) / r0;
            return d >= lo && d < hi;
        };
        const Deviation b = MeasureExact(area, e, double(n), samples.area, r0, band);
        std::printf("  distance to the edge %.2f..%.2f r0: mean %.4f over %d sites\n", lo, hi, b.mean,
                    b.sites);
    }
    EXPECT_GT(dCorner.sites, 8);
    EXPECT_LT(dAll.worst, 5.0) << "every site within 5 standard errors of e";
    // The means' noise: a site's own is ~2.5 % at an edge (half a disc of 3 140 photons), ~3.6 %
    // in a corner, and neighbouring sites share most photons: ~80 independent discs along the
    // edges, ~4 per corner, so 0.3 % and 1.8 %. Measured over five seeds (3..7): edges
    // -0.34 % +- 0.2 % (8x the samples: the same), corners -0.9 % +- 1.1 %.
    EXPECT_NEAR(dEdge.mean, 1, 0.01);
    EXPECT_NEAR(dCorner.mean, 1, 0.05);
    EXPECT_LT(pEdge.mean, 0.85) << "the paper estimate loses the disc beyond the edge";
    EXPECT_LT(pCorner.mean, 0.6);
    EXPECT_GT(pCorner.worst, 10.0);
    EXPECT_EQ(stats.sitesWithoutArea, 0u);
    EXPECT_EQ(stats.samples, samples.samples.size());
}

TEST(Layer0Area, AdaptiveRadiusKeepsTheEdgeOfASpotSharp) {
    // The unit square lit at e = 20 left of x = 0.5 and e = 1 right of it (photons of one power:
    // 400k left, 20k right), r_0 = 0.05. A dim site 0.55..0.95 r_0 from the edge holds a segment
    // of the bright side in its r_0 disc (7 % of it at 0.75 r_0: about 2.4 e); its r_0 / 2 disc
    // holds none, and the photons there fall ~6 standard deviations short of the share the
    // samples give it (at 0.75 r_0), so the adaptive radius takes that disc: e within its noise
    // (~78 photons and 128 samples a disc: ~12 % a site, ~1.5 % over the band's ~65 discs).
    // Away from the edge (> 1.1 r_0) the field is even and the radius stays r_0: the same bytes
    // as the fixed radius but for the test's false alarms (3 standard deviations: well under
    // 1 % of sites).
    const float r0 = 0.05f;
    const double as = kPiD * r0 * r0 / 512;
    std::vector<Photon> photons =
        QuadPhotons({0, 0, 0}, {0.5f, 0, 0}, {0, 1, 0}, {0, 0, 1}, 20, 400000, 21);
    const auto dim = QuadPhotons({0.5f, 0, 0}, {0.5f, 0, 0}, {0, 1, 0}, {0, 0, 1}, 1, 20000, 22);
    photons.insert(photons.end(), dim.begin(), dim.end());
    const SampleSet samples = SquareSamples(1, as, 23);
    LayerOptions fixedRadius;
    fixedRadius.adaptiveConfidence = 0;
    const auto adaptive = BuildLayer0(photons, samples, r0, LayerOptions(), nullptr);
    const auto fixed = BuildLayer0(photons, samples, r0, fixedRadius, nullptr);
    ASSERT_EQ(adaptive.size(), fixed.size());
    double sumAdaptive = 0, sumFixed = 0;
    int band = 0, even = 0, same = 0;
    for (size_t j = 0; j < fixed.size(); ++j) {
        const Vec3 p = fixed[j].Position();
        ASSERT_EQ(std::memcmp(fixed[j].position, adaptive[j].position, sizeof(float) * 3), 0);
        if (!Interior(p, 1, 1.1f * r0)) continue;  // the square's own edges
        const float d = (p.x - 0.5f) / r0;
        if (d > 0.55f && d < 0.95f) {
            sumAdaptive += adaptive[j].irradiance[0];
            sumFixed += fixed[j].irradiance[0];
            ++band;
        } else if (std::fabs(d) > 1.1f) {
            ++even;
            same += std::memcmp(&adaptive[j], &fixed[j], sizeof(LayerEstimate)) == 0;
        }
    }
    const double meanAdaptive = sumAdaptive / band, meanFixed = sumFixed / band;
    std::printf("dim side 0.55..0.95 r0 from the edge (%d sites): adaptive %.4f, fixed %.4f; "
                "even field: %d of %d sites unchanged\n",
                band, meanAdaptive, meanFixed, same, even);
    ASSERT_GT(band, 60);
    EXPECT_GT(meanFixed, 1.8) << "the fixed disc reaches across the edge";
    // Nearer 0.95 r_0 the segment is small (1.13 e at 0.95 r_0) and the test may not see it:
    // at least nine tenths of the band's excess must go, and nothing may be overcorrected.
    EXPECT_LT(meanAdaptive - 1, 0.1 * (meanFixed - 1));
    EXPECT_GT(meanAdaptive, 0.95);
    EXPECT_GT(same, int(0.99 * even));
}

TEST(Layer0Area, VoronoiAreasPartitionTheSampledArea) {
    const float r0 = 0.05f;
    const double as = kPiD * r0 * r0 / 512;
    const auto photons = QuadPhotons({0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}, 1, 100000, 4);
    const SampleSet samples = SquareSamples(1, as, 4);
    LayerBuildStats stats;
    const auto est = BuildLayer0(photons, samples, r0, LayerOptions(), &stats);
    double sum = 0, smallest = 1;
    for (const auto &x : est) sum += x.area, smallest = std::min<double>(smallest, x.area);
    EXPECT_EQ(stats.unassignedSamples, 0u);
    EXPECT_NEAR(sum, 1.0, 1e-5) << "every sample in one cell: the cells tile the square";
    // Sites are r_0 / 4 apart: a cell holds ~16 / (512 / pi) ... ~6 samples, never none here.
    EXPECT_GT(smallest, 0);
    std::printf("%zu sites, areas sum to %.6f, smallest %.3g (%.1f samples)\n", est.size(), sum,
                smallest, smallest / samples.area);
}

TEST(Layer0Area, ThinSlabNarrowerThanTheRadius) {
    // The top of a closed slab 0.4 r_0 wide and 0.2 r_0 thick, lit uniformly from above (e = 5):
    // the photons land on the top face only. The emitter writes one sample record per side that
    // photons reach: up on the top, down on the bottom, sideways on the sides -- the inside of
    // the slab is not reached. Every top site is e. The paper estimate is e times the strip's
    // share of the disc; samples that stood for both sides (the inner face of the bottom, facing
    // up, 0.2 r_0 below) would halve it.
    const float r0 = 0.05f, w = 0.4f * r0, t = 0.2f * r0;
    const double e = 5, as = kPiD * r0 * r0 / 512;
    const uint64_t n = 200000;
    const auto photons = QuadPhotons({0, 0, 0}, {1, 0, 0}, {0, w, 0}, {0, 0, 1}, e, n, 5);
    SampleSet reached;
    reached.area = as;
    for (const auto &part :
         {GridSamples({0, 0, 0}, {1, 0, 0}, {0, w, 0}, {0, 0, 1}, as, 1),       // top
          GridSamples({0, 0, -t}, {1, 0, 0}, {0, w, 0}, {0, 0, -1}, as, 2),     // bottom
          GridSamples({0, 0, -t}, {1, 0, 0}, {0, 0, t}, {0, -1, 0}, as, 3),     // side y = 0
          GridSamples({0, w, -t}, {1, 0, 0}, {0, 0, t}, {0, 1, 0}, as, 4)})     // side y = w
        reached.samples.insert(reached.samples.end(), part.begin(), part.end());
    SampleSet twoSided = reached;
    const auto inner = GridSamples({0, 0, -t}, {1, 0, 0}, {0, w, 0}, {0, 0, 1}, as, 5);
    twoSided.samples.insert(twoSided.samples.end(), inner.begin(), inner.end());
    const auto area = BuildLayer0(photons, reached, r0, LayerOptions(), nullptr);
    const auto paper = BuildLayer0(photons, SampleSet(), r0, Paper(), nullptr);
    const auto both = BuildLayer0(photons, twoSided, r0, LayerOptions(), nullptr);
    auto all = [](const Vec3 &) { return true; };
    const double perArea = double(n) / (w * 1.0);
    // The strip is ~0.4 r_0 x 2 r_0 inside a disc: its share is ~0.25 of pi r_0^2 (MeasureExact's).
    const Deviation d = MeasureExact(area, e, perArea, as, r0, all);
    const Deviation p = MeasureExact(paper, e, perArea, as, r0, all);
    const Deviation b = MeasureExact(both, e, perArea, as, r0, all);
    std::printf("slab: area worst %.2f sigma, mean %.4f over %d sites; paper mean %.4f; "
                "two-sided samples mean %.4f\n",
                d.worst, d.mean, d.sites, p.mean, b.mean);
    ASSERT_GT(d.sites, 100);
    EXPECT_LT(d.worst, 5.0);
    EXPECT_NEAR(d.mean, 1, 0.005);
    EXPECT_LT(p.mean, 0.35);
    // Samples of the inner face would have halved it, but that face is a parallel sheet 0.2 r_0
    // below the top: the sheet test (OnSameSheet) keeps it out as well.
    EXPECT_NEAR(b.mean, 1, 0.005);
}

TEST(Layer0Area, ParallelSheetsKeepTheirOwnLight) {
    // A picture (the square [0.3, 0.7]^2, e = 6 on its front) hangs 0.2 r_0 in front of a wall
    // (the unit square, e = 6 but 0 behind the picture, in its shadow), both facing +z. Sites
    // on the picture are e: the wall behind it is another sheet (without the sheet test they
    // counted its samples).
    const float r0 = 0.05f, gap = 0.2f * r0;
    const double e = 6, as = kPiD * r0 * r0 / 512;
    auto behind = [](const Vec3 &p) { return p.x > 0.3f && p.x < 0.7f && p.y > 0.3f && p.y < 0.7f; };
    auto picture = QuadPhotons({0.3f, 0.3f, gap}, {0.4f, 0, 0}, {0, 0.4f, 0}, {0, 0, 1}, e,
                               64000, 11);
    std::vector<Photon> photons;
    for (const Photon &p : QuadPhotons({0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}, e, 400000, 12))
        if (!behind(p.position)) photons.push_back(p);
    photons.insert(photons.end(), picture.begin(), picture.end());
    SampleSet samples = SquareSamples(1, as, 13);
    const auto front = GridSamples({0.3f, 0.3f, gap}, {0.4f, 0, 0}, {0, 0.4f, 0}, {0, 0, 1}, as, 14);
    samples.samples.insert(samples.samples.end(), front.begin(), front.end());
    const auto est = BuildLayer0(photons, samples, r0, LayerOptions(), nullptr);
    const double perArea = 400000;
    auto onPicture = [&](const Vec3 &p) { return p.z > 0.5f * gap; };
    const Deviation d = MeasureExact(est, e, perArea, as, r0, onPicture);
    std::printf("picture: mean %.4f, worst %.2f sigma over %d sites\n", d.mean, d.worst, d.sites);
    ASSERT_GT(d.sites, 100);
    EXPECT_NEAR(d.mean, 1, 0.01);
    EXPECT_LT(d.worst, 5.0);
}

TEST(Layer0Area, CylinderCutByTheNormalTest) {
    // A cylinder of radius r_0 (64 flat facets, as a mesh), lit uniformly on its outside (e = 3):
    // facets beyond ~26 degrees fail the normal test, so a disc keeps a band ~0.87 r_0 wide
    // around its axis... the area estimate divides by exactly that band's samples.
    const float r0 = 0.05f, rho = r0, len = 0.6f;
    const double e = 3, as = kPiD * r0 * r0 / 512;
    const int facets = 64;
    std::vector<Photon> photons;
    SampleSet samples;
    samples.area = as;
    const uint64_t perFacet = 4000;
    for (int k = 0; k < facets; ++k) {
        const double a0 = 2 * kPiD * k / facets, a1 = 2 * kPiD * (k + 1) / facets;
        const Vec3 p0(float(rho * std::cos(a0)), 0, float(rho * std::sin(a0)));
        const Vec3 p1(float(rho * std::cos(a1)), 0, float(rho * std::sin(a1)));
        const Vec3 n = Normalize(Cross(p1 - p0, Vec3(0, -1, 0)));  // outward
        const auto ph = QuadPhotons(p0, p1 - p0, {0, len, 0}, n, e, perFacet, 100 + k);
        photons.insert(photons.end(), ph.begin(), ph.end());
        const auto sm = GridSamples(p0, p1 - p0, {0, len, 0}, n, as, 200 + k);
        samples.samples.insert(samples.samples.end(), sm.begin(), sm.end());
    }
    const double facetArea = Length(Vec3d(rho * (std::cos(2 * kPiD / facets) - 1), 0,
                                          rho * std::sin(2 * kPiD / facets))) * len;
    const double perArea = double(perFacet) / facetArea;
    const auto area = BuildLayer0(photons, samples, r0, LayerOptions(), nullptr);
    const auto paper = BuildLayer0(photons, SampleSet(), r0, Paper(), nullptr);
    auto all = [](const Vec3 &) { return true; };
    const Deviation d = MeasureExact(area, e, perArea, as, r0, all);
    const Deviation p = MeasureExact(paper, e, perArea, as, r0, all);
    std::printf("cylinder: area worst %.2f sigma, mean %.4f over %d sites; paper mean %.4f\n",
                d.worst, d.mean, d.sites, p.mean);
    ASSERT_GT(d.sites, 100);
    EXPECT_LT(d.worst, 5.0);
    EXPECT_NEAR(d.mean, 1, 0.005);
    EXPECT_LT(p.mean, 0.6);
}

TEST(Layer0Area, CornerKeepsEachWallItsOwnValue) {
    // Floor (e = 1) and wall (e = 10) meeting along the y axis: near the corner each site is its
    // own surface's value (the normal test keeps them apart, the samples measure the half disc).
    const float r0 = 0.05f;
    const double as = kPiD * r0 * r0 / 512;
    const uint64_t n = 150000;
    auto photons = QuadPhotons({0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}, 1, n, 6);
    const auto wall = QuadPhotons({0, 0, 0}, {0, 1, 0}, {0, 0, 1}, {1, 0, 0}, 10, n, 7);
    photons.insert(photons.end(), wall.begin(), wall.end());
    SampleSet samples;
    samples.area = as;
    for (const auto &part : {GridSamples({0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}, as, 1),
                             GridSamples({0, 0, 0}, {0, 1, 0}, {0, 0, 1}, {1, 0, 0}, as, 2)})
        samples.samples.insert(samples.samples.end(), part.begin(), part.end());
    const auto est = BuildLayer0(photons, samples, r0, LayerOptions(), nullptr);
    const auto paper = BuildLayer0(photons, SampleSet(), r0, Paper(), nullptr);
    for (int floor = 0; floor < 2; ++floor) {
        const double e = floor ? 1 : 10;
        std::vector<LayerEstimate> mine, theirs;
        for (size_t k = 0; k < est.size(); ++k) {
            const Vec3 q = est[k].Position();
            const bool onFloor = est[k].Normal().z > 0.5f;
            const float toCorner = onFloor ? q.x : q.z;
            if (onFloor == bool(floor) && toCorner < r0 / 2 && q.y > r0 && q.y < 1 - r0) {
                mine.push_back(est[k]);
                theirs.push_back(paper[k]);
            }
        }
        auto all = [](const Vec3 &) { return true; };
        const Deviation d = MeasureExact(mine, e, double(n), as, r0, all);
        const Deviation p = MeasureExact(theirs, e, double(n), as, r0, all);
        std::printf("%s near the corner: area mean %.4f worst %.2f sigma (%d sites), paper %.4f\n",
                    floor ? "floor" : "wall", d.mean, d.worst, d.sites, p.mean);
        ASSERT_GT(d.sites, 20);
        EXPECT_LT(d.worst, 5.0);
        EXPECT_NEAR(d.mean, 1, 0.01);
        EXPECT_LT(p.mean, 0.8);
    }
}

TEST(LayerKArea, WeightsUndoTheCrowdingOfSites) {
    // A new disc of radius 1 around a site at the origin (E = 2, no area of its own): its left
    // half holds 40 small parents (E = 1, area 0.01 each), its right half 4 large ones (E = 3,
    // area 0.1 each) -- equal areas, so the surface's mean is 2. The plain mean of the paper is
    // pulled to the crowded side: (40 + 12 + 2) / 45 = 1.2.
    std::vector<LayerEstimate> est = {Estimate({0, 0, 0}, 2, 0.5f)};
    est[0].area = 0;
    Rng rng(3, 3);
    for (int i = 0; i < 44; ++i) {
        const bool left = i < 40;
        float x, y;
        do {
            x = (left ? -0.45f : 0.05f) + 0.4f * rng.Uniform();
            y = -0.45f + 0.9f * rng.Uniform();
        } while (x * x + y * y > 0.2f);
        est.push_back(Estimate({x, y, 0}, left ? 1 : 3, 0.5f));
        est.back().area = left ? 0.01f : 0.1f;
    }
    for (LayerEstimateKind kind : {LayerEstimateKind::kArea, LayerEstimateKind::kPaper}) {
        std::string path = testing::TempPath("crowd.mglayer");
        WriteLayerFile(path, HeaderFor(0.5f, 0, kind), est);
        IrradianceLayer parent(path);
        LayerOptions opt;
        opt.spacingFraction = 0;  // every estimate becomes a site
        auto next = BuildNextLayer(parent, 1.0f, opt, nullptr);
        bool found = false;
        for (const auto &x : next)
            if (LengthSquared(x.Position()) == 0) {
                found = true;
                EXPECT_NEAR(x.irradiance[0], kind == LayerEstimateKind::kArea ? 2.0 : 1.2, 1e-5)
                    << LayerEstimateKindName(kind);
            }
        EXPECT_TRUE(found);
    }
}

TEST(LayerKArea, UniformSquareChainStaysExactAtEdges) {
    // The chain over the uniformly lit square: every level's estimates stay e within noise,
    // edges and corners included, and each level's areas still tile the square. The paper's
    // chain carries its layer-0 edge deficit up (and its sites crowd the edges).
    const uint64_t n = 400000;
    const float r0 = 0.03f;
    const double e = 2, as = kPiD * r0 * r0 / 512;
    const auto photons = QuadPhotons({0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}, e, n, 9);
    const SampleSet samples = SquareSamples(1, as, 9);
    for (LayerEstimateKind kind : {LayerEstimateKind::kArea, LayerEstimateKind::kPaper}) {
        LayerOptions opt;
        opt.estimate = kind;
        std::string path = testing::TempPath("chain0.mglayer");
        WriteLayerFile(path, HeaderFor(r0, 0, kind),
                       BuildLayer0(photons, kind == LayerEstimateKind::kArea ? samples : SampleSet(),
                                   r0, opt, nullptr));
        // Layer-0 noise bounds every level's (a mean of layer-0 values); its worst site sees a
        // quarter disc.
        const double rel = 1 / std::sqrt(double(n) * 0.25 * kPiD * r0 * r0) + 2 * as / (0.25 * kPiD * r0 * r0);
        float r = r0;
        for (int level = 1; level <= 4; ++level) {
            IrradianceLayer parent(path);
            r *= 2;
            auto next = BuildNextLayer(parent, r, opt, nullptr);
            double worst = 0, sum = 0, edgeMean = 0;
            int edgeSites = 0;
            for (const auto &x : next) {
                worst = std::max(worst, std::fabs(x.irradiance[0] / e - 1) / rel);
                sum += x.area;
                if (!Interior(x.Position(), 1, r / 2)) edgeMean += x.irradiance[0] / e, ++edgeSites;
            }
            edgeMean /= std::max(edgeSites, 1);
            std::printf("%s level %d: %zu sites, worst %.2f sigma, edge mean %.4f, areas %.5f\n",
                        LayerEstimateKindName(kind), level, next.size(), worst, edgeMean, sum);
            if (kind == LayerEstimateKind::kArea) {
                EXPECT_LT(worst, 5.0) << "level " << level;
                EXPECT_NEAR(edgeMean, 1, 0.01) << "level " << level;
                EXPECT_NEAR(sum, 1.0, 1e-4) << "level " << level;
            } else {
                EXPECT_LT(edgeMean, 0.96) << "level " << level;
            }
            path = testing::TempPath("chain" + std::to_string(level) + ".mglayer");
            WriteLayerFile(path, HeaderFor(r, level, kind), next);
        }
    }
}

TEST(LayerK, UniformFieldKeepsItsValueExactly) {
    // A layer 0 whose every estimate is E: every later layer must be E too.
    Rng rng(9, 0);
    std::vector<LayerEstimate> est(5000);
    for (auto &x : est) {
        Vec3 p(rng.Uniform() * 2, rng.Uniform() * 2, 0);
        for (int a = 0; a < 3; ++a) x.position[a] = p[a];
        EncodeOct16({0, 0, 1}, x.normal);
        x.irradiance[0] = x.irradiance[1] = x.irradiance[2] = 3.25f;
        x.area = 1e-4f * float(1 + rng.NextU32() % 7);  // weights must not move a uniform field
    }
    std::string path = testing::TempPath("uniform_l0.mglayer");
    WriteLayerFile(path, HeaderFor(0.02f, 0), est);
    double total = 0;
    for (const auto &x : est) total += x.area;
    for (int level = 1; level <= 4; ++level) {
        IrradianceLayer parent(path);
        float r = parent.header().radius * 2;
        LayerBuildStats stats;
        auto next = BuildNextLayer(parent, r, LayerOptions(), &stats);
        ASSERT_FALSE(next.empty());
        double sum = 0;
        for (const auto &x : next) {
            ASSERT_FLOAT_EQ(x.irradiance[1], 3.25f);
            sum += x.area;
        }
        // Every parent's area goes to one site: the level's areas still sum to the total.
        EXPECT_NEAR(sum, total, 1e-5 * total) << "level " << level;
        EXPECT_EQ(stats.unassignedParents, 0u);
        path = testing::TempPath("uniform_l" + std::to_string(level) + ".mglayer");
        WriteLayerFile(path, HeaderFor(r, level), next);
    }
}

TEST(LayerK, UniformPhotonsStayWithinNoiseAcrossLevels) {
    const uint64_t n = 300000;
    const float side = 1, power = 2, r0 = 0.02f;
    auto est = BuildLayer0(UniformPlane(n, side, power, 5), SampleSet(), r0, Paper(), nullptr);
    std::string path = testing::TempPath("noise_l0.mglayer");
    WriteLayerFile(path, HeaderFor(r0, 0, LayerEstimateKind::kPaper), est);
    IrradianceLayer l0(path);
    auto l1 = BuildNextLayer(l0, 2 * r0, LayerOptions(), nullptr);
    const double e = power / (side * side);
    const double rel = 1 / std::sqrt(n * kPiD * r0 * r0);  // at most the layer-0 noise
    for (const auto &x : l1)
        if (Interior(x.Position(), side, 3 * r0)) {
            EXPECT_NEAR(x.irradiance[0] / e, 1, 5 * rel);
        }
}

TEST(Pruning, SitesAreSpacedAndCoverEveryCandidate) {
    Rng rng(11, 0);
    const int n = 3000;
    const float spacing = 0.05f, thr = 0.9f;
    std::vector<Vec3> pos(n), nrm(n);
    const Vec3 choices[3] = {{0, 0, 1}, {0, 0, -1}, Normalize(Vec3(0, 0.3f, 1))};
    for (int i = 0; i < n; ++i) {
        pos[i] = {rng.Uniform(), rng.Uniform(), rng.Uniform() * 0.1f};
        nrm[i] = choices[rng.NextU32() % 3];
    }
    auto all = [&](uint32_t, auto &&f) {
        for (uint32_t j = 0; j < uint32_t(n); ++j) f(j);
    };
    auto sites = PruneSites(pos, nrm, spacing, thr, all);
    std::vector<char> isSite(n, 0);
    for (uint32_t s : sites) isSite[s] = 1;
    for (size_t a = 0; a < sites.size(); ++a)
        for (size_t b = a + 1; b < sites.size(); ++b) {
            const uint32_t i = sites[a], j = sites[b];
            bool related = Dot(nrm[i], nrm[j]) >= thr;
            EXPECT_FALSE(related && Length(pos[i] - pos[j]) <= spacing) << i << " " << j;
        }
    for (int c = 0; c < n; ++c) {
        if (isSite[c]) continue;
        bool covered = false;
        for (uint32_t s : sites)
            covered |= Length(pos[s] - pos[c]) <= spacing && Dot(nrm[s], nrm[c]) >= thr;
        EXPECT_TRUE(covered) << "candidate " << c;
    }
}


TEST(LayerK, OnlyEstimatesFullyInsideTheDiscContribute) {
    // Around the site at the origin (E = 1) for a new disc of radius 1: one estimate of
    // radius 0.5 at distance 0.4 lies inside (0.4 + 0.5 <= 1, E = 3); one at 0.7 does not
    // (0.7 + 0.5 > 1, E = 100) although its centre is inside. The right mean is 2; a
    // centre-inside rule gives 34.7.
    std::vector<LayerEstimate> est = {Estimate({0, 0, 0}, 1, 0.5f), Estimate({0.4f, 0, 0}, 3, 0.5f),
                                      Estimate({0, 0.7f, 0}, 100, 0.5f)};
    std::string path = testing::TempPath("contain.mglayer");
    WriteLayerFile(path, HeaderFor(0.5f, 0), est);
    IrradianceLayer parent(path);
    LayerOptions opt;
    opt.spacingFraction = 0;  // every estimate becomes a site
    auto next = BuildNextLayer(parent, 1.0f, opt, nullptr);
    ASSERT_EQ(next.size(), 3u);
    bool found = false;
    for (const auto &x : next)
        if (LengthSquared(x.Position()) == 0) {
            found = true;
            EXPECT_FLOAT_EQ(x.irradiance[0], 2.0f);
        }
    EXPECT_TRUE(found);
}

TEST(Layer0, PerpendicularWallsDoNotMix) {
    // Floor z = 0 (x > 0) with E = 1 and wall x = 0 (z > 0) with E = 10 meet along the y axis.
    Rng rng(21, 0);
    std::vector<Photon> photons;
    const int n = 100000;
    for (int i = 0; i < n; ++i) {
        Photon floor{{rng.Uniform(), rng.Uniform(), 0},
                     {0, 0, 1},
                     Normalize(Vec3(0.2f, 0.1f, -1)),
                     {1e-5f, 1e-5f, 1e-5f}};
        Photon wall{{0, rng.Uniform(), rng.Uniform()},
                    {1, 0, 0},
                    Normalize(Vec3(-1, 0.1f, 0.2f)),
                    {1e-4f, 1e-4f, 1e-4f}};
        photons.push_back(floor);
        photons.push_back(wall);
    }
    const float r0 = 0.05f;
    auto est = BuildLayer0(photons, SampleSet(), r0, Paper(), nullptr);
    // Reference: brute force over the photons of the site's own surface only.
    int nearCorner = 0;
    for (const auto &x : est) {
        Vec3 p = x.Position(), nx = x.Normal();
        if (std::min(p.x, p.z) > r0) continue;
        ++nearCorner;
        double sum = 0;
        for (const auto &ph : photons)
            if (Dot(ph.normal, nx) > 0.99f && Length(ph.position - p) <= r0) sum += ph.power.x;
        EXPECT_NEAR(x.irradiance[0], sum / (kPiD * r0 * r0), 1e-4 * sum / (kPiD * r0 * r0));
    }
    EXPECT_GT(nearCorner, 20);
}

std::string Slurp(const std::string &path) {
    std::ifstream f(path, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(f), {});
}

TEST(Layer, SameBytesForOneAndTwoThreads) {
    auto photons = UniformPlane(100000, 1, 1, 8);
    const SampleSet samples = SquareSamples(1, 1e-4, 8);
    for (int variant = 0; variant < 3; ++variant) {
        const bool edgeCorrection = variant == 1;
        SCOPED_TRACE(variant == 0 ? "area" : (edgeCorrection ? "paper, edge correction" : "paper"));
        std::string bytes[2];
        for (int t = 1; t <= 2; ++t) {
            LayerOptions opt = variant == 0 ? LayerOptions() : Paper();
            opt.threads = t;
            opt.edgeCorrection = edgeCorrection;
            std::string p0 = testing::TempPath("det0_" + std::to_string(t));
            WriteLayerFile(p0, HeaderFor(0.03f, 0, opt.estimate),
                           BuildLayer0(photons, samples, 0.03f, opt, nullptr));
            IrradianceLayer l0(p0);
            std::string p1 = testing::TempPath("det1_" + std::to_string(t));
            WriteLayerFile(p1, HeaderFor(0.06f, 1, opt.estimate),
                           BuildNextLayer(l0, 0.06f, opt, nullptr));
            bytes[t - 1] = Slurp(p0) + Slurp(p1);
        }
        ASSERT_GT(bytes[0].size(), 1000u);
        EXPECT_TRUE(bytes[0] == bytes[1]);
    }
}

// A photon file with varied density and orientation: a floor, a wall meeting it, a tilted
// panel and a dense spot on the floor; a few photons arrive on the back side.
std::string WriteVariedPhotonFile(const std::string &name, uint64_t n) {
    Rng rng(31, 0);
    std::vector<Photon> photons(n);
    const Vec3 tilted = Normalize(Vec3(0.3f, -0.2f, 1));
    for (uint64_t i = 0; i < n; ++i) {
        Photon &p = photons[i];
        float u = rng.Uniform(), v = rng.Uniform();
        switch (rng.NextU32() % 5) {
            case 0:
                p.position = {u, v, 0}, p.normal = {0, 0, 1};
                break;
            case 1:
                p.position = {0, u, v}, p.normal = {1, 0, 0};
                break;
            case 2:
                p.position = {0.5f + 0.03f * u, 0.5f + 0.03f * v, 0}, p.normal = {0, 0, 1};
                break;
            case 3:
                p.position = {0.5f + 0.3f * u, 0.2f + 0.5f * v, 0.3f + 0.09f * u - 0.06f * v};
                p.normal = tilted;
                break;
            default:
                p.position = {u, 0.4f * v, 0}, p.normal = {0, 0, 1};
                break;
        }
        Vec3 d = Normalize(Vec3(rng.Uniform() - 0.5f, rng.Uniform() - 0.5f, -1 - rng.Uniform()));
        // Travel against the normal (front side), one in eight on the back side.
        p.direction = Dot(d, p.normal) < 0 ? d : -d;
        if (rng.NextU32() % 8 == 0) p.direction = -p.direction;
        float w = 1.0f / float(n) * (0.5f + rng.Uniform());
        p.power = {w, 0.5f * w, 0.25f * w};
    }
    // Surface samples of the same surfaces, and of a ceiling no photon reached.
    const double as = 1.0 / 40000;
    std::vector<SurfaceSample> samples;
    for (const auto &part : {GridSamples({0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}, as, 1),
                             GridSamples({0, 0, 0}, {0, 1, 0}, {0, 0, 1}, {1, 0, 0}, as, 2),
                             GridSamples({0.5f, 0.2f, 0.3f}, {0.3f, 0, 0.09f}, {0, 0.5f, -0.06f},
                                         tilted, as, 3),
                             GridSamples({0, 0, 1}, {1, 0, 0}, {0, 1, 0}, {0, 0, -1}, as, 4)})
        samples.insert(samples.end(), part.begin(), part.end());
    PhotonHeader h;
    h.emittedCount = n;
    h.totalPower = {1, 1, 1};
    h.sceneBounds.Extend(Vec3(0, 0, 0));
    h.sceneBounds.Extend(Vec3(1, 1, 1));
    h.chunkPhotons = 4096;
    h.sampleArea = as;
    h.surfaceArea = as * double(samples.size());
    std::string path = testing::TempPath(name);
    PhotonWriter writer(path, h);
    for (uint64_t first = 0; first < n; first += h.chunkPhotons) {
        uint64_t count = std::min<uint64_t>(h.chunkPhotons, n - first);
        writer.WriteChunk(photons.data() + first, count, first, count);
    }
    for (size_t first = 0; first < samples.size(); first += 10000)
        writer.WriteSampleChunk(samples.data() + first, std::min<size_t>(10000, samples.size() - first));
    writer.Close();
    return path;
}

TEST(Layer0Partitioned, SameBytesAsTheInMemoryBuild) {
    // Small runs split every bucket across runs; small ranges make most sites' marks cross a
    // range boundary, so the halo's sites decide the result; the estimates are scattered from
    // the photon file, so the sums' order differs from the in-memory gather's.
    const uint64_t n = 120000;
    const std::string photonPath = WriteVariedPhotonFile("ooc_photons.mgph", n);
    PhotonHeader header;
    SampleSet samples;
    const std::vector<Photon> photons =
        ReadAllPhotons(photonPath, &header, nullptr, &samples.samples);
    samples.area = header.sampleArea;
    struct Case {
        float spacing, threshold;
        uint64_t rangePhotons;
        bool edgeCorrection;
        LayerEstimateKind estimate;
    };
    // The area estimate (its sample counts scattered in the same pass as the photons) and the
    // paper's: default spacing with ranges of about 3000 photons and of one bucket each;
    // spacing 1.5 r_0 with a looser normal threshold; paper with the edge correction (a second
    // scatter pass finds the extents).
    const auto area = LayerEstimateKind::kArea, paper = LayerEstimateKind::kPaper;
    for (const Case &c :
         {Case{-1, 0.9f, 3000, false, area}, Case{-1, 0.9f, 1, false, area},
          Case{1.5f, 0.5f, 3000, false, area}, Case{-1, 0.9f, 3000, false, paper},
          Case{1.5f, 0.5f, 3000, false, paper}, Case{-1, 0.9f, 3000, true, paper},
          Case{-1, 0.9f, 1, true, paper}}) {
        SCOPED_TRACE("spacing " + std::to_string(c.spacing) + " range " +
                     std::to_string(c.rangePhotons) + " edge correction " +
                     std::to_string(c.edgeCorrection) + " " + LayerEstimateKindName(c.estimate));
        LayerOptions opt;
        opt.spacingFraction = c.spacing;
        opt.normalThreshold = c.threshold;
        opt.edgeCorrection = c.edgeCorrection;
        opt.estimate = c.estimate;
        const float r0 = 0.04f;
        LayerBuildStats memStats, partStats;
        std::vector<LayerEstimate> mem = BuildLayer0(photons, samples, r0, opt, &memStats);
        PartitionOptions po;
        po.runPhotons = 7777;
        po.rangePhotons = c.rangePhotons;
        po.spillDirectory = ::testing::TempDir();
        PartitionStats ps;
        std::vector<LayerEstimate> part =
            BuildLayer0Partitioned({photonPath}, r0, opt, po, &partStats, &ps);
        EXPECT_EQ(ps.runs, (n + po.runPhotons - 1) / po.runPhotons);
        EXPECT_GT(ps.ranges, 20u);
        EXPECT_EQ(ps.loadedPhotons, n) << "each photon is read back once";
        EXPECT_GT(ps.haloSites, ps.ranges) << "ranges must carry earlier sites";
        EXPECT_EQ(partStats.candidates, n);
        ASSERT_GT(mem.size(), 300u);
        if (c.edgeCorrection || c.estimate == area) {
            // The option must reach both builds: the floor/wall edge makes it change estimates.
            LayerOptions plainOpt = opt;
            plainOpt.edgeCorrection = false;
            plainOpt.estimate = paper;
            std::vector<LayerEstimate> plain = BuildLayer0(photons, samples, r0, plainOpt, nullptr);
            ASSERT_EQ(plain.size(), mem.size());
            int changed = 0;
            for (size_t k = 0; k < mem.size(); ++k)
                changed += mem[k].irradiance[0] > plain[k].irradiance[0] * 1.05f;
            EXPECT_GT(changed, 50);
        }
        EXPECT_EQ(partStats.sites, memStats.sites);
        EXPECT_EQ(partStats.meanContributors, memStats.meanContributors);
        EXPECT_EQ(partStats.meanAcceptedSamples, memStats.meanAcceptedSamples);
        EXPECT_EQ(partStats.unassignedSamples, memStats.unassignedSamples);
        if (c.estimate == area) {
            EXPECT_EQ(memStats.samples, samples.samples.size());
            EXPECT_GT(memStats.unassignedSamples, 30000u) << "the unlit ceiling's samples";
        }
        // Bit-identical files, and the estimates already in the same order before the writer
        // sorts them.
        ASSERT_EQ(part.size(), mem.size());
        EXPECT_EQ(std::memcmp(part.data(), mem.data(), mem.size() * sizeof(LayerEstimate)), 0);
        const std::string a = testing::TempPath("ooc_mem.mglayer"),
                          b = testing::TempPath("ooc_part.mglayer");
        WriteLayerFile(a, HeaderFor(r0, 0, c.estimate), mem);
        WriteLayerFile(b, HeaderFor(r0, 0, c.estimate), part);
        const std::string bytesA = Slurp(a), bytesB = Slurp(b);
        ASSERT_GT(bytesA.size(), 1000u);
        EXPECT_TRUE(bytesA == bytesB);
    }
}

TEST(Layer0Partitioned, BudgetSizesRunsAndRanges) {
    // 256 MiB with 40 MiB held and 10^7 photons: 256 - 40 - 1.2 (site bits) - 16 MiB fixed,
    // three quarters of the rest for the runs (64 B a photon) and ranges (128 B a photon).
    const uint64_t mib = 1 << 20, n = 10000000;
    PartitionOptions po = PartitionOptionsForBudget(256 * mib, 40 * mib, n);
    const double usable = (256.0 * mib - 40.0 * mib - n / 8.0 - 16.0 * mib) * 0.75;
    EXPECT_NEAR(double(po.runPhotons), usable / kRunBytesPerPhoton, 2);
    EXPECT_NEAR(double(po.rangePhotons), usable / kRangeBytesPerPhoton, 2);
    EXPECT_THROW(PartitionOptionsForBudget(50 * mib, 40 * mib, n), std::invalid_argument);
}

}  // namespace
}  // namespace mg
