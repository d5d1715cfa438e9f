// Fuzz target: photon files (PhotonReader chunk by chunk, photons then surface samples,
// ReadAllPhotons, PeekPhotonTrailer).
// Input: one mode byte, then the file. Mode bit 0 recomputes every CRC32C before reading and
// bit 1 also makes the chunk fields and the trailer's totals and content hash agree, so that
// mutations reach the checks and decoding behind the checksums instead of stopping there.
// Invariants beyond "no crash": every decoded photon is finite, and the streaming reader,
// ReadAllPhotons and the trailer peek agree about what they accept.
#include <cmath>
#include <cstdint>
#include <vector>

#include "formats/common/content_hash.h"
#include "formats/common/crc32c.h"
#include "formats/common/format_error.h"
#include "formats/photons/photon_file.h"
#include "formats/photons/photon_layout.h"
#include "tests/fuzz/fuzz_util.h"

namespace {

using namespace mg;
using namespace mg::fuzz;
namespace pl = mg::photon_layout;

constexpr uint8_t kFixCrc = 1, kFixTotals = 2;

// Walks header, chunks and trailer as far as the lengths allow and rewrites what `mode` asks.
void Repair(Bytes *file, uint8_t mode) {
    Bytes &b = *file;
    if (b.size() < pl::kHeaderBodyOffset) return;
    const uint32_t bodyBytes = Get<uint32_t>(b, pl::kHeaderLengthOffset);
    if (bodyBytes < pl::kHeaderBodyBytesV2 || bodyBytes > pl::kHeaderBodyMaxBytes ||
        pl::kHeaderBodyOffset + bodyBytes > b.size())
        return;
    if (mode & kFixCrc)
        Put(&b, pl::kHeaderCrcOffset,
            Crc32c(b.data() + pl::kHeaderBodyOffset, bodyBytes,
                   Crc32c(b.data(), pl::kHeaderCrcOffset)));
    const float scale = Get<float>(b, pl::kHeaderBodyOffset + pl::kPowerScaleField);
    uint64_t chunks = 0, stored = 0, paths = 0, sampleChunks = 0, samples = 0;
    double power[3] = {0, 0, 0};
    size_t at = pl::kHeaderBodyOffset + bodyBytes;
    while (at + 8 <= b.size()) {
        if (std::memcmp(b.data() + at, pl::kChunkTag, 4) == 0) {
            if (at + pl::kChunkHeaderBytes > b.size()) return;
            const uint32_t count = Get<uint32_t>(b, at + pl::kChunkPhotonCountField);
            if (mode & kFixTotals) {
                Put<uint64_t>(&b, at + pl::kChunkFirstPathField, paths);
                if (uint64_t(count) * pl::kRecordBytes <= b.size() - at - pl::kChunkHeaderBytes)
                    Put<uint64_t>(&b, at + pl::kChunkPayloadLengthField,
                                  uint64_t(count) * pl::kRecordBytes);
            }
            const uint64_t length = Get<uint64_t>(b, at + pl::kChunkPayloadLengthField);
            const size_t payload = at + pl::kChunkHeaderBytes;
            if (length > b.size() - payload) return;
            if (mode & kFixCrc) {
                Put(&b, at + pl::kChunkPayloadCrcField, Crc32c(b.data() + payload, length));
                Put(&b, at + pl::kChunkHeaderCrcField,
                    Crc32c(b.data() + at, pl::kChunkHeaderCrcField));
            }
            // The reader sums decoded powers in file order, in double: do the same.
            for (uint64_t i = 0; i + 1 <= length / pl::kRecordBytes && i < count; ++i) {
                Rgb p = DecodeRgb9e5(Get<uint32_t>(b, payload + i * pl::kRecordBytes + 20), scale);
                for (int c = 0; c < 3; ++c) power[c] += double(p[c]);
            }
            ++chunks;
            stored += count;
            paths += Get<uint64_t>(b, at + pl::kChunkPathCountField);
            at = payload + length;
            continue;
        }
        if (std::memcmp(b.data() + at, pl::kSampleChunkTag, 4) == 0) {
            if (at + pl::kSampleChunkHeaderBytes > b.size()) return;
            const uint32_t count = Get<uint32_t>(b, at + pl::kSampleChunkCountField);
            if (mode & kFixTotals) {
                Put<uint64_t>(&b, at + pl::kSampleChunkFirstField, samples);
                if (uint64_t(count) * pl::kSampleRecordBytes <=
                    b.size() - at - pl::kSampleChunkHeaderBytes)
                    Put<uint64_t>(&b, at + pl::kSampleChunkPayloadLengthField,
                                  uint64_t(count) * pl::kSampleRecordBytes);
            }
            const uint64_t length = Get<uint64_t>(b, at + pl::kSampleChunkPayloadLengthField);
            const size_t payload = at + pl::kSampleChunkHeaderBytes;
            if (length > b.size() - payload) return;
            if (mode & kFixCrc) {
                Put(&b, at + pl::kSampleChunkPayloadCrcField, Crc32c(b.data() + payload, length));
                Put(&b, at + pl::kSampleChunkHeaderCrcField,
                    Crc32c(b.data() + at, pl::kSampleChunkHeaderCrcField));
            }
            ++sampleChunks;
            samples += count;
            at = payload + length;
            continue;
        }
        if (std::memcmp(b.data() + at, pl::kTrailerTag, 4) != 0) return;
        const uint32_t length = Get<uint32_t>(b, at + pl::kTrailerLengthField);
        if (length < pl::kTrailerBytesV2 || length > pl::kTrailerMaxBytes || length > b.size() - at)
            return;
        if (mode & kFixTotals) {
            Put(&b, at + pl::kTrailerStoredCountField, stored);
            Put(&b, at + pl::kTrailerChunkCountField, chunks);
            Put(&b, at + pl::kTrailerPathCountField, paths);
            Put(&b, at + pl::kTrailerSampleCountField, samples);
            Put(&b, at + pl::kTrailerSampleChunkCountField, sampleChunks);
            for (int c = 0; c < 3; ++c)
                Put(&b, at + pl::kTrailerStoredPowerField + 8 * c, power[c]);
            Put(&b, at + pl::kTrailerContentHashField, HashBytes(b.data(), at));
            Put<uint64_t>(&b, at + pl::kTrailerFileSizeField, at + length);
            Put(&b, at + length - 8, length);
        }
        if (mode & kFixCrc) Put(&b, at + length - 4, Crc32c(b.data() + at, length - 4));
        return;
    }
}

void CheckPhoton(const Photon &p) {
    FUZZ_CHECK(IsFinite(p.position));
    FUZZ_CHECK(IsFinite(p.normal) && std::fabs(Length(p.normal) - 1) < 1e-3f);
    FUZZ_CHECK(IsFinite(p.direction) && std::fabs(Length(p.direction) - 1) < 1e-3f);
    FUZZ_CHECK(IsFinite(p.power) && p.power.x >= 0 && p.power.y >= 0 && p.power.z >= 0);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
    if (size == 0) return 0;
    Bytes file(data + 1, data + size);
    Repair(&file, data[0]);
    const std::string path = WriteTemp("input.mgph", file);

    // Streaming, with the trailer's totals checked against what was read.
    bool streamOk = false, shard = false;
    uint64_t streamCount = 0;
    try {
        PhotonReader reader(path);
        shard = reader.header().IsShard();
        FUZZ_CHECK(reader.header().powerScale > 0 && std::isfinite(reader.header().powerScale));
        std::vector<Photon> chunk;
        while (reader.NextChunk(&chunk)) {
            FUZZ_CHECK(chunk.size() == reader.chunkInfo().photonCount);
            for (const Photon &p : chunk) CheckPhoton(p);
            streamCount += chunk.size();
        }
        FUZZ_CHECK(!reader.NextChunk(&chunk) && chunk.empty());  // stays at the end
        std::vector<SurfaceSample> samples;
        uint64_t sampleCount = 0;
        while (reader.NextSampleChunk(&samples)) {
            for (const SurfaceSample &s : samples)
                FUZZ_CHECK(IsFinite(s.position) && std::fabs(Length(s.normal) - 1) < 1e-3f);
            sampleCount += samples.size();
        }
        const PhotonTrailer &t = reader.trailer();
        FUZZ_CHECK(t.storedCount == streamCount);
        FUZZ_CHECK(t.sampleCount == sampleCount);
        // A shard's chunks cover its own paths, a whole file's all of them (CoveredPaths).
        FUZZ_CHECK(t.pathCount == reader.header().CoveredPaths());
        FUZZ_CHECK(t.fileSize == file.size());
        streamOk = true;
    } catch (const FormatError &) {
    }

    // The whole-file helper must accept exactly what the streaming reader accepts, but for a
    // shard (mg-layer reads a sharded emission's shards together, PhotonSet).
    bool allOk = false;
    try {
        PhotonHeader h;
        PhotonTrailer t;
        std::vector<Photon> all = ReadAllPhotons(path, &h, &t);
        FUZZ_CHECK(all.size() == t.storedCount);
        allOk = true;
        FUZZ_CHECK(all.size() == streamCount);
    } catch (const FormatError &) {
    }
    FUZZ_CHECK(allOk == (streamOk && !shard));

    // The peek checks less (no chunks, no content hash), so it accepts at least those files.
    try {
        PhotonHeader h;
        PhotonFileVersion v;
        PhotonTrailer t = PeekPhotonTrailer(path, &h, &v);
        FUZZ_CHECK(t.fileSize == file.size());
    } catch (const FormatError &) {
        FUZZ_CHECK(!streamOk);
    }
    return 0;
}
