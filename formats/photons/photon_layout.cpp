#include "formats/photons/photon_layout.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>

#include "formats/common/crc32c.h"
#include "formats/common/format_error.h"

namespace mg {
namespace photon_layout {
namespace {

template <typename T>
void Put(unsigned char *out, size_t offset, T v) {
    std::memcpy(out + offset, &v, sizeof v);
}

template <typename T>
T Get(const unsigned char *in, size_t offset) {
    T v;
    std::memcpy(&v, in + offset, sizeof v);
    return v;
}

void PutVec3(unsigned char *out, size_t offset, const Vec3 &v) {
    Put(out, offset, v.x);
    Put(out, offset + 4, v.y);
    Put(out, offset + 8, v.z);
}

Vec3 GetVec3(const unsigned char *in, size_t offset) {
    return {Get<float>(in, offset), Get<float>(in, offset + 4), Get<float>(in, offset + 8)};
}

std::string Vec3Text(const Vec3d &v) {
    char s[96];
    std::snprintf(s, sizeof s, "(%g %g %g)", v.x, v.y, v.z);
    return s;
}

[[noreturn]] void FieldError(const std::string &path, size_t field, const std::string &what) {
    throw FormatError(path, kHeaderBodyOffset + field, what);
}

}  // namespace

void SerializeHeaderBody(const PhotonHeader &h, unsigned char *out) {
    std::memset(out, 0, kHeaderBodyBytesV2);
    Put(out, kSceneHashField, h.sceneHash);
    Put(out, kEmittedCountField, h.emittedCount);
    Put(out, kSeedField, h.seed);
    Put(out, kOriginField, h.origin.x);
    Put(out, kOriginField + 8, h.origin.y);
    Put(out, kOriginField + 16, h.origin.z);
    PutVec3(out, kTotalPowerField, h.totalPower);
    PutVec3(out, kBoundsLowerField, h.sceneBounds.lower);
    PutVec3(out, kBoundsUpperField, h.sceneBounds.upper);
    Put(out, kMaxBouncesField, h.maxBounces);
    Put(out, kChunkPhotonsField, h.chunkPhotons);
    Put(out, kPowerScaleField, h.powerScale);
    Put(out, kSurfaceAreaField, h.surfaceArea);
    Put(out, kSampleAreaField, h.sampleArea);
}

std::vector<unsigned char> SerializeHeaderSection(const PhotonHeader &h) {
    const bool shard = h.shardCount > 0;
    const uint32_t bodyBytes = shard ? kHeaderBodyBytesShard : kHeaderBodyBytesV2;
    const uint16_t minor = shard ? kPhotonVersionMinorShard : kPhotonVersionMinor;
    const uint32_t flags = shard ? kFlagShard : 0;
    std::vector<unsigned char> out(kHeaderBodyOffset + bodyBytes, 0);
    std::memcpy(out.data() + kMagicOffset, kPhotonMagic, 8);
    Put(out.data(), kMajorOffset, kPhotonVersionMajor);
    Put(out.data(), kMinorOffset, minor);
    Put(out.data(), kFlagsOffset, flags);
    Put(out.data(), kHeaderLengthOffset, bodyBytes);
    unsigned char *body = out.data() + kHeaderBodyOffset;
    SerializeHeaderBody(h, body);
    if (shard) {
        Put(body, kShardIndexField, h.shardIndex);
        Put(body, kShardCountField, h.shardCount);
        Put(body, kShardFirstPathField, h.shardFirstPath);
        Put(body, kShardPathCountField, h.shardPathCount);
    }
    uint32_t crc = Crc32c(out.data(), kHeaderCrcOffset);
    crc = Crc32c(body, bodyBytes, crc);
    Put(out.data(), kHeaderCrcOffset, crc);
    return out;
}

PhotonHeader ParseHeaderBody(const unsigned char *in) {
    PhotonHeader h;
    h.sceneHash = Get<uint64_t>(in, kSceneHashField);
    h.emittedCount = Get<uint64_t>(in, kEmittedCountField);
    h.seed = Get<uint64_t>(in, kSeedField);
    h.origin = {Get<double>(in, kOriginField), Get<double>(in, kOriginField + 8),
                Get<double>(in, kOriginField + 16)};
    h.totalPower = GetVec3(in, kTotalPowerField);
    h.sceneBounds.lower = GetVec3(in, kBoundsLowerField);
    h.sceneBounds.upper = GetVec3(in, kBoundsUpperField);
    h.maxBounces = Get<uint32_t>(in, kMaxBouncesField);
    h.chunkPhotons = Get<uint32_t>(in, kChunkPhotonsField);
    h.powerScale = Get<float>(in, kPowerScaleField);
    h.surfaceArea = Get<double>(in, kSurfaceAreaField);
    h.sampleArea = Get<double>(in, kSampleAreaField);
    return h;
}

void CheckHeaderFields(const PhotonHeader &h, const std::string &path) {
    const Rgb &p = h.totalPower;
    if (!IsFinite(p) || p.x < 0 || p.y < 0 || p.z < 0)
        FieldError(path, kTotalPowerField,
                   "total power " + Vec3Text(Vec3d(p)) + " is not finite and non-negative");
    const Bounds3 &b = h.sceneBounds;
    for (int a = 0; a < 3; ++a) {
        if (std::isnan(b.lower[a])) FieldError(path, kBoundsLowerField + 4 * a, "bounds are NaN");
        if (std::isnan(b.upper[a])) FieldError(path, kBoundsUpperField + 4 * a, "bounds are NaN");
    }
    // Either the default empty box (+inf..-inf on every axis) or a finite, ordered one.
    bool empty = true, finite = true, ordered = true;
    for (int a = 0; a < 3; ++a) {
        empty = empty && b.lower[a] == INFINITY && b.upper[a] == -INFINITY;
        finite = finite && std::isfinite(b.lower[a]) && std::isfinite(b.upper[a]);
        ordered = ordered && b.lower[a] <= b.upper[a];
    }
    if (!empty && !(finite && ordered))
        FieldError(path, kBoundsLowerField,
                   "bounds " + Vec3Text(Vec3d(b.lower)) + ".." + Vec3Text(Vec3d(b.upper)) +
                       " are neither empty nor finite with lower <= upper");
    if (!IsFinite(h.origin))
        FieldError(path, kOriginField, "origin " + Vec3Text(h.origin) + " is not finite");
    if (!(h.powerScale >= kMinPowerScale && h.powerScale <= kMaxPowerScale))
        FieldError(path, kPowerScaleField,
                   "power scale " + std::to_string(h.powerScale) + " is outside [2^-100, 2^100]");
    if (!(std::isfinite(h.surfaceArea) && h.surfaceArea >= 0))
        FieldError(path, kSurfaceAreaField,
                   "surface area " + std::to_string(h.surfaceArea) + " is not finite and >= 0");
    if (!(std::isfinite(h.sampleArea) && h.sampleArea >= 0))
        FieldError(path, kSampleAreaField,
                   "sample area " + std::to_string(h.sampleArea) + " is not finite and >= 0");
    if (h.shardCount > 0) {
        const std::string part = std::to_string(h.shardIndex) + "/" + std::to_string(h.shardCount);
        if (h.shardIndex > h.shardCount)
            FieldError(path, kShardIndexField, "shard " + part + ": index beyond the count");
        if (h.shardFirstPath > h.emittedCount ||
            h.shardPathCount > h.emittedCount - h.shardFirstPath)
            FieldError(path, kShardFirstPathField,
                       "shard " + part + ": paths beyond the " + std::to_string(h.emittedCount) +
                           " emitted");
        if (h.shardIndex == h.shardCount && (h.shardPathCount != 0 || !(h.sampleArea > 0)))
            FieldError(path, kShardPathCountField,
                       "the samples shard " + part + " must cover no paths and have samples");
    }
}

float ChoosePowerScale(const PhotonHeader &h) {
    if (h.emittedCount == 0) return 1;
    // The nominal power in float, as an emitter computes it; /256 is exact (a power of two).
    float nominal = float(double(MaxComponent(h.totalPower)) / double(h.emittedCount));
    float scale = std::ldexp(nominal, -8);
    if (!(scale > 0) || !std::isfinite(scale)) return 1;
    return std::clamp(scale, kMinPowerScale, kMaxPowerScale);
}

void SerializeTrailer(const TrailerFields &t, unsigned char out[kTrailerBytesV2]) {
    std::memcpy(out, kTrailerTag, 4);
    Put(out, kTrailerLengthField, kTrailerBytesV2);
    Put(out, kTrailerStoredCountField, t.storedCount);
    Put(out, kTrailerChunkCountField, t.chunkCount);
    Put(out, kTrailerPathCountField, t.pathCount);
    for (int c = 0; c < 3; ++c) Put(out, kTrailerStoredPowerField + 8 * c, t.storedPower[c]);
    Put(out, kTrailerContentHashField, t.contentHash);
    Put(out, kTrailerFileSizeField, t.fileSize);
    Put(out, kTrailerSampleCountField, t.sampleCount);
    Put(out, kTrailerSampleChunkCountField, t.sampleChunkCount);
    Put(out, kTrailerBytesV2 - 8, kTrailerBytesV2);
    Put(out, kTrailerBytesV2 - 4, Crc32c(out, kTrailerBytesV2 - 4));
}

TrailerFields ParseTrailer(const unsigned char *in, uint32_t length, uint64_t base,
                           const std::string &path) {
    if (std::memcmp(in, kTrailerTag, 4) != 0)
        throw FormatError(path, base, "expected the trailer tag 'PEND'");
    if (Get<uint32_t>(in, kTrailerLengthField) != length)
        throw FormatError(path, base + kTrailerLengthField, "trailer length does not match");
    uint32_t stored = Get<uint32_t>(in, length - 4);
    uint32_t computed = Crc32c(in, length - 4);
    if (stored != computed)
        throw FormatError(path, base + length - 4,
                          "trailer CRC32C mismatch (stored " + HexU32(stored) + ", computed " +
                              HexU32(computed) + ")");
    if (Get<uint32_t>(in, length - 8) != length)
        throw FormatError(path, base + length - 8, "trailer length copies disagree");
    TrailerFields t;
    t.length = length;
    t.storedCount = Get<uint64_t>(in, kTrailerStoredCountField);
    t.chunkCount = Get<uint64_t>(in, kTrailerChunkCountField);
    t.pathCount = Get<uint64_t>(in, kTrailerPathCountField);
    for (int c = 0; c < 3; ++c)
        t.storedPower[c] = Get<double>(in, kTrailerStoredPowerField + 8 * c);
    t.contentHash = Get<uint64_t>(in, kTrailerContentHashField);
    t.fileSize = Get<uint64_t>(in, kTrailerFileSizeField);
    t.sampleCount = Get<uint64_t>(in, kTrailerSampleCountField);
    t.sampleChunkCount = Get<uint64_t>(in, kTrailerSampleChunkCountField);
    if (t.fileSize != base + length)
        throw FormatError(path, base + kTrailerFileSizeField,
                          "trailer says the file is " + std::to_string(t.fileSize) +
                              " bytes, but it ends at " + std::to_string(base + length));
    for (int c = 0; c < 3; ++c)
        if (!std::isfinite(t.storedPower[c]) || t.storedPower[c] < 0)
            throw FormatError(path, base + kTrailerStoredPowerField + 8 * c,
                              "stored power is not finite and non-negative");
    return t;
}

std::string HexU32(uint32_t v) {
    char s[16];
    std::snprintf(s, sizeof s, "0x%08x", v);
    return s;
}

}  // namespace photon_layout
}  // namespace mg
