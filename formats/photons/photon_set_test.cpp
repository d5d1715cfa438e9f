// Shards (2.1) and the set reader: a set of shards reads as the whole file, trailer and content
// hash included; bad sets are refused.
#include "formats/photons/photon_set.h"

#include <gtest/gtest.h>

#include "formats/common/content_hash.h"
#include "formats/photons/photon_test_util.h"

namespace mg {
namespace {

using namespace testing_util;

struct ShardFixture {
    PhotonHeader h = TestHeader(10, 2);  // 5 chunks of 2 paths
    std::vector<std::vector<Photon>> chunks;
    std::vector<SurfaceSample> samples = RandomSamples(7, 3);
    std::string whole = TempPath("set_whole.mgph");
    PhotonTrailer wholeTrailer;
    ShardFixture() {
        for (int c = 0; c < 5; ++c) chunks.push_back(RandomPhotons(size_t(c % 3) * 2, h, c));
        wholeTrailer = WritePhotonFile(whole, h, chunks, {samples});
    }
    // Shard i of n gets chunks [5i/n, 5(i+1)/n); the samples shard has the samples.
    std::string Shard(uint32_t i, uint32_t n, PhotonHeader base, const std::string &tag = "") {
        const std::string path =
            TempPath("set_" + tag + std::to_string(i) + "of" + std::to_string(n) + ".mgph");
        PhotonHeader s = base;
        s.shardIndex = i;
        s.shardCount = n;
        if (i == n) {
            s.shardFirstPath = s.emittedCount;
            PhotonWriter w(path, s);
            w.WriteSampleChunk(samples.data(), samples.size());
            w.Close();
            return path;
        }
        const uint32_t c0 = 5 * i / n, c1 = 5 * (i + 1) / n;
        s.shardFirstPath = c0 * 2;
        s.shardPathCount = (c1 - c0) * 2;
        PhotonWriter w(path, s);
        for (uint32_t c = c0; c < c1; ++c) w.WriteChunk(chunks[c].data(), chunks[c].size());
        w.WriteSideHits({uint8_t(i == 0 ? 1 : 0), uint8_t(i == 1 ? 2 : 0), 0});
        w.Close();
        return path;
    }
};

TEST(PhotonSet, ShardsReadAsTheWholeFile) {
    ShardFixture f;
    const std::vector<std::string> paths = {f.Shard(2, 3, f.h), f.Shard(0, 3, f.h),
                                            f.Shard(3, 3, f.h), f.Shard(1, 3, f.h)};
    PhotonHeader header;
    PhotonTrailer trailer;
    std::vector<SurfaceSample> samples;
    std::vector<Photon> photons = ReadAllPhotonSet(paths, &header, &trailer, &samples);
    std::vector<SurfaceSample> wholeSamples;
    PhotonTrailer expected;
    std::vector<Photon> wholePhotons = ReadAllPhotons(f.whole, nullptr, &expected, &wholeSamples);
    ASSERT_EQ(photons.size(), wholePhotons.size());
    for (size_t i = 0; i < photons.size(); ++i)
        EXPECT_EQ(photons[i].position, wholePhotons[i].position) << i;
    EXPECT_EQ(samples.size(), wholeSamples.size());
    EXPECT_EQ(trailer.contentHash, expected.contentHash);
    EXPECT_EQ(trailer.fileSize, expected.fileSize);
    EXPECT_EQ(trailer.storedCount, expected.storedCount);
    EXPECT_EQ(trailer.chunkCount, expected.chunkCount);
    EXPECT_EQ(trailer.sampleChunkCount, expected.sampleChunkCount);
    EXPECT_EQ(trailer.storedPower, expected.storedPower);
    EXPECT_FALSE(header.IsShard());
    PhotonSetReader reader(paths);
    std::vector<Photon> chunk;
    while (reader.NextChunk(&chunk)) {
    }
    EXPECT_EQ(reader.sideHits(), (std::vector<uint8_t>{1, 2, 0}));
    // A whole file alone still reads; a shard alone through ReadAllPhotons does not.
    EXPECT_EQ(ReadAllPhotonSet({f.whole}).size(), wholePhotons.size());
    ExpectFormatError([&] { ReadAllPhotons(paths[0]); }, "a shard as a whole file");
}

TEST(PhotonSet, RefusesBadSets) {
    ShardFixture f;
    const std::string s0 = f.Shard(0, 2, f.h), s1 = f.Shard(1, 2, f.h), s2 = f.Shard(2, 2, f.h);
    auto refused = [&](const std::vector<std::string> &paths, const std::string &words) {
        FormatError e = ExpectFormatError([&] { ReadAllPhotonSet(paths); }, words);
        EXPECT_NE(std::string(e.what()).find(words), std::string::npos) << e.what();
    };
    refused({s0, s2}, "shard 1/2 of this emission is missing");
    refused({s0, s1}, "shard 2/2 of this emission is missing");
    refused({s0, s1, s1, s2}, "is given twice");
    refused({s0, s1, s2, f.whole}, "a whole photon file, not a shard");
    PhotonHeader other = f.h;
    other.seed = 8;
    refused({s0, f.Shard(1, 2, other, "seed"), s2}, "another seed");
    other = f.h;
    other.sceneHash ^= 1;
    refused({s0, f.Shard(1, 2, other, "scene"), s2}, "another scene");
    refused({s0, f.Shard(1, 3, f.h), s2}, "another sharding");
}

TEST(PhotonSet, ShardFlagAndFieldsAreChecked) {
    ShardFixture f;
    const std::string s0 = f.Shard(0, 2, f.h);
    std::vector<unsigned char> bytes = ReadFileBytes(s0);
    EXPECT_EQ(bytes[10], 1);  // minor 1
    EXPECT_EQ(bytes[12], 1);  // the shard flag
    // A photon chunk after the side hits, or a flipped hits byte: errors.
    std::vector<unsigned char> flipped = bytes;
    flipped[flipped.size() - 96 - 1] ^= 0x40;
    const std::string bad = TempPath("set_bad.mgph");
    WriteFileBytes(bad, flipped);
    ExpectFormatError([&] { ReadThrough(bad); }, "hits payload flip");
    // Writers refuse samples in a photon shard and a photon shard without hits.
    PhotonHeader s = f.h;
    s.shardCount = 2;
    s.shardPathCount = 0;
    {
        PhotonWriter w(TempPath("set_nohits.mgph"), s);
        EXPECT_THROW(w.WriteSampleChunk(f.samples.data(), 1), FormatError);
    }
    {
        PhotonWriter w(TempPath("set_nohits2.mgph"), s);
        EXPECT_THROW(w.Close(), std::logic_error);
    }
}

}  // namespace
}  // namespace mg
