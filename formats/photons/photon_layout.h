#pragma once
// Photon file v2 byte layout, shared by the writer, the reader and the trailer peek (internal to
// formats/photons; README.md here is the normative description, these constants mirror it).
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "formats/photons/photon_file.h"

namespace mg {
namespace photon_layout {

// Preamble and header section.
constexpr size_t kMagicOffset = 0;
constexpr size_t kMajorOffset = 8;
constexpr size_t kMinorOffset = 10;
constexpr size_t kFlagsOffset = 12;
constexpr size_t kHeaderLengthOffset = 16;
constexpr size_t kHeaderCrcOffset = 20;
constexpr size_t kHeaderBodyOffset = 24;
constexpr uint32_t kHeaderBodyBytesV2 = 112;  // what 2.0 writes; later 2.x may append fields
constexpr uint32_t kHeaderBodyMaxBytes = 4096;
constexpr size_t kFirstChunkOffsetV2 = kHeaderBodyOffset + kHeaderBodyBytesV2;  // 136

// Field offsets inside the header body (add kHeaderBodyOffset for the file offset).
constexpr size_t kSceneHashField = 0;
constexpr size_t kEmittedCountField = 8;
constexpr size_t kSeedField = 16;
constexpr size_t kOriginField = 24;       // f64 x3
constexpr size_t kTotalPowerField = 48;   // f32 x3
constexpr size_t kBoundsLowerField = 60;  // f32 x3
constexpr size_t kBoundsUpperField = 72;  // f32 x3
constexpr size_t kMaxBouncesField = 84;
constexpr size_t kChunkPhotonsField = 88;
constexpr size_t kPowerScaleField = 92;  // f32
constexpr size_t kSurfaceAreaField = 96;  // f64 (2.0)
constexpr size_t kSampleAreaField = 104;  // f64 (2.0)
// A shard's place in its emission (2.1, only with kFlagShard; README.md, "Shards").
constexpr uint32_t kHeaderBodyBytesShard = 136;
constexpr size_t kShardIndexField = 112;      // u32
constexpr size_t kShardCountField = 116;      // u32
constexpr size_t kShardFirstPathField = 120;  // u64
constexpr size_t kShardPathCountField = 128;  // u64

// Flags: the low 16 bits are required (a reader refuses bits it does not know), the high 16
// are optional (a reader may ignore them). 2.1 defines one required flag: the file is one
// shard of a sharded emission (a 2.0 reader must not take it for the whole emission).
constexpr uint32_t kRequiredFlagsMask = 0x0000FFFFu;
constexpr uint32_t kFlagShard = 0x00000001u;
constexpr uint32_t kKnownRequiredFlags = kFlagShard;

// Chunks.
constexpr char kChunkTag[4] = {'P', 'C', 'H', 'K'};
constexpr size_t kChunkHeaderBytes = 40;
constexpr size_t kChunkPhotonCountField = 4;
constexpr size_t kChunkFirstPathField = 8;
constexpr size_t kChunkPathCountField = 16;
constexpr size_t kChunkPayloadLengthField = 24;
constexpr size_t kChunkPayloadCrcField = 32;
constexpr size_t kChunkHeaderCrcField = 36;
constexpr size_t kRecordBytes = 24;
// Caps what a corrupt or hostile chunk header can make a reader allocate (1.5 GiB).
constexpr uint32_t kMaxChunkPhotons = 1u << 26;

// Surface-sample chunks (2.0), after the photon chunks.
constexpr char kSampleChunkTag[4] = {'S', 'C', 'H', 'K'};
constexpr size_t kSampleChunkHeaderBytes = 32;
constexpr size_t kSampleChunkCountField = 4;
constexpr size_t kSampleChunkFirstField = 8;
constexpr size_t kSampleChunkPayloadLengthField = 16;
constexpr size_t kSampleChunkPayloadCrcField = 24;
constexpr size_t kSampleChunkHeaderCrcField = 28;
constexpr size_t kSampleRecordBytes = 16;

// Side hits (2.1, photon shards only): which sides of each triangle stored a photon, between
// the photon chunks and the trailer; the samples shard ORs them (README.md, "Shards").
constexpr char kHitsTag[4] = {'H', 'I', 'T', 'S'};
constexpr size_t kHitsHeaderBytes = 32;
constexpr size_t kHitsTriangleCountField = 8;   // u64
constexpr size_t kHitsPayloadLengthField = 16;  // u64 = ceil(triangles / 4)
constexpr size_t kHitsPayloadCrcField = 24;
constexpr size_t kHitsHeaderCrcField = 28;
constexpr uint64_t kMaxHitsTriangles = uint64_t(1) << 32;

// Trailer.
constexpr char kTrailerTag[4] = {'P', 'E', 'N', 'D'};
constexpr uint32_t kTrailerBytesV2 = 96;
constexpr uint32_t kTrailerMaxBytes = 4096;
constexpr size_t kTrailerLengthField = 4;
constexpr size_t kTrailerStoredCountField = 8;
constexpr size_t kTrailerChunkCountField = 16;
constexpr size_t kTrailerPathCountField = 24;
constexpr size_t kTrailerStoredPowerField = 32;  // f64 x3
constexpr size_t kTrailerContentHashField = 56;
constexpr size_t kTrailerFileSizeField = 64;
constexpr size_t kTrailerSampleCountField = 72;       // 2.0
constexpr size_t kTrailerSampleChunkCountField = 80;  // 2.0
// The last 8 bytes of every trailer, whatever its length: u32 length copy, u32 CRC32C.
constexpr size_t kTrailerTailBytes = 8;

// Power encoding: these scale bounds keep every decoded value a finite float.
constexpr float kMinPowerScale = 0x1p-100f;
constexpr float kMaxPowerScale = 0x1p100f;
constexpr double kRgb9e5Max = 511.0 / 512.0 * 65536.0;  // 65408

// The header body as written by this version (kHeaderBodyBytesV2 bytes).
void SerializeHeaderBody(const PhotonHeader &h, unsigned char *out);
// Parses the first kHeaderBodyBytesV2 bytes of a body; no validation.
PhotonHeader ParseHeaderBody(const unsigned char *body);
// The preamble and header section a writer puts first (kFirstChunkOffsetV2 bytes for a whole
// file, version 2.0; 24 + kHeaderBodyBytesShard for a shard, 2.1 with kFlagShard), CRC set.
std::vector<unsigned char> SerializeHeaderSection(const PhotonHeader &h);
// Throws FormatError(path, offset of the offending field, ...) for values no reader accepts.
void CheckHeaderFields(const PhotonHeader &h, const std::string &path);

// Chooses the power scale: the nominal photon power p = max(totalPower) / emittedCount encodes
// as exactly 256 (so it decodes exactly), leaving 255x headroom above it and 2^24 below.
float ChoosePowerScale(const PhotonHeader &h);

// The trailer's fields as stored (the double power sum is kept exactly for comparison).
struct TrailerFields {
    uint32_t length = kTrailerBytesV2;
    uint64_t storedCount = 0;
    uint64_t chunkCount = 0;
    uint64_t pathCount = 0;
    double storedPower[3] = {0, 0, 0};
    uint64_t contentHash = 0;
    uint64_t fileSize = 0;
    uint64_t sampleCount = 0;
    uint64_t sampleChunkCount = 0;
};
void SerializeTrailer(const TrailerFields &t, unsigned char out[kTrailerBytesV2]);
// Checks the tag, both lengths and the CRC of `length` bytes at file offset `base`; parses.
TrailerFields ParseTrailer(const unsigned char *bytes, uint32_t length, uint64_t base,
                           const std::string &path);

std::string HexU32(uint32_t v);  // "0x0000abcd"

}  // namespace photon_layout
}  // namespace mg
