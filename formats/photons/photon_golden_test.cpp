// The committed golden file tests/golden/photons/v2-small.mgph: this reader must keep reading
// it, with exactly these values, for as long as version 2 files exist. Its photons and samples
// are chosen to be exactly representable (axis-aligned vectors, dyadic powers), so equality is
// exact. tests/golden/photons/v1-small.mgph (version 1.0, no surface samples) must be refused
// with a message that says what to do.
//
// To regenerate v2 (only for a deliberate, documented v2 writer change; a new version gets a
// new file beside it instead): MG_REGENERATE_GOLDEN=1 photon_file_test
// --gtest_filter='PhotonGolden.*'
#include <cstdlib>

#include "formats/common/content_hash.h"
#include "formats/photons/photon_test_util.h"

namespace mg {
namespace {

using namespace testing_util;

const std::string kGoldenPath = std::string(MG_SOURCE_DIR) + "/tests/golden/photons/v2-small.mgph";
const std::string kGoldenV1Path =
    std::string(MG_SOURCE_DIR) + "/tests/golden/photons/v1-small.mgph";
constexpr uint64_t kGoldenContentHash = 0x2c63602bd4e0648cull;  // of its first 568 bytes
constexpr size_t kGoldenBytes =
    136 + (40 + 6 * 24) + (40 + 4 * 24) + (32 + 5 * 16) + 96;  // 664

PhotonHeader GoldenHeader() {
    PhotonHeader h;
    h.sceneHash = 0x0123456789abcdefull;
    h.emittedCount = 12;
    h.totalPower = Rgb(12, 6, 3);
    h.sceneBounds.lower = Vec3(-1, -2, -3);
    h.sceneBounds.upper = Vec3(4, 5, 6);
    h.origin = Vec3d(100.5, -2, 1e5);
    h.seed = 42;
    h.maxBounces = 8;
    h.chunkPhotons = 6;
    h.surfaceArea = 3;
    h.sampleArea = 0.5;
    return h;
}

Photon GoldenPhoton(int i) {
    const Vec3 axes[3] = {{0, 0, 1}, {1, 0, 0}, {0, -1, 0}};
    Photon p;
    p.position = Vec3(0.5f * i, -0.25f * i, 1.0f + i);
    p.normal = axes[i % 3];
    p.direction = -axes[i % 3];
    p.power = Rgb(1, 0.5f, 0.25f) * (float(i + 1) / 8);
    return p;
}

SurfaceSample GoldenSample(int i) {
    const Vec3 axes[3] = {{0, 1, 0}, {0, 0, -1}, {-1, 0, 0}};
    return {Vec3(0.25f * i, 2.0f - i, -0.5f * i), axes[i % 3]};
}

// Chunk 0: photons 0-5 for paths 0-5; chunk 1: photons 6-9 for paths 6-11; then one chunk of
// surface samples 0-4.
void WriteGolden(const std::string &path) {
    std::vector<Photon> first, second;
    for (int i = 0; i < 6; ++i) first.push_back(GoldenPhoton(i));
    for (int i = 6; i < 10; ++i) second.push_back(GoldenPhoton(i));
    std::vector<SurfaceSample> samples;
    for (int i = 0; i < 5; ++i) samples.push_back(GoldenSample(i));
    WritePhotonFile(path, GoldenHeader(), {first, second}, {samples});
}

TEST(PhotonGolden, RefusesTheV1FileSayingWhatToDo) {
    ASSERT_TRUE(FileExists(kGoldenV1Path)) << kGoldenV1Path;
    for (auto read : {std::function<void()>([] { ReadAllPhotons(kGoldenV1Path); }),
                      std::function<void()>([] { PeekPhotonTrailer(kGoldenV1Path); })}) {
        FormatError e = ExpectFormatError(read, "v1");
        EXPECT_EQ(e.offset(), 8u);
        EXPECT_EQ(e.detail(),
                  "version 1.0 has no surface samples, which layer 0 and this reader (2.x) need: "
                  "emit the photons again with this mg-emit");
    }
}

TEST(PhotonGolden, ReadsCommittedV2FileWithKnownValues) {
    if (std::getenv("MG_REGENERATE_GOLDEN")) WriteGolden(kGoldenPath);
    ASSERT_TRUE(FileExists(kGoldenPath)) << kGoldenPath;
    EXPECT_EQ(ReadFileBytes(kGoldenPath).size(), kGoldenBytes);

    PhotonReader reader(kGoldenPath);
    const PhotonHeader &h = reader.header();
    EXPECT_EQ(h.sceneHash, 0x0123456789abcdefull);
    EXPECT_EQ(h.emittedCount, 12u);
    EXPECT_EQ(h.totalPower, Rgb(12, 6, 3));
    EXPECT_EQ(h.sceneBounds.lower, Vec3(-1, -2, -3));
    EXPECT_EQ(h.sceneBounds.upper, Vec3(4, 5, 6));
    EXPECT_EQ(h.origin, Vec3d(100.5, -2, 1e5));
    EXPECT_EQ(h.seed, 42u);
    EXPECT_EQ(h.maxBounces, 8u);
    EXPECT_EQ(h.chunkPhotons, 6u);
    EXPECT_EQ(h.powerScale, 1.0f / 256);  // nominal 1 W
    EXPECT_EQ(h.surfaceArea, 3.0);
    EXPECT_EQ(h.sampleArea, 0.5);

    std::vector<Photon> chunk;
    int i = 0;
    const size_t sizes[2] = {6, 4};
    for (int c = 0; c < 2; ++c) {
        ASSERT_TRUE(reader.NextChunk(&chunk));
        ASSERT_EQ(chunk.size(), sizes[c]);
        EXPECT_EQ(reader.chunkInfo().firstPath, uint64_t(6 * c));
        EXPECT_EQ(reader.chunkInfo().pathCount, 6u);
        for (const Photon &p : chunk) {
            Photon e = GoldenPhoton(i++);
            EXPECT_EQ(p.position, e.position) << "photon " << i - 1;
            EXPECT_EQ(p.normal, e.normal) << "photon " << i - 1;
            EXPECT_EQ(p.direction, e.direction) << "photon " << i - 1;
            EXPECT_EQ(p.power, e.power) << "photon " << i - 1;
        }
    }
    EXPECT_FALSE(reader.NextChunk(&chunk));
    std::vector<SurfaceSample> samples;
    ASSERT_TRUE(reader.NextSampleChunk(&samples));
    ASSERT_EQ(samples.size(), 5u);
    for (int k = 0; k < 5; ++k) {
        EXPECT_EQ(samples[k].position, GoldenSample(k).position) << "sample " << k;
        EXPECT_EQ(samples[k].normal, GoldenSample(k).normal) << "sample " << k;
    }
    EXPECT_FALSE(reader.NextSampleChunk(&samples));
    const PhotonTrailer &t = reader.trailer();
    EXPECT_EQ(t.storedCount, 10u);
    EXPECT_EQ(t.sampleCount, 5u);
    EXPECT_EQ(t.sampleChunkCount, 1u);
    EXPECT_EQ(t.chunkCount, 2u);
    EXPECT_EQ(t.pathCount, 12u);
    EXPECT_EQ(t.fileSize, kGoldenBytes);
    EXPECT_EQ(reader.version().major, 2);
    EXPECT_EQ(reader.version().minor, 0);
    EXPECT_EQ(reader.version().flags, 0u);
    EXPECT_EQ(t.storedPower, Rgb(6.875f, 3.4375f, 1.71875f));  // (1, 1/2, 1/4) x 55/8
    EXPECT_EQ(HashToHex(t.contentHash), HashToHex(kGoldenContentHash));
    EXPECT_EQ(PeekPhotonTrailer(kGoldenPath).contentHash, t.contentHash);
}

TEST(PhotonGolden, CurrentWriterReproducesV2BytesExactly) {
    // Fails on any change of the v2 encoding: such a change needs a new version number and a
    // new golden file, while this one must still be read.
    const std::string path = TempPath("golden_again.mgph");
    WriteGolden(path);
    EXPECT_EQ(ReadFileBytes(path), ReadFileBytes(kGoldenPath));
}

}  // namespace
}  // namespace mg
