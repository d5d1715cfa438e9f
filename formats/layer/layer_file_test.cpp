#include "formats/layer/layer_file.h"

#include <fcntl.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "formats/common/crc32c.h"
#include "formats/common/format_error.h"
#include "tests/support/scratch_dir.h"

namespace mg {
namespace {

// ---- helpers ----

// Per process: ctest -j runs the cases of one binary in parallel processes.
std::string TempPath(const std::string &name) {
    return mg::test::ScratchPath(name);
}

std::vector<unsigned char> ReadAll(const std::string &path) {
    std::ifstream in(path, std::ios::binary);
    return std::vector<unsigned char>(std::istreambuf_iterator<char>(in), {});
}

void WriteAll(const std::string &path, const std::vector<unsigned char> &bytes) {
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char *>(bytes.data()), bytes.size());
}

template <typename T>
T Get(const std::vector<unsigned char> &b, size_t at) {
    T v;
    std::memcpy(&v, b.data() + at, sizeof v);
    return v;
}
template <typename T>
void Put(std::vector<unsigned char> &b, size_t at, T v) {
    std::memcpy(b.data() + at, &v, sizeof v);
}

// Offsets from README.md's layout.
constexpr size_t kHeaderCrcAt = 204, kTableAt = 208, kTableCrcAt = 280, kEstimatesAt = 320;
size_t CellsAt(const std::vector<unsigned char> &b) { return Get<uint64_t>(b, kTableAt + 48); }
size_t CellBytes(const std::vector<unsigned char> &b) { return Get<uint64_t>(b, kTableAt + 56); }
void FixHeaderCrc(std::vector<unsigned char> &b) {
    Put(b, kHeaderCrcAt, Crc32c(b.data(), kHeaderCrcAt));
}
void FixCellCrc(std::vector<unsigned char> &b) {
    Put(b, kTableAt + 64, Crc32c(b.data() + CellsAt(b), CellBytes(b)));
    Put(b, kTableCrcAt, Crc32c(b.data() + kTableAt, kTableCrcAt - kTableAt));
}

LayerEstimate MakeEstimate(Vec3 p, Vec3 n, Rgb e, float area) {
    LayerEstimate est{};
    est.position[0] = p.x, est.position[1] = p.y, est.position[2] = p.z;
    EncodeOct16(Normalize(n), est.normal);
    est.irradiance[0] = e.x, est.irradiance[1] = e.y, est.irradiance[2] = e.z;
    est.area = area;
    return est;
}

// Points on the six walls of the unit box plus a uniform cloud, so both surface-like and
// volume-like cell occupancy are exercised.
std::vector<LayerEstimate> RandomEstimates(size_t n, uint64_t seed, float radius) {
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<float> u(0, 1);
    std::vector<LayerEstimate> v;
    for (size_t i = 0; i < n; ++i) {
        Vec3 p(u(rng), u(rng), u(rng)), nrm(u(rng) - 0.5f, u(rng) - 0.5f, u(rng) - 0.5f);
        if (i % 4 != 0) {
            int wall = int(i % 6);
            p[wall / 2] = float(wall % 2);
            nrm = Vec3();
            nrm[wall / 2] = wall % 2 ? -1.0f : 1.0f;
        }
        v.push_back(MakeEstimate(p, nrm, Rgb(u(rng), u(rng), float(i)), radius));
    }
    return v;
}

LayerHeader MakeHeader(float radius) {
    LayerHeader h;
    h.level = 3;
    h.radius = radius;
    h.sceneHash = 0x1122334455667788ull;
    h.parentHash = 0x99aabbccddeeff00ull;
    h.origin = Vec3d(1e5, -2.5, 0.125);
    h.sceneDiagonal = 1.7320508f;
    h.radius0 = radius / 8;
    h.factor = 2;
    h.spacingFraction = 0.75f;
    h.normalThreshold = 0.9f;
    h.emittedPhotons = 1000000;
    h.estimate = LayerEstimateKind::kPaper;  // not the default: the round trip must keep it
    return h;
}

bool SameBytes(const LayerEstimate &a, const LayerEstimate &b) {
    return std::memcmp(&a, &b, sizeof a) == 0;
}
bool BytesLess(const LayerEstimate &a, const LayerEstimate &b) {
    return std::memcmp(&a, &b, sizeof a) < 0;
}

std::vector<uint64_t> BruteWithin(const IrradianceLayer &l, Vec3 p, float r) {
    std::vector<uint64_t> out;
    for (uint64_t i = 0; i < l.size(); ++i) {
        float dx = l[i].position[0] - p.x, dy = l[i].position[1] - p.y, dz = l[i].position[2] - p.z;
        if (dx * dx + dy * dy + dz * dz <= r * r) out.push_back(i);
    }
    return out;
}

std::vector<uint64_t> GridWithin(const IrradianceLayer &l, Vec3 p, float r) {
    std::vector<uint64_t> out;
    l.ForEachWithin(p, r, [&](const LayerEstimate &e, uint64_t i) {
        EXPECT_EQ(&e, &l[i]);
        out.push_back(i);
    });
    std::sort(out.begin(), out.end());
    return out;
}

// ForEachCellWithin's cells, their estimates tested by the caller as its users do.
std::vector<uint64_t> CellsWithin(const IrradianceLayer &l, Vec3 p, float r) {
    std::vector<uint64_t> out;
    l.ForEachCellWithin(p, r, [&](const IrradianceLayer::CellRange &c) {
        EXPECT_EQ(c.estimates, l.data() + c.begin);
        for (uint32_t i = 0; i < c.count; ++i) {
            const LayerEstimate &e = c.estimates[i];
            float dx = e.position[0] - p.x, dy = e.position[1] - p.y, dz = e.position[2] - p.z;
            if (dx * dx + dy * dy + dz * dz <= r * r) out.push_back(c.begin + i);
        }
    });
    std::sort(out.begin(), out.end());
    return out;
}

template <typename Pred>
int64_t BruteNearest(const IrradianceLayer &l, Vec3 p, float maxR, Pred pred) {
    int64_t best = -1;
    float bestD2 = maxR * maxR;
    for (uint64_t i = 0; i < l.size(); ++i) {
        float dx = l[i].position[0] - p.x, dy = l[i].position[1] - p.y, dz = l[i].position[2] - p.z;
        float d2 = dx * dx + dy * dy + dz * dz;
        if ((d2 < bestD2 || (d2 == bestD2 && best < 0)) && pred(l[i]))
            best = int64_t(i), bestD2 = d2;
    }
    return best;
}

// Opens and verifies; returns the FormatError message, or "" when the file is accepted.
std::string OpenError(const std::string &path, bool verify = true) {
    try {
        IrradianceLayer l(path);
        if (verify) l.Verify();
        return "";
    } catch (const FormatError &e) {
        return e.what();
    }
}

// ---- round trip ----

TEST(LayerFile, RoundTripKeepsEveryEstimateAndHeaderField) {
    const float r = 0.02f;
    auto in = RandomEstimates(5000, 1, r);
    std::string path = TempPath("roundtrip.mglayer");
    LayerHeader h = MakeHeader(r);
    uint64_t hash = WriteLayerFile(path, h, in);
    IrradianceLayer l(path);
    l.Verify();
    ASSERT_EQ(l.size(), in.size());
    const LayerHeader &g = l.header();
    EXPECT_EQ(g.level, 3u);
    EXPECT_EQ(g.radius, r);
    EXPECT_EQ(g.count, 5000u);
    EXPECT_EQ(g.sceneHash, h.sceneHash);
    EXPECT_EQ(g.parentHash, h.parentHash);
    EXPECT_EQ(g.contentHash, hash);
    EXPECT_NE(hash, 0u);
    EXPECT_EQ(g.origin, h.origin);
    EXPECT_EQ(g.sceneDiagonal, h.sceneDiagonal);
    EXPECT_EQ(g.radius0, h.radius0);
    EXPECT_EQ(g.factor, h.factor);
    EXPECT_EQ(g.spacingFraction, h.spacingFraction);
    EXPECT_EQ(g.normalThreshold, h.normalThreshold);
    EXPECT_EQ(g.estimate, LayerEstimateKind::kPaper);
    EXPECT_EQ(g.emittedPhotons, h.emittedPhotons);
    Bounds3 b;
    for (const auto &e : in) b.Extend(e.Position());
    EXPECT_EQ(g.bounds.lower, b.lower);
    EXPECT_EQ(g.bounds.upper, b.upper);
    EXPECT_EQ(l.path(), path);
    EXPECT_DOUBLE_EQ(l.cellSize(), double(kLayerCellSizeFactor) * r);

    // Bit-exact multiset equality: every input estimate present exactly once.
    std::vector<LayerEstimate> out(l.data(), l.data() + l.size());
    std::sort(in.begin(), in.end(), BytesLess);
    std::sort(out.begin(), out.end(), BytesLess);
    for (size_t i = 0; i < in.size(); ++i) ASSERT_TRUE(SameBytes(in[i], out[i])) << i;
}

TEST(LayerFile, SameSetInAnotherOrderGivesIdenticalBytes) {
    auto in = RandomEstimates(3000, 2, 0.03f);
    in.push_back(in[17]);  // an exact duplicate: the byte tie-break must still be total
    in.push_back(in[5]);
    std::string a = TempPath("order_a.mglayer"), b = TempPath("order_b.mglayer");
    uint64_t ha = WriteLayerFile(a, MakeHeader(0.03f), in);
    std::shuffle(in.begin(), in.end(), std::mt19937_64(9));
    uint64_t hb = WriteLayerFile(b, MakeHeader(0.03f), in);
    EXPECT_EQ(ha, hb);
    EXPECT_EQ(ReadAll(a), ReadAll(b));
}

TEST(LayerFile, ContentHashDependsOnValuesAndHeader) {
    auto in = RandomEstimates(100, 3, 0.05f);
    uint64_t h0 = WriteLayerFile(TempPath("h0.mglayer"), MakeHeader(0.05f), in);
    in[40].irradiance[1] += 1;
    uint64_t h1 = WriteLayerFile(TempPath("h1.mglayer"), MakeHeader(0.05f), in);
    LayerHeader other = MakeHeader(0.05f);
    other.parentHash ^= 1;
    uint64_t h2 = WriteLayerFile(TempPath("h2.mglayer"), other, in);
    EXPECT_NE(h0, h1);
    EXPECT_NE(h1, h2);
}

TEST(LayerFile, WritesToStdout) {
    auto in = RandomEstimates(300, 4, 0.05f);
    std::string file = TempPath("file.mglayer"), piped = TempPath("stdout.mglayer");
    WriteLayerFile(file, MakeHeader(0.05f), in);
    std::fflush(stdout);
    int saved = dup(1);
    int fd = open(piped.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    ASSERT_GE(fd, 0);
    dup2(fd, 1);
    close(fd);
    WriteLayerFile("-", MakeHeader(0.05f), in);
    std::fflush(stdout);
    dup2(saved, 1);
    close(saved);
    EXPECT_EQ(ReadAll(file), ReadAll(piped));
}

TEST(LayerFile, WriterRejectsBadInput) {
    auto in = RandomEstimates(10, 5, 0.05f);
    EXPECT_THROW(WriteLayerFile(TempPath("bad.mglayer"), MakeHeader(0), in), FormatError);
    EXPECT_THROW(WriteLayerFile(TempPath("bad.mglayer"), MakeHeader(NAN), in), FormatError);
    in[3].position[1] = NAN;
    EXPECT_THROW(WriteLayerFile(TempPath("bad.mglayer"), MakeHeader(0.05f), in), FormatError);
    EXPECT_FALSE(std::ifstream(TempPath("bad.mglayer")).good());
}

TEST(LayerFile, HugeExtentCoarsensGridInsteadOfOverflowingMorton) {
    // 10^7 units of extent with r = 10^-3: 10^10 cells per axis would not fit 21 bits.
    std::vector<LayerEstimate> in = {MakeEstimate({0, 0, 0}, {0, 0, 1}, {1, 1, 1}, 1e-3f),
                                     MakeEstimate({1e7f, 5, -3}, {0, 0, 1}, {2, 2, 2}, 1e-3f)};
    std::string path = TempPath("huge.mglayer");
    WriteLayerFile(path, MakeHeader(1e-3f), in);
    IrradianceLayer l(path);
    l.Verify();
    EXPECT_GE(l.cellSize(), 1e7 / double(1 << 21));
    EXPECT_EQ(GridWithin(l, {1e7f, 5, -3}, 1e-3f), std::vector<uint64_t>{1});
    EXPECT_EQ(l.Nearest({9e6f, 0, 0}, INFINITY, [](const LayerEstimate &) { return true; }), 1);
}

// ---- queries against brute force ----

void CheckQueries(const IrradianceLayer &l, uint64_t seed, int queries) {
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<float> u(-0.3f, 1.3f);  // some outside the bounds
    const float r = l.header().radius;
    const float radii[] = {0,        std::numeric_limits<float>::denorm_min(),
                           1e-40f,   1e-6f * r,
                           0.1f * r, 0.5f * r,
                           r,        2 * r,
                           3 * r,    20 * r,
                           1e4f * r};
    auto facingUp = [](const LayerEstimate &e) { return e.Normal().z > 0.5f; };
    auto always = [](const LayerEstimate &) { return true; };
    for (int q = 0; q < queries; ++q) {
        Vec3 p(u(rng), u(rng), u(rng));
        if (q % 3 == 0 && l.size() > 0) p = l[rng() % l.size()].Position();  // on an estimate
        for (float radius : radii) {
            ASSERT_EQ(GridWithin(l, p, radius), BruteWithin(l, p, radius))
                << "p=(" << p.x << "," << p.y << "," << p.z << ") radius=" << radius;
            ASSERT_EQ(CellsWithin(l, p, radius), BruteWithin(l, p, radius)) << radius;
            ASSERT_EQ(l.Nearest(p, radius, always), BruteNearest(l, p, radius, always)) << radius;
            ASSERT_EQ(l.Nearest(p, radius, facingUp), BruteNearest(l, p, radius, facingUp))
                << radius;
        }
        ASSERT_EQ(l.Nearest(p, INFINITY, always), BruteNearest(l, p, INFINITY, always));
        ASSERT_EQ(l.Nearest(p, INFINITY, facingUp), BruteNearest(l, p, INFINITY, facingUp));
    }
}

TEST(LayerQuery, MatchesBruteForceOnRandomData) {
    for (float cellRadius : {0.01f, 0.05f, 0.3f}) {
        std::string path = TempPath("query.mglayer");
        WriteLayerFile(path, MakeHeader(cellRadius), RandomEstimates(4000, 11, cellRadius));
        IrradianceLayer l(path);
        CheckQueries(l, 12, 150);
    }
}

TEST(LayerQuery, SingleEstimateAndEmptyLayers) {
    std::string one = TempPath("one.mglayer"), none = TempPath("none.mglayer");
    WriteLayerFile(one, MakeHeader(0.1f),
                   {MakeEstimate({0.5f, 0.25f, -4}, {0, 1, 0}, {1, 2, 3}, 0.1f)});
    WriteLayerFile(none, MakeHeader(0.1f), {});
    IrradianceLayer l1(one), l0(none);
    l1.Verify();
    l0.Verify();
    ASSERT_EQ(l1.size(), 1u);
    EXPECT_EQ(l0.size(), 0u);
    EXPECT_TRUE(l0.header().bounds.Empty());
    CheckQueries(l1, 13, 60);
    CheckQueries(l0, 14, 20);
    EXPECT_EQ(GridWithin(l1, {0.5f, 0.25f, -4}, 0), std::vector<uint64_t>{0});
    EXPECT_EQ(l1.Nearest({100, 100, 100}, INFINITY, [](const LayerEstimate &) { return true; }), 0);
    EXPECT_EQ(l1.Nearest({100, 100, 100}, 1, [](const LayerEstimate &) { return true; }), -1);
    EXPECT_EQ(l0.Nearest({0, 0, 0}, INFINITY, [](const LayerEstimate &) { return true; }), -1);
}

TEST(LayerQuery, EstimatesExactlyOnCellBoundaries) {
    // Cell edge = kLayerCellSizeFactor * r = 0.25 exactly, origin 0: a lattice of estimates
    // on cell faces, edges and corners, queried from lattice points with lattice radii.
    const float r = 0.25f / kLayerCellSizeFactor, c = 0.25f;
    std::vector<LayerEstimate> in;
    for (int x = 0; x <= 8; ++x)
        for (int y = 0; y <= 8; ++y)
            for (int z = 0; z <= 2; ++z)
                in.push_back(MakeEstimate({x * c / 2, y * c / 2, z * c}, {0, 0, 1}, {1, 1, 1}, r));
    std::string path = TempPath("lattice.mglayer");
    WriteLayerFile(path, MakeHeader(r), in);
    IrradianceLayer l(path);
    l.Verify();
    ASSERT_DOUBLE_EQ(l.cellSize(), 0.25);
    auto always = [](const LayerEstimate &) { return true; };
    for (int x = 0; x <= 8; ++x)
        for (int y = 0; y <= 8; ++y)
            for (float radius : {0.0f, c / 2, c, 1.5f * c, 2 * c}) {
                Vec3 p(x * c / 2, y * c / 2, c);
                ASSERT_EQ(GridWithin(l, p, radius), BruteWithin(l, p, radius)) << x << " " << y;
                ASSERT_EQ(l.Nearest(p, radius, always), BruteNearest(l, p, radius, always));
            }
    CheckQueries(l, 15, 60);
}

TEST(LayerQuery, ZeroAndDenormalRadiiAgreeWithBruteForceInEveryQuery) {
    // Estimates 1e-23 apart near the origin, in cells of 1e-26: their float squared distances
    // underflow to 0 or a denormal, so the float test accepts some of them at radius 0 and at
    // denormal radii although they lie hundreds of cells from the query point.
    const float r = 1e-30f;
    std::vector<LayerEstimate> in;
    int k = 0;
    for (float dx : {0.0f, 1e-45f, 1e-38f, 1e-23f, -2e-23f, 5e-23f, 1e-22f, 3e-20f})
        for (float dy : {0.0f, 1e-23f})
            in.push_back(
                MakeEstimate({dx, dy, 0}, {0, k % 2 ? 1.0f : -1.0f, 1}, {1, 1, float(k)}, r)),
                ++k;
    std::string path = TempPath("denormal.mglayer");
    WriteLayerFile(path, MakeHeader(r), in);
    IrradianceLayer l(path);
    l.Verify();
    ASSERT_LT(l.cellSize(), 1e-25);
    // The edge this test is about: at radius 0 the float test takes more than the exact hits.
    ASSERT_GT(BruteWithin(l, {0, 0, 0}, 0).size(), 3u);
    auto always = [](const LayerEstimate &) { return true; };
    auto facingUp = [](const LayerEstimate &e) { return e.Normal().y > 0; };
    const float radii[] = {0,      std::numeric_limits<float>::denorm_min(),
                           1e-40f, std::numeric_limits<float>::min(),
                           1e-23f, 3e-23f,
                           1e-20f, r};
    std::vector<Vec3> points = {{0, 0, 0}, {2e-23f, -1e-23f, 0}, {1e-23f, 1e-23f, 1e-23f}};
    for (uint64_t i = 0; i < l.size(); ++i) points.push_back(l[i].Position());
    for (const Vec3 &p : points)
        for (float radius : radii) {
            const auto want = BruteWithin(l, p, radius);
            ASSERT_EQ(GridWithin(l, p, radius), want) << p.x << " " << p.y << " r=" << radius;
            ASSERT_EQ(CellsWithin(l, p, radius), want) << p.x << " " << p.y << " r=" << radius;
            ASSERT_EQ(l.Nearest(p, radius, always), BruteNearest(l, p, radius, always))
                << p.x << " " << p.y << " r=" << radius;
            ASSERT_EQ(l.Nearest(p, radius, facingUp), BruteNearest(l, p, radius, facingUp))
                << p.x << " " << p.y << " r=" << radius;
        }
}

TEST(LayerQuery, NearestBreaksTiesByLowestIndex) {
    std::vector<LayerEstimate> in;
    for (int i = 0; i < 8; ++i)  // eight estimates at distance 1 from the origin
        in.push_back(
            MakeEstimate({i & 1 ? 1.0f : -1.0f, 0, float(i)}, {0, 0, 1}, {1, 1, float(i)}, 0.2f));
    for (auto &e : in) e.position[2] = 0;
    std::string path = TempPath("ties.mglayer");
    WriteLayerFile(path, MakeHeader(0.2f), in);
    IrradianceLayer l(path);
    auto always = [](const LayerEstimate &) { return true; };
    EXPECT_EQ(l.Nearest({0, 0, 0}, 2, always), BruteNearest(l, {0, 0, 0}, 2, always));
    EXPECT_EQ(l.Nearest({0, 0, 0}, 2, always), 0);
    auto odd = [](const LayerEstimate &e) { return int(e.irradiance[2]) % 2 == 1; };
    int64_t i = l.Nearest({0, 0, 0}, 2, odd);
    ASSERT_GE(i, 0);
    EXPECT_TRUE(odd(l[i]));
    EXPECT_EQ(i, BruteNearest(l, {0, 0, 0}, 2, odd));
    EXPECT_EQ(l.Nearest({0, 0, 0}, 0.99f, always), -1);
}

// Most of a cell refused by pred, nearest first (a thin wall's back, a corner): Nearest gives
// up trying nearest first after a few and tries the rest in index order; the same answer.
TEST(LayerQuery, NearestPastManyRefusedEstimatesMatchesBruteForce) {
    std::mt19937 rng(9);
    std::uniform_real_distribution<float> u(-1, 1);
    for (int trial = 0; trial < 20; ++trial) {
        std::vector<LayerEstimate> in;
        // 60 refused ones close to the origin, 20 accepted farther out, all in one cell or two.
        for (int i = 0; i < 80; ++i) {
            const float reach = i < 60 ? 0.05f : 0.15f;
            in.push_back(MakeEstimate({u(rng) * reach, u(rng) * reach, 0}, {0, 0, 1},
                                      {1, 1, float(i < 60 ? 1 : 2)}, 0.2f));
        }
        std::string path = TempPath("refused.mglayer");
        WriteLayerFile(path, MakeHeader(0.2f), in);
        IrradianceLayer l(path);
        auto accepted = [](const LayerEstimate &e) { return e.irradiance[2] == 2; };
        for (int q = 0; q < 20; ++q) {
            const Vec3 p(u(rng) * 0.05f, u(rng) * 0.05f, 0);
            const int64_t i = l.Nearest(p, 0.2f, accepted);
            ASSERT_EQ(i, BruteNearest(l, p, 0.2f, accepted)) << trial << " " << q;
            ASSERT_GE(i, 0);
        }
    }
}

// Nearest's selection step against a plain scan: the least value, the lowest lane on ties,
// NaN (an estimate already tried) skipped, for lengths around the eight-lane groups.
TEST(LayerQuery, LowestDistanceIsTheFirstLeastNonNanLane) {
    std::mt19937 rng(5);
    for (uint32_t n = 0; n <= 37; ++n)
        for (int trial = 0; trial < 200; ++trial) {
            std::vector<float> d2(n);
            // Few distinct values, so that ties are common; some NaN and some infinite.
            for (float &v : d2) {
                const uint32_t r = rng() % 8;
                v = r == 0 ? NAN : (r == 1 ? INFINITY : float(rng() % 4));
            }
            int64_t expected = -1;
            for (uint32_t j = 0; j < n; ++j)
                if (!std::isnan(d2[j]) && (expected < 0 || d2[j] < d2[size_t(expected)]))
                    expected = j;
            uint32_t lane = 99;
            const bool found = layer_detail::LowestDistance(d2.data(), n, &lane);
            ASSERT_EQ(found, expected >= 0) << n;
            if (found) {
                ASSERT_EQ(int64_t(lane), expected) << n << " trial " << trial;
            }
        }
}

// ---- corrupt and foreign files ----

std::string SmallLayer(const std::string &name, size_t n = 40) {
    std::string path = TempPath(name);
    WriteLayerFile(path, MakeHeader(0.1f), RandomEstimates(n, 21, 0.1f));
    return path;
}

TEST(LayerCorrupt, TruncationAtEverySectionBoundaryAndRandomOffsets) {
    std::string path = SmallLayer("trunc_src.mglayer");
    auto bytes = ReadAll(path);
    std::vector<size_t> cuts = {0,
                                1,
                                8,
                                15,
                                16,
                                17,
                                kHeaderCrcAt,
                                kTableAt,
                                kTableCrcAt,
                                288,
                                kEstimatesAt,
                                kEstimatesAt + 32,
                                CellsAt(bytes),
                                CellsAt(bytes) + CellBytes(bytes),
                                bytes.size() - 1};
    std::mt19937_64 rng(3);
    for (int i = 0; i < 60; ++i) cuts.push_back(rng() % bytes.size());
    std::string cut = TempPath("trunc.mglayer");
    for (size_t n : cuts) {
        WriteAll(cut, std::vector<unsigned char>(bytes.begin(), bytes.begin() + n));
        EXPECT_NE(OpenError(cut), "") << "truncated to " << n;
    }
    // Extended files are refused too.
    auto longer = bytes;
    longer.resize(bytes.size() + 64);
    WriteAll(cut, longer);
    EXPECT_NE(OpenError(cut), "");
}

TEST(LayerCorrupt, EverySingleBitFlipIsDetected) {
    std::string path = SmallLayer("flip_src.mglayer");
    const auto bytes = ReadAll(path);
    const size_t estimatesEnd = kEstimatesAt + 40 * sizeof(LayerEstimate);
    std::string flipped = TempPath("flip.mglayer");
    WriteAll(flipped, bytes);
    // One byte rewritten in place per flip: rewriting the whole file each time is slow on
    // some file systems.
    int fd = open(flipped.c_str(), O_WRONLY);
    ASSERT_GE(fd, 0);
    for (size_t at = 0; at < bytes.size(); ++at) {
        for (int bit = 0; bit < 8; ++bit) {
            unsigned char c = bytes[at] ^ uint8_t(1u << bit);
            ASSERT_EQ(pwrite(fd, &c, 1, off_t(at)), 1);
            bool inEstimates = at >= kEstimatesAt && at < CellsAt(bytes);
            if (inEstimates && at < estimatesEnd) {
                // Opening must not read the estimates; Verify must catch the flip.
                ASSERT_EQ(OpenError(flipped, false), "") << "byte " << at;
            }
            if (inEstimates) {
                ASSERT_NE(OpenError(flipped, true), "") << "byte " << at << " bit " << bit;
            } else {
                ASSERT_NE(OpenError(flipped, false), "") << "byte " << at << " bit " << bit;
            }
        }
        ASSERT_EQ(pwrite(fd, &bytes[at], 1, off_t(at)), 1);
    }
    close(fd);
    EXPECT_EQ(OpenError(flipped), "");
}

TEST(LayerCorrupt, NewerMajorVersionNamesBothVersions) {
    auto b = ReadAll(SmallLayer("ver_src.mglayer"));
    Put<uint16_t>(b, 8, 3);
    std::string p = TempPath("ver.mglayer");
    WriteAll(p, b);
    std::string err = OpenError(p);
    EXPECT_NE(err.find("3.0"), std::string::npos) << err;
    EXPECT_NE(err.find("newer"), std::string::npos) << err;
    EXPECT_NE(err.find("2.0"), std::string::npos) << err;
}

TEST(LayerCorrupt, NewerMinorVersionAndOptionalFlagsAreAccepted) {
    auto b = ReadAll(SmallLayer("minor_src.mglayer"));
    Put<uint16_t>(b, 10, 7);
    Put<uint32_t>(b, 12, 0x00010000u);  // an optional flag
    FixHeaderCrc(b);
    std::string p = TempPath("minor.mglayer");
    WriteAll(p, b);
    EXPECT_EQ(OpenError(p), "");
    Put<uint32_t>(b, 12, 0x00000004u);  // an unknown required flag
    FixHeaderCrc(b);
    WriteAll(p, b);
    EXPECT_NE(OpenError(p).find("flags"), std::string::npos);
}

TEST(LayerCorrupt, WrongMagicAndEmptyFile) {
    auto b = ReadAll(SmallLayer("magic_src.mglayer"));
    b[3] = 'X';
    std::string p = TempPath("magic.mglayer");
    WriteAll(p, b);
    EXPECT_NE(OpenError(p).find("magic"), std::string::npos);
    WriteAll(p, {});
    EXPECT_NE(OpenError(p).find("empty"), std::string::npos);
    EXPECT_NE(OpenError(TempPath("does_not_exist.mglayer")), "");
}

TEST(LayerCorrupt, FieldSanityIsCheckedEvenWithAValidChecksum) {
    const auto good = ReadAll(SmallLayer("sanity_src.mglayer"));
    std::string p = TempPath("sanity.mglayer");
    auto expectRefused = [&](size_t at, auto value, const char *what) {
        auto b = good;
        Put(b, at, value);
        FixHeaderCrc(b);
        WriteAll(p, b);
        EXPECT_NE(OpenError(p, false), "") << what;
    };
    expectRefused(24, -1.0f, "negative radius");
    expectRefused(24, INFINITY, "infinite radius");
    expectRefused(32, uint64_t(41), "count != section length");
    expectRefused(40, NAN, "NaN bounds");
    expectRefused(16 + 144, 0.0, "zero cell size");
    expectRefused(16 + 152, uint32_t(0), "zero grid dimension");
    expectRefused(16 + 168, uint64_t(3), "slots not a power of two");
    expectRefused(16 + 176, uint64_t(1) << 20, "occupied above slots / 2");
    expectRefused(16 + 164, uint32_t(0), "estimate kind 0");
    expectRefused(16 + 164, uint32_t(3), "estimate kind 3");
}

TEST(LayerCorrupt, CorruptCellTableCannotCauseOutOfBoundsReads) {
    const auto good = ReadAll(SmallLayer("cells_src.mglayer"));
    const size_t cells = CellsAt(good), slots = CellBytes(good) / 16;
    size_t first = 0;
    while (Get<uint64_t>(good, cells + first * 16) == 0) ++first;
    const size_t at = cells + first * 16;
    std::string p = TempPath("cells.mglayer");
    auto refuse = [&](auto edit, const char *what) {
        auto b = good;
        edit(b);
        FixCellCrc(b);
        WriteAll(p, b);
        EXPECT_NE(OpenError(p, false), "") << what;
    };
    refuse([&](auto &b) { Put<uint32_t>(b, at + 8, 0xFFFFFFF0u); }, "begin far past the end");
    refuse([&](auto &b) { Put<uint32_t>(b, at + 12, 1000u); }, "count past the end");
    refuse([&](auto &b) { Put<uint32_t>(b, at + 12, 0u); }, "empty cell");
    refuse([&](auto &b) { Put<uint64_t>(b, at, ~uint64_t(0)); }, "key outside the grid");
    refuse(
        [&](auto &b) {  // no empty slot left: a lookup would never terminate
            for (size_t s = 0; s < slots; ++s)
                if (Get<uint64_t>(b, cells + s * 16) == 0) Put<uint64_t>(b, cells + s * 16, 1 + s);
        },
        "full table");

    // Ranges shuffled between cells (all in bounds, consistent CRCs): opens, Verify refuses,
    // and queries stay inside the estimates.
    auto b = good;
    size_t second = first + 1;
    while (Get<uint64_t>(b, cells + second * 16) == 0) ++second;
    auto begin1 = Get<uint32_t>(b, at + 8), count1 = Get<uint32_t>(b, at + 12);
    auto begin2 = Get<uint32_t>(b, cells + second * 16 + 8);
    auto count2 = Get<uint32_t>(b, cells + second * 16 + 12);
    Put(b, at + 8, begin2), Put(b, at + 12, count2);
    Put(b, cells + second * 16 + 8, begin1), Put(b, cells + second * 16 + 12, count1);
    FixCellCrc(b);
    WriteAll(p, b);
    IrradianceLayer l(p);
    if (count1 != count2 || begin1 != begin2) {
        EXPECT_THROW(l.Verify(), FormatError);
    }
    size_t hits = 0;
    for (float x = -0.5f; x < 1.5f; x += 0.1f)
        l.ForEachWithin({x, 0.5f, 0.5f}, 1.0f, [&](const LayerEstimate &, uint64_t i) {
            EXPECT_LT(i, l.size());
            ++hits;
        });
    EXPECT_GT(hits, 0u);
}

// A lookup probes from a key's home slot to the first empty slot: a table where some key lies
// beyond that run is refused on open, and exactly those (the reference: FindCell simulated
// here on the edited table, for every occupied entry moved to every empty slot).
TEST(LayerCorrupt, CellKeyUnreachableFromItsHomeSlotIsRefused) {
    const auto good = ReadAll(SmallLayer("probe_src.mglayer"));
    const size_t cells = CellsAt(good), slots = CellBytes(good) / 16;
    int shift = 64;
    for (size_t s = slots; s > 1; s >>= 1) --shift;
    auto key = [&](const std::vector<unsigned char> &b, size_t s) {
        return Get<uint64_t>(b, cells + s * 16);
    };
    auto allFound = [&](const std::vector<unsigned char> &b) {
        for (size_t s = 0; s < slots; ++s) {
            if (key(b, s) == 0) continue;
            size_t probe = layer_detail::HashSlot(key(b, s), shift);
            while (key(b, probe) != 0 && probe != s) probe = (probe + 1) % slots;
            if (probe != s) return false;
        }
        return true;
    };
    ASSERT_TRUE(allFound(good));
    std::string p = TempPath("probe.mglayer");
    int refused = 0, accepted = 0, wrapped = 0;
    for (size_t from = 0; from < slots; ++from) {
        if (key(good, from) == 0) continue;
        for (size_t to = 0; to < slots; ++to) {
            if (key(good, to) != 0) continue;
            auto b = good;
            std::memcpy(b.data() + cells + to * 16, good.data() + cells + from * 16, 16);
            std::memset(b.data() + cells + from * 16, 0, 16);
            FixCellCrc(b);
            WriteAll(p, b);
            const std::string err = OpenError(p, false);
            if (allFound(b)) {
                ASSERT_EQ(err, "") << from << " -> " << to;
                ++accepted;
            } else {
                ASSERT_NE(err.find("not reachable"), std::string::npos) << from << " -> " << to;
                ++refused;
            }
        }
    }
    EXPECT_GT(refused, 100);
    EXPECT_EQ(accepted, 0);  // a moved entry leaves a hole in its own run
    // Wrapped runs (home near the end, entry near the start) open: the writer makes them.
    std::string many = TempPath("probe_many.mglayer");
    std::mt19937_64 rng(41);
    std::uniform_real_distribution<float> u(0, 1);
    for (int tries = 0; tries < 300 && !wrapped; ++tries) {
        std::vector<LayerEstimate> in;  // one estimate per cell, 16-31 cells
        for (int i = 0; i < 16 + tries % 16; ++i)
            in.push_back(MakeEstimate({u(rng), u(rng), u(rng)}, {0, 0, 1}, {1, 1, 1}, 0.01f));
        WriteLayerFile(many, MakeHeader(0.01f), in);
        const auto b = ReadAll(many);
        const size_t c = CellsAt(b), m = CellBytes(b) / 16;
        int sh = 64;
        for (size_t s = m; s > 1; s >>= 1) --sh;
        for (size_t s = 0; s < m; ++s) {
            const uint64_t k = Get<uint64_t>(b, c + s * 16);
            wrapped += k != 0 && layer_detail::HashSlot(k, sh) > s;
        }
        if (wrapped) {
            EXPECT_EQ(OpenError(many), "") << tries;
        }
    }
    EXPECT_GT(wrapped, 0);
}

// Two entries with the same key (a cell's range split in two, every estimate still in its
// cell): a lookup finds one of them, so Verify refuses the file.
TEST(LayerCorrupt, CellKeyTwiceFailsVerify) {
    auto b = ReadAll(SmallLayer("dup_src.mglayer"));
    const size_t cells = CellsAt(b), slots = CellBytes(b) / 16;
    size_t s = 0;
    while (Get<uint64_t>(b, cells + s * 16) == 0 || Get<uint32_t>(b, cells + s * 16 + 12) < 2) {
        ++s;
        ASSERT_LT(s, slots) << "no cell with two estimates";
    }
    size_t t = (s + 1) % slots;  // the first empty slot after it: reachable
    while (Get<uint64_t>(b, cells + t * 16) != 0) t = (t + 1) % slots;
    const uint32_t begin = Get<uint32_t>(b, cells + s * 16 + 8);
    const uint32_t count = Get<uint32_t>(b, cells + s * 16 + 12);
    Put<uint64_t>(b, cells + t * 16, Get<uint64_t>(b, cells + s * 16));
    Put<uint32_t>(b, cells + s * 16 + 12, 1);
    Put<uint32_t>(b, cells + t * 16 + 8, begin + 1);
    Put<uint32_t>(b, cells + t * 16 + 12, count - 1);
    Put<uint64_t>(b, 16 + 176, Get<uint64_t>(b, 16 + 176) + 1);  // occupied cells
    FixHeaderCrc(b);
    FixCellCrc(b);
    std::string p = TempPath("dup.mglayer");
    WriteAll(p, b);
    EXPECT_EQ(OpenError(p, false), "");
    EXPECT_NE(OpenError(p, true).find("key order"), std::string::npos) << OpenError(p, true);
}

// ---- golden file ----

// Ten estimates with known values; tests/golden/layer/v2-small.mglayer was written from these
// by this writer (MG_WRITE_GOLDEN=1 rewrites it) and must keep opening with these values.
std::vector<LayerEstimate> GoldenEstimates() {
    std::vector<LayerEstimate> v;
    for (int i = 0; i < 10; ++i)
        v.push_back(MakeEstimate({0.125f * i, 0.5f, i % 2 ? 1.0f : 0.0f},
                                 {0, 0, i % 2 ? -1.0f : 1.0f}, {float(i), 2.0f * i, 0.5f}, 0.25f));
    return v;
}
LayerHeader GoldenHeader() {
    LayerHeader h = MakeHeader(0.25f);
    h.level = 1;
    h.estimate = LayerEstimateKind::kArea;
    return h;
}

TEST(LayerGolden, V1SmallIsRefusedSayingWhatToDo) {
    const std::string v1 = std::string(MG_SOURCE_DIR) + "/tests/golden/layer/v1-small.mglayer";
    try {
        IrradianceLayer l(v1);
        ADD_FAILURE() << "a 1.0 layer opened";
    } catch (const FormatError &e) {
        EXPECT_EQ(e.offset(), 8u);
        EXPECT_EQ(e.detail(),
                  "layer file version 1.0 is older than this reader (2.0): its estimates carry "
                  "disc radii, not areas; build the layers again with this mg-layer");
    }
}

TEST(LayerGolden, V2SmallOpensWithKnownValues) {
    const std::string golden = std::string(MG_SOURCE_DIR) + "/tests/golden/layer/v2-small.mglayer";
    if (std::getenv("MG_WRITE_GOLDEN")) WriteLayerFile(golden, GoldenHeader(), GoldenEstimates());
    IrradianceLayer l(golden);
    l.Verify();
    const LayerHeader &h = l.header();
    EXPECT_EQ(h.level, 1u);
    EXPECT_EQ(h.radius, 0.25f);
    EXPECT_EQ(h.count, 10u);
    EXPECT_EQ(h.sceneHash, 0x1122334455667788ull);
    EXPECT_EQ(h.parentHash, 0x99aabbccddeeff00ull);
    EXPECT_EQ(h.origin, Vec3d(1e5, -2.5, 0.125));
    EXPECT_EQ(h.emittedPhotons, 1000000u);
    EXPECT_EQ(h.bounds.lower, Vec3(0, 0.5f, 0));
    EXPECT_EQ(h.bounds.upper, Vec3(1.125f, 0.5f, 1));
    EXPECT_EQ(h.estimate, LayerEstimateKind::kArea);
    // Each known estimate is found at its position with its exact values.
    for (const LayerEstimate &want : GoldenEstimates()) {
        int found = 0;
        l.ForEachWithin(want.Position(), 0, [&](const LayerEstimate &e, uint64_t) {
            EXPECT_TRUE(SameBytes(e, want));
            ++found;
        });
        EXPECT_EQ(found, 1);
    }
    EXPECT_EQ(l[0].irradiance[0], 0.0f);  // Morton order: cell (0,0,0) holds i = 0 and 2 first
    EXPECT_EQ(l[1].irradiance[0], 2.0f);
    // The writer still produces these bytes: a format change must bump the version and
    // add a new golden file, not silently rewrite this one.
    std::string again = TempPath("golden_again.mglayer");
    uint64_t hash = WriteLayerFile(again, GoldenHeader(), GoldenEstimates());
    EXPECT_EQ(hash, h.contentHash);
    EXPECT_EQ(ReadAll(again), ReadAll(golden));
}

}  // namespace
}  // namespace mg
