// A whole photon file or a set of shards read as one emission (photon_set.h).
#include "formats/photons/photon_set.h"

#include <algorithm>
#include <cstring>

#include "formats/common/content_hash.h"
#include "formats/common/format_error.h"
#include "formats/photons/photon_layout.h"
#include "formats/photons/read_all.h"

namespace mg {

namespace pl = photon_layout;

namespace {

std::string PartName(const PhotonHeader &h) {
    return std::to_string(h.shardIndex) + "/" + std::to_string(h.shardCount);
}

PhotonHeader WholeHeader(PhotonHeader h) {
    h.shardIndex = h.shardCount = 0;
    h.shardFirstPath = h.shardPathCount = 0;
    return h;
}

[[noreturn]] void Refuse(const std::string &path, size_t bodyField, const std::string &what) {
    throw FormatError(path, pl::kHeaderBodyOffset + bodyField, what);
}

// Same emission: every 2.0 header field equal; names the first that differs.
void CheckSameEmission(const PhotonSetPart &a, const PhotonSetPart &b) {
    unsigned char x[pl::kHeaderBodyBytesV2], y[pl::kHeaderBodyBytesV2];
    pl::SerializeHeaderBody(a.header, x);
    pl::SerializeHeaderBody(b.header, y);
    const std::string than = " than " + a.path + " (shard " + PartName(a.header) + ")";
    if (a.header.sceneHash != b.header.sceneHash)
        Refuse(b.path, pl::kSceneHashField,
               "shard " + PartName(b.header) + " was emitted for another scene" + than);
    if (a.header.seed != b.header.seed)
        Refuse(b.path, pl::kSeedField,
               "shard " + PartName(b.header) + " was emitted with another seed" + than);
    if (a.header.emittedCount != b.header.emittedCount)
        Refuse(b.path, pl::kEmittedCountField,
               "shard " + PartName(b.header) + " was emitted with another photon count" + than);
    if (std::memcmp(x, y, sizeof x) != 0)
        Refuse(b.path, 0,
               "shard " + PartName(b.header) + " was emitted with other parameters" + than);
    if (a.header.shardCount != b.header.shardCount)
        Refuse(b.path, pl::kShardCountField,
               "shard " + PartName(b.header) + " belongs to another sharding" + than);
}

}  // namespace

std::vector<PhotonSetPart> OrderPhotonSet(const std::vector<std::string> &paths,
                                          bool requireSamples) {
    if (paths.empty()) throw std::invalid_argument("OrderPhotonSet: no paths");
    std::vector<PhotonSetPart> parts;
    for (const std::string &path : paths) {
        PhotonReader reader(path);
        parts.push_back({path, reader.header()});
    }
    if (parts.size() == 1 && !parts[0].header.IsShard()) return parts;
    for (const PhotonSetPart &p : parts)
        if (!p.header.IsShard())
            throw FormatError(p.path, pl::kFlagsOffset,
                              "a whole photon file, not a shard: give it alone");
    for (size_t i = 1; i < parts.size(); ++i) CheckSameEmission(parts[0], parts[i]);
    std::stable_sort(parts.begin(), parts.end(),
                     [](const PhotonSetPart &a, const PhotonSetPart &b) {
                         return a.header.shardIndex < b.header.shardIndex;
                     });
    for (size_t i = 1; i < parts.size(); ++i)
        if (parts[i].header.shardIndex == parts[i - 1].header.shardIndex)
            Refuse(parts[i].path, pl::kShardIndexField,
                   "shard " + PartName(parts[i].header) + " is given twice (also " +
                       parts[i - 1].path + ")");
    const PhotonHeader &h = parts[0].header;
    const uint32_t n = h.shardCount;
    const bool samples = h.sampleArea > 0 && requireSamples;
    for (uint32_t i = 0, k = 0; i < n + (samples ? 1 : 0); ++i, ++k)
        if (k >= parts.size() || parts[k].header.shardIndex != i)
            throw FormatError(parts[0].path, FormatError::kNoOffset,
                              "shard " + std::to_string(i) + "/" + std::to_string(n) +
                                  " of this emission is missing (" + std::to_string(n) +
                                  " photon shards" + (samples ? " and the samples shard" : "") +
                                  " are needed)");
    if (!requireSamples && parts.back().header.IsSamplesShard())
        Refuse(parts.back().path, pl::kShardIndexField,
               "the samples shard " + PartName(parts.back().header) + " is not wanted here");
    uint64_t next = 0;
    for (uint32_t i = 0; i < n; ++i) {
        const PhotonHeader &p = parts[i].header;
        if (p.shardFirstPath != next)
            Refuse(parts[i].path, pl::kShardFirstPathField,
                   "shard " + PartName(p) + " starts at path " + std::to_string(p.shardFirstPath) +
                       ", expected " + std::to_string(next));
        next += p.shardPathCount;
    }
    if (next != h.emittedCount)
        Refuse(parts[n - 1].path, pl::kShardPathCountField,
               "the shards cover " + std::to_string(next) + " of the " +
                   std::to_string(h.emittedCount) + " emitted paths");
    return parts;
}

PhotonTrailer PeekPhotonSet(const std::vector<std::string> &paths, PhotonHeader *header) {
    if (paths.size() == 1) {
        PhotonHeader h;
        PhotonTrailer t = PeekPhotonTrailer(paths[0], &h);
        if (!h.IsShard()) {
            if (header) *header = h;
            return t;
        }
    }
    const std::vector<PhotonSetPart> parts = OrderPhotonSet(paths);
    PhotonTrailer sum;
    for (const PhotonSetPart &p : parts) {
        const PhotonTrailer t = PeekPhotonTrailer(p.path);
        sum.storedCount += t.storedCount;
        sum.chunkCount += t.chunkCount;
        sum.pathCount += t.pathCount;
        sum.sampleCount += t.sampleCount;
        sum.sampleChunkCount += t.sampleChunkCount;
    }
    if (header) *header = WholeHeader(parts[0].header);
    return sum;
}

// PhotonSetReader

struct PhotonSetReader::Impl {
    std::vector<PhotonSetPart> parts;
    PhotonHeader header;
    std::unique_ptr<PhotonReader> reader;  // of parts[current]
    size_t current = 0;
    bool whole = false;  // a single whole file: the reader's own trailer
    bool done = false;
    ContentHasher hasher;  // of the whole file the shards stand for
    uint64_t bytes = 0;    // its size so far
    pl::TrailerFields totals;
    PhotonTrailer trailer;
    std::vector<uint8_t> sideHits;

    void Open(size_t i) {
        current = i;
        reader = std::make_unique<PhotonReader>(parts[i].path);
        if (!whole) reader->SetChunkHashSink(&hasher);
    }
    // The current part's end: its own trailer checked, its hits merged.
    void FinishPart() {
        reader->trailer();
        const std::vector<uint8_t> &hits = reader->sideHits();
        if (sideHits.empty()) sideHits.assign(hits.size(), 0);
        if (hits.size() != sideHits.size())
            throw FormatError(reader->path(), FormatError::kNoOffset,
                              "side hits of another triangle count than the other shards'");
        for (size_t t = 0; t < hits.size(); ++t) sideHits[t] |= hits[t];
    }
};

PhotonSetReader::PhotonSetReader(const std::vector<std::string> &paths, bool requireSamples)
    : impl_(std::make_unique<Impl>()) {
    Impl &m = *impl_;
    if (paths.size() == 1 && paths[0] == "-") {
        m.parts.push_back({"-", PhotonHeader()});
        m.whole = true;
        m.Open(0);
        if (m.reader->header().IsShard())
            throw FormatError("-", FormatError::kNoOffset,
                              "a shard from stdin: give mg-layer all the shards as files");
        m.header = m.reader->header();
        return;
    }
    m.parts = OrderPhotonSet(paths, requireSamples);
    m.whole = !m.parts[0].header.IsShard();
    m.header = WholeHeader(m.parts[0].header);
    if (!m.whole) {
        const std::vector<unsigned char> head = pl::SerializeHeaderSection(m.header);
        m.hasher.Update(head.data(), head.size());
        m.bytes = head.size();
    }
    m.Open(0);
}

PhotonSetReader::~PhotonSetReader() = default;
const PhotonHeader &PhotonSetReader::header() const { return impl_->header; }
const std::vector<uint8_t> &PhotonSetReader::sideHits() const { return impl_->sideHits; }
const std::string &PhotonSetReader::path() const { return impl_->parts[0].path; }
size_t PhotonSetReader::parts() const { return impl_->parts.size(); }

bool PhotonSetReader::NextChunk(std::vector<Photon> *out) {
    Impl &m = *impl_;
    if (m.whole) return m.reader->NextChunk(out);
    const uint32_t photonParts = m.parts[0].header.shardCount;
    while (m.current < photonParts) {
        if (m.reader->NextChunk(out)) {
            m.totals.storedCount += out->size();
            m.totals.chunkCount += 1;
            m.totals.pathCount += m.reader->chunkInfo().pathCount;
            for (const Photon &p : *out)
                for (int c = 0; c < 3; ++c) m.totals.storedPower[c] += double(p.power[c]);
            m.bytes += pl::kChunkHeaderBytes + out->size() * pl::kRecordBytes;
            return true;
        }
        m.FinishPart();
        if (m.current + 1 < m.parts.size()) {
            m.Open(m.current + 1);
        } else {
            m.current = m.parts.size();
            m.reader.reset();
        }
    }
    out->clear();
    return false;
}

bool PhotonSetReader::NextSampleChunk(std::vector<SurfaceSample> *out) {
    Impl &m = *impl_;
    if (m.whole) return m.reader->NextSampleChunk(out);
    std::vector<Photon> skipped;
    while (NextChunk(&skipped)) {
    }
    out->clear();
    if (!m.reader) return false;  // no samples shard
    if (m.reader->NextSampleChunk(out)) {
        m.totals.sampleCount += out->size();
        m.totals.sampleChunkCount += 1;
        m.bytes += pl::kSampleChunkHeaderBytes + out->size() * pl::kSampleRecordBytes;
        return true;
    }
    m.reader->trailer();
    m.reader.reset();
    return false;
}

const PhotonTrailer &PhotonSetReader::trailer() {
    Impl &m = *impl_;
    if (m.whole) return m.reader->trailer();
    if (!m.done) {
        std::vector<SurfaceSample> skipped;
        while (NextSampleChunk(&skipped)) {
        }
        PhotonTrailer &t = m.trailer;
        t.storedCount = m.totals.storedCount;
        t.chunkCount = m.totals.chunkCount;
        t.pathCount = m.totals.pathCount;
        t.storedPower = Rgb(float(m.totals.storedPower[0]), float(m.totals.storedPower[1]),
                            float(m.totals.storedPower[2]));
        t.contentHash = m.hasher.Digest();
        t.fileSize = m.bytes + pl::kTrailerBytesV2;
        t.sampleCount = m.totals.sampleCount;
        t.sampleChunkCount = m.totals.sampleChunkCount;
        m.done = true;
    }
    return m.trailer;
}

std::vector<Photon> ReadAllPhotonSet(const std::vector<std::string> &paths, PhotonHeader *header,
                                     PhotonTrailer *trailer, std::vector<SurfaceSample> *samples,
                                     const std::function<void(uint64_t)> &progress) {
    PhotonSetReader reader(paths);
    return ReadAllFrom(reader, header, trailer, samples, progress);
}

}  // namespace mg
