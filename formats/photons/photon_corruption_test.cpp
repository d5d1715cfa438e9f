// Photon file v2 against damaged input: truncation at every boundary and at random offsets,
// single-bit flips, versions and flags, and fields that are wrong but correctly checksummed.
#include <cstring>

#include "formats/common/content_hash.h"
#include "formats/common/crc32c.h"
#include "formats/photons/photon_test_util.h"

namespace mg {
namespace {

using namespace testing_util;
using Bytes = std::vector<unsigned char>;

constexpr size_t kHeaderEnd = 136, kChunkHeader = 40, kRecord = 24, kTrailer = 96;
constexpr size_t kSampleHeader = 32, kSampleRecord = 16;

template <typename T>
void Poke(Bytes &b, size_t offset, T v) {
    std::memcpy(b.data() + offset, &v, sizeof v);
}
template <typename T>
T Peek(const Bytes &b, size_t offset) {
    T v;
    std::memcpy(&v, b.data() + offset, sizeof v);
    return v;
}

// A file of three photon chunks (5, 0 and 7 photons) and two surface-sample chunks (4 and 6
// samples), and where each of its chunks starts.
struct Sample {
    Bytes bytes;
    std::vector<size_t> chunkOffsets, sampleChunkOffsets;
    std::vector<size_t> chunkPhotons = {5, 0, 7};
    std::vector<size_t> chunkSamples = {4, 6};
};

const Sample &SampleFile() {
    static const Sample sample = [] {
        Sample s;
        const std::string path = TempPath("sample.mgph");
        PhotonHeader h = TestHeader(60, 20);
        std::vector<std::vector<Photon>> chunks;
        size_t offset = kHeaderEnd;
        for (size_t i = 0; i < s.chunkPhotons.size(); ++i) {
            chunks.push_back(RandomPhotons(s.chunkPhotons[i], h, i));
            s.chunkOffsets.push_back(offset);
            offset += kChunkHeader + kRecord * s.chunkPhotons[i];
        }
        std::vector<std::vector<SurfaceSample>> samples;
        for (size_t i = 0; i < s.chunkSamples.size(); ++i) {
            samples.push_back(RandomSamples(s.chunkSamples[i], i));
            s.sampleChunkOffsets.push_back(offset);
            offset += kSampleHeader + kSampleRecord * s.chunkSamples[i];
        }
        WritePhotonFile(path, h, chunks, samples);
        s.bytes = ReadFileBytes(path);
        EXPECT_EQ(s.bytes.size(), offset + kTrailer);
        return s;
    }();
    return sample;
}

// Recomputes what a writer would have: the header CRC, every chunk's CRCs, and the trailer's
// content hash, file size and CRC, so that a test can fail a check other than a checksum. Walks
// the sample's known chunk layout (moved by `shift` bytes), not the possibly spoiled lengths.
void Reseal(Bytes &b, size_t shift = 0) {
    const Sample &s = SampleFile();
    uint32_t bodyBytes = Peek<uint32_t>(b, 16);
    if (24 + size_t(bodyBytes) == kHeaderEnd + shift) {
        uint32_t crc = Crc32c(b.data(), 20);
        Poke(b, 20, Crc32c(b.data() + 24, bodyBytes, crc));
    }
    for (size_t i = 0; i < s.chunkOffsets.size(); ++i) {
        size_t at = s.chunkOffsets[i] + shift, payload = s.chunkPhotons[i] * kRecord;
        Poke(b, at + 32, Crc32c(b.data() + at + kChunkHeader, payload));
        Poke(b, at + 36, Crc32c(b.data() + at, 36));
    }
    for (size_t i = 0; i < s.sampleChunkOffsets.size(); ++i) {
        size_t at = s.sampleChunkOffsets[i] + shift, payload = s.chunkSamples[i] * kSampleRecord;
        Poke(b, at + 24, Crc32c(b.data() + at + kSampleHeader, payload));
        Poke(b, at + 28, Crc32c(b.data() + at, 28));
    }
    size_t trailerAt = b.size() - kTrailer;
    Poke(b, trailerAt + 56, HashBytes(b.data(), trailerAt));
    Poke(b, trailerAt + 64, uint64_t(b.size()));
    Poke(b, b.size() - 4, Crc32c(b.data() + trailerAt, kTrailer - 4));
}

FormatError ReadBroken(const Bytes &b, const std::string &context) {
    const std::string path = TempPath("broken.mgph");
    WriteFileBytes(path, b);
    return ExpectFormatError([&] { ReadThrough(path); }, context);
}

// Truncation

TEST(PhotonCorruption, TruncationAtEveryBoundaryNamesWhereTheFileEnds) {
    const Sample &s = SampleFile();
    std::vector<size_t> cuts = {0, 1, 7, 8, 10, 12, 16, 20, 24, 60, kHeaderEnd - 1};
    for (size_t c : s.chunkOffsets)
        for (size_t d : {size_t(0), size_t(4), size_t(20), kChunkHeader - 1, kChunkHeader,
                         kChunkHeader + kRecord})
            cuts.push_back(c + d);
    for (size_t c : s.sampleChunkOffsets)
        for (size_t d : {size_t(0), size_t(4), size_t(16), kSampleHeader - 1, kSampleHeader,
                         kSampleHeader + kSampleRecord})
            cuts.push_back(c + d);
    const size_t trailerAt = s.bytes.size() - kTrailer;
    for (size_t d : {size_t(0), size_t(4), size_t(8), size_t(40), kTrailer - 4, kTrailer - 1})
        cuts.push_back(trailerAt + d);
    for (size_t cut : cuts) {
        Bytes b(s.bytes.begin(), s.bytes.begin() + cut);
        FormatError e = ReadBroken(b, "cut at " + std::to_string(cut));
        EXPECT_EQ(e.offset(), cut) << e.what();
        EXPECT_TRUE(cut == 0 ? e.detail().find("empty") != std::string::npos
                             : e.detail().find("truncated") != std::string::npos)
            << e.what();
    }
}

TEST(PhotonCorruption, TruncationAtRandomOffsets) {
    const Sample &s = SampleFile();
    Rng rng(11, 12);
    const std::string path = TempPath("cut.mgph");
    for (int i = 0; i < 300; ++i) {
        size_t cut = size_t(rng.Uniform() * float(s.bytes.size()));
        if (cut >= s.bytes.size()) continue;
        WriteFileBytes(path, Bytes(s.bytes.begin(), s.bytes.begin() + cut));
        FormatError e = ExpectFormatError([&] { ReadThrough(path); }, "cut " + std::to_string(cut));
        EXPECT_EQ(e.offset(), cut) << e.what();
        // The seek-to-the-end summary must not accept a cut file either.
        ExpectFormatError([&] { PeekPhotonTrailer(path); }, "peek cut " + std::to_string(cut));
    }
}

TEST(PhotonCorruption, TrailingBytesAfterTheTrailer) {
    Bytes b = SampleFile().bytes;
    b.push_back(0);
    FormatError e = ReadBroken(b, "trailing byte");
    EXPECT_EQ(e.offset(), b.size() - 1);
    EXPECT_NE(e.detail().find("trailing"), std::string::npos);
}

// Bit Flips

void ExpectFlipDetected(const Bytes &original, size_t byte, int bit, bool peekToo) {
    Bytes b = original;
    b[byte] ^= uint8_t(1u << bit);
    const std::string path = TempPath("flip.mgph");
    WriteFileBytes(path, b);
    std::string context = "byte " + std::to_string(byte) + " bit " + std::to_string(bit);
    FormatError e = ExpectFormatError([&] { ReadThrough(path); }, context);
    EXPECT_LE(e.offset(), b.size()) << context << ": " << e.what();
    if (peekToo) ExpectFormatError([&] { PeekPhotonTrailer(path); }, "peek " + context);
}

TEST(PhotonCorruption, EveryBitOfHeaderAndTrailerIsChecked) {
    const Bytes &bytes = SampleFile().bytes;
    for (size_t i = 0; i < kHeaderEnd; ++i)
        for (int bit = 0; bit < 8; ++bit) ExpectFlipDetected(bytes, i, bit, true);
    for (size_t i = bytes.size() - kTrailer; i < bytes.size(); ++i)
        for (int bit = 0; bit < 8; ++bit) ExpectFlipDetected(bytes, i, bit, true);
}

TEST(PhotonCorruption, EveryBitOfChunkHeadersAndASampleOfPayloadIsChecked) {
    const Sample &s = SampleFile();
    for (size_t c : s.chunkOffsets)
        for (size_t i = c; i < c + kChunkHeader; ++i)
            for (int bit = 0; bit < 8; ++bit) ExpectFlipDetected(s.bytes, i, bit, false);
    Rng rng(13, 14);
    for (int n = 0; n < 300; ++n) {
        size_t chunk = n % 2 == 0 ? 0 : 2;  // the two chunks with photons
        size_t payload = s.chunkPhotons[chunk] * kRecord;
        size_t i = s.chunkOffsets[chunk] + kChunkHeader +
                   std::min(payload - 1, size_t(rng.Uniform() * float(payload)));
        ExpectFlipDetected(s.bytes, i, int(rng.Uniform() * 8) & 7, false);
    }
}

TEST(PhotonCorruption, EveryBitOfSampleChunksIsChecked) {
    const Sample &s = SampleFile();
    for (size_t k = 0; k < s.sampleChunkOffsets.size(); ++k) {
        const size_t c = s.sampleChunkOffsets[k];
        for (size_t i = c; i < c + kSampleHeader + s.chunkSamples[k] * kSampleRecord; ++i)
            for (int bit = 0; bit < 8; ++bit) ExpectFlipDetected(s.bytes, i, bit, false);
    }
}

// Versions And Flags

TEST(PhotonCorruption, NewerMajorVersionIsRefusedByName) {
    Bytes b = SampleFile().bytes;
    Poke<uint16_t>(b, 8, 3);
    Poke<uint16_t>(b, 10, 0);
    Reseal(b);
    FormatError e = ReadBroken(b, "major 3");
    EXPECT_EQ(e.offset(), 8u);
    EXPECT_NE(e.detail().find("version 3.0 is newer than this reader (2.x)"), std::string::npos)
        << e.what();
    Poke<uint16_t>(b, 8, 1);
    Reseal(b);
    e = ReadBroken(b, "major 1");
    EXPECT_EQ(e.offset(), 8u);
    EXPECT_NE(e.detail().find("emit the photons again"), std::string::npos) << e.what();
    Poke<uint16_t>(b, 8, 0);
    Reseal(b);
    EXPECT_NE(ReadBroken(b, "major 0").detail().find("version 0.0"), std::string::npos);
}

TEST(PhotonCorruption, NewerMinorVersionWithALongerHeaderIsRead) {
    const Sample &s = SampleFile();
    Bytes b = s.bytes;
    Poke<uint16_t>(b, 10, 7);
    Poke<uint32_t>(b, 16, 112 + 16);
    b.insert(b.begin() + kHeaderEnd, 16, 0xAB);  // fields a 2.7 writer appended
    Reseal(b, 16);
    const std::string path = TempPath("minor7.mgph");
    WriteFileBytes(path, b);
    PhotonReader reader(path);
    EXPECT_EQ(reader.version().minor, 7);
    std::vector<Photon> chunk;
    size_t n = 0;
    while (reader.NextChunk(&chunk)) n += chunk.size();
    EXPECT_EQ(n, 12u);
    std::vector<SurfaceSample> samples;
    n = 0;
    while (reader.NextSampleChunk(&samples)) n += samples.size();
    EXPECT_EQ(n, 10u);
    EXPECT_EQ(reader.trailer().fileSize, s.bytes.size() + 16);
}

TEST(PhotonCorruption, UnknownRequiredFlagIsRefusedOptionalIgnored) {
    Bytes b = SampleFile().bytes;
    Poke<uint32_t>(b, 12, 0x4);
    Reseal(b);
    FormatError e = ReadBroken(b, "required flag");
    EXPECT_EQ(e.offset(), 12u);
    EXPECT_NE(e.detail().find("unknown required flags 0x00000004"), std::string::npos);
    Poke<uint32_t>(b, 12, 0x40000);
    Reseal(b);
    const std::string path = TempPath("optional_flag.mgph");
    WriteFileBytes(path, b);
    EXPECT_EQ(ReadAllPhotons(path).size(), 12u);
}

// Wrong Values Under Correct Checksums

TEST(PhotonCorruption, CheckedFieldsBehindValidChecksums) {
    const Sample &s = SampleFile();
    const size_t trailerAt = s.bytes.size() - kTrailer, c0 = s.chunkOffsets[0];
    const size_t s0 = s.sampleChunkOffsets[0], s1 = s.sampleChunkOffsets[1];
    struct Case {
        const char *name;
        size_t offset;  // where the error must point
        std::function<void(Bytes &)> spoil;
    } cases[] = {
        {"NaN bounds", 24 + 64, [](Bytes &b) { Poke(b, 24 + 64, NAN); }},
        {"inverted bounds", 24 + 60, [](Bytes &b) { Poke(b, 24 + 60, 100.0f); }},
        {"negative power", 24 + 48, [](Bytes &b) { Poke(b, 24 + 48, -1.0f); }},
        {"NaN position", c0 + kChunkHeader + kRecord,
         [=](Bytes &b) { Poke(b, c0 + kChunkHeader + kRecord + 4, NAN); }},
        {"payload length", c0 + 24, [=](Bytes &b) { Poke<uint64_t>(b, c0 + 24, 5 * 24 - 1); }},
        {"path gap", s.chunkOffsets[1] + 8,
         [&](Bytes &b) { Poke<uint64_t>(b, s.chunkOffsets[1] + 8, 21); }},
        {"stored count", trailerAt + 8, [=](Bytes &b) { Poke<uint64_t>(b, trailerAt + 8, 13); }},
        {"chunk count", trailerAt + 16, [=](Bytes &b) { Poke<uint64_t>(b, trailerAt + 16, 2); }},
        {"stored power", trailerAt + 40,
         [=](Bytes &b) { Poke(b, trailerAt + 40, Peek<double>(b, trailerAt + 40) * 1.0000001); }},
        {"emitted count", trailerAt + 24, [](Bytes &b) { Poke<uint64_t>(b, 24 + 8, 61); }},
        {"NaN sample position", s0 + kSampleHeader + 2 * kSampleRecord,
         [=](Bytes &b) { Poke(b, s0 + kSampleHeader + 2 * kSampleRecord + 8, NAN); }},
        {"sample payload length", s0 + 16,
         [=](Bytes &b) { Poke<uint64_t>(b, s0 + 16, 4 * 16 + 1); }},
        {"sample gap", s1 + 8, [=](Bytes &b) { Poke<uint64_t>(b, s1 + 8, 5); }},
        {"samples without area", s0, [](Bytes &b) { Poke(b, 24 + 104, 0.0); }},
        {"negative surface area", 24 + 96, [](Bytes &b) { Poke(b, 24 + 96, -1.0); }},
        {"sample count", trailerAt + 72,
         [=](Bytes &b) { Poke<uint64_t>(b, trailerAt + 72, 11); }},
        {"sample chunk count", trailerAt + 80,
         [=](Bytes &b) { Poke<uint64_t>(b, trailerAt + 80, 1); }},
        {"a photon chunk after the samples", s1, [=](Bytes &b) { std::memcpy(&b[s1], "PCHK", 4); }},
    };
    for (const auto &c : cases) {
        Bytes b = s.bytes;
        c.spoil(b);
        Reseal(b);
        FormatError e = ReadBroken(b, c.name);
        EXPECT_EQ(e.offset(), c.offset) << c.name << ": " << e.what();
    }
    // And the content hash itself, with only the trailer CRC made to match.
    Bytes b = s.bytes;
    Poke<uint64_t>(b, trailerAt + 56, Peek<uint64_t>(b, trailerAt + 56) ^ 1);
    Poke(b, b.size() - 4, Crc32c(b.data() + trailerAt, kTrailer - 4));
    EXPECT_EQ(ReadBroken(b, "content hash").offset(), trailerAt + 56);
}

TEST(PhotonCorruption, EmptyWrongMagicAndMissingFiles) {
    FormatError e = ReadBroken({}, "empty");
    EXPECT_EQ(e.offset(), 0u);
    EXPECT_NE(e.detail().find("empty"), std::string::npos);
    Bytes b = SampleFile().bytes;
    std::memcpy(b.data(), "MGLAYER\n", 8);
    e = ReadBroken(b, "layer magic");
    EXPECT_EQ(e.offset(), 0u);
    EXPECT_NE(e.detail().find("not a photon file"), std::string::npos);
    e = ReadBroken(Bytes{'h', 'i'}, "short text");
    EXPECT_EQ(e.offset(), 0u);
    e = ExpectFormatError([] { ReadThrough(TempPath("does_not_exist.mgph")); }, "missing");
    EXPECT_EQ(e.offset(), FormatError::kNoOffset);
}

}  // namespace
}  // namespace mg
