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
        if (p.power.y > 0) {
            EXPECT_GT(p.position.y, -0.95f);
        }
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
        opt.surfaceSamples = 20000;
        files[threads - 1] = testing::TempPath("emit_t" + std::to_string(threads) + ".mgph");
        PhotonWriter writer(files[threads - 1], MakePhotonHeader(box, opt));
        EmitPhotons(box, opt, &writer);
        writer.Close();
    }
    std::string a = Slurp(files[0]), b = Slurp(files[1]);
    ASSERT_GT(a.size(), 30000u * 24 + 20000u * 16);
    EXPECT_TRUE(a == b);
}

// Surface Samples
// A closed box (walls facing inward, albedo 0.5) lit by a point light, with a closed slab
// 0.04 thick lying in it: photons reach the box's inner sides and the slab's outer sides only.
struct SampledScene {
    Scene scene;
    std::vector<Photon> photons;
    std::vector<SurfaceSample> samples;
    PhotonHeader header;
    EmitStats stats;
};
SampledScene EmitSampled(Scene scene, uint64_t photons, uint64_t points, const std::string &tag) {
    SampledScene r;
    r.scene = std::move(scene);
    EmitOptions opt;
    opt.photons = photons;
    opt.surfaceSamples = points;
    const std::string path = testing::TempPath(tag + ".mgph");
    {
        PhotonWriter writer(path, MakePhotonHeader(r.scene, opt));
        r.stats = EmitPhotons(r.scene, opt, &writer);
        writer.Close();
    }
    PhotonTrailer t;
    r.photons = ReadAllPhotons(path, &r.header, &t, &r.samples);
    EXPECT_EQ(t.sampleCount, r.samples.size());
    EXPECT_EQ(r.stats.samples.records, r.samples.size());
    return r;
}

Scene BoxWithSlab() {
    Scene box = testing::MakeClosedBox(1, {0.5f, 0.5f, 0.5f});
    testing::AddBox(&box, {0, -0.5f, 0}, {0.4f, 0.02f, 0.3f}, {0.5f, 0.5f, 0.5f});
    testing::FinishScene(&box);
    box.lights.push_back(Point({0.2f, 0.6f, 0.1f}, {1, 1, 1}));
    return box;
}

TEST(SurfaceSamples, CoverEveryReachedSideWithItsArea) {
    const uint64_t points = 100000;
    SampledScene s = EmitSampled(BoxWithSlab(), 20000, points, "sampled_box");
    const double boxArea = 24, slabArea = 2 * (0.8 * 0.6 + 0.8 * 0.04 + 0.6 * 0.04);
    EXPECT_NEAR(s.header.surfaceArea, boxArea + slabArea, 1e-5);
    EXPECT_DOUBLE_EQ(s.header.sampleArea, s.header.surfaceArea / points);
    const double as = s.header.sampleArea;
    // Every point placed, each with exactly one side: the box's inside, the slab's outside.
    EXPECT_NEAR(double(s.stats.samples.points), double(points), 1.0);
    EXPECT_EQ(s.samples.size(), s.stats.samples.points);
    double boxRecords = 0, slabRecords = 0, slabTop = 0;
    for (const SurfaceSample &x : s.samples) {
        const Vec3 p = x.position, n = x.normal;
        const bool onSlab = std::fabs(p.x) <= 0.4f + 1e-5f && std::fabs(p.z) <= 0.3f + 1e-5f &&
                            std::fabs(p.y + 0.5f) <= 0.02f + 1e-5f;
        if (onSlab) {
            ++slabRecords;
            // Outward: the normal points away from the slab's centre.
            EXPECT_GT(Dot(n, p - Vec3(0, -0.5f, 0)), 0) << p.x << " " << p.y << " " << p.z;
            if (n.y > 0.99f) ++slabTop;
        } else {
            ++boxRecords;
            EXPECT_LT(Dot(n, p), 0) << "a box wall's inner side faces the centre";
        }
    }
    // Error diffusion keeps each triangle's count within one sample of area / a_s, and a
    // surface's consecutive triangles share the rounding.
    EXPECT_NEAR(boxRecords * as, boxArea, 13 * as);
    EXPECT_NEAR(slabRecords * as, slabArea, 13 * as);
    EXPECT_NEAR(slabTop * as, 0.8 * 0.6, 3 * as);
    // Probes found the box's outside and the slab's inside unreachable.
    EXPECT_GT(s.stats.samples.sidesProbed, 20u);
    std::printf("records: box %.0f (area %.4f), slab %.0f (area %.4f), slab top %.4f\n",
                boxRecords, boxRecords * as, slabRecords, slabRecords * as, slabTop * as);
}

TEST(SurfaceSamples, KeepPointsThatLookOutOfAnOpenBox) {
    // A box open at +z (as the Cornell box is toward the camera), lit inside, with a block
    // standing on its floor. The block's front face looks out through the opening: its points'
    // probes mostly leave the scene, and such a point is exposed, not enclosed, so it keeps its
    // record (dropping those took a third of the Cornell short box's samples and made its
    // estimates 1.5x too bright). The floor under the block, which every probe finds closed,
    // is still dropped.
    Scene open;
    open.path = "<open box>";
    open.contentHash = 0x0b0e;
    const Rgb grey(0.5f, 0.5f, 0.5f);
    testing::AddQuad(&open, {0, -1, 0}, {1, 0, 0}, {0, 0, -1}, grey, {}, false);  // floor, +y
    testing::AddQuad(&open, {0, 1, 0}, {1, 0, 0}, {0, 0, 1}, grey, {}, false);    // ceiling
    testing::AddQuad(&open, {-1, 0, 0}, {0, 1, 0}, {0, 0, 1}, grey, {}, false);   // left
    testing::AddQuad(&open, {1, 0, 0}, {0, 0, 1}, {0, 1, 0}, grey, {}, false);    // right
    testing::AddQuad(&open, {0, 0, -1}, {1, 0, 0}, {0, 1, 0}, grey, {}, false);   // back
    testing::AddBox(&open, {0, -0.8f, 0}, {0.2f, 0.2f, 0.2f}, grey);
    testing::FinishScene(&open);
    open.lights.push_back(Point({0, 0.8f, -0.3f}, {1, 1, 1}));
    const uint64_t points = 100000;
    SampledScene s = EmitSampled(std::move(open), 50000, points, "sampled_open_box");
    const double as = s.header.sampleArea;
    double front = 0, floor = 0, underBlock = 0;
    for (const SurfaceSample &x : s.samples) {
        const Vec3 p = x.position, n = x.normal;
        if (n.z > 0.99f && std::fabs(p.z - 0.2f) < 1e-4f) ++front;
        if (n.y > 0.99f && std::fabs(p.y + 1) < 1e-4f) {
            ++floor;
            if (std::fabs(p.x) < 0.2f && std::fabs(p.z) < 0.2f) ++underBlock;
        }
    }
    std::printf("block front %.4f of 0.16, floor %.4f of 3.84, under the block %.4f; dropped %llu\n",
                front * as, floor * as, underBlock * as,
                (unsigned long long)s.stats.samples.droppedByPointProbes);
    EXPECT_NEAR(front * as, 0.16, 3 * as);
    EXPECT_EQ(underBlock, 0);
    EXPECT_NEAR(floor * as, 4 - 0.16, 0.01 * 3.84);
}

TEST(SurfaceSamples, CarryTheNormalAPhotonStoredThereCarries) {
    SampledScene s = EmitSampled(BoxWithSlab(), 20000, 20000, "sampled_normals");
    // The floor's photons and the floor's samples: the same normal, bit for bit (through the
    // same oct16 encoding), facing the side photons arrive on.
    Vec3 photonFloor, sampleFloor;
    int photons = 0, samples = 0;
    auto onFloor = [](const Vec3 &p) {
        return p.y < -0.999f && std::fabs(p.x) < 0.99f && std::fabs(p.z) < 0.99f;
    };
    for (const Photon &p : s.photons)
        if (onFloor(p.position)) {
            if (photons++ == 0) photonFloor = p.normal;
            EXPECT_EQ(p.normal, photonFloor);
        }
    for (const SurfaceSample &x : s.samples)
        if (onFloor(x.position)) {
            if (samples++ == 0) sampleFloor = x.normal;
            EXPECT_EQ(x.normal, sampleFloor);
        }
    ASSERT_GT(photons, 100);
    ASSERT_GT(samples, 100);
    EXPECT_EQ(photonFloor, sampleFloor);
    EXPECT_EQ(sampleFloor, Vec3(0, 1, 0));
}

TEST(SurfaceSamples, CountInADiscVariesFarLessThanRandomPoints) {
    // The floor's samples in discs of radius 0.05 (~160 samples each) at random centres well
    // inside it: independent uniform points would give a Poisson count (variance = mean); the
    // low-discrepancy placement must give a small fraction of that.
    SampledScene s = EmitSampled(BoxWithSlab(), 2000, 500000, "sampled_discs");
    std::vector<Vec3> floor;
    for (const SurfaceSample &x : s.samples)
        if (x.position.y < -0.999f) floor.push_back(x.position);
    ASSERT_GT(floor.size(), 50000u);
    Rng rng(5, 6);
    const float r = 0.05f;
    std::vector<double> counts;
    for (int k = 0; k < 300; ++k) {
        const float cx = -0.9f + 1.8f * rng.Uniform(), cz = -0.9f + 1.8f * rng.Uniform();
        int n = 0;
        for (const Vec3 &p : floor) n += (p.x - cx) * (p.x - cx) + (p.z - cz) * (p.z - cz) <= r * r;
        counts.push_back(n);
    }
    double mean = 0, var = 0;
    for (double c : counts) mean += c / counts.size();
    for (double c : counts) var += (c - mean) * (c - mean) / (counts.size() - 1);
    const double expected = kPiD * r * r / s.header.sampleArea;
    std::printf("disc counts: mean %.2f (expected %.2f), variance %.2f (Poisson %.2f)\n", mean,
                expected, var, mean);
    EXPECT_NEAR(mean, expected, 0.02 * expected);
    EXPECT_LT(var, 0.1 * mean);
}

TEST(SurfaceSamples, FollowTheAlphaMaskExactly) {
    // A quad (facing up, lit from above) whose texture's left half is opaque and right half
    // cut away by alphaMode MASK: its samples lie on the left half only, as many as its area.
    Scene box = testing::MakeClosedBox(1, {0.5f, 0.5f, 0.5f});
    const uint32_t mat =
        testing::AddQuad(&box, {0, 0, 0}, {0.5f, 0, 0}, {0, 0, -0.5f}, {0.5f, 0.5f, 0.5f}, {});
    const float uvs[8] = {0, 0, 1, 0, 1, 1, 0, 1};  // the quad's corners c-u-v, c+u-v, ...
    for (int k = 0; k < 8; ++k) box.uvs[box.uvs.size() - 8 + k] = uvs[k];
    Texture tex;
    tex.width = 2;
    tex.height = 1;
    tex.rgba = {1, 1, 1, 1, 1, 1, 1, 0};  // left texel alpha 1, right 0
    box.textures.push_back(tex);
    box.materials[mat].baseColorTexture = 0;
    box.materials[mat].alphaMode = AlphaMode::kMask;
    testing::FinishScene(&box);
    box.lights.push_back(Point({0, 0.6f, 0}, {1, 1, 1}));
    SampledScene s = EmitSampled(box, 20000, 200000, "sampled_mask");
    double kept = 0;
    for (const SurfaceSample &x : s.samples) {
        if (std::fabs(x.position.y) > 1e-6f) continue;
        EXPECT_LE(x.position.x, 1e-6f) << "a sample where the mask cuts the quad away";
        kept += x.normal.y > 0;  // the lit top side (the bottom is lit by the floor too)
    }
    EXPECT_NEAR(kept * s.header.sampleArea, 0.5, 2 * s.header.sampleArea);
    EXPECT_GT(s.stats.samples.maskedPoints, 0u);
}

}  // namespace
}  // namespace mg
