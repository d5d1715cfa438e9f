// BinGuideRecords against an independent computation (double precision, atan2 for the bins),
// and its AVX2 kernel against the scalar one bit for bit.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <vector>

#include "stages/core/rng.h"
#include "stages/core/sampling.h"
#include "stages/render/guide_binning.h"
#include "stages/render/guide_distribution.h"

namespace mg {
namespace {

// Records around p: most within a few units, some right next to p (the floor), some below
// its horizon, and some exactly in its tangent plane (z = 0: no mass).
std::vector<GuideRecord> RandomRecords(Rng &rng, const Vec3 &p, const Vec3 &n, size_t count) {
    std::vector<GuideRecord> out;
    Vec3 t1, t2;
    OrthonormalBasis(n, &t1, &t2);
    for (size_t i = 0; i < count; ++i) {
        Vec3 d = UniformSphere(rng.Uniform(), rng.Uniform());
        const float u = rng.Uniform();
        float len = u < 0.05f ? 0.01f * rng.Uniform() : 0.1f + 5 * rng.Uniform();
        if (u > 0.97f) d = t1 * (rng.Uniform() - 0.5f) + t2 * (rng.Uniform() - 0.5f);  // z = 0
        const Vec3 q = p + d * len;
        out.push_back({{q.x, q.y, q.z}, 0.1f + rng.Uniform()});
    }
    return out;
}

TEST(GuideBinning, MatchesADoublePrecisionSumWithAtan2Bins) {
    Rng rng(5, 0);
    const Vec3 p(0.3f, -1.2f, 2.0f), n = Normalize(Vec3(0.2f, 0.9f, -0.4f));
    Vec3 t1, t2;
    OrthonormalBasis(n, &t1, &t2);
    const float minD2 = 0.01f;
    const std::vector<GuideRecord> records = RandomRecords(rng, p, n, 4001);
    std::vector<double> want(kGuideBins, 0.0);
    std::vector<bool> nearEdge(kGuideBins, false);
    for (const GuideRecord &r : records) {
        const double v[3] = {double(r.p[0]) - p.x, double(r.p[1]) - p.y, double(r.p[2]) - p.z};
        const double x = v[0] * t1.x + v[1] * t1.y + v[2] * t1.z,
                     y = v[0] * t2.x + v[1] * t2.y + v[2] * t2.z,
                     z = v[0] * n.x + v[1] * n.y + v[2] * n.z;
        if (!(z > 1e-6)) continue;
        const double d2 = x * x + y * y + z * z;
        double phi = std::atan2(y, x);
        if (phi < 0) phi += 2 * kPiD;
        const double fc = phi / (2 * kPiD) * kGuideCols, fr = (x * x + y * y) / d2 * kGuideRows;
        const int bin = std::min(int(fr), kGuideRows - 1) * kGuideCols + int(fc) % kGuideCols;
        want[bin] += r.w * (z / std::sqrt(d2)) / std::max(d2, double(minD2));
        if (std::fabs(fc - std::round(fc)) < 1e-3 || std::fabs(fr - std::round(fr)) < 1e-3)
            nearEdge[bin] = true;  // either neighbour may have this record
    }
    for (GuideBinningKernel kernel : {GuideBinningKernel::kScalar, BestGuideBinningKernel()}) {
    float mass[kGuideBins];
    BinGuideRecords(records, p, n, t1, t2, minD2, mass, kernel);
    int compared = 0;
    double total = 0, wantTotal = 0;
    for (int b = 0; b < kGuideBins; ++b) {
        total += mass[b];
        wantTotal += want[b];
        if (nearEdge[b]) continue;
        EXPECT_NEAR(mass[b], want[b], 1e-4 * want[b] + 1e-6) << "bin " << b;
        ++compared;
    }
    EXPECT_GT(compared, kGuideBins / 2);
    EXPECT_NEAR(total, wantTotal, 1e-4 * wantTotal);
    }
}

TEST(GuideBinning, Avx2KernelGivesTheScalarBits) {
    if (BestGuideBinningKernel() != GuideBinningKernel::kAvx2) GTEST_SKIP() << "no AVX2 here";
    Rng rng(11, 0);
    for (int trial = 0; trial < 200; ++trial) {
        const Vec3 p(rng.Uniform() * 4 - 2, rng.Uniform() * 4 - 2, rng.Uniform() * 4 - 2);
        const Vec3 n = UniformSphere(rng.Uniform(), rng.Uniform());
        Vec3 t1, t2;
        OrthonormalBasis(n, &t1, &t2);
        // Every tail length 0..7 past the groups of eight.
        const std::vector<GuideRecord> records = RandomRecords(rng, p, n, size_t(trial * 13 % 300));
        const float minD2 = trial % 2 ? 0.0f : 0.04f;
        float scalar[kGuideBins], avx2[kGuideBins];
        BinGuideRecords(records, p, n, t1, t2, minD2, scalar, GuideBinningKernel::kScalar);
        BinGuideRecords(records, p, n, t1, t2, minD2, avx2, GuideBinningKernel::kAvx2);
        ASSERT_EQ(std::memcmp(scalar, avx2, sizeof scalar), 0) << "trial " << trial;
    }
}

}  // namespace
}  // namespace mg
