// Photon file v2: the streaming reader, which checks every field and checksum as it goes, and
// the trailer peek that mg-info uses on regular files.
#include <cmath>
#include <cstdio>
#include <cstring>
#include <memory>

#include "formats/common/content_hash.h"
#include "formats/common/crc32c.h"
#include "formats/common/binary_io.h"
#include "formats/common/format_error.h"
#include "formats/photons/photon_file.h"
#include "formats/photons/photon_layout.h"
#include "formats/photons/read_all.h"

namespace mg {

namespace pl = photon_layout;

namespace {

template <typename T>
T Get(const unsigned char *in, size_t offset) {
    T v;
    std::memcpy(&v, in + offset, sizeof v);
    return v;
}

// Reads exactly n bytes; a short read is "truncated" at the offset where the file ended.
void ReadExact(FileReader &in, void *dst, size_t n, const std::string &what) {
    uint64_t start = in.Offset();
    size_t got = in.ReadSome(dst, n);
    if (got != n)
        throw FormatError(in.path(), start + got,
                          "truncated: the file ends inside " + what + " (" + std::to_string(n) +
                              " bytes from offset " + std::to_string(start) + ")");
}

// Preamble and header section: magic, version, flags, length, body, CRC, field sanity.
PhotonHeader ReadHeaderSection(FileReader &in, ContentHasher *hasher, PhotonFileVersion *version) {
    const std::string &path = in.path();
    unsigned char pre[pl::kHeaderBodyOffset];
    size_t got = in.ReadSome(pre, 8);
    if (got == 0) throw FormatError(path, 0, "empty file (expected a photon file)");
    if (std::memcmp(pre, kPhotonMagic, got) != 0)
        throw FormatError(path, 0,
                          "not a photon file: magic " + PrintableBytes(pre, got) + ", expected " +
                              PrintableBytes(reinterpret_cast<const unsigned char *>(kPhotonMagic), 8));
    if (got < 8) throw FormatError(path, got, "truncated: the file ends inside the magic");
    ReadExact(in, pre + 8, sizeof pre - 8, "the preamble");

    const uint16_t major = Get<uint16_t>(pre, pl::kMajorOffset);
    const uint16_t minor = Get<uint16_t>(pre, pl::kMinorOffset);
    const std::string versionText = std::to_string(major) + "." + std::to_string(minor);
    const std::string ours = std::to_string(kPhotonVersionMajor) + ".x";
    if (major > kPhotonVersionMajor)
        throw FormatError(path, pl::kMajorOffset,
                          "version " + versionText + " is newer than this reader (" + ours + ")");
    if (major == kPhotonVersionWithoutSamples)
        throw FormatError(path, pl::kMajorOffset,
                          "version " + versionText +
                              " has no surface samples, which layer 0 and this reader (" + ours +
                              ") need: emit the photons again with this mg-emit");
    if (major < kPhotonVersionMajor)
        throw FormatError(
            path, pl::kMajorOffset,
            "version " + versionText + " is older than any this reader knows (" + ours + ")");
    const uint32_t flags = Get<uint32_t>(pre, pl::kFlagsOffset);
    const uint32_t unknown = flags & pl::kRequiredFlagsMask & ~pl::kKnownRequiredFlags;
    if (unknown)
        throw FormatError(
            path, pl::kFlagsOffset,
            "unknown required flags " + pl::HexU32(unknown) + " (version " + versionText + ")");
    const uint32_t bodyBytes = Get<uint32_t>(pre, pl::kHeaderLengthOffset);
    if (bodyBytes < pl::kHeaderBodyBytesV2 || bodyBytes > pl::kHeaderBodyMaxBytes)
        throw FormatError(path, pl::kHeaderLengthOffset,
                          "header length " + std::to_string(bodyBytes) + " is outside [" +
                              std::to_string(pl::kHeaderBodyBytesV2) + ", " +
                              std::to_string(pl::kHeaderBodyMaxBytes) + "]");
    std::vector<unsigned char> body(bodyBytes);
    ReadExact(in, body.data(), bodyBytes, "the header");

    const uint32_t stored = Get<uint32_t>(pre, pl::kHeaderCrcOffset);
    uint32_t computed = Crc32c(pre, pl::kHeaderCrcOffset);
    computed = Crc32c(body.data(), bodyBytes, computed);
    if (stored != computed)
        throw FormatError(path, pl::kHeaderCrcOffset,
                          "header CRC32C mismatch (stored " + pl::HexU32(stored) + ", computed " +
                              pl::HexU32(computed) + ")");
    PhotonHeader h = pl::ParseHeaderBody(body.data());
    if (flags & pl::kFlagShard) {
        if (bodyBytes < pl::kHeaderBodyBytesShard)
            throw FormatError(path, pl::kHeaderLengthOffset,
                              "header length " + std::to_string(bodyBytes) +
                                  " has no room for the shard fields of a shard (flag 0x1)");
        h.shardIndex = Get<uint32_t>(body.data(), pl::kShardIndexField);
        h.shardCount = Get<uint32_t>(body.data(), pl::kShardCountField);
        h.shardFirstPath = Get<uint64_t>(body.data(), pl::kShardFirstPathField);
        h.shardPathCount = Get<uint64_t>(body.data(), pl::kShardPathCountField);
        if (h.shardCount == 0)
            throw FormatError(path, pl::kHeaderBodyOffset + pl::kShardCountField,
                              "a shard (flag 0x1) with a shard count of 0");
    }
    pl::CheckHeaderFields(h, path);
    *version = {major, minor, flags};
    if (hasher) {
        hasher->Update(pre, sizeof pre);
        hasher->Update(body.data(), bodyBytes);
    }
    return h;
}

PhotonTrailer ToPublic(const pl::TrailerFields &t) {
    PhotonTrailer p;
    p.storedCount = t.storedCount;
    p.chunkCount = t.chunkCount;
    p.storedPower = Rgb(float(t.storedPower[0]), float(t.storedPower[1]), float(t.storedPower[2]));
    p.contentHash = t.contentHash;
    p.pathCount = t.pathCount;
    p.fileSize = t.fileSize;
    p.sampleCount = t.sampleCount;
    p.sampleChunkCount = t.sampleChunkCount;
    return p;
}

}  // namespace

// PhotonReader

struct PhotonReader::Impl {
    explicit Impl(const std::string &path) : in(path) {}
    void Read(void *dst, size_t n, const std::string &what) {
        ReadExact(in, dst, n, what);
        Hash(dst, n);
    }
    // Chunk bytes: the file's hash and the caller's sink (SetChunkHashSink).
    void Hash(const void *data, size_t n) {
        hasher.Update(data, n);
        if (sink) sink->Update(data, n);
    }
    void ReadSideHits(uint64_t at);
    [[noreturn]] void Fail(uint64_t offset, const std::string &what) const {
        throw FormatError(in.path(), offset, what);
    }
    void ReadChunk(uint64_t at, std::vector<Photon> *out);
    void ReadSampleChunk(uint64_t at, std::vector<SurfaceSample> *out);
    void ReadTrailer(uint64_t at);
    bool NextPhotons(std::vector<Photon> *out);
    bool NextSamples(std::vector<SurfaceSample> *out);
    void ReadToEnd();  // the rest of the file, checked (samples not yet read are discarded)

    FileReader in;
    ContentHasher hasher;
    ContentHasher *sink = nullptr;
    std::vector<uint8_t> sideHits;
    bool hitsRead = false;
    PhotonHeader header;
    PhotonTrailer trailer;
    PhotonChunkInfo info;
    PhotonFileVersion version;
    pl::TrailerFields totals;  // running sums over the chunks read so far
    std::vector<unsigned char> buffer;
    // Where the stream is: photon chunks, then sample chunks (the first one's tag may have
    // been read already, at sampleTagAt), then done (the trailer was read and checked).
    enum class Section { kPhotons, kSamples, kDone } section = Section::kPhotons;
    bool sampleTagRead = false;
    uint64_t sampleTagAt = 0;
};

PhotonReader::PhotonReader(const std::string &path) : impl_(std::make_unique<Impl>(path)) {
    impl_->header = ReadHeaderSection(impl_->in, &impl_->hasher, &impl_->version);
}

PhotonReader::~PhotonReader() = default;
const PhotonHeader &PhotonReader::header() const { return impl_->header; }
const PhotonTrailer &PhotonReader::trailer() const {
    impl_->ReadToEnd();
    return impl_->trailer;
}
const std::string &PhotonReader::path() const { return impl_->in.path(); }
const PhotonChunkInfo &PhotonReader::chunkInfo() const { return impl_->info; }
const PhotonFileVersion &PhotonReader::version() const { return impl_->version; }
const std::vector<uint8_t> &PhotonReader::sideHits() const { return impl_->sideHits; }
void PhotonReader::SetChunkHashSink(ContentHasher *sink) { impl_->sink = sink; }

bool PhotonReader::NextChunk(std::vector<Photon> *out) { return impl_->NextPhotons(out); }

bool PhotonReader::NextSampleChunk(std::vector<SurfaceSample> *out) {
    return impl_->NextSamples(out);
}

bool PhotonReader::Impl::NextPhotons(std::vector<Photon> *out) {
    out->clear();
    if (section != Section::kPhotons) return false;
    const uint64_t at = in.Offset();
    unsigned char tag[4];
    ReadExact(in, tag, 4, "the tag of a chunk or the trailer");
    if (std::memcmp(tag, pl::kChunkTag, 4) == 0) {
        if (hitsRead) Fail(at, "a photon chunk after the side hits");
        Hash(tag, 4);
        ReadChunk(at, out);
        return true;
    }
    if (std::memcmp(tag, pl::kHitsTag, 4) == 0) {
        if (!header.IsShard() || header.IsSamplesShard() || hitsRead)
            Fail(at, "side hits ('HITS') belong once in a photon shard only");
        hasher.Update(tag, 4);
        ReadSideHits(at);
        return NextPhotons(out);
    }
    if (std::memcmp(tag, pl::kSampleChunkTag, 4) == 0) {
        if (header.IsShard() && !header.IsSamplesShard())
            Fail(at, "surface samples in a photon shard (the samples shard holds them)");
        Hash(tag, 4);
        section = Section::kSamples;
        sampleTagRead = true;
        sampleTagAt = at;
        return false;
    }
    if (std::memcmp(tag, pl::kTrailerTag, 4) == 0) {
        ReadTrailer(at);
        return false;
    }
    Fail(at, "expected a photon chunk ('PCHK'), a surface-sample chunk ('SCHK') or the trailer "
             "('PEND'), found " + PrintableBytes(tag, 4));
}

bool PhotonReader::Impl::NextSamples(std::vector<SurfaceSample> *out) {
    out->clear();
    std::vector<Photon> skipped;
    while (NextPhotons(&skipped)) {
    }
    if (section == Section::kDone) return false;
    if (sampleTagRead) {
        sampleTagRead = false;
        ReadSampleChunk(sampleTagAt, out);
        return true;
    }
    const uint64_t at = in.Offset();
    unsigned char tag[4];
    ReadExact(in, tag, 4, "the tag of a surface-sample chunk or the trailer");
    if (std::memcmp(tag, pl::kSampleChunkTag, 4) == 0) {
        Hash(tag, 4);
        ReadSampleChunk(at, out);
        return true;
    }
    if (std::memcmp(tag, pl::kTrailerTag, 4) == 0) {
        ReadTrailer(at);
        return false;
    }
    Fail(at, "expected a surface-sample chunk ('SCHK') or the trailer ('PEND') after the "
             "surface samples began, found " + PrintableBytes(tag, 4));
}

void PhotonReader::Impl::ReadToEnd() {
    std::vector<SurfaceSample> samples;
    while (NextSamples(&samples)) {
    }
}

void PhotonReader::Impl::ReadSideHits(uint64_t at) {
    unsigned char head[pl::kHitsHeaderBytes];
    std::memcpy(head, pl::kHitsTag, 4);
    ReadExact(in, head + 4, sizeof head - 4, "the header of the side hits");
    hasher.Update(head + 4, sizeof head - 4);
    if (Get<uint32_t>(head, pl::kHitsHeaderCrcField) != Crc32c(head, pl::kHitsHeaderCrcField))
        Fail(at + pl::kHitsHeaderCrcField, "side hits: header CRC32C mismatch");
    const uint64_t triangles = Get<uint64_t>(head, pl::kHitsTriangleCountField);
    const uint64_t payloadLength = Get<uint64_t>(head, pl::kHitsPayloadLengthField);
    if (triangles > pl::kMaxHitsTriangles)
        Fail(at + pl::kHitsTriangleCountField, "side hits: more than 2^32 triangles");
    if (payloadLength != (triangles + 3) / 4)
        Fail(at + pl::kHitsPayloadLengthField, "side hits: payload length " +
                                                   std::to_string(payloadLength) + " is not " +
                                                   std::to_string(triangles) + " x 2 bits");
    const uint64_t payloadAt = at + pl::kHitsHeaderBytes;
    if (in.FileSize() >= 0 && payloadLength > uint64_t(in.FileSize()) - payloadAt)
        Fail(uint64_t(in.FileSize()), "truncated: the file ends inside the side hits");
    buffer.resize(payloadLength);
    ReadExact(in, buffer.data(), payloadLength, "the side hits");
    hasher.Update(buffer.data(), payloadLength);
    if (Crc32c(buffer.data(), payloadLength) != Get<uint32_t>(head, pl::kHitsPayloadCrcField))
        Fail(payloadAt, "side hits: payload CRC32C mismatch");
    sideHits.resize(triangles);
    for (uint64_t i = 0; i < triangles; ++i) sideHits[i] = (buffer[i / 4] >> (2 * (i % 4))) & 3;
    hitsRead = true;
}

void PhotonReader::Impl::ReadSampleChunk(uint64_t at, std::vector<SurfaceSample> *out) {
    const std::string name = "surface-sample chunk " + std::to_string(totals.sampleChunkCount);
    unsigned char head[pl::kSampleChunkHeaderBytes];
    std::memcpy(head, pl::kSampleChunkTag, 4);
    Read(head + 4, sizeof head - 4, "the header of " + name);
    if (Get<uint32_t>(head, pl::kSampleChunkHeaderCrcField) !=
        Crc32c(head, pl::kSampleChunkHeaderCrcField))
        Fail(at + pl::kSampleChunkHeaderCrcField, name + ": chunk header CRC32C mismatch");
    const uint32_t count = Get<uint32_t>(head, pl::kSampleChunkCountField);
    const uint64_t first = Get<uint64_t>(head, pl::kSampleChunkFirstField);
    const uint64_t payloadLength = Get<uint64_t>(head, pl::kSampleChunkPayloadLengthField);
    if (!(header.sampleArea > 0))
        Fail(at, name + ": surface samples in a file whose header sample area is 0");
    if (header.IsShard() && !header.IsSamplesShard())
        Fail(at, name + ": surface samples in a photon shard (the samples shard holds them)");
    if (count > kMaxSampleChunk)
        Fail(at + pl::kSampleChunkCountField, name + ": " + std::to_string(count) +
                                                  " samples exceed the limit of " +
                                                  std::to_string(kMaxSampleChunk));
    if (payloadLength != uint64_t(count) * pl::kSampleRecordBytes)
        Fail(at + pl::kSampleChunkPayloadLengthField,
             name + ": payload length " + std::to_string(payloadLength) + " is not " +
                 std::to_string(count) + " records of " + std::to_string(pl::kSampleRecordBytes));
    if (first != totals.sampleCount)
        Fail(at + pl::kSampleChunkFirstField, name + ": starts at sample " + std::to_string(first) +
                                                  ", expected " +
                                                  std::to_string(totals.sampleCount));
    const uint64_t payloadAt = at + pl::kSampleChunkHeaderBytes;
    if (in.FileSize() >= 0 && payloadLength > uint64_t(in.FileSize()) - payloadAt)
        Fail(uint64_t(in.FileSize()), "truncated: the file ends inside the payload of " + name +
                                          " (" + std::to_string(payloadLength) +
                                          " bytes from offset " + std::to_string(payloadAt) + ")");
    buffer.resize(payloadLength);
    Read(buffer.data(), payloadLength, "the payload of " + name);
    const uint32_t crc = Crc32c(buffer.data(), payloadLength);
    const uint32_t storedCrc = Get<uint32_t>(head, pl::kSampleChunkPayloadCrcField);
    if (crc != storedCrc)
        Fail(payloadAt, name + ": payload CRC32C mismatch (stored " + pl::HexU32(storedCrc) +
                            ", computed " + pl::HexU32(crc) + ")");
    out->resize(count);
    for (uint32_t i = 0; i < count; ++i) {
        const unsigned char *rec = buffer.data() + size_t(i) * pl::kSampleRecordBytes;
        SurfaceSample &sample = (*out)[i];
        sample.position = {Get<float>(rec, 0), Get<float>(rec, 4), Get<float>(rec, 8)};
        if (!IsFinite(sample.position))
            Fail(payloadAt + uint64_t(i) * pl::kSampleRecordBytes,
                 name + ": sample " + std::to_string(i) + " has a non-finite position");
        int16_t oct[2];
        std::memcpy(oct, rec + 12, 4);
        sample.normal = DecodeOct16(oct);
    }
    totals.sampleCount += count;
    totals.sampleChunkCount += 1;
}

void PhotonReader::Impl::ReadChunk(uint64_t at, std::vector<Photon> *out) {
    const std::string name = "chunk " + std::to_string(totals.chunkCount);
    unsigned char head[pl::kChunkHeaderBytes];
    std::memcpy(head, pl::kChunkTag, 4);
    Read(head + 4, sizeof head - 4, "the header of " + name);
    const uint32_t headCrc = Crc32c(head, pl::kChunkHeaderCrcField);
    if (Get<uint32_t>(head, pl::kChunkHeaderCrcField) != headCrc)
        Fail(at + pl::kChunkHeaderCrcField, name + ": chunk header CRC32C mismatch");

    const uint32_t count = Get<uint32_t>(head, pl::kChunkPhotonCountField);
    const uint64_t firstPath = Get<uint64_t>(head, pl::kChunkFirstPathField);
    const uint64_t pathCount = Get<uint64_t>(head, pl::kChunkPathCountField);
    const uint64_t payloadLength = Get<uint64_t>(head, pl::kChunkPayloadLengthField);
    if (count > pl::kMaxChunkPhotons)
        Fail(at + pl::kChunkPhotonCountField, name + ": " + std::to_string(count) +
                                                  " photons exceed the limit of " +
                                                  std::to_string(pl::kMaxChunkPhotons));
    if (payloadLength != uint64_t(count) * pl::kRecordBytes)
        Fail(at + pl::kChunkPayloadLengthField,
             name + ": payload length " + std::to_string(payloadLength) + " is not " +
                 std::to_string(count) + " records of " + std::to_string(pl::kRecordBytes));
    const uint64_t expectedFirst = header.FirstPath() + totals.pathCount;
    if (firstPath != expectedFirst)
        Fail(at + pl::kChunkFirstPathField, name + ": starts at path " + std::to_string(firstPath) +
                                                ", expected " + std::to_string(expectedFirst));
    if (pathCount > header.CoveredPaths() - totals.pathCount)
        Fail(at + pl::kChunkPathCountField, name + ": covers paths beyond the " +
                                                std::to_string(header.CoveredPaths()) +
                                                " of the file");
    const uint64_t payloadAt = at + pl::kChunkHeaderBytes;
    if (in.FileSize() >= 0 && payloadLength > uint64_t(in.FileSize()) - payloadAt)
        Fail(uint64_t(in.FileSize()), "truncated: the file ends inside the payload of " + name +
                                          " (" + std::to_string(payloadLength) +
                                          " bytes from offset " + std::to_string(payloadAt) + ")");

    buffer.resize(payloadLength);
    Read(buffer.data(), payloadLength, "the payload of " + name);
    const uint32_t crc = Crc32c(buffer.data(), payloadLength);
    const uint32_t storedCrc = Get<uint32_t>(head, pl::kChunkPayloadCrcField);
    if (crc != storedCrc)
        Fail(payloadAt, name + ": payload CRC32C mismatch (stored " + pl::HexU32(storedCrc) +
                            ", computed " + pl::HexU32(crc) + ")");

    out->resize(count);
    const float scale = header.powerScale;
    for (uint32_t i = 0; i < count; ++i) {
        const unsigned char *rec = buffer.data() + size_t(i) * pl::kRecordBytes;
        Photon &p = (*out)[i];
        p.position = {Get<float>(rec, 0), Get<float>(rec, 4), Get<float>(rec, 8)};
        if (!IsFinite(p.position))
            Fail(payloadAt + uint64_t(i) * pl::kRecordBytes,
                 name + ": photon " + std::to_string(i) + " has a non-finite position");
        int16_t oct[2];
        std::memcpy(oct, rec + 12, 4);
        p.normal = DecodeOct16(oct);
        std::memcpy(oct, rec + 16, 4);
        p.direction = DecodeOct16(oct);
        p.power = DecodeRgb9e5(Get<uint32_t>(rec, 20), scale);
        for (int c = 0; c < 3; ++c) totals.storedPower[c] += double(p.power[c]);
    }
    info = {totals.chunkCount, at, firstPath, pathCount, count};
    totals.storedCount += count;
    totals.chunkCount += 1;
    totals.pathCount += pathCount;
}

void PhotonReader::Impl::ReadTrailer(uint64_t at) {
    uint32_t length;
    ReadExact(in, &length, 4, "the trailer");
    if (length < pl::kTrailerBytesV2 || length > pl::kTrailerMaxBytes)
        Fail(at + pl::kTrailerLengthField, "trailer length " + std::to_string(length) +
                                               " is outside [" +
                                               std::to_string(pl::kTrailerBytesV2) + ", " +
                                               std::to_string(pl::kTrailerMaxBytes) + "]");
    std::vector<unsigned char> bytes(length);
    std::memcpy(bytes.data(), pl::kTrailerTag, 4);
    std::memcpy(bytes.data() + 4, &length, 4);
    ReadExact(in, bytes.data() + 8, length - 8, "the trailer");
    const pl::TrailerFields t = pl::ParseTrailer(bytes.data(), length, at, in.path());

    auto expect = [&](uint64_t stored, uint64_t actual, size_t field, const char *what) {
        if (stored != actual)
            Fail(at + field, std::string("trailer ") + what + " " + std::to_string(stored) +
                                 " does not match the " + std::to_string(actual) + " read");
    };
    expect(t.chunkCount, totals.chunkCount, pl::kTrailerChunkCountField, "chunk count");
    expect(t.storedCount, totals.storedCount, pl::kTrailerStoredCountField, "stored count");
    expect(t.pathCount, totals.pathCount, pl::kTrailerPathCountField, "path count");
    expect(t.sampleCount, totals.sampleCount, pl::kTrailerSampleCountField, "sample count");
    expect(t.sampleChunkCount, totals.sampleChunkCount, pl::kTrailerSampleChunkCountField,
           "sample chunk count");
    if (totals.pathCount != header.CoveredPaths())
        Fail(at + pl::kTrailerPathCountField,
             "the chunks cover " + std::to_string(totals.pathCount) + " of the " +
                 std::to_string(header.CoveredPaths()) +
                 (header.IsShard() ? " paths of the shard" : " emitted paths"));
    if (header.IsShard() && !header.IsSamplesShard() && !hitsRead)
        Fail(at, "a photon shard without its side hits ('HITS')");
    for (int c = 0; c < 3; ++c)
        if (t.storedPower[c] != totals.storedPower[c])  // exact: same values, same order
            Fail(at + pl::kTrailerStoredPowerField + 8 * c,
                 "trailer stored power does not match the sum of the photons read");
    const uint64_t hash = hasher.Digest();
    if (t.contentHash != hash)
        Fail(at + pl::kTrailerContentHashField, "content hash mismatch (trailer " +
                                                    HashToHex(t.contentHash) + ", computed " +
                                                    HashToHex(hash) + ")");
    unsigned char extra;
    if (in.ReadSome(&extra, 1) == 1) Fail(in.Offset() - 1, "trailing bytes after the trailer");
    trailer = ToPublic(t);
    section = Section::kDone;
}

// Whole-file helpers

std::vector<Photon> ReadAllPhotons(const std::string &path, PhotonHeader *header,
                                   PhotonTrailer *trailer, std::vector<SurfaceSample> *samples,
                                   const std::function<void(uint64_t)> &progress) {
    PhotonReader reader(path);
    if (reader.header().IsShard())
        throw FormatError(path, pl::kHeaderBodyOffset + pl::kShardIndexField,
                          "is shard " + std::to_string(reader.header().shardIndex) + "/" +
                              std::to_string(reader.header().shardCount) +
                              " of a sharded emission: mg-layer reads all its shards together");
    return ReadAllFrom(reader, header, trailer, samples, progress);
}

PhotonTrailer PeekPhotonTrailer(const std::string &path, PhotonHeader *header,
                                PhotonFileVersion *version) {
    FileReader in(path);
    PhotonFileVersion v;
    PhotonHeader h = ReadHeaderSection(in, nullptr, &v);
    if (in.FileSize() < 0 || path == "-")
        throw FormatError(path, FormatError::kNoOffset,
                          "not a regular file: cannot seek to the trailer");
    const uint64_t size = uint64_t(in.FileSize()), headerEnd = in.Offset();
    if (size < headerEnd + pl::kTrailerBytesV2)
        throw FormatError(path, size, "truncated: no room for a trailer after the header");

    std::unique_ptr<FILE, int (*)(FILE *)> f(std::fopen(path.c_str(), "rb"), &std::fclose);
    auto readAt = [&](uint64_t offset, void *dst, size_t n) {
        if (!f || fseeko(f.get(), off_t(offset), SEEK_SET) != 0 ||
            std::fread(dst, 1, n, f.get()) != n)
            throw FormatError(path, offset, "cannot read the trailer");
    };
    uint32_t length;
    readAt(size - pl::kTrailerTailBytes, &length, 4);
    if (length < pl::kTrailerBytesV2 || length > pl::kTrailerMaxBytes || length > size - headerEnd)
        throw FormatError(path, size - pl::kTrailerTailBytes,
                          "no valid trailer at the end of the file (truncated or corrupt?)");
    std::vector<unsigned char> bytes(length);
    readAt(size - length, bytes.data(), length);
    const pl::TrailerFields t = pl::ParseTrailer(bytes.data(), length, size - length, path);
    if (header) *header = h;
    if (version) *version = v;
    return ToPublic(t);
}

}  // namespace mg
