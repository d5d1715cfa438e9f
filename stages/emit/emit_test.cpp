// Energy and distribution tests of photon emission against closed-form answers; every
// tolerance is a multiple of a standard error computed from the binomial/geometric law.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <iterator>

#include "formats/photons/photon_file.h"
#include "stages/emit/photon_emitter.h"
#include "stages/lights/light_distribution.h"
#include "tests/support/test_scenes.h"

namespace mg {
namespace {

std::vector<Photon> Trace(const Scene &scene, uint64_t n, uint64_t seed = 7) {
    RayTracer tracer(scene);
    LightDistribution lights(scene);
    EmitOptions opt;
    opt.photons = n;
    opt.seed = seed;
    std::vector<Photon> out;
    TracePhotonPaths(scene, tracer, lights, opt, 0, n, &out);
    return out;
}

PunctualLight Point(const Vec3 &p, const Rgb &intensity) {
    PunctualLight l;
    l.type = LightType::kPoint;
    l.position = p;
    l.intensity = intensity;
    return l;
}

TEST(Emit, PointLightPowerSplitsOneSixthPerFace) {
    Scene box = testing::MakeClosedBox(1, {0, 0, 0});
    box.lights.push_back(Point({0, 0, 0}, {1, 2, 3}));
    const uint64_t n = 120000;
    auto photons = Trace(box, n);
    ASSERT_EQ(photons.size(), n);  // albedo 0: exactly one stored hit per path
    Vec3d total;
    double floorG = 0;
    for (const auto &p : photons) {
        total += Vec3d(p.power);
        if (p.position.y < -0.999f) floorG += p.power.y;
        EXPECT_LT(Dot(p.direction, p.normal), 0.0f);
    }
    const double phi = 4 * kPiD;  // per unit intensity
    EXPECT_NEAR(total.x / phi, 1, 1e-4);
    EXPECT_NEAR(total.y / phi, 2, 2e-4);
    EXPECT_NEAR(total.z / phi, 3, 3e-4);
    const double p6 = 1.0 / 6, sigma = std::sqrt(p6 * (1 - p6) / n);
    EXPECT_NEAR(floorG / (2 * phi), p6, 4 * sigma);
}

TEST(Emit, SpotPowerMatchesNumericalIntegralOfFalloff) {
    PunctualLight spot;
    spot.type = LightType::kSpot;
    spot.intensity = {2, 2, 2};
    spot.cosInner = std::cos(0.3f);
    spot.cosOuter = std::cos(0.5f);
    // Phi = I * integral of t^2 over the sphere, by the midpoint rule in cos(theta).
    double integral = 0;
    const int steps = 200000;
    for (int i = 0; i < steps; ++i) {
        double c = -1 + (i + 0.5) * 2.0 / steps;
        integral += spot.SpotFalloff(float(c)) * 2.0 / steps;
    }
    EXPECT_NEAR(spot.Power().x / (2 * 2 * kPiD * integral), 1, 1e-4);
}

TEST(Emit, SpotDirectionsFollowGltfFalloff) {
    Scene box = testing::MakeClosedBox(1, {0, 0, 0});
    PunctualLight spot;
    spot.type = LightType::kSpot;
    spot.position = {0, -0.5f, 0};
    spot.direction = {0, 1, 0};
    spot.intensity = {1, 1, 1};
    spot.cosInner = std::cos(0.2f);
    spot.cosOuter = std::cos(0.6f);
    box.lights.push_back(spot);
    const uint64_t n = 100000;
    auto photons = Trace(box, n);
    ASSERT_EQ(photons.size(), n);
    // Histogram of cos(theta) to the axis; expected mass per bin = integral of t^2 dc.
    const int bins = 12;
    std::vector<double> counts(bins), expected(bins);
    double lo = spot.cosOuter, width = (1 - lo) / bins, norm = 0;
    for (int b = 0; b < bins; ++b) {
        for (int k = 0; k < 1000; ++k) expected[b] += spot.SpotFalloff(float(lo + (b + (k + 0.5) / 1000) * width));
        norm += expected[b];
    }
    for (const auto &p : photons) {
        float c = Dot(p.direction, spot.direction);
        ASSERT_GE(c, spot.cosOuter - 1e-5f);
        counts[std::min(bins - 1, int((c - lo) / width))] += 1;
    }
    for (int b = 0; b < bins; ++b) {
        double pb = expected[b] / norm, sigma = std::sqrt(pb * (1 - pb) / n);
        EXPECT_NEAR(counts[b] / n, pb, 5 * sigma + 1e-9) << "bin " << b;
    }
}

TEST(Emit, EmissiveTriangleAndPointShareByPower) {
    Scene box = testing::MakeClosedBox(1, {0, 0, 0});
    // A green quad emitter facing up above the floor, and a red point light.
    testing::AddQuad(&box, {0, -0.9f, 0}, {0.2f, 0, 0}, {0, 0, -0.2f}, {0, 0, 0}, {0, 3, 0});
    testing::FinishScene(&box);
    box.lights.push_back(Point({0, 0.5f, 0}, {1, 0, 0}));
    LightDistribution lights(box);
    const double phiQuad = kPiD * 3 * (0.4 * 0.4), phiPoint = 4 * kPiD;
    EXPECT_NEAR(lights.TotalPower().y, phiQuad, 1e-4 * phiQuad);
    EXPECT_NEAR(lights.TotalPower().x, phiPoint, 1e-4 * phiPoint);
    const uint64_t n = 100000;
    auto photons = Trace(box, n);
    Vec3d total;
    for (const auto &p : photons) {
        total += Vec3d(p.power);
        // The quad emits upward only: no green photon reaches the floor under it.
        if (p.power.y > 0) EXPECT_GT(p.position.y, -0.95f);
    }
    const double pRed = phiPoint / (phiPoint + phiQuad);
    const double sigma = (phiPoint + phiQuad) * std::sqrt(pRed * (1 - pRed) / n);
    EXPECT_NEAR(total.x, phiPoint, 4 * sigma);
    EXPECT_NEAR(total.y, phiQuad, 4 * sigma);
    EXPECT_NEAR(total.x + total.y, phiPoint + phiQuad, 1e-4 * (phiPoint + phiQuad));
}

TEST(Emit, StoresEveryBounceWithRussianRoulette) {
    const float rho = 0.5f;
    Scene box = testing::MakeClosedBox(1, {rho, rho, rho});
    box.lights.push_back(Point({0.1f, 0.2f, 0.3f}, {1, 1, 1}));
    const uint64_t n = 50000;
    auto photons = Trace(box, n);
    // Stored hits per path are geometric: mean 1/(1-rho), variance rho/(1-rho)^2.
    double mean = double(photons.size()) / n, sigma = std::sqrt(rho) / (1 - rho) / std::sqrt(n);
    EXPECT_NEAR(mean, 1 / (1 - rho), 4 * sigma);
    Vec3d total;
    for (const auto &p : photons) total += Vec3d(p.power);
    // Power is not rescaled for grey albedo (rho/max rho = 1): total = Phi * mean.
    EXPECT_NEAR(total.x / (4 * kPiD), mean, 1e-4 * mean);
}

std::string Slurp(const std::string &path) {
    std::ifstream f(path, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(f), {});
}

TEST(Emit, SameBytesForOneAndTwoThreads) {
    Scene box = testing::MakeClosedBox(1, {0.7f, 0.5f, 0.3f});
    box.lights.push_back(Point({0, 0, 0}, {1, 1, 1}));
    std::string files[2];
    for (int threads = 1; threads <= 2; ++threads) {
        EmitOptions opt;
        opt.photons = 30000;
        opt.chunkPaths = 1000;
        opt.threads = threads;
        files[threads - 1] = testing::TempPath("emit_t" + std::to_string(threads) + ".mgph");
        PhotonWriter writer(files[threads - 1], MakePhotonHeader(box, opt));
        EmitPhotons(box, opt, &writer);
        writer.Close();
    }
    std::string a = Slurp(files[0]), b = Slurp(files[1]);
    ASSERT_GT(a.size(), 30000u * 24);
    EXPECT_TRUE(a == b);
}

}  // namespace
}  // namespace mg
