// Photon file v2: the RGB9E5 codec and the streaming writer (the reader is photon_reader.cpp).
#include "formats/photons/photon_file.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <stdexcept>

#include "formats/common/content_hash.h"
#include "formats/common/crc32c.h"
#include "formats/common/format_error.h"
#include "formats/photons/photon_layout.h"

namespace mg {

namespace pl = photon_layout;

// RGB9E5 Codec
// The shared-exponent layout of EXT_texture_shared_exponent: red bits 0-8, green 9-17, blue
// 18-26, exponent 27-31 with bias 15; value = mantissa x 2^(exponent - 24).

namespace {

// 2^e for exponents in the normal range, without a libm call (the codec runs per photon).
double PowerOfTwo(int e) {
    uint64_t bits = uint64_t(e + 1023) << 52;
    double d;
    std::memcpy(&d, &bits, 8);
    return d;
}
float PowerOfTwoF(int e) {
    uint32_t bits = uint32_t(e + 127) << 23;
    float f;
    std::memcpy(&f, &bits, 4);
    return f;
}

}  // namespace

uint32_t EncodeRgb9e5(const Rgb &c, float scale) {
    constexpr int kBias = 15, kMantissaBits = 9;
    double v[3];
    for (int i = 0; i < 3; ++i) {
        double x = double(c[i]) / double(scale);
        v[i] = x > 0 ? std::min(x, pl::kRgb9e5Max) : 0.0;  // also maps NaN to 0
    }
    double maxc = std::max(v[0], std::max(v[1], v[2]));
    if (maxc <= 0) return 0;
    int e;
    std::frexp(maxc, &e);  // maxc in [2^(e-1), 2^e)
    int shared = std::max(0, e + kBias);
    // Mantissa = round(v / quantum); quantum is a power of two, so multiplying is exact, and
    // adding 0.5 then truncating rounds (values are non-negative).
    double inverse = PowerOfTwo(kBias + kMantissaBits - shared);
    if (uint32_t(maxc * inverse + 0.5) >= 512) {  // rounding carried into a tenth bit
        ++shared;
        inverse *= 0.5;
    }
    uint32_t m[3];
    for (int i = 0; i < 3; ++i) m[i] = uint32_t(v[i] * inverse + 0.5);
    return m[0] | m[1] << 9 | m[2] << 18 | uint32_t(shared) << 27;
}

Rgb DecodeRgb9e5(uint32_t v, float scale) {
    // Mantissa x 2^(e - 24) is exact; the one rounding is the product with scale, the same in
    // every writer and reader (the trailer's power sum relies on it).
    const float unit = PowerOfTwoF(int(v >> 27) - 24);
    return {float(v & 511) * unit * scale, float((v >> 9) & 511) * unit * scale,
            float((v >> 18) & 511) * unit * scale};
}

uint32_t EncodeRgb9e5(const Rgb &c) { return EncodeRgb9e5(c, 1.0f); }
Rgb DecodeRgb9e5(uint32_t v) { return DecodeRgb9e5(v, 1.0f); }

// PhotonWriter

struct PhotonWriter::Impl {
    explicit Impl(const std::string &path) : out(path) {}
    void Emit(const void *data, size_t size) {
        hasher.Update(data, size);
        out.Write(data, size);
    }
    [[noreturn]] void Fail(uint64_t offset, const std::string &what) const {
        throw FormatError(out.path(), offset, what);
    }
    void EncodeRecord(const Photon &p, uint64_t index, uint64_t offset, unsigned char *r);

    AtomicOutputFile out;
    ContentHasher hasher;
    PhotonHeader header;
    double maxPower = 0;  // W, the largest encodable channel
    std::vector<unsigned char> buffer;
    pl::TrailerFields totals;
    PhotonTrailer trailer;
    bool closed = false;
    bool inSamples = false;  // a sample chunk was written: no more photon chunks
    bool hitsWritten = false;  // a photon shard's side hits: no more photon chunks
};

PhotonWriter::PhotonWriter(const std::string &path, const PhotonHeader &header) {
    PhotonHeader h = header;
    h.powerScale = pl::ChoosePowerScale(h);
    pl::CheckHeaderFields(h, path);  // before creating anything
    impl_ = std::make_unique<Impl>(path);
    impl_->header = h;
    impl_->maxPower = pl::kRgb9e5Max * double(h.powerScale);

    const std::vector<unsigned char> pre = pl::SerializeHeaderSection(h);
    impl_->Emit(pre.data(), pre.size());
}

PhotonWriter::~PhotonWriter() = default;

const PhotonHeader &PhotonWriter::header() const { return impl_->header; }

void PhotonWriter::Impl::EncodeRecord(const Photon &p, uint64_t index, uint64_t offset,
                                      unsigned char *r) {
    auto which = [&] { return "photon " + std::to_string(index) + " of the chunk: "; };
    if (!IsFinite(p.position)) Fail(offset, which() + "position is not finite");
    if (!IsFinite(p.normal)) Fail(offset + 12, which() + "normal is not finite");
    if (!IsFinite(p.direction)) Fail(offset + 16, which() + "direction is not finite");
    for (int c = 0; c < 3; ++c) {
        if (!std::isfinite(p.power[c]) || p.power[c] < 0)
            Fail(offset + 20, which() + "power is negative or not finite");
        if (p.power[c] > maxPower)
            Fail(offset + 20, which() + "power " + std::to_string(p.power[c]) +
                                  " W exceeds the encodable " + std::to_string(maxPower) +
                                  " W (255.5x the nominal totalPower / emittedCount)");
    }
    std::memcpy(r, &p.position.x, 4);
    std::memcpy(r + 4, &p.position.y, 4);
    std::memcpy(r + 8, &p.position.z, 4);
    int16_t oct[2];
    EncodeOct16(p.normal, oct);
    std::memcpy(r + 12, oct, 4);
    EncodeOct16(p.direction, oct);
    std::memcpy(r + 16, oct, 4);
    uint32_t power = EncodeRgb9e5(p.power, header.powerScale);
    std::memcpy(r + 20, &power, 4);
    // The trailer's sum is over decoded values, so a reader can recompute it exactly.
    Rgb decoded = DecodeRgb9e5(power, header.powerScale);
    for (int c = 0; c < 3; ++c) totals.storedPower[c] += double(decoded[c]);
}

void PhotonWriter::WriteChunk(const Photon *photons, size_t count) {
    const PhotonHeader &h = impl_->header;
    uint64_t remaining = h.CoveredPaths() - impl_->totals.pathCount;
    uint64_t paths =
        h.chunkPhotons == 0 ? remaining : std::min<uint64_t>(h.chunkPhotons, remaining);
    WriteChunk(photons, count, h.FirstPath() + impl_->totals.pathCount, paths);
}

void PhotonWriter::WriteChunk(const Photon *photons, size_t count, uint64_t firstPath,
                              uint64_t pathCount) {
    Impl &w = *impl_;
    if (w.closed) throw std::logic_error("PhotonWriter::WriteChunk after Close");
    if (w.inSamples) throw std::logic_error("PhotonWriter::WriteChunk after WriteSampleChunk");
    if (w.hitsWritten) throw std::logic_error("PhotonWriter::WriteChunk after WriteSideHits");
    const uint64_t chunkOffset = w.out.Offset();
    pl::TrailerFields &t = w.totals;
    const uint64_t expectedFirst = w.header.FirstPath() + t.pathCount;
    if (firstPath != expectedFirst)
        w.Fail(chunkOffset, "chunk " + std::to_string(t.chunkCount) + " starts at path " +
                                std::to_string(firstPath) + ", expected " +
                                std::to_string(expectedFirst));
    if (pathCount > w.header.CoveredPaths() - t.pathCount)
        w.Fail(chunkOffset, "chunks cover more than the " +
                                std::to_string(w.header.CoveredPaths()) + " paths of the file");
    if (count > pl::kMaxChunkPhotons)
        w.Fail(chunkOffset, std::to_string(count) + " photons in one chunk exceed the limit of " +
                                std::to_string(pl::kMaxChunkPhotons));

    const size_t payloadBytes = count * pl::kRecordBytes;
    w.buffer.resize(pl::kChunkHeaderBytes + payloadBytes);
    unsigned char *head = w.buffer.data(), *payload = head + pl::kChunkHeaderBytes;
    for (size_t i = 0; i < count; ++i)
        w.EncodeRecord(photons[i], i, chunkOffset + pl::kChunkHeaderBytes + i * pl::kRecordBytes,
                       payload + i * pl::kRecordBytes);

    const uint32_t photonCount = uint32_t(count);
    const uint64_t payloadLength = payloadBytes;
    const uint32_t payloadCrc = Crc32c(payload, payloadBytes);
    std::memcpy(head, pl::kChunkTag, 4);
    std::memcpy(head + pl::kChunkPhotonCountField, &photonCount, 4);
    std::memcpy(head + pl::kChunkFirstPathField, &firstPath, 8);
    std::memcpy(head + pl::kChunkPathCountField, &pathCount, 8);
    std::memcpy(head + pl::kChunkPayloadLengthField, &payloadLength, 8);
    std::memcpy(head + pl::kChunkPayloadCrcField, &payloadCrc, 4);
    const uint32_t headCrc = Crc32c(head, pl::kChunkHeaderCrcField);
    std::memcpy(head + pl::kChunkHeaderCrcField, &headCrc, 4);
    w.Emit(w.buffer.data(), w.buffer.size());

    t.storedCount += count;
    t.chunkCount += 1;
    t.pathCount += pathCount;
}

void PhotonWriter::WriteSampleChunk(const SurfaceSample *samples, size_t count) {
    Impl &w = *impl_;
    if (w.closed) throw std::logic_error("PhotonWriter::WriteSampleChunk after Close");
    w.inSamples = true;
    const uint64_t chunkOffset = w.out.Offset();
    pl::TrailerFields &t = w.totals;
    if (w.header.IsShard() && !w.header.IsSamplesShard())
        w.Fail(chunkOffset, "surface samples in a photon shard (the samples shard holds them)");
    if (!(w.header.sampleArea > 0))
        w.Fail(chunkOffset, "surface samples need a header sample area > 0");
    if (count > kMaxSampleChunk)
        w.Fail(chunkOffset, std::to_string(count) + " surface samples in one chunk exceed the "
                                "limit of " + std::to_string(kMaxSampleChunk));
    const size_t payloadBytes = count * pl::kSampleRecordBytes;
    w.buffer.resize(pl::kSampleChunkHeaderBytes + payloadBytes);
    unsigned char *head = w.buffer.data(), *payload = head + pl::kSampleChunkHeaderBytes;
    for (size_t i = 0; i < count; ++i) {
        const SurfaceSample &s = samples[i];
        const uint64_t at = chunkOffset + pl::kSampleChunkHeaderBytes + i * pl::kSampleRecordBytes;
        const std::string which = "surface sample " + std::to_string(i) + " of the chunk: ";
        if (!IsFinite(s.position)) w.Fail(at, which + "position is not finite");
        if (!IsFinite(s.normal)) w.Fail(at + 12, which + "normal is not finite");
        unsigned char *r = payload + i * pl::kSampleRecordBytes;
        std::memcpy(r, &s.position.x, 4);
        std::memcpy(r + 4, &s.position.y, 4);
        std::memcpy(r + 8, &s.position.z, 4);
        int16_t oct[2];
        EncodeOct16(s.normal, oct);
        std::memcpy(r + 12, oct, 4);
    }
    const uint32_t n = uint32_t(count);
    const uint64_t first = t.sampleCount, payloadLength = payloadBytes;
    const uint32_t payloadCrc = Crc32c(payload, payloadBytes);
    std::memcpy(head, pl::kSampleChunkTag, 4);
    std::memcpy(head + pl::kSampleChunkCountField, &n, 4);
    std::memcpy(head + pl::kSampleChunkFirstField, &first, 8);
    std::memcpy(head + pl::kSampleChunkPayloadLengthField, &payloadLength, 8);
    std::memcpy(head + pl::kSampleChunkPayloadCrcField, &payloadCrc, 4);
    const uint32_t headCrc = Crc32c(head, pl::kSampleChunkHeaderCrcField);
    std::memcpy(head + pl::kSampleChunkHeaderCrcField, &headCrc, 4);
    w.Emit(w.buffer.data(), w.buffer.size());
    t.sampleCount += count;
    t.sampleChunkCount += 1;
}

void PhotonWriter::WriteSideHits(const std::vector<uint8_t> &sides) {
    Impl &w = *impl_;
    if (w.closed || w.inSamples || w.hitsWritten || !w.header.IsShard() ||
        w.header.IsSamplesShard())
        throw std::logic_error("PhotonWriter::WriteSideHits: once, in a photon shard, after its "
                               "photon chunks");
    const uint64_t triangles = sides.size();
    if (triangles > pl::kMaxHitsTriangles)
        w.Fail(w.out.Offset(), "more than 2^32 triangles' side hits");
    const uint64_t payloadLength = (triangles + 3) / 4;
    w.buffer.assign(pl::kHitsHeaderBytes + payloadLength, 0);
    unsigned char *head = w.buffer.data(), *payload = head + pl::kHitsHeaderBytes;
    for (uint64_t i = 0; i < triangles; ++i)
        payload[i / 4] |= uint8_t((sides[i] & 3) << (2 * (i % 4)));
    const uint32_t payloadCrc = Crc32c(payload, payloadLength);
    std::memcpy(head, pl::kHitsTag, 4);
    std::memcpy(head + pl::kHitsTriangleCountField, &triangles, 8);
    std::memcpy(head + pl::kHitsPayloadLengthField, &payloadLength, 8);
    std::memcpy(head + pl::kHitsPayloadCrcField, &payloadCrc, 4);
    const uint32_t headCrc = Crc32c(head, pl::kHitsHeaderCrcField);
    std::memcpy(head + pl::kHitsHeaderCrcField, &headCrc, 4);
    w.Emit(w.buffer.data(), w.buffer.size());
    w.hitsWritten = true;
}

PhotonTrailer PhotonWriter::Close() {
    Impl &w = *impl_;
    if (w.closed) return w.trailer;
    pl::TrailerFields &t = w.totals;
    if (t.pathCount != w.header.CoveredPaths())
        w.Fail(w.out.Offset(), "the chunks cover " + std::to_string(t.pathCount) + " of the " +
                                   std::to_string(w.header.CoveredPaths()) + " paths of the file");
    if (w.header.IsShard() && !w.header.IsSamplesShard() && !w.hitsWritten)
        throw std::logic_error("PhotonWriter::Close: a photon shard needs its side hits");
    t.contentHash = w.hasher.Digest();
    t.fileSize = w.out.Offset() + pl::kTrailerBytesV2;
    unsigned char bytes[pl::kTrailerBytesV2];
    pl::SerializeTrailer(t, bytes);
    w.out.Write(bytes, sizeof bytes);  // not part of the content hash
    w.out.Commit();
    w.closed = true;
    w.trailer.storedCount = t.storedCount;
    w.trailer.chunkCount = t.chunkCount;
    w.trailer.storedPower =
        Rgb(float(t.storedPower[0]), float(t.storedPower[1]), float(t.storedPower[2]));
    w.trailer.contentHash = t.contentHash;
    w.trailer.pathCount = t.pathCount;
    w.trailer.fileSize = t.fileSize;
    w.trailer.sampleCount = t.sampleCount;
    w.trailer.sampleChunkCount = t.sampleChunkCount;
    return w.trailer;
}

}  // namespace mg
