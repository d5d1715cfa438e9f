// Layer building against closed-form answers and brute-force references.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <fstream>
#include <iterator>

#include "formats/layer/layer_file.h"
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

LayerHeader HeaderFor(float radius, uint32_t level) {
    LayerHeader h;
    h.level = level;
    h.radius = radius;
    h.radius0 = radius / std::pow(2.0f, float(level));
    h.sceneDiagonal = 10;
    return h;
}

bool Interior(const Vec3 &p, float side, float margin) {
    return p.x > margin && p.y > margin && p.x < side - margin && p.y < side - margin;
}

TEST(Layer0, UniformPlaneGivesAnalyticIrradiance) {
    const uint64_t n = 400000;
    const float side = 1, power = 8, r0 = 0.05f;
    auto photons = UniformPlane(n, side, power, 3);
    // Photons claiming the front normal but travelling away from it must not count.
    auto wrongSide = UniformPlane(20000, side, 1000, 4);
    for (auto &p : wrongSide) p.direction = -p.direction;
    photons.insert(photons.end(), wrongSide.begin(), wrongSide.end());
    LayerOptions opt;
    LayerBuildStats stats;
    auto est = BuildLayer0(photons, r0, opt, &stats);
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

TEST(LayerK, UniformFieldKeepsItsValueExactly) {
    // A layer 0 whose every estimate is E: every later layer must be E too.
    Rng rng(9, 0);
    std::vector<LayerEstimate> est(5000);
    for (auto &x : est) {
        Vec3 p(rng.Uniform() * 2, rng.Uniform() * 2, 0);
        for (int a = 0; a < 3; ++a) x.position[a] = p[a];
        EncodeOct16({0, 0, 1}, x.normal);
        x.irradiance[0] = x.irradiance[1] = x.irradiance[2] = 3.25f;
        x.radius = 0.02f;
    }
    std::string path = testing::TempPath("uniform_l0.mglayer");
    WriteLayerFile(path, HeaderFor(0.02f, 0), est);
    for (int level = 1; level <= 4; ++level) {
        IrradianceLayer parent(path);
        float r = parent.header().radius * 2;
        auto next = BuildNextLayer(parent, r, LayerOptions(), nullptr);
        ASSERT_FALSE(next.empty());
        for (const auto &x : next) ASSERT_FLOAT_EQ(x.irradiance[1], 3.25f);
        path = testing::TempPath("uniform_l" + std::to_string(level) + ".mglayer");
        WriteLayerFile(path, HeaderFor(r, level), next);
    }
}

TEST(LayerK, UniformPhotonsStayWithinNoiseAcrossLevels) {
    const uint64_t n = 300000;
    const float side = 1, power = 2, r0 = 0.02f;
    auto est = BuildLayer0(UniformPlane(n, side, power, 5), r0, LayerOptions(), nullptr);
    std::string path = testing::TempPath("noise_l0.mglayer");
    WriteLayerFile(path, HeaderFor(r0, 0), est);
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
    auto all = [&](uint32_t, const std::function<void(uint32_t)> &f) {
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

LayerEstimate Estimate(const Vec3 &p, float e, float radius, const Vec3 &n = {0, 0, 1}) {
    LayerEstimate x;
    for (int a = 0; a < 3; ++a) x.position[a] = p[a];
    EncodeOct16(n, x.normal);
    x.irradiance[0] = x.irradiance[1] = x.irradiance[2] = e;
    x.radius = radius;
    return x;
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
    opt.spacing = 0;  // every estimate becomes a site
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
    auto est = BuildLayer0(photons, r0, LayerOptions(), nullptr);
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
    std::string bytes[2];
    for (int t = 1; t <= 2; ++t) {
        LayerOptions opt;
        opt.threads = t;
        std::string p0 = testing::TempPath("det0_" + std::to_string(t));
        WriteLayerFile(p0, HeaderFor(0.03f, 0), BuildLayer0(photons, 0.03f, opt, nullptr));
        IrradianceLayer l0(p0);
        std::string p1 = testing::TempPath("det1_" + std::to_string(t));
        WriteLayerFile(p1, HeaderFor(0.06f, 1), BuildNextLayer(l0, 0.06f, opt, nullptr));
        bytes[t - 1] = Slurp(p0) + Slurp(p1);
    }
    ASSERT_GT(bytes[0].size(), 1000u);
    EXPECT_TRUE(bytes[0] == bytes[1]);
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
    PhotonHeader h;
    h.emittedCount = n;
    h.totalPower = {1, 1, 1};
    h.sceneBounds.Extend(Vec3(0, 0, 0));
    h.sceneBounds.Extend(Vec3(1, 1, 1));
    h.chunkPhotons = 4096;
    std::string path = testing::TempPath(name);
    PhotonWriter writer(path, h);
    for (uint64_t first = 0; first < n; first += h.chunkPhotons) {
        uint64_t count = std::min<uint64_t>(h.chunkPhotons, n - first);
        writer.WriteChunk(photons.data() + first, count, first, count);
    }
    writer.Close();
    return path;
}

TEST(Layer0Partitioned, SameBytesAsTheInMemoryBuild) {
    // Small runs split every bucket across runs; small ranges make most sites' discs and marks
    // cross a range boundary, so the halo and the mark carry-over decide the result.
    const uint64_t n = 120000;
    const std::string photonPath = WriteVariedPhotonFile("ooc_photons.mgph", n);
    const std::vector<Photon> photons = ReadAllPhotons(photonPath);
    struct Case {
        float spacing, threshold;
        uint64_t rangePhotons;
    };
    // Default spacing (reach r_0) with ranges of about 15k photons and of one bucket each;
    // spacing 1.5 r_0 (reach = the spacing) with a looser normal threshold.
    for (const Case &c : {Case{-1, 0.9f, 15000}, Case{-1, 0.9f, 1}, Case{1.5f, 0.5f, 15000}}) {
        SCOPED_TRACE("spacing " + std::to_string(c.spacing) + " range " +
                     std::to_string(c.rangePhotons));
        LayerOptions opt;
        opt.spacing = c.spacing;
        opt.normalThreshold = c.threshold;
        const float r0 = 0.04f;
        LayerBuildStats memStats, partStats;
        std::vector<LayerEstimate> mem = BuildLayer0(photons, r0, opt, &memStats);
        PartitionOptions po;
        po.runPhotons = 7777;
        po.rangePhotons = c.rangePhotons;
        po.spillDirectory = ::testing::TempDir();
        PartitionStats ps;
        std::vector<LayerEstimate> part =
            BuildLayer0Partitioned(photonPath, r0, opt, po, &partStats, &ps);
        EXPECT_EQ(ps.runs, (n + po.runPhotons - 1) / po.runPhotons);
        EXPECT_GT(ps.ranges, 20u);
        EXPECT_GT(ps.loadedPhotons, n + n / 2) << "halos must be loaded";
        EXPECT_EQ(partStats.candidates, n);
        ASSERT_GT(mem.size(), 300u);
        EXPECT_EQ(partStats.sites, memStats.sites);
        EXPECT_EQ(partStats.meanContributors, memStats.meanContributors);
        // Bit-identical files, and the estimates already in the same order before the writer
        // sorts them.
        ASSERT_EQ(part.size(), mem.size());
        EXPECT_EQ(std::memcmp(part.data(), mem.data(), mem.size() * sizeof(LayerEstimate)), 0);
        const std::string a = testing::TempPath("ooc_mem.mglayer"),
                          b = testing::TempPath("ooc_part.mglayer");
        WriteLayerFile(a, HeaderFor(r0, 0), mem);
        WriteLayerFile(b, HeaderFor(r0, 0), part);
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
