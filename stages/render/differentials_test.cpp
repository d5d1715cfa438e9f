// Tests of the final-gather differentials and directions against closed-form truths and
// independent computations (finite differences of real rays, least squares by construction).
#include "stages/render/differentials.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <limits>
#include <vector>

#include "stages/core/math.h"
#include "stages/core/rng.h"
#include "stages/core/sampling.h"
#include "stages/render/gather_directions.h"

namespace mg {
namespace {

Vec3 RandomUnit(Rng &rng) { return UniformSphere(rng.Uniform(), rng.Uniform()); }

Vec3 RandomVec(Rng &rng, float scale) {
    return Vec3(rng.Uniform() * 2 - 1, rng.Uniform() * 2 - 1, rng.Uniform() * 2 - 1) * scale;
}

// FootprintFormula Tests
TEST(FootprintFormula, NamesRoundTripAndUnknownNamesFail) {
    for (FootprintFormula f : {FootprintFormula::kPaper, FootprintFormula::kSolidAngle}) {
        FootprintFormula parsed = f == FootprintFormula::kPaper ? FootprintFormula::kSolidAngle
                                                                : FootprintFormula::kPaper;
        ASSERT_TRUE(ParseFootprintFormula(FootprintFormulaName(f), &parsed));
        EXPECT_EQ(parsed, f);
    }
    EXPECT_STREQ(FootprintFormulaName(FootprintFormula::kPaper), "paper");
    EXPECT_STREQ(FootprintFormulaName(FootprintFormula::kSolidAngle), "solid-angle");
    FootprintFormula untouched = FootprintFormula::kPaper;
    for (const char *bad : {"", "Paper", "solid_angle", "solidangle", "paper "}) {
        EXPECT_FALSE(ParseFootprintFormula(bad, &untouched)) << bad;
        EXPECT_EQ(untouched, FootprintFormula::kPaper);
    }
}

// Initial Differential Tests
TEST(InitialDifferentials, BetaMatchesClosedForms) {
    // paper: sqrt(2/200)/0.5 = 0.2; solid-angle: 1/sqrt(200·0.5) = 0.1.
    EXPECT_NEAR(InitialGatherBeta(FootprintFormula::kPaper, 200, 0.5f), 0.2f, 1e-7f);
    EXPECT_NEAR(InitialGatherBeta(FootprintFormula::kSolidAngle, 200, 0.5f), 0.1f, 1e-7f);
    EXPECT_NEAR(InitialGatherBeta(FootprintFormula::kPaper, 50, 1.0f), 0.2f, 1e-7f);
    EXPECT_NEAR(InitialGatherBeta(FootprintFormula::kSolidAngle, 800, 0.02f), 0.25f, 1e-7f);
}

TEST(InitialDifferentials, OrthogonalToDirectionWithLengthBeta) {
    Rng rng(11, 0);
    for (int i = 0; i < 1000; ++i) {
        Vec3 d = RandomUnit(rng);
        float c = rng.Uniform();
        for (FootprintFormula f : {FootprintFormula::kPaper, FootprintFormula::kSolidAngle}) {
            float beta = InitialGatherBeta(f, 200, c);
            RayDifferential rd = InitialGatherDifferential(f, 200, d, c);
            EXPECT_EQ(rd.dPdu, Vec3());
            EXPECT_EQ(rd.dPdv, Vec3());
            EXPECT_NEAR(Length(rd.dDdu), beta, 1e-5f * beta);
            EXPECT_NEAR(Length(rd.dDdv), beta, 1e-5f * beta);
            EXPECT_NEAR(Dot(rd.dDdu, d), 0.0f, 1e-5f * beta);
            EXPECT_NEAR(Dot(rd.dDdv, d), 0.0f, 1e-5f * beta);
            EXPECT_NEAR(Dot(rd.dDdu, rd.dDdv), 0.0f, 1e-5f * beta * beta);
        }
    }
}

// Hemisphere Coverage Tests
// Each ray's direction footprint is the disc α ∂D/∂u + β ∂D/∂v, α² + β² ≤ 1, on the unit sphere:
// solid angle π‖∂D/∂u × ∂D/∂v‖ = π β². S = Σ_j π β_j² over the M rays of one shading point.
// Cosine sampling, pdf p = μ/π (μ = cos θ), m = max(μ, c), c = kMinGatherCos:
//   solid-angle: π β² = π/(M m), E[S] = M ∫ p π/(M m) dω = 2π ∫₀¹ μ/m dμ = 2π (1 − c/2);
//     without the clamp exactly 2π: π β² = 1/(M p) is the importance-sampling estimate of ∫dω.
//   paper: π β² = 2π/(M m²), E[S] = 4π ∫₀¹ μ/m² dμ = 4π (ln(1/c) + 1/2), i.e. 2 ln(1/c) + 1
//     times 2π (14.8 for c = 1e-3). It diverges as c → 0; even at the pole the paper's disc has
//     twice the solid angle a cosine-sampled ray owns (2/cos θ times in general).
// Stratification into equal-probability strata does not change E[S] and cannot increase its
// variance beyond the i.i.d. value M Var(X), X = π β² of one ray, so the tolerances below use
//   solid-angle: M² E[X²] = 2π² (ln(1/c) + 1/2),   paper: M² E[X²] = 8π² (1/c² − 1/2).
// The paper's 1/c² makes its full coverage slow to estimate (its variance is carried by
// rays within a few c of the horizon), so its bulk (μ ≥ 0.1, E = 4π ln 10, M² E[X²] =
// 4π² (1/0.1² − 1)) is checked tightly as well.
struct CoverageTruth {
    double mean, varTimesM;  // E[S], and M Var(S) for i.i.d. rays (an upper bound)
};

CoverageTruth SolidAngleTruth(double c) {
    double mean = 2 * kPiD * (1 - c / 2);
    return {mean, 2 * kPiD * kPiD * (std::log(1 / c) + 0.5) - mean * mean};
}
CoverageTruth PaperTruth(double c) {
    double mean = 4 * kPiD * (std::log(1 / c) + 0.5);
    return {mean, 8 * kPiD * kPiD * (1 / (c * c) - 0.5) - mean * mean};
}
CoverageTruth PaperBulkTruth(double mu0) {
    double mean = 4 * kPiD * std::log(1 / mu0);
    return {mean, 4 * kPiD * kPiD * (1 / (mu0 * mu0) - 1) - mean * mean};
}

TEST(Coverage, TruthsMatchQuadratureOfBeta) {
    // The closed forms above against a direct quadrature of the code's β over μ (midpoint rule
    // on a log grid, fine enough to resolve the clamp): E[S] = ∫₀¹ 2μ M π β(μ)² dμ.
    for (FootprintFormula f : {FootprintFormula::kPaper, FootprintFormula::kSolidAngle}) {
        const int M = 200;
        double sum = 0;
        const int n = 200000;
        const double lo = std::log(1e-9);
        for (int i = 0; i < n; ++i) {
            double x0 = std::exp(lo + (0 - lo) * i / n), x1 = std::exp(lo + (0 - lo) * (i + 1) / n);
            double mu = 0.5 * (x0 + x1);
            double beta = InitialGatherBeta(f, M, float(mu));
            sum += 2 * mu * M * kPiD * beta * beta * (x1 - x0);
        }
        double truth = f == FootprintFormula::kPaper ? PaperTruth(kMinGatherCos).mean
                                                     : SolidAngleTruth(kMinGatherCos).mean;
        EXPECT_NEAR(sum, truth, 2e-4 * truth) << FootprintFormulaName(f);
    }
}

TEST(Coverage, StratifiedRaysCoverTheHemisphere) {
    const double c = kMinGatherCos, mu0 = 0.1;
    const CoverageTruth solid = SolidAngleTruth(c), paper = PaperTruth(c),
                        bulk = PaperBulkTruth(mu0);
    const double kRays = 4e6;  // per M
    for (int M : {50, 200, 800, 1800}) {
        const int trials = int(kRays / M);
        Rng rng(2024, uint64_t(M));
        std::vector<Vec3> dirs;
        std::vector<float> cosTheta;
        double sumSolid = 0, sumPaper = 0, sumBulk = 0;
        for (int k = 0; k < trials; ++k) {
            Vec3 n = RandomUnit(rng);
            GatherDirections(n, M, rng, &dirs, &cosTheta);
            double s = 0, p = 0, b = 0;
            for (int j = 0; j < M; ++j) {
                RayDifferential rs = InitialGatherDifferential(FootprintFormula::kSolidAngle, M,
                                                               dirs[j], cosTheta[j]);
                RayDifferential rp =
                    InitialGatherDifferential(FootprintFormula::kPaper, M, dirs[j], cosTheta[j]);
                double as = kPiD * Length(Cross(Vec3d(rs.dDdu), Vec3d(rs.dDdv)));
                double ap = kPiD * Length(Cross(Vec3d(rp.dDdu), Vec3d(rp.dDdv)));
                s += as;
                p += ap;
                if (cosTheta[j] >= mu0) b += ap;
            }
            sumSolid += s;
            sumPaper += p;
            sumBulk += b;
        }
        const double meanSolid = sumSolid / trials, meanPaper = sumPaper / trials,
                     meanBulk = sumBulk / trials;
        auto tol = [&](const CoverageTruth &t) { return 4 * std::sqrt(t.varTimesM / M / trials); };
        std::printf(
            "M=%4d trials=%6d  solid-angle: %.5f sr = %.5f x 2pi (expected %.5f +- %.5f)  "
            "paper: %.3f sr = %.3f x 2pi (expected %.3f +- %.3f)  paper mu>=0.1: %.4f (%.4f)\n",
            M, trials, meanSolid, meanSolid / (2 * kPiD), solid.mean, tol(solid), meanPaper,
            meanPaper / (2 * kPiD), paper.mean, tol(paper), meanBulk, bulk.mean);
        EXPECT_NEAR(meanSolid, solid.mean, tol(solid)) << "M=" << M;
        EXPECT_NEAR(meanPaper, paper.mean, tol(paper)) << "M=" << M;
        EXPECT_NEAR(meanBulk, bulk.mean, tol(bulk)) << "M=" << M;
        // The tolerances must be tight enough to tell the formulas apart and to see the clamp.
        ASSERT_LT(tol(solid), 0.01 * solid.mean);
        ASSERT_LT(tol(bulk), 0.01 * bulk.mean);
        ASSERT_LT(tol(paper), 0.25 * paper.mean);
    }
}

// Transfer Tests
struct RayD {
    Vec3d o, d;
};

// Ray parameter of the hit of o + s d with the plane through p0 with normal n.
double HitParameter(const RayD &r, const Vec3d &p0, const Vec3d &n) {
    return Dot(p0 - r.o, n) / Dot(r.d, n);
}
Vec3d HitPoint(const RayD &r, const Vec3d &p0, const Vec3d &n) {
    return r.o + r.d * HitParameter(r, p0, n);
}

// Central differences of the hit point of the perturbed rays ray(±ε), with the truncation error
// estimated from ε and ε/2 (Richardson: the O(ε²) error of the ε/2 estimate is a third of their
// difference). Returns the ε/2 estimate; *err is its error bound (the full difference).
template <typename MakeRay>
Vec3d FiniteDifference(const MakeRay &makeRay, const Vec3d &p0, const Vec3d &n, double eps,
                       double *err) {
    auto fd = [&](double e) {
        return (HitPoint(makeRay(e), p0, n) - HitPoint(makeRay(-e), p0, n)) / (2 * e);
    };
    Vec3d coarse = fd(eps), fine = fd(eps / 2);
    *err = Length(coarse - fine);
    return fine;
}

// The code works in float in and out: allow its output rounding on top of the truncation error.
double FloatSlack(double scale) { return 8 * std::numeric_limits<float>::epsilon() * scale; }

TEST(Transfer, ClosedFormTiltedPlane) {
    // D = −z from height t onto a plane tilted by φ about y: ∂P = tβ (1, 0, −tan φ), ‖∂P‖ = tβ/cos
    // φ.
    const float t = 3, beta = 0.25f;
    for (float phi : {0.0f, 0.3f, 1.0f, 1.4f}) {
        Vec3 n(std::sin(phi), 0, std::cos(phi));
        Vec3 dP = TransferDirectionDifferential(Vec3(0, 0, -1), t, n, Vec3(beta, 0, 0));
        EXPECT_NEAR(dP.x, t * beta, 1e-5f);
        EXPECT_NEAR(dP.y, 0, 1e-6f);
        EXPECT_NEAR(dP.z, -t * beta * std::tan(phi), 1e-5f * (1 + std::tan(phi)));
        // The normal's orientation does not matter.
        Vec3 dQ = TransferDirectionDifferential(Vec3(0, 0, -1), t, -n * 7.0f, Vec3(beta, 0, 0));
        EXPECT_NEAR(Length(dQ - dP), 0, 1e-5f * Length(dP));
    }
}

TEST(Transfer, GatherRayMatchesFiniteDifferencesOfNormalisedRays) {
    Rng rng(5, 1);
    const double eps = 1e-3;
    for (int i = 0; i < 500; ++i) {
        Vec3 o = RandomVec(rng, 10), d = RandomUnit(rng), n = RandomUnit(rng);
        if (std::fabs(Dot(d, n)) < 0.15f) continue;  // grazing is tested on its own
        float t = 0.1f + 5 * rng.Uniform();
        RayDifferential rd = InitialGatherDifferential(FootprintFormula::kSolidAngle, 50, d,
                                                       0.05f + 0.95f * rng.Uniform());
        const Vec3d p0 = Vec3d(o) + Vec3d(d) * double(t);
        RayDifferential moved = rd;
        TransferDifferential(d, t, n, &moved);
        // With ∂P = 0 the general transfer is the plain one.
        Vec3 plainU = TransferDirectionDifferential(d, t, n, rd.dDdu);
        EXPECT_NEAR(Length(plainU - moved.dPdu), 0, 1e-6f * Length(plainU));
        for (int axis = 0; axis < 2; ++axis) {
            const Vec3d dD(axis == 0 ? rd.dDdu : rd.dDdv);
            auto makeRay = [&](double e) { return RayD{Vec3d(o), Normalize(Vec3d(d) + dD * e)}; };
            double err;
            Vec3d truth = FiniteDifference(makeRay, p0, Vec3d(n), eps, &err);
            Vec3d got(axis == 0 ? moved.dPdu : moved.dPdv);
            EXPECT_LE(Length(got - truth), err + FloatSlack(Length(truth) + t * Length(dD)))
                << "case " << i << " axis " << axis;
            EXPECT_GT(Length(truth), 0.5 * t * Length(dD));  // the check is not vacuous
        }
    }
}

TEST(Transfer, GeneralTransferMatchesFiniteDifferences) {
    // (a) camera-like rays: unnormalised D, arbitrary ∂D (not ⟂ D), non-zero ∂P, t the ray
    //     parameter; the perturbed rays are o + ε∂P + s (D + ε∂D), unnormalised.
    // (b) unit D with ∂D ⟂ D and non-zero ∂P, perturbed rays normalised (t a distance).
    Rng rng(6, 2);
    const double eps = 1e-4;
    for (int i = 0; i < 500; ++i) {
        const bool unitCase = i % 2 == 1;
        Vec3 o = RandomVec(rng, 10), n = RandomUnit(rng);
        Vec3 d = unitCase ? RandomUnit(rng) : RandomUnit(rng) * (0.5f + 1.5f * rng.Uniform());
        if (std::fabs(Dot(Normalize(d), n)) < 0.15f) continue;
        RayDifferential rd;
        rd.dPdu = RandomVec(rng, 0.5f);
        rd.dPdv = RandomVec(rng, 0.5f);
        rd.dDdu = RandomVec(rng, 0.3f);
        rd.dDdv = RandomVec(rng, 0.3f);
        if (unitCase) {
            rd.dDdu -= d * Dot(rd.dDdu, d);
            rd.dDdv -= d * Dot(rd.dDdv, d);
        }
        float t = 0.1f + 5 * rng.Uniform();
        const Vec3d p0 = Vec3d(o) + Vec3d(d) * double(t);
        RayDifferential moved = rd;
        TransferDifferential(d, t, n, &moved);
        for (int axis = 0; axis < 2; ++axis) {
            const Vec3d dP(axis == 0 ? rd.dPdu : rd.dPdv), dD(axis == 0 ? rd.dDdu : rd.dDdv);
            auto makeRay = [&](double e) {
                Vec3d dir = Vec3d(d) + dD * e;
                return RayD{Vec3d(o) + dP * e, unitCase ? Normalize(dir) : dir};
            };
            double err;
            Vec3d truth = FiniteDifference(makeRay, p0, Vec3d(n), eps, &err);
            Vec3d got(axis == 0 ? moved.dPdu : moved.dPdv);
            double scale = Length(truth) + Length(dP) + t * Length(dD);
            EXPECT_LE(Length(got - truth), err + FloatSlack(scale))
                << "case " << i << " axis " << axis << (unitCase ? " unit" : " unnormalised");
            // The transferred differential lies in the plane: P + ε∂P' stays on it.
            EXPECT_NEAR(Dot(Vec3d(got), Vec3d(n)), 0, FloatSlack(scale));
        }
        // Direction differentials are carried unchanged.
        EXPECT_EQ(moved.dDdu, rd.dDdu);
        EXPECT_EQ(moved.dDdv, rd.dDdv);
    }
}

// Grazing Tests
TEST(Grazing, InitialDifferentialsStayFinite) {
    for (FootprintFormula f : {FootprintFormula::kPaper, FootprintFormula::kSolidAngle}) {
        const float atFloor = InitialGatherBeta(f, 50, kMinGatherCos);
        for (float c : {0.0f, -0.0f, 1e-30f, 1e-4f, -0.5f, std::numeric_limits<float>::quiet_NaN(),
                        -std::numeric_limits<float>::infinity()}) {
            float beta = InitialGatherBeta(f, 50, c);
            EXPECT_TRUE(std::isfinite(beta)) << c;
            EXPECT_EQ(beta, atFloor) << c;
            RayDifferential rd = InitialGatherDifferential(f, 50, Vec3(1, 0, 0), c);
            EXPECT_TRUE(IsFinite(rd.dDdu) && IsFinite(rd.dDdv)) << c;
        }
        // M < 1 counts as 1; c = π p > 1 (a guided ray denser than the cosine's pole) shrinks
        // β further, down to the ceiling kMaxGatherCos; +Inf counts as the ceiling.
        EXPECT_EQ(InitialGatherBeta(f, 0, 0.5f), InitialGatherBeta(f, 1, 0.5f));
        EXPECT_EQ(InitialGatherBeta(f, -7, 0.5f), InitialGatherBeta(f, 1, 0.5f));
        EXPECT_LT(InitialGatherBeta(f, 50, 1.5f), InitialGatherBeta(f, 50, 1.0f));
        const float atCeiling = InitialGatherBeta(f, 50, kMaxGatherCos);
        EXPECT_GT(atCeiling, 0.0f);
        EXPECT_EQ(InitialGatherBeta(f, 50, 10 * kMaxGatherCos), atCeiling);
        EXPECT_EQ(InitialGatherBeta(f, 50, std::numeric_limits<float>::infinity()), atCeiling);
    }
}

TEST(Grazing, HitsStayFiniteAndTheRadiusIsCapped) {
    const Vec3 d(1, 0, 0);
    const float t = 10, cap = 5;
    for (double dn : {1e-8, 0.0, -0.0, -1e-12, 1e-30}) {
        const Vec3 n(float(dn), float(std::sqrt(1 - dn * dn)), 0);
        for (FootprintFormula f : {FootprintFormula::kPaper, FootprintFormula::kSolidAngle}) {
            for (float c : {0.0f, 0.5f}) {
                RayDifferential rd = InitialGatherDifferential(f, 50, d, c);
                TransferDifferential(d, t, n, &rd);
                EXPECT_TRUE(IsFinite(rd.dPdu) && IsFinite(rd.dPdv)) << dn;
                Footprint fp = MakeFootprint(rd.dPdu, rd.dPdv, cap);
                EXPECT_TRUE(std::isfinite(fp.radius));
                EXPECT_LE(fp.radius, cap);
                EXPECT_TRUE(IsFinite(fp.a) && IsFinite(fp.b));
                EXPECT_LE(std::max(Length(fp.a), Length(fp.b)), cap * (1 + 1e-6f));
                Footprint g = GatherRayFootprint(f, 50, d, c, t, n, cap);
                EXPECT_LE(g.radius, cap);
                FootprintEllipse e(fp);
                EXPECT_TRUE(e.Contains(Vec3()));
                EXPECT_FALSE(e.Contains(Vec3(0, 0, 2 * cap)));
            }
        }
        // The floor bounds the stretch at 1/kMinHitCos and keeps the side: ∂D = (0, 1, 0).
        Vec3 dP = TransferDirectionDifferential(d, t, n, Vec3(0, 1, 0));
        EXPECT_TRUE(IsFinite(dP));
        EXPECT_LE(Length(dP), t * (1 / kMinHitCos) * 1.0001f);
        EXPECT_GE(Length(dP), t * (1 / kMinHitCos) * 0.9999f);
        // −t (∂D·n)/(D·n) along D: the side of the floor follows the sign of D·n (a zero has
        // no meaningful sign: −0 in n gives +0 in the dot product).
        const bool alongMinusD = dP.x<0, positive = dn> 0;
        if (dn != 0) {
            EXPECT_EQ(alongMinusD, positive) << dn;
        }
    }
    // A hit at infinity or a NaN normal: a disc of the capped radius.
    RayDifferential rd = InitialGatherDifferential(FootprintFormula::kPaper, 50, d, 0.5f);
    TransferDifferential(d, std::numeric_limits<float>::infinity(), Vec3(1, 0, 0), &rd);
    Footprint fp = MakeFootprint(rd.dPdu, rd.dPdv, cap);
    EXPECT_EQ(fp.radius, cap);
    EXPECT_TRUE(FootprintEllipse(fp).IsDisc());
    Footprint nanFp = GatherRayFootprint(FootprintFormula::kSolidAngle, 50, d, 0.5f, t,
                                         Vec3(std::nanf(""), 0, 0), cap);
    EXPECT_EQ(nanFp.radius, cap);
}

// Footprint Tests
TEST(Footprint, RadiusIsTheLongerVectorAndTheCapKeepsTheShape) {
    Footprint fp = MakeFootprint(Vec3(3, 4, 0), Vec3(0, 0, 2));
    EXPECT_FLOAT_EQ(fp.radius, 5);
    EXPECT_EQ(fp.a, Vec3(3, 4, 0));
    fp = MakeFootprint(Vec3(3, 4, 0), Vec3(0, 0, 2), 2.5f);
    EXPECT_FLOAT_EQ(fp.radius, 2.5f);
    EXPECT_NEAR(Length(fp.a - Vec3(1.5f, 2, 0)), 0, 1e-6f);
    EXPECT_NEAR(Length(fp.b - Vec3(0, 0, 1)), 0, 1e-6f);
    // Vectors whose squared length does not fit a float.
    fp = MakeFootprint(Vec3(3e30f, 4e30f, 0), Vec3(0, 0, 1), 10);
    EXPECT_FLOAT_EQ(fp.radius, 10);
    EXPECT_NEAR(Length(fp.a - Vec3(6, 8, 0)), 0, 1e-5f);
}

// Layer Choice Tests
TEST(LayerChoice, TableOfCases) {
    const std::vector<float> five = LayerRadii(0.1f, 2, 5);  // 0.1 0.2 0.4 0.8 1.6
    ASSERT_EQ(five.size(), 5u);
    EXPECT_FLOAT_EQ(five[4], 1.6f);
    const std::vector<float> quad = {1, 4, 16};  // geometric midpoints 2 and 8 are exact
    const std::vector<float> one = {0.1f};
    const std::vector<float> none;
    const float nan = std::numeric_limits<float>::quiet_NaN();
    const float inf = std::numeric_limits<float>::infinity();
    struct Case {
        const std::vector<float> *radii;
        float R;
        int layer;
        bool nearestOnly;
        const char *what;
    };
    const Case cases[] = {
        {&five, 0.05f, 0, true, "below r0"},
        {&five, 0.0f, 0, true, "zero"},
        {&five, nan, 0, true, "NaN"},
        {&five, 0.1f, 0, false, "exactly r0: closest 0, finer clamps to 0"},
        {&five, 0.2f, 0, false, "exactly r1"},
        {&five, 0.4f, 1, false, "exactly r2"},
        {&five, 0.8f, 2, false, "exactly r3"},
        {&five, 1.6f, 3, false, "exactly r4 (top)"},
        {&five, 0.28f, 0, false, "below sqrt(r1 r2) = 0.283: closest r1"},
        {&five, 0.29f, 1, false, "above 0.283, below the linear midpoint 0.3: closest r2 in log"},
        {&five, 0.5f, 1, false, "between r2 and r3, nearer r2"},
        {&five, 0.6f, 2, false, "between r2 and r3, nearer r3"},
        {&five, 100.0f, 3, false, "larger than every layer"},
        {&five, inf, 3, false, "infinite"},
        {&quad, 8.0f, 0, false, "exact geometric midpoint: the finer closest"},
        {&quad, 8.001f, 1, false, "just past the midpoint"},
        {&quad, 2.0f, 0, false, "midpoint of the first pair"},
        {&one, 0.05f, 0, true, "single layer, below"},
        {&one, 0.1f, 0, false, "single layer, at"},
        {&one, 1e6f, 0, false, "single layer, far above"},
        {&none, 1.0f, -1, true, "no layers"},
    };
    for (const Case &c : cases) {
        LayerChoice got = ChooseLayer(c.R, *c.radii);
        EXPECT_EQ(got.layer, c.layer) << c.what;
        EXPECT_EQ(got.nearestOnly, c.nearestOnly) << c.what;
    }
}

TEST(LayerChoice, ScaleInvariantAndOneFinerThanClosestInLog) {
    // Against an independent log-scale computation, at 1000x and 0.001x scale too.
    Rng rng(9, 9);
    for (float scale : {1e-3f, 1.0f, 1e3f}) {
        const std::vector<float> radii = LayerRadii(0.05f * scale, 2, 8);
        for (int i = 0; i < 2000; ++i) {
            float R = 0.05f * scale * std::exp2(-1 + 10 * rng.Uniform());
            LayerChoice got = ChooseLayer(R, radii);
            double k = std::log2(double(R) / radii[0]);
            if (k < 0) {
                EXPECT_TRUE(got.nearestOnly);
                continue;
            }
            if (std::fabs(k - std::floor(k) - 0.5) < 1e-4) continue;  // ties: table above
            int closest = std::min(int(std::lround(k)), 7);
            EXPECT_FALSE(got.nearestOnly);
            EXPECT_EQ(got.layer, std::max(closest - 1, 0)) << R;
        }
    }
}

// Footprint Ellipse Tests
// A rotation taking the xy plane to an arbitrary plane.
struct Frame {
    Vec3 x, y, z;
};
Frame RandomFrame(Rng &rng) {
    Frame f;
    f.z = RandomUnit(rng);
    OrthonormalBasis(f.z, &f.x, &f.y);
    return f;
}

void ExpectBoundaryBehaviour(const Vec3 &a, const Vec3 &b, const Vec3 &normal) {
    FootprintEllipse e(a, b, std::max(Length(a), Length(b)));
    ASSERT_FALSE(e.IsDisc());
    const float delta = 1e-3f;
    // Float rounding of d (relative to the longer axis) seen through the shorter one.
    const float coordTol =
        1e-5f * (1 + std::max(Length(a), Length(b)) / std::min(Length(a), Length(b)));
    for (int i = 0; i < 64; ++i) {
        float phi = 2 * kPi * i / 64;
        float ca = std::cos(phi), sb = std::sin(phi);
        Vec3 onBoundary = a * ca + b * sb;  // α² + β² = 1 by construction
        EXPECT_TRUE(e.Contains(onBoundary * (1 - delta))) << phi;
        EXPECT_FALSE(e.Contains(onBoundary * (1 + delta))) << phi;
        float alpha, beta;
        e.Coordinates(onBoundary * 0.5f, &alpha, &beta);
        EXPECT_NEAR(alpha, 0.5f * ca, coordTol);
        EXPECT_NEAR(beta, 0.5f * sb, coordTol);
        // Least squares in the plane ignores the normal component, however large.
        // (Relative to the shorter axis: float rounding of a far-off point swamps the rest.)
        const float h = 10 * std::min(Length(a), Length(b));
        EXPECT_TRUE(e.Contains(onBoundary * (1 - delta) + normal * h)) << phi;
        EXPECT_FALSE(e.Contains(onBoundary * (1 + delta) - normal * h)) << phi;
    }
    EXPECT_TRUE(e.Contains(Vec3()));
}

// The ellipse's principal axes against a brute force over its boundary: |alpha a + beta b| on
// alpha^2 + beta^2 = 1 has its maximum and minimum at the semi-axes.
TEST(EllipseAxes, MatchBruteForceOnSkewedFootprints) {
    Rng rng(17, 18);
    const Vec3 n(0, 0, 1);
    for (int trial = 0; trial < 200; ++trial) {
        Footprint fp;
        fp.a = Vec3(rng.Uniform() - 0.5f, rng.Uniform() - 0.5f, 0) * (0.01f + rng.Uniform());
        fp.b = Vec3(rng.Uniform() - 0.5f, rng.Uniform() - 0.5f, 0) * (0.01f + rng.Uniform());
        fp.radius = std::max(Length(fp.a), Length(fp.b));
        double lo = INFINITY, hi = 0;
        Vec3 hiDir;
        for (int k = 0; k < 20000; ++k) {
            const double phi = 2 * kPiD * k / 20000;
            const Vec3 p = fp.a * float(std::cos(phi)) + fp.b * float(std::sin(phi));
            const double len = Length(Vec3d(p));
            lo = std::min(lo, len);
            if (len > hi) hi = len, hiDir = p;
        }
        const EllipseAxes axes = FootprintAxes(fp, n);
        EXPECT_NEAR(axes.majorLength, hi, 1e-4 * hi) << trial;
        EXPECT_NEAR(axes.minorLength, lo, 1e-3 * hi + 1e-4 * lo) << trial;
        EXPECT_NEAR(std::fabs(Dot(axes.major, Normalize(hiDir))), 1, 1e-3) << trial;
        EXPECT_NEAR(Dot(axes.major, axes.minor), 0, 1e-5);
        EXPECT_NEAR(Dot(axes.minor, n), 0, 1e-5);
        // Unclamped, the orthogonal axes describe the same ellipse: same area, same extremes.
        const Footprint same = ClampAnisotropy(fp, n, 1e9f);
        const double area = Length(Cross(Vec3d(fp.a), Vec3d(fp.b)));
        EXPECT_NEAR(Length(Cross(Vec3d(same.a), Vec3d(same.b))), area, 2e-4 * hi * hi) << trial;
        EXPECT_EQ(same.radius, fp.radius);
    }
}

TEST(EllipseAxes, ClampWidensTheMinorAxisOnly) {
    const Vec3 n(0, 0, 1);
    Footprint fp;
    fp.a = Vec3(1, 0, 0);
    fp.b = Vec3(0, 0.05f, 0);  // anisotropy 20
    fp.radius = 1;
    for (float maxAniso : {1.0f, 4.0f, 8.0f, 30.0f}) {
        const Footprint c = ClampAnisotropy(fp, n, maxAniso);
        EXPECT_FLOAT_EQ(Length(c.a), 1);
        EXPECT_FLOAT_EQ(Length(c.b), std::max(0.05f, 1 / maxAniso));
        EXPECT_EQ(c.radius, 1.0f);
    }
    // A segment (a parallel to b) gets a width across it, in the hit's tangent plane.
    fp.b = Vec3(0.5f, 0, 0);
    const Footprint c = ClampAnisotropy(fp, n, 4);
    EXPECT_NEAR(Length(c.a), std::hypot(1.0f, 0.5f), 1e-5);
    EXPECT_NEAR(Length(c.b), Length(c.a) / 4, 1e-5);
    EXPECT_NEAR(Dot(Normalize(c.b), Vec3(0, 1, 0)), 1, 1e-5f);
    // A disc (the non-finite fallback) stays a disc.
    Footprint disc;
    disc.radius = 2;
    const EllipseAxes axes = FootprintAxes(disc, n);
    EXPECT_EQ(axes.majorLength, 2.0f);
    EXPECT_EQ(axes.minorLength, 2.0f);
}

TEST(LayerChoice, FootprintLayerComesFromTheMinorAxis) {
    const std::vector<float> radii = LayerRadii(0.1f, 2, 6);  // 0.1 .. 3.2
    Footprint fp;
    fp.a = Vec3(1.6f, 0, 0);
    fp.b = Vec3(0, 0.2f, 0);
    fp.radius = 1.6f;
    // Minor 0.2: closest layer 1, one finer: 0. The major alone would give closest 4, then 3.
    EXPECT_EQ(ChooseFootprintLayer(fp, radii).layer, 0);
    EXPECT_FALSE(ChooseFootprintLayer(fp, radii).nearestOnly);
    EXPECT_EQ(ChooseLayer(fp.radius, radii).layer, 3);
    fp.b = Vec3(0, 0.8f, 0);  // closest 3, one finer: 2
    EXPECT_EQ(ChooseFootprintLayer(fp, radii).layer, 2);
    // Below r_0 on the minor axis only: the average still runs in layer 0.
    fp.b = Vec3(0, 0.01f, 0);
    EXPECT_EQ(ChooseFootprintLayer(fp, radii).layer, 0);
    EXPECT_FALSE(ChooseFootprintLayer(fp, radii).nearestOnly);
    // The whole footprint below r_0: the nearest estimate.
    fp.a = Vec3(0.05f, 0, 0);
    fp.radius = 0.05f;
    EXPECT_TRUE(ChooseFootprintLayer(fp, radii).nearestOnly);
}

TEST(FootprintEllipse, OrthogonalAxesBoundary) {
    Rng rng(3, 3);
    for (int i = 0; i < 20; ++i) {
        Frame f = RandomFrame(rng);
        ExpectBoundaryBehaviour(f.x * 2.0f, f.y * 0.5f, f.z);
    }
}

TEST(FootprintEllipse, SkewedAxesBoundary) {
    Rng rng(4, 4);
    for (int i = 0; i < 20; ++i) {
        Frame f = RandomFrame(rng);
        Vec3 a = f.x * 1.0f, b = f.x * 0.8f + f.y * 0.3f;  // 20.6° apart
        ExpectBoundaryBehaviour(a, b, f.z);
        ExpectBoundaryBehaviour(a * 0.1f, b * 100.0f, f.z);  // unequal lengths
    }
    // A point inside the parallelogram's corner but outside the ellipse, and vice versa.
    FootprintEllipse e(Vec3(1, 0, 0), Vec3(0, 1, 0), 1);
    EXPECT_FALSE(e.Contains(Vec3(0.8f, 0.8f, 0)));
    EXPECT_TRUE(e.Contains(Vec3(0.7f, 0.7f, 0)));
}

TEST(FootprintEllipse, ResidualIsOrthogonalToThePlane) {
    // The ellipse's (α, β) minimise ‖d − α a − β b‖ iff the residual is orthogonal to a and b.
    Rng rng(8, 8);
    for (int i = 0; i < 200; ++i) {
        Vec3 a = RandomVec(rng, 1), b = RandomVec(rng, 1), d = RandomVec(rng, 2);
        FootprintEllipse e(a, b, 1);
        if (e.IsDisc()) continue;
        float alpha, beta;
        e.Coordinates(d, &alpha, &beta);
        Vec3d r = Vec3d(d) - Vec3d(a) * double(alpha) - Vec3d(b) * double(beta);
        // The residual is orthogonal to both vectors (the normal equations).
        double scale =
            Length(Vec3d(d)) + std::fabs(alpha) * Length(a) + std::fabs(beta) * Length(b);
        EXPECT_NEAR(Dot(r, Vec3d(a)), 0, 1e-5 * scale * Length(a));
        EXPECT_NEAR(Dot(r, Vec3d(b)), 0, 1e-5 * scale * Length(b));
    }
}

TEST(FootprintEllipse, DegenerateFallsBackToDisc) {
    // Parallel: the disc of radius R = max(‖a‖, ‖b‖).
    FootprintEllipse par(Vec3(1, 0, 0), Vec3(2, 0, 0), 2);
    EXPECT_TRUE(par.IsDisc());
    EXPECT_TRUE(par.Contains(Vec3(1.9f, 0, 0)));
    EXPECT_TRUE(par.Contains(Vec3(0, 0, 1.9f)));
    EXPECT_FALSE(par.Contains(Vec3(2.1f, 0, 0)));
    EXPECT_FALSE(par.Contains(Vec3(0, 1.5f, 1.5f)));
    // Anti-parallel and nearly parallel (sin² of the angle below 1e-6).
    EXPECT_TRUE(FootprintEllipse(Vec3(1, 0, 0), Vec3(-3, 0, 0), 3).IsDisc());
    EXPECT_TRUE(FootprintEllipse(Vec3(1, 0, 0), Vec3(2, 1e-4f, 0), 2).IsDisc());
    EXPECT_FALSE(FootprintEllipse(Vec3(1, 0, 0), Vec3(2, 1e-2f, 0), 2).IsDisc());
    // Zero vectors.
    FootprintEllipse oneZero(Vec3(), Vec3(0, 1, 0), 1);
    EXPECT_TRUE(oneZero.IsDisc());
    EXPECT_TRUE(oneZero.Contains(Vec3(0.9f, 0, 0)));
    EXPECT_FALSE(oneZero.Contains(Vec3(1.1f, 0, 0)));
    FootprintEllipse bothZero(Vec3(), Vec3(), 0);
    EXPECT_TRUE(bothZero.IsDisc());
    EXPECT_TRUE(bothZero.Contains(Vec3()));
    EXPECT_FALSE(bothZero.Contains(Vec3(1e-10f, 0, 0)));
    FootprintEllipse fromZero(MakeFootprint(Vec3(), Vec3()));
    EXPECT_FALSE(fromZero.Contains(Vec3(1e-10f, 0, 0)));
    // Default: contains only the origin.
    FootprintEllipse none;
    EXPECT_TRUE(none.Contains(Vec3()));
    EXPECT_FALSE(none.Contains(Vec3(1, 0, 0)));
    // So small that the dual basis would overflow a float: a disc, never NaN.
    FootprintEllipse tiny(Vec3(1e-40f, 0, 0), Vec3(0, 1e-40f, 0), 1e-40f);
    EXPECT_TRUE(tiny.IsDisc());
    EXPECT_FALSE(tiny.Contains(Vec3(1, 0, 0)));
    // Small but representable: still an ellipse.
    FootprintEllipse small(Vec3(1e-30f, 0, 0), Vec3(0, 2e-30f, 0), 2e-30f);
    EXPECT_FALSE(small.IsDisc());
    EXPECT_TRUE(small.Contains(Vec3(0.9e-30f, 0, 0)));
    EXPECT_FALSE(small.Contains(Vec3(1.1e-30f, 0, 0)));
    EXPECT_TRUE(small.Contains(Vec3(0, 1.9e-30f, 0)));
    // NaN footprint vectors.
    FootprintEllipse nanE(MakeFootprint(Vec3(std::nanf(""), 0, 0), Vec3(0, 1, 0), 3));
    EXPECT_TRUE(nanE.IsDisc());
    EXPECT_TRUE(nanE.Contains(Vec3(2.9f, 0, 0)));
    EXPECT_FALSE(nanE.Contains(Vec3(3.1f, 0, 0)));
}

// Gather Direction Tests
TEST(GatherDirections, StrataLayout) {
    EXPECT_EQ(GatherStrataColumns(50), std::vector<int>(5, 10));
    EXPECT_EQ(GatherStrataColumns(200), std::vector<int>(10, 20));
    EXPECT_EQ(GatherStrataColumns(800), std::vector<int>(25, 32));
    EXPECT_EQ(GatherStrataColumns(1800), std::vector<int>(40, 45));
    EXPECT_EQ(GatherStrataColumns(1), std::vector<int>(1, 1));
    EXPECT_EQ(GatherStrataColumns(0), std::vector<int>(1, 1));
    EXPECT_EQ(GatherStrataColumns(7), (std::vector<int>{2, 2, 3}));
    for (int M = 1; M <= 2000; ++M) {
        std::vector<int> cols = GatherStrataColumns(M);
        int total = 0;
        double worst = 1;
        for (int c : cols) {
            ASSERT_GE(c, 1);
            total += c;
            // A stratum is 1/c wide and c/M tall.
            worst = std::max(worst, std::max(double(c) * c / M, double(M) / (double(c) * c)));
        }
        EXPECT_EQ(total, M);
        EXPECT_LE(worst, M >= 4 ? 2.0 : 3.0) << M;
    }
}

TEST(GatherDirections, JitterStaysInsideItsStratum) {
    const float largest = 0x1.fffffep-1f;  // the largest value Rng::Uniform returns
    for (int c : {3, 7, 10, 45, 1800}) {
        for (int j = 0; j < c; ++j) {
            const double lo = double(j) / c, hi = double(j + 1) / c;
            for (float xi : {0.0f, 0.5f, largest}) {
                float u = JitterInStratum(lo, hi, xi);
                EXPECT_GE(double(u), lo) << c << " " << j << " " << xi;
                EXPECT_LT(double(u), hi) << c << " " << j << " " << xi;
            }
        }
    }
    EXPECT_LT(JitterInStratum(0.9, 1.0, largest), 1.0f);  // (9 + largest) / 10 rounds to 1.0f
}

TEST(GatherDirections, UnitUpperHemisphereOneSamplePerStratum) {
    Rng rng(1, 1);
    std::vector<Vec3> dirs;
    std::vector<float> cosTheta, square;
    for (int M : {1, 2, 3, 7, 37, 50, 200, 800, 1800}) {
        for (int trial = 0; trial < 20; ++trial) {
            Vec3 n = trial == 0 ? Vec3(0, 0, -1) : (trial == 1 ? Vec3(0, 0, 1) : RandomUnit(rng));
            GatherDirections(n, M, rng, &dirs, &cosTheta, &square);
            ASSERT_EQ(dirs.size(), size_t(M));
            ASSERT_EQ(cosTheta.size(), size_t(M));
            ASSERT_EQ(square.size(), 2 * size_t(M));
            for (int j = 0; j < M; ++j) {
                EXPECT_NEAR(Length(dirs[j]), 1, 1e-5f);
                EXPECT_GE(cosTheta[j], 0);
                EXPECT_GE(Dot(dirs[j], n), -1e-6f);
                EXPECT_NEAR(Dot(dirs[j], n), cosTheta[j], 2e-6f);
                EXPECT_EQ(cosTheta[j], CosineHemisphere(square[2 * j], square[2 * j + 1]).z);
            }
            // Exactly one sample per stratum, with the strata computed here in exact ratios.
            std::vector<int> cols = GatherStrataColumns(M);
            std::vector<int> count(M, 0);
            for (int j = 0; j < M; ++j) {
                const double u1 = square[2 * j], u2 = square[2 * j + 1];
                ASSERT_GE(u1, 0);
                ASSERT_LT(u1, 1);
                int row = 0, first = 0;
                while (row + 1 < int(cols.size()) && u2 >= double(first + cols[row]) / M) {
                    first += cols[row];
                    ++row;
                }
                ASSERT_GE(u2, double(first) / M);
                ASSERT_LT(u2, double(first + cols[row]) / M);
                int col = 0;
                while (col + 1 < cols[row] && u1 >= double(col + 1) / cols[row]) ++col;
                ++count[first + col];
            }
            for (int s = 0; s < M; ++s) EXPECT_EQ(count[s], 1) << "M=" << M << " stratum " << s;
        }
    }
}

TEST(GatherDirections, MeanCosineAndStratificationPaysOff) {
    // E[cos θ] = 2/3 under pdf cos θ/π, Var = 1/2 − 4/9 = 1/18 per i.i.d. sample. Equal-probability
    // strata cannot do worse than i.i.d., and do better (cos θ is smooth inside the disc).
    for (int M : {50, 200, 800, 1800}) {
        Rng rng(77, uint64_t(M));
        const int trials = 2000;
        std::vector<Vec3> dirs;
        std::vector<float> cosTheta;
        double sum = 0, sum2 = 0;
        for (int k = 0; k < trials; ++k) {
            GatherDirections(RandomUnit(rng), M, rng, &dirs, &cosTheta);
            double m = 0;
            for (float c : cosTheta) m += c;
            m /= M;
            sum += m;
            sum2 += m * m;
        }
        const double mean = sum / trials;
        const double var = (sum2 / trials - mean * mean) * trials / (trials - 1);
        const double iidVar = 1.0 / 18 / M;
        EXPECT_NEAR(mean, 2.0 / 3.0, 4 * std::sqrt(iidVar / trials)) << M;
        EXPECT_LT(var, 0.5 * iidVar) << M;  // measured 0.28 at M = 50, 0.013 at 1800
        std::printf("M=%4d mean cos %.6f, variance of the per-point mean %.3g (i.i.d. %.3g)\n", M,
                    mean, var, iidVar);
    }
}

TEST(GatherDirections, DeterministicPerStream) {
    std::vector<Vec3> a, b;
    std::vector<float> ca, cb;
    Rng r1(5, 42), r2(5, 42);
    GatherDirections(Normalize(Vec3(1, 2, 3)), 200, r1, &a, &ca);
    GatherDirections(Normalize(Vec3(1, 2, 3)), 200, r2, &b, &cb);
    EXPECT_EQ(a, b);
    EXPECT_EQ(ca, cb);
}

}  // namespace
}  // namespace mg
