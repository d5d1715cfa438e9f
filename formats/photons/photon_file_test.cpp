// Photon file v2: codecs, round trips, writer validation, pipes, the committed golden file.
// Corruption (truncation, bit flips, versions) is in photon_corruption_test.cpp.
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <thread>

#include "formats/photons/photon_test_util.h"

namespace mg {
namespace {

using namespace testing_util;

double AngleDegrees(const Vec3 &a, const Vec3 &b) {
    Vec3d c = Cross(Vec3d(a), Vec3d(b));
    return std::atan2(Length(c), Dot(Vec3d(a), Vec3d(b))) * 180 / kPiD;
}

// RGB9E5 Codec

TEST(Rgb9e5, KnownEncodings) {
    EXPECT_EQ(EncodeRgb9e5(Rgb(0, 0, 0)), 0u);
    // 1.0 = 256 x 2^(16 - 24): mantissas 256, exponent field 16.
    EXPECT_EQ(EncodeRgb9e5(Rgb(1, 1, 1)), 0x84020100u);
    EXPECT_EQ(DecodeRgb9e5(0x84020100u), Rgb(1, 1, 1));
    EXPECT_EQ(EncodeRgb9e5(Rgb(65408, 65408, 65408)), 0xFFFFFFFFu);
    EXPECT_EQ(DecodeRgb9e5(0xFFFFFFFFu), Rgb(65408, 65408, 65408));
    // Clamping of what the writer never passes: negative and NaN to 0, huge to the maximum.
    EXPECT_EQ(DecodeRgb9e5(EncodeRgb9e5(Rgb(-1, NAN, 1e30f))), Rgb(0, 0, 65408));
    // A value that rounds up into a tenth mantissa bit moves to the next exponent.
    EXPECT_EQ(DecodeRgb9e5(EncodeRgb9e5(Rgb(511.9f, 0, 0))), Rgb(512, 0, 0));
}

TEST(Rgb9e5, RelativeErrorAtMostTwoToMinusNineOfLargestChannel) {
    Rng rng(3, 4);
    double worst = 0;
    for (int i = 0; i < 200000; ++i) {
        // Largest channel across the normalised range [2^-15, 2^15], the others anywhere below.
        float big = std::ldexp(1.0f + rng.Uniform(), int(rng.Uniform() * 30) - 15);
        Rgb c(big, big * rng.Uniform(), big * rng.Uniform() * rng.Uniform());
        if (i % 3 == 1) std::swap(c.x, c.y);
        if (i % 3 == 2) std::swap(c.x, c.z);
        Rgb d = DecodeRgb9e5(EncodeRgb9e5(c));
        for (int k = 0; k < 3; ++k) worst = std::max(worst, std::fabs(d[k] - c[k]) / double(big));
    }
    EXPECT_LE(worst, std::ldexp(1.0, -9));
    EXPECT_GT(worst, std::ldexp(1.0, -11));  // the bound is tight, not vacuous
}

TEST(Rgb9e5, ScaleMovesTheRange) {
    // A photon of a 1 W light among 10^8: 1e-8 W, below the unscaled format's precision.
    const Rgb tiny(1e-8f, 0.5e-8f, 0.25e-9f);
    Rgb unscaled = DecodeRgb9e5(EncodeRgb9e5(tiny));
    EXPECT_GT(std::fabs(unscaled.x - tiny.x), 0.01 * tiny.x);
    const float scale = 1e-8f / 256;
    Rgb scaled = DecodeRgb9e5(EncodeRgb9e5(tiny, scale), scale);
    EXPECT_EQ(scaled.x, tiny.x);  // the nominal power itself is exact
    for (int k = 0; k < 3; ++k) EXPECT_LE(std::fabs(scaled[k] - tiny[k]), tiny.x / 512);
}

TEST(PhotonFile, NominalPhotonPowerIsStoredExactly) {
    // First hits carry exactly totalPower / N: a rounding error there would bias the total.
    const std::string path = TempPath("nominal.mgph");
    PhotonHeader h = TestHeader(2000000, 0);
    h.totalPower = Rgb(0.514393628f, 0.514393628f, 0.3f);
    std::vector<Photon> photons = RandomPhotons(3, h, 1);
    for (auto &p : photons) p.power = h.totalPower / float(h.emittedCount);
    WritePhotonFile(path, h, {photons});
    for (const Photon &p : ReadAllPhotons(path)) {
        EXPECT_EQ(p.power.x, photons[0].power.x);
        EXPECT_EQ(p.power.y, photons[0].power.y);
        EXPECT_NEAR(p.power.z, photons[0].power.z, photons[0].power.x / 512);
    }
}

TEST(Oct16, StoredVectorsWithinStatedAngle) {
    Rng rng(5, 6);
    double worst = 0;
    for (int i = 0; i < 200000; ++i) {
        Vec3 v = UniformSphere(rng.Uniform(), rng.Uniform());
        int16_t e[2];
        EncodeOct16(v, e);
        worst = std::max(worst, AngleDegrees(v, DecodeOct16(e)));
    }
    EXPECT_LT(worst, 0.006);  // README.md: "about 0.006 degrees"
    EXPECT_GT(worst, 0.001);
}

// Round Trips

TEST(PhotonFile, RoundTripPreservesValuesWithinStatedPrecision) {
    const std::string path = TempPath("roundtrip.mgph");
    PhotonHeader h = TestHeader(1000, 300);  // chunks of 300, 300, 300, 100 paths
    std::vector<std::vector<Photon>> chunks = {
        RandomPhotons(500, h, 1), {}, RandomPhotons(7, h, 2), RandomPhotons(1200, h, 3)};
    std::vector<std::vector<SurfaceSample>> samples = {RandomSamples(300, 1), {},
                                                       RandomSamples(45, 2)};
    PhotonTrailer written = WritePhotonFile(path, h, chunks, samples);
    EXPECT_EQ(written.storedCount, 1707u);
    EXPECT_EQ(written.chunkCount, 4u);
    EXPECT_EQ(written.sampleCount, 345u);
    EXPECT_EQ(written.sampleChunkCount, 3u);

    PhotonReader reader(path);
    const PhotonHeader &r = reader.header();
    EXPECT_EQ(r.sceneHash, h.sceneHash);
    EXPECT_EQ(r.emittedCount, h.emittedCount);
    EXPECT_EQ(r.totalPower, h.totalPower);
    EXPECT_EQ(r.sceneBounds.lower, h.sceneBounds.lower);
    EXPECT_EQ(r.sceneBounds.upper, h.sceneBounds.upper);
    EXPECT_EQ(r.origin, h.origin);
    EXPECT_EQ(r.seed, h.seed);
    EXPECT_EQ(r.maxBounces, h.maxBounces);
    EXPECT_EQ(r.chunkPhotons, h.chunkPhotons);
    EXPECT_EQ(r.powerScale, 0.03f / 256);  // nominal 30 W / 1000 photons, over 256
    EXPECT_EQ(r.surfaceArea, h.surfaceArea);
    EXPECT_EQ(r.sampleArea, h.sampleArea);

    std::vector<Photon> got;
    double sum[3] = {0, 0, 0};
    const uint64_t firstPaths[4] = {0, 300, 600, 900};
    for (size_t c = 0; c < chunks.size(); ++c) {
        ASSERT_TRUE(reader.NextChunk(&got));
        EXPECT_EQ(reader.chunkInfo().index, c);
        EXPECT_EQ(reader.chunkInfo().firstPath, firstPaths[c]);
        EXPECT_EQ(reader.chunkInfo().pathCount, c == 3 ? 100u : 300u);
        ASSERT_EQ(got.size(), chunks[c].size());
        for (size_t i = 0; i < got.size(); ++i) {
            const Photon &a = chunks[c][i], &b = got[i];
            EXPECT_EQ(a.position, b.position);
            EXPECT_LT(AngleDegrees(a.normal, b.normal), 0.006);
            EXPECT_LT(AngleDegrees(a.direction, b.direction), 0.006);
            float tol = MaxComponent(a.power) / 512;
            for (int k = 0; k < 3; ++k) EXPECT_LE(std::fabs(a.power[k] - b.power[k]), tol);
            for (int k = 0; k < 3; ++k) sum[k] += b.power[k];
        }
    }
    EXPECT_FALSE(reader.NextChunk(&got));
    EXPECT_TRUE(got.empty());
    EXPECT_FALSE(reader.NextChunk(&got));  // stays at the end of the photons
    std::vector<SurfaceSample> gotSamples;
    for (size_t c = 0; c < samples.size(); ++c) {
        ASSERT_TRUE(reader.NextSampleChunk(&gotSamples));
        ASSERT_EQ(gotSamples.size(), samples[c].size());
        for (size_t i = 0; i < gotSamples.size(); ++i) {
            EXPECT_EQ(gotSamples[i].position, samples[c][i].position);
            EXPECT_LT(AngleDegrees(gotSamples[i].normal, samples[c][i].normal), 0.006);
        }
    }
    EXPECT_FALSE(reader.NextSampleChunk(&gotSamples));
    EXPECT_TRUE(gotSamples.empty());
    EXPECT_FALSE(reader.NextChunk(&got));
    const PhotonTrailer &t = reader.trailer();
    EXPECT_EQ(t.storedCount, 1707u);
    EXPECT_EQ(t.chunkCount, 4u);
    EXPECT_EQ(t.sampleCount, 345u);
    EXPECT_EQ(t.sampleChunkCount, 3u);
    EXPECT_EQ(t.contentHash, written.contentHash);
    EXPECT_EQ(t.storedPower, written.storedPower);
    EXPECT_EQ(t.storedPower, Rgb(float(sum[0]), float(sum[1]), float(sum[2])));
    EXPECT_EQ(PeekPhotonTrailer(path).contentHash, written.contentHash);
    EXPECT_EQ(PeekPhotonTrailer(path).sampleCount, 345u);
    // The whole-file helper, with and without the samples; and a reader that never asks for
    // the samples still checks them on its way to the trailer.
    std::vector<SurfaceSample> all;
    EXPECT_EQ(ReadAllPhotons(path, nullptr, nullptr, &all).size(), 1707u);
    EXPECT_EQ(all.size(), 345u);
    PhotonReader photonsOnly(path);
    while (photonsOnly.NextChunk(&got)) {
    }
    EXPECT_EQ(photonsOnly.trailer().contentHash, written.contentHash);
}

TEST(PhotonFile, ZeroPhotonsAndZeroPaths) {
    const std::string path = TempPath("zero.mgph");
    PhotonHeader h;  // defaults: empty bounds, no power, no paths
    PhotonTrailer t = WritePhotonFile(path, h, {});
    EXPECT_EQ(t.chunkCount, 0u);
    PhotonHeader r;
    PhotonTrailer rt;
    EXPECT_TRUE(ReadAllPhotons(path, &r, &rt).empty());
    EXPECT_TRUE(r.sceneBounds.Empty());
    EXPECT_EQ(rt.storedPower, Rgb(0, 0, 0));
    EXPECT_EQ(ReadFileBytes(path).size(), 232u);  // 136 header + 96 trailer
}

TEST(PhotonFile, UnchunkedHeaderLetsTheFirstChunkCoverAllPaths) {
    const std::string path = TempPath("unchunked.mgph");
    PhotonHeader h = TestHeader(50, 0);
    WritePhotonFile(path, h, {RandomPhotons(20, h, 1), RandomPhotons(3, h, 2)});
    PhotonReader reader(path);
    std::vector<Photon> got;
    ASSERT_TRUE(reader.NextChunk(&got));
    EXPECT_EQ(reader.chunkInfo().pathCount, 50u);
    ASSERT_TRUE(reader.NextChunk(&got));
    EXPECT_EQ(reader.chunkInfo().pathCount, 0u);
    EXPECT_FALSE(reader.NextChunk(&got));
}

// Writer Validation

TEST(PhotonWriter, RejectsBadPhotonsAndLeavesNoFile) {
    const std::string path = TempPath("bad_input.mgph");
    std::remove(path.c_str());
    PhotonHeader h = TestHeader(10, 10);
    const float nominal = 3.0f;  // 30 W / 10
    struct Case {
        const char *name;
        std::function<void(Photon &)> spoil;
    } cases[] = {
        {"NaN power", [](Photon &p) { p.power.y = NAN; }},
        {"negative power", [](Photon &p) { p.power.z = -1e-6f; }},
        {"infinite power", [](Photon &p) { p.power.x = INFINITY; }},
        {"power beyond range", [&](Photon &p) { p.power.x = nominal * 300; }},
        {"NaN position", [](Photon &p) { p.position.x = NAN; }},
        {"infinite normal", [](Photon &p) { p.normal.z = -INFINITY; }},
        {"NaN direction", [](Photon &p) { p.direction.y = NAN; }},
    };
    for (const auto &c : cases) {
        std::vector<Photon> photons = RandomPhotons(4, h, 1);
        c.spoil(photons[2]);
        FormatError e = ExpectFormatError(
            [&] {
                PhotonWriter writer(path, h);
                writer.WriteChunk(photons.data(), photons.size());
                writer.Close();
            },
            c.name);
        EXPECT_NE(e.detail().find("photon 2"), std::string::npos) << c.name << ": " << e.what();
        EXPECT_GE(e.offset(), 136u + 40 + 2 * 24) << c.name;
        EXPECT_FALSE(FileExists(path)) << c.name;
    }
    // Just inside the range is fine.
    std::vector<Photon> photons = RandomPhotons(1, h, 1);
    photons[0].power = Rgb(nominal * 100, 0, 0);
    WritePhotonFile(path, h, {photons});
    EXPECT_NEAR(ReadAllPhotons(path)[0].power.x, nominal * 100, nominal * 100 / 512);
}

TEST(PhotonWriter, RejectsBadSamplesAndOutOfOrderChunks) {
    const std::string path = TempPath("bad_samples.mgph");
    std::remove(path.c_str());
    PhotonHeader h = TestHeader(10, 10);
    std::vector<Photon> photons = RandomPhotons(4, h, 1);
    std::vector<SurfaceSample> samples = RandomSamples(5, 1);
    samples[3].position.y = NAN;
    FormatError e = ExpectFormatError(
        [&] {
            PhotonWriter writer(path, h);
            writer.WriteChunk(photons.data(), photons.size());
            writer.WriteSampleChunk(samples.data(), samples.size());
            writer.Close();
        },
        "NaN sample");
    EXPECT_NE(e.detail().find("surface sample 3"), std::string::npos) << e.what();
    EXPECT_EQ(e.offset(), 136u + 40 + 4 * 24 + 32 + 3 * 16);
    EXPECT_FALSE(FileExists(path));
    // Samples need an area; photon chunks may not follow them.
    samples = RandomSamples(5, 1);
    h.sampleArea = 0;
    ExpectFormatError(
        [&] {
            PhotonWriter writer(path, h);
            writer.WriteChunk(photons.data(), photons.size());
            writer.WriteSampleChunk(samples.data(), samples.size());
        },
        "no sample area");
    h = TestHeader(20, 10);
    PhotonWriter writer(path, h);
    writer.WriteChunk(photons.data(), photons.size());
    writer.WriteSampleChunk(samples.data(), samples.size());
    EXPECT_THROW(writer.WriteChunk(photons.data(), photons.size()), std::logic_error);
}

TEST(PhotonWriter, RejectsBadHeaderFields) {
    PhotonHeader h = TestHeader(10, 10);
    h.sceneBounds.upper.y = NAN;
    FormatError e = ExpectFormatError([&] { PhotonWriter w(TempPath("badh.mgph"), h); }, "NaN");
    EXPECT_EQ(e.offset(), 24u + 72 + 4);  // the NaN field itself
    h = TestHeader(10, 10);
    h.totalPower.x = -1;
    ExpectFormatError([&] { PhotonWriter w(TempPath("badh.mgph"), h); }, "negative power");
    h = TestHeader(10, 10);
    h.origin.z = INFINITY;
    ExpectFormatError([&] { PhotonWriter w(TempPath("badh.mgph"), h); }, "origin");
    h = TestHeader(10, 10);
    h.sampleArea = -1;
    e = ExpectFormatError([&] { PhotonWriter w(TempPath("badh.mgph"), h); }, "sample area");
    EXPECT_EQ(e.offset(), 24u + 104);
}

TEST(PhotonWriter, CloseRequiresEveryEmittedPathCovered) {
    const std::string path = TempPath("short.mgph");
    std::remove(path.c_str());
    PhotonHeader h = TestHeader(100, 30);
    std::vector<Photon> photons = RandomPhotons(5, h, 1);
    FormatError e = ExpectFormatError(
        [&] {
            PhotonWriter writer(path, h);
            for (int i = 0; i < 3; ++i) writer.WriteChunk(photons.data(), photons.size());
            writer.Close();
        },
        "90 of 100");
    EXPECT_NE(e.detail().find("cover 90 of the 100"), std::string::npos) << e.what();
    EXPECT_FALSE(FileExists(path));
    PhotonWriter writer(path, h);
    ExpectFormatError([&] { writer.WriteChunk(photons.data(), 5, 10, 30); }, "gap");
}

// Pipes And Standard Streams

TEST(PhotonFile, StreamsThroughAPipe) {
    const std::string path = TempPath("source.mgph"), fifo = TempPath("fifo");
    PhotonHeader h = TestHeader(40, 10);
    WritePhotonFile(path, h, {RandomPhotons(3, h, 1), RandomPhotons(9, h, 2), {}, {}},
                    {RandomSamples(7, 1)});
    std::vector<unsigned char> bytes = ReadFileBytes(path);
    std::remove(fifo.c_str());
    ASSERT_EQ(mkfifo(fifo.c_str(), 0600), 0);
    for (size_t keep : {bytes.size(), bytes.size() - 30, size_t(200)}) {
        std::thread feeder([&] {
            int fd = open(fifo.c_str(), O_WRONLY);
            ASSERT_EQ(write(fd, bytes.data(), keep), ssize_t(keep));
            close(fd);
        });
        if (keep == bytes.size()) {
            EXPECT_EQ(ReadAllPhotons(fifo).size(), 12u);
        } else {
            FormatError e = ExpectFormatError([&] { ReadThrough(fifo); }, "truncated pipe");
            EXPECT_EQ(e.offset(), keep);
        }
        feeder.join();
    }
    std::remove(fifo.c_str());
}

TEST(PhotonFile, DashWritesStdoutWithTheSameBytes) {
    const std::string path = TempPath("file.mgph"), captured = TempPath("stdout.mgph");
    PhotonHeader h = TestHeader(20, 10);
    std::vector<std::vector<Photon>> chunks = {RandomPhotons(4, h, 1), RandomPhotons(2, h, 2)};
    std::vector<std::vector<SurfaceSample>> samples = {RandomSamples(3, 1)};
    WritePhotonFile(path, h, chunks, samples);
    std::fflush(stdout);
    int saved = dup(1);
    int fd = open(captured.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0600);
    ASSERT_GE(fd, 0);
    dup2(fd, 1);
    close(fd);
    WritePhotonFile("-", h, chunks, samples);
    std::fflush(stdout);
    dup2(saved, 1);
    close(saved);
    EXPECT_EQ(ReadFileBytes(captured), ReadFileBytes(path));
}

// Throughput (also a larger round trip). Prints MB/s; asserts only correctness.

TEST(PhotonFile, LargeStreamRoundTrip) {
    const std::string path = TempPath("large.mgph");
    const uint32_t kChunk = 65536;
    const int kChunks = 32;  // 2M photons, 48 MiB
    PhotonHeader h = TestHeader(uint64_t(kChunk) * kChunks, kChunk);
    std::vector<Photon> photons = RandomPhotons(kChunk, h, 1);
    using Clock = std::chrono::steady_clock;
    auto seconds = [](Clock::time_point a, Clock::time_point b) {
        return std::chrono::duration<double>(b - a).count();
    };
    auto t0 = Clock::now(), t1 = t0;
    {
        PhotonWriter writer(path, h);
        for (int c = 0; c < kChunks; ++c) writer.WriteChunk(photons.data(), photons.size());
        t1 = Clock::now();
        writer.Close();  // flush, fsync, rename
    }
    auto t2 = Clock::now();
    PhotonReader reader(path);
    std::vector<Photon> got;
    uint64_t n = 0;
    while (reader.NextChunk(&got)) n += got.size();
    auto t3 = Clock::now();
    EXPECT_EQ(n, uint64_t(kChunk) * kChunks);
    struct stat st {};
    ASSERT_EQ(stat(path.c_str(), &st), 0);
    double mb = double(st.st_size) / 1e6;
    std::printf("photon file %.1f MB: write %.0f MB/s (%.0f MB/s with fsync), read %.0f MB/s\n", mb,
                mb / seconds(t0, t1), mb / seconds(t0, t2), mb / seconds(t2, t3));
    std::remove(path.c_str());
}

}  // namespace
}  // namespace mg
