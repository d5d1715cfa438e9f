// Tests of guided and pixel-stratified gather directions (ALGORITHM.md §3) against independent
// computations: quadrature on a world-frame grid that knows nothing of the guide's bins, sample
// histograms against that quadrature, closed-form integrals, and variances measured here.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <vector>

#include "stages/core/math.h"
#include "stages/core/rng.h"
#include "stages/core/sampling.h"
#include "stages/render/differentials.h"
#include "stages/render/gather_directions.h"
#include "stages/render/guide_distribution.h"

namespace mg {
namespace {

Vec3 RandomUnit(Rng &rng) { return UniformSphere(rng.Uniform(), rng.Uniform()); }

// Guide tables of four shapes that stress the CDFs: smooth random, one hot bin over a weak
// floor, sparse (most bins empty), and whole rows empty.
std::vector<float> RandomTable(Rng &rng, int kind) {
    std::vector<float> v(kGuideBins, 0.0f);
    for (int i = 0; i < kGuideBins; ++i) {
        const float u = rng.Uniform();
        switch (kind % 4) {
            case 0:
                v[i] = u;
                break;
            case 1:
                v[i] = 0.05f * u;
                break;
            case 2:
                v[i] = u < 0.85f ? 0.0f : rng.Uniform();
                break;
            default:
                v[i] = (i / kGuideCols) % 2 == 0 ? 0.0f : -std::log(1 - u);
        }
    }
    if (kind % 4 == 1) {
        // The hot spot: a 2 × 2 block of bins (the solid angle of one bin of an 8 × 16 table, so
        // that PdfIntegratesToOneOnRandomGuides' quadrature, which its edges cut, keeps its error).
        const int r = std::min(int(rng.Uniform() * (kGuideRows - 1)), kGuideRows - 2),
                  c = std::min(int(rng.Uniform() * kGuideCols), kGuideCols - 1);
        for (int dr = 0; dr < 2; ++dr)
            for (int dc = 0; dc < 2; ++dc) v[(r + dr) * kGuideCols + (c + dc) % kGuideCols] = 100;
    }
    if (kind % 4 == 2) v[0] = std::max(v[0], 0.5f);  // never all zero
    return v;
}

struct RandomGuide {
    std::vector<float> cdf = std::vector<float>(kGuideCdfFloats);
    GuideDistribution dist;
};
RandomGuide MakeRandomGuide(Rng &rng, int kind, const Vec3 &n) {
    RandomGuide g;
    std::vector<float> values = RandomTable(rng, kind);
    EXPECT_TRUE(BuildGuideCdf(values.data(), g.cdf.data()));
    g.dist = GuideDistribution(g.cdf.data(), n);
    return g;
}

// ∫ f over the unit sphere by the midpoint rule in z = cos θ and φ of the world frame
// (dω = dz dφ), nz × 2nz cells: independent of the guide's frame and bins.
template <typename F>
double SphereIntegral(F &&f, int nz) {
    const int nphi = 2 * nz;
    double sum = 0;
    for (int i = 0; i < nz; ++i) {
        const double z = -1 + 2 * (i + 0.5) / nz, r = std::sqrt(std::max(0.0, 1 - z * z));
        for (int j = 0; j < nphi; ++j) {
            const double phi = 2 * kPiD * (j + 0.5) / nphi;
            sum += f(Vec3(float(r * std::cos(phi)), float(r * std::sin(phi)), float(z)));
        }
    }
    return sum * (2.0 / nz) * (2 * kPiD / nphi);
}

// GuideDistribution Tests
TEST(GuideDistribution, UniformTableIsExactlyCosineSampling) {
    std::vector<float> ones(kGuideBins, 1.0f), cdf(kGuideCdfFloats);
    ASSERT_TRUE(BuildGuideCdf(ones.data(), cdf.data()));
    Rng rng(3, 0);
    for (int k = 0; k < 1000; ++k) {
        const Vec3 n = RandomUnit(rng), w = RandomUnit(rng);
        GuideDistribution g(cdf.data(), n);
        for (int r = 0; r < kGuideRows; ++r)
            for (int c = 0; c < kGuideCols; ++c) ASSERT_EQ(g.BinDensity(r, c), 1.0f);
        EXPECT_NEAR(g.Pdf(w), std::max(Dot(w, n), 0.0f) / kPi, 1e-6f);
        // A sample lies at the polar-map position of (u1, u2): sin²θ = u1, φ = 2π u2.
        const float u1 = rng.Uniform(), u2 = rng.Uniform();
        const Vec3 d = g.Sample(u1, u2);
        EXPECT_NEAR(Length(d), 1, 1e-5f);
        EXPECT_NEAR(1 - Dot(d, n) * Dot(d, n), u1, 2e-5f);
    }
}

TEST(GuideDistribution, EmptyAndInvalidTablesAreRefused) {
    std::vector<float> cdf(kGuideCdfFloats);
    std::vector<float> v(kGuideBins, 0.0f);
    EXPECT_FALSE(BuildGuideCdf(v.data(), cdf.data()));
    for (float bad : {-1.0f, std::numeric_limits<float>::quiet_NaN(),
                      std::numeric_limits<float>::infinity()}) {
        std::vector<float> w(kGuideBins, 1.0f);
        w[17] = bad;
        EXPECT_FALSE(BuildGuideCdf(w.data(), cdf.data())) << bad;
    }
    v[kGuideBins - 1] = 1e-30f;  // one tiny bin is a valid guide: everything goes there
    ASSERT_TRUE(BuildGuideCdf(v.data(), cdf.data()));
    GuideDistribution g(cdf.data(), Vec3(0, 0, 1));
    EXPECT_EQ(g.BinDensity(kGuideRows - 1, kGuideCols - 1), float(kGuideBins));
    EXPECT_EQ(g.BinDensity(0, 0), 0.0f);
}

// GuideBinOf against atan2 and sin²θ computed in double, away from the bin edges (where
// either answer is right).
TEST(GuideDistribution, BinOfMatchesTheAngles) {
    Rng rng(37, 0);
    int checked = 0;
    for (int i = 0; i < 200000; ++i) {
        Vec3 w = RandomUnit(rng);
        if (!(w.z > 1e-3f)) continue;
        const float len = 0.01f + 10 * rng.Uniform();  // any length
        const double x = w.x, y = w.y, z = w.z;
        double phi = std::atan2(y, x);
        if (phi < 0) phi += 2 * kPiD;
        const double s = (x * x + y * y) / (x * x + y * y + z * z);
        const double fc = phi / (2 * kPiD) * kGuideCols, fr = s * kGuideRows;
        if (std::fabs(fc - std::round(fc)) < 1e-4 || std::fabs(fr - std::round(fr)) < 1e-4)
            continue;
        const int want = std::min(int(fr), kGuideRows - 1) * kGuideCols + int(fc) % kGuideCols;
        ASSERT_EQ(GuideBinOf(w.x * len, w.y * len, w.z * len), want) << x << " " << y << " " << z;
        ++checked;
    }
    EXPECT_GT(checked, 95000);  // the upper half of 200000, less the edges
}

// The guide's pdf and the mixture's integrate to 1 (numerically, on random guides): the
// quadrature grid is the world's, so bin edges cut its cells; 1200 × 2400 cells keep that
// error under 1e-3 (measured: at most 6e-4 with 16 × 32 bins, 2e-4 with 8 × 16).
TEST(GuideDistribution, PdfIntegratesToOneOnRandomGuides) {
    Rng rng(41, 0);
    for (int k = 0; k < 8; ++k) {
        const Vec3 na = RandomUnit(rng);
        // A shading normal related to the anchor's (n·n_a ≥ 0.9), as GatherGuide::Find returns.
        Vec3 ns = Normalize(na + RandomUnit(rng) * 0.3f);
        while (Dot(ns, na) < 0.9f) ns = Normalize(na + RandomUnit(rng) * 0.3f);
        RandomGuide g = MakeRandomGuide(rng, k, na);
        const double guide = SphereIntegral([&](const Vec3 &w) { return g.dist.Pdf(w); }, 1200);
        const float mix = 0.5f;
        const double mixture = SphereIntegral(
            [&](const Vec3 &w) { return GatherPiPdf(ns, &g.dist, mix, w) / kPiD; }, 1200);
        const double cosine = SphereIntegral(
            [&](const Vec3 &w) { return GatherPiPdf(ns, nullptr, 0, w) / kPiD; }, 1200);
        std::printf("guide %d: integral of the guide pdf %.6f, of the mixture %.6f, cosine %.6f\n",
                    k, guide, mixture, cosine);
        EXPECT_NEAR(guide, 1, 1e-3) << k;
        EXPECT_NEAR(mixture, 1, 1e-3) << k;
        EXPECT_NEAR(cosine, 1, 1e-3) << k;
        // Nothing below the anchor's hemisphere.
        EXPECT_EQ(g.dist.Pdf(-na), 0.0f);
    }
}

// Directions drawn by Sample have the density p = q cos θ / π: a histogram of 400k samples, in
// cells of the guide's frame uniform in cos θ (20) and φ (36 of 10°, not aligned with the
// bins' 22.5°), against each cell's exact probability: cells and bins are both rectangles in
// (cos θ, φ) (a bin row is an interval of s = 1 − cos²θ), so ∫ q cos θ/π dcos θ dφ over their
// intersections is exact. χ², with cells of fewer than 20 expected samples pooled into one.
// (Quadrature in the world frame was tried first: bin edges cut its cells, and even 32 × 32
// points per cell left errors that 400k samples of a hot bin see.)
TEST(GuideDistribution, SamplesFollowThePdf) {
    Rng rng(43, 0);
    const int nc = 20, nphi = 36, N = 400000;
    for (int k = 0; k < 8; ++k) {
        const Vec3 n = RandomUnit(rng);
        RandomGuide g = MakeRandomGuide(rng, k, n);
        Vec3 t1, t2;
        OrthonormalBasis(n, &t1, &t2);
        std::vector<double> observed(nc * nphi, 0), expected(nc * nphi, 0);
        for (int s = 0; s < N; ++s) {
            const Vec3 d = g.dist.Sample(rng.Uniform(), rng.Uniform());
            double phi = std::atan2(double(Dot(d, t2)), double(Dot(d, t1)));
            if (phi < 0) phi += 2 * kPiD;
            const int i = std::clamp(int(double(Dot(d, n)) * nc), 0, nc - 1);
            const int j = std::clamp(int(phi / (2 * kPiD) * nphi), 0, nphi - 1);
            observed[i * nphi + j]++;
        }
        for (int r = 0; r < kGuideRows; ++r) {
            // Bin row r: s ∈ [r, r+1)/R, i.e. cos θ ∈ (sqrt(1 − (r+1)/R), sqrt(1 − r/R)].
            const double bc0 = std::sqrt(1 - double(r + 1) / kGuideRows),
                         bc1 = std::sqrt(1 - double(r) / kGuideRows);
            for (int c = 0; c < kGuideCols; ++c) {
                const double q = g.dist.BinDensity(r, c);
                const double bp0 = 2 * kPiD * c / kGuideCols, bp1 = 2 * kPiD * (c + 1) / kGuideCols;
                for (int i = 0; i < nc; ++i) {
                    const double c0 = std::max(bc0, double(i) / nc),
                                 c1 = std::min(bc1, double(i + 1) / nc);
                    if (!(c1 > c0)) continue;
                    for (int j = 0; j < nphi; ++j) {
                        const double p0 = std::max(bp0, 2 * kPiD * j / nphi),
                                     p1 = std::min(bp1, 2 * kPiD * (j + 1) / nphi);
                        if (!(p1 > p0)) continue;
                        expected[i * nphi + j] += N * q / kPiD * (c1 * c1 - c0 * c0) / 2 * (p1 - p0);
                    }
                }
            }
        }
        double chi2 = 0, poolO = 0, poolE = 0, total = 0;
        int dof = 0;
        for (int c = 0; c < nc * nphi; ++c) {
            total += expected[c];
            if (expected[c] < 20) {
                poolO += observed[c];
                poolE += expected[c];
                continue;
            }
            chi2 += (observed[c] - expected[c]) * (observed[c] - expected[c]) / expected[c];
            ++dof;
        }
        if (poolE >= 20) {
            chi2 += (poolO - poolE) * (poolO - poolE) / poolE;
            ++dof;
        }
        std::printf("guide %d: chi2 %.1f over %d cells\n", k, chi2, dof);
        EXPECT_NEAR(total, N, 1e-3 * N);  // the exact probabilities add up
        ASSERT_GE(dof, 8);
        // χ² with dof − 1 degrees of freedom: mean dof − 1, sd sqrt(2 (dof − 1)); 5 sd.
        EXPECT_LT(chi2, dof + 5 * std::sqrt(2.0 * dof)) << k;
    }
}

// Mixture Sampling Tests
// (1/M) Σ w_j f(ω_j) estimates (1/π) ∫ f cos θ dω for any f: every direction's weight
// w = cos θ / (π p) uses the mixture's density whichever technique drew it. f: lobes
// max(0, ω·v)^8 toward random v, some inside the guide's hot bins, some outside; truth by
// quadrature. Tolerance 4 standard errors measured over the trials.
TEST(MixtureSampling, WeightedDirectionsEstimateCosineIntegralsWithoutBias) {
    Rng rng(47, 0);
    const int M = 64, trials = 4000;
    std::vector<float> square(2 * M);
    PixelGatherStrata strata(M, 1);
    GatherRays rays;
    for (int k = 0; k < 8; ++k) {
        const Vec3 na = RandomUnit(rng);
        Vec3 ns = Normalize(na + RandomUnit(rng) * 0.3f);
        while (Dot(ns, na) < 0.9f) ns = Normalize(na + RandomUnit(rng) * 0.3f);
        RandomGuide g = MakeRandomGuide(rng, k, na);
        Vec3 v = k < 4 ? g.dist.Sample(rng.Uniform(), rng.Uniform()) : RandomUnit(rng);
        if (Dot(v, ns) < 0) v = -v;  // a lobe above the horizon: an integral the test can see
        auto f = [&](const Vec3 &w) { return std::pow(std::max(0.0f, Dot(w, v)), 8.0f); };
        const double truth = SphereIntegral(
            [&](const Vec3 &w) { return f(w) * std::max(0.0f, Dot(w, ns)) / kPiD; }, 1000);
        const float mix = k % 2 ? 0.5f : 0.8f;
        double sum = 0, sum2 = 0;
        for (int t = 0; t < trials; ++t) {
            strata.Points(0, rng, square.data());
            MapGatherDirections(ns, &g.dist, mix, square.data(), M, &rays);
            double e = 0;
            for (int j = 0; j < M; ++j) {
                // The outputs agree with each other and with GatherPiPdf.
                const float piPdf = GatherPiPdf(ns, &g.dist, mix, rays.dirs[j]);
                ASSERT_NEAR(rays.equivalentCos[j], piPdf, 1e-4f * piPdf + 1e-6f);
                if (rays.cosTheta[j] > 0) {
                    // GatherPiPdf takes cos θ from the world direction, the weight from the
                    // sampling frame: the two differ by a float rounding (~1e-7), which near
                    // the horizon is a relative 1e-7 / cos θ.
                    ASSERT_NEAR(rays.weight[j], rays.cosTheta[j] / piPdf,
                                (1e-4f + 1e-6f / rays.cosTheta[j]) * rays.weight[j] + 1e-6f);
                } else {
                    ASSERT_EQ(rays.weight[j], 0.0f);
                }
                e += rays.weight[j] * f(rays.dirs[j]);
            }
            e /= M;
            sum += e;
            sum2 += e * e;
        }
        const double mean = sum / trials, se = std::sqrt((sum2 / trials - mean * mean) / trials);
        std::printf("lobe %d: estimate %.6f, truth %.6f, se %.2g\n", k, mean, truth, se);
        EXPECT_NEAR(mean, truth, 4 * se + 1e-4 * truth) << k;
        EXPECT_LT(se, 0.02 * truth) << k;  // the test has power
    }
}

// Guided Footprint Tests
// A ray drawn with density p stands for the solid angle Ω = 1/(M p) (ALGORITHM.md §3). Its
// initial differentials must span a disc of that solid angle on the unit sphere (π β² = Ω), its
// footprint at a hit at distance t on a plane at angle θ_y the ellipse of area Ω t² / cos θ_y,
// and the M footprints of one shading point must cover its hemisphere: E[Σ Ω_j] = 2π, for any
// guide, because p > 0 on the whole hemisphere (the cosine part of the mixture).
TEST(GuidedFootprints, SizeMatchesTheSolidAngleAndTheRaysCoverTheHemisphere) {
    Rng rng(53, 0);
    for (int M : {16, 64, 200}) {
        const int trials = 4000000 / M;
        std::vector<float> square(2 * M);
        PixelGatherStrata strata(M, 1);
        GatherRays rays;
        double sum = 0, sum2 = 0;
        for (int t = 0; t < trials; ++t) {
            const Vec3 na = RandomUnit(rng);
            Vec3 ns = Normalize(na + RandomUnit(rng) * 0.3f);
            while (Dot(ns, na) < 0.9f) ns = Normalize(na + RandomUnit(rng) * 0.3f);
            RandomGuide g = MakeRandomGuide(rng, t, na);
            strata.Points(0, rng, square.data());
            MapGatherDirections(ns, &g.dist, 0.5f, square.data(), M, &rays);
            double cover = 0;
            for (int j = 0; j < M; ++j) {
                const Vec3 d = rays.dirs[j];
                const double omega = kPiD / (double(M) * rays.equivalentCos[j]);  // 1/(M p)
                const RayDifferential rd = InitialGatherDifferential(
                    FootprintFormula::kSolidAngle, M, d, rays.equivalentCos[j]);
                const double disc = kPiD * Length(Cross(Vec3d(rd.dDdu), Vec3d(rd.dDdv)));
                if (rays.equivalentCos[j] >= kMinGatherCos) {
                    ASSERT_NEAR(disc, omega, 1e-5 * omega);
                }
                if (rays.cosTheta[j] > 0) {
                    cover += disc;
                } else {
                    ASSERT_EQ(rays.weight[j], 0.0f);
                }
                // The footprint on a plane the ray hits at distance dist, |cos θ_y| ≥ 0.2.
                if (t >= 200) continue;
                Vec3 ny = RandomUnit(rng);
                if (Dot(ny, d) > 0) ny = -ny;
                if (-Dot(ny, d) < 0.2f) continue;
                const float dist = 0.1f + 5 * rng.Uniform();
                const Footprint fp = GatherRayFootprint(FootprintFormula::kSolidAngle, M, d,
                                                        rays.equivalentCos[j], dist, ny);
                const double area = kPiD * Length(Cross(Vec3d(fp.a), Vec3d(fp.b)));
                const double want = disc * dist * dist / -Dot(ny, d);
                ASSERT_NEAR(area, want, 1e-4 * want);
            }
            sum += cover;
            sum2 += cover * cover;
        }
        const double mean = sum / trials, se = std::sqrt((sum2 / trials - mean * mean) / trials);
        std::printf("M=%d: footprints cover %.5f x 2pi of the hemisphere (se %.5f)\n", M,
                    mean / (2 * kPiD), se / (2 * kPiD));
        // The kMinGatherCos clamp can only shrink the coverage, by at most the cosine's 0.05 %.
        EXPECT_NEAR(mean, 2 * kPiD * (1 - 0.00025), 4 * se + 2 * kPiD * 0.00025) << M;
        EXPECT_LT(4 * se, 0.01 * 2 * kPiD) << M;
    }
}

// PixelGatherStrata Tests
// The stratum (of M) and sub-stratum (of spp·M) that a point (u1, u2) lies in, computed here
// from the layouts in exact ratios.
struct StratumIndex {
    int stratum, sub;
};
StratumIndex Locate(int M, int spp, double u1, double u2) {
    const std::vector<int> cols = GatherStrataColumns(M), sc = GatherStrataColumns(spp);
    int row = 0, first = 0;
    while (row + 1 < int(cols.size()) && u2 >= double(first + cols[row]) / M) first += cols[row++];
    const int c = cols[row];
    const int col = std::min(int(u1 * c), c - 1);
    // Position inside the stratum, in [0, 1)².
    const double x = u1 * c - col, y = (u2 - double(first) / M) * M / c;
    int srow = 0, sfirst = 0;
    while (srow + 1 < int(sc.size()) && y >= double(sfirst + sc[srow]) / spp) sfirst += sc[srow++];
    const int scol = std::min(int(x * sc[srow]), sc[srow] - 1);
    return {first + col, sfirst + scol};
}

TEST(PixelGatherStrata, EachCameraSampleAndThePixelAreStratified) {
    Rng rng(59, 0);
    std::vector<float> square;
    for (int M : {1, 7, 16, 50, 64}) {
        for (int spp : {1, 2, 3, 4, 9, 16}) {
            PixelGatherStrata strata(M, spp);
            square.resize(2 * M);
            for (int trial = 0; trial < 5; ++trial) {
                strata.Shuffle(rng);
                std::vector<int> perPixel(size_t(M) * spp, 0);
                for (int s = 0; s < spp; ++s) {
                    strata.Points(s, rng, square.data());
                    std::vector<int> perSample(M, 0);
                    for (int j = 0; j < M; ++j) {
                        ASSERT_GE(square[2 * j], 0.0f);
                        ASSERT_LT(square[2 * j], 1.0f);
                        ASSERT_GE(square[2 * j + 1], 0.0f);
                        ASSERT_LT(square[2 * j + 1], 1.0f);
                        const StratumIndex k = Locate(M, spp, square[2 * j], square[2 * j + 1]);
                        EXPECT_EQ(k.stratum, j) << "M=" << M << " spp=" << spp;
                        ++perSample[k.stratum];
                        ++perPixel[size_t(k.stratum) * spp + k.sub];
                    }
                    for (int c : perSample) ASSERT_EQ(c, 1) << "M=" << M << " spp=" << spp;
                }
                for (int c : perPixel) ASSERT_EQ(c, 1) << "M=" << M << " spp=" << spp;
            }
        }
    }
}

TEST(PixelGatherStrata, OneSamplePerPixelIsGatherDirectionsBitForBit) {
    for (int M : {1, 7, 50, 200}) {
        Rng a(61, uint64_t(M)), b(61, uint64_t(M));
        const Vec3 n = Normalize(Vec3(0.3f, -0.5f, 0.8f));
        std::vector<Vec3> dirs;
        std::vector<float> cosTheta;
        GatherDirections(n, M, a, &dirs, &cosTheta);
        PixelGatherStrata strata(M, 1);
        strata.Shuffle(b);  // draws nothing for spp = 1
        std::vector<float> square(2 * M);
        strata.Points(0, b, square.data());
        GatherRays rays;
        MapGatherDirections(n, nullptr, 0, square.data(), M, &rays);
        EXPECT_EQ(rays.dirs, dirs);
        EXPECT_EQ(rays.cosTheta, cosTheta);
        EXPECT_EQ(rays.equivalentCos, cosTheta);
        EXPECT_EQ(rays.weight, std::vector<float>(M, 1.0f));
        EXPECT_EQ(a.NextU32(), b.NextU32());  // the same draws were consumed
    }
}

// Issue 12's stratification test: the mean over one pixel of spp × M cosine-weighted directions
// estimates (1/π) ∫ f cos θ dω of a known f better when the pixel's directions are one
// stratified set than when each camera sample is stratified alone (as before) or nothing is.
// f = 1{θ < 50°, φ < 2.2} + cos²θ, exact mean (2.2 / 2π) sin²50° + 1/2: a discontinuous
// part (the stratified variance falls as N^(-3/2), so joint stratification of spp·M points
// should beat spp independent stratified sets by about sqrt(spp)) and a smooth one.
// The camera samples of a pixel see the same normal here, the case the pixel's stratification
// is made for (neighbouring points of one surface).
TEST(PixelGatherStrata, PixelMeanBeatsIndependentSamplingByAMeasuredVarianceRatio) {
    const double theta0 = 50 * kPiD / 180, phi0 = 2.2;
    const double exact = phi0 / (2 * kPiD) * std::sin(theta0) * std::sin(theta0) + 0.5;
    auto f = [&](const Vec3 &local) {
        double phi = std::atan2(double(local.y), double(local.x));
        if (phi < 0) phi += 2 * kPiD;
        const double c = local.z;
        return (c > std::cos(theta0) && phi < phi0 ? 1.0 : 0.0) + c * c;
    };
    for (int spp : {4, 16}) {
        const int M = 16, trials = 20000;
        PixelGatherStrata joint(M, spp), alone(M, 1);
        std::vector<float> square(2 * M);
        const Vec3 n(0, 0, 1);
        GatherRays rays;
        Rng rng(67, uint64_t(spp));
        double sum[3] = {0, 0, 0}, sum2[3] = {0, 0, 0};
        for (int t = 0; t < trials; ++t) {
            double m[3] = {0, 0, 0};
            joint.Shuffle(rng);
            for (int s = 0; s < spp; ++s) {
                joint.Points(s, rng, square.data());  // 0: the pixel's one stratified set
                MapGatherDirections(n, nullptr, 0, square.data(), M, &rays);
                for (const Vec3 &d : rays.dirs) m[0] += f(d);
                alone.Points(0, rng, square.data());  // 1: each camera sample alone
                MapGatherDirections(n, nullptr, 0, square.data(), M, &rays);
                for (const Vec3 &d : rays.dirs) m[1] += f(d);
                for (int j = 0; j < M; ++j)  // 2: independent directions
                    m[2] += f(CosineHemisphere(rng.Uniform(), rng.Uniform()));
            }
            for (int k = 0; k < 3; ++k) {
                m[k] /= spp * M;
                sum[k] += m[k];
                sum2[k] += m[k] * m[k];
            }
        }
        double var[3];
        for (int k = 0; k < 3; ++k) {
            const double mean = sum[k] / trials;
            var[k] = (sum2[k] / trials - mean * mean) * trials / (trials - 1);
            EXPECT_NEAR(mean, exact, 4 * std::sqrt(var[k] / trials)) << spp << " scheme " << k;
        }
        std::printf(
            "spp=%d M=%d: variance of the pixel mean: one stratified set %.3g, per camera sample "
            "%.3g (ratio %.2f), independent %.3g (ratio %.2f); sqrt(spp) = %.1f\n",
            spp, M, var[0], var[1], var[1] / var[0], var[2], var[2] / var[0], std::sqrt(spp));
        // The discontinuous part alone would give about sqrt(spp), the smooth part alone up to
        // spp (stratified variance ∝ N^(-2)); measured 5.2 (spp 4) and 9.5 (spp 16). A variance
        // from 20000 trials is good to a few %, so sqrt(spp) is a safe floor.
        EXPECT_GT(var[1] / var[0], std::sqrt(double(spp))) << spp;
        EXPECT_GT(var[2] / var[0], var[1] / var[0]) << spp;
    }
}

TEST(PixelSamplePosition, OneCameraSamplePerCellOfEqualArea) {
    const float largest = 0x1.fffffep-1f;
    for (int spp = 1; spp <= 40; ++spp) {
        const std::vector<int> cols = GatherStrataColumns(spp);
        for (float j : {0.0f, 0.5f, largest}) {
            std::vector<int> hits(spp, 0);
            for (int s = 0; s < spp; ++s) {
                float sx, sy;
                PixelSamplePosition(spp, cols, s, j, j, &sx, &sy);
                ASSERT_GE(sx, 0.0f);
                ASSERT_LT(sx, 1.0f);
                ASSERT_GE(sy, 0.0f);
                ASSERT_LT(sy, 1.0f);
                // The cell of (sx, sy) in the layout (rows of height cols[i]/spp), in double.
                int row = 0, first = 0;
                while (row + 1 < int(cols.size()) && double(sy) >= double(first + cols[row]) / spp)
                    first += cols[row++];
                ++hits[first + std::min(int(double(sx) * cols[row]), cols[row] - 1)];
            }
            for (int h : hits) EXPECT_EQ(h, 1) << "spp=" << spp;
        }
        // spp = n²: the n × n grid.
        const int n = int(std::lround(std::sqrt(double(spp))));
        if (n * n == spp)
            for (int s = 0; s < spp; ++s) {
                float sx, sy;
                PixelSamplePosition(spp, cols, s, 0.25f, 0.75f, &sx, &sy);
                EXPECT_NEAR(sx, (s % n + 0.25f) / n, 1e-6f);
                EXPECT_NEAR(sy, (s / n + 0.75f) / n, 1e-6f);
            }
    }
}

}  // namespace
}  // namespace mg
