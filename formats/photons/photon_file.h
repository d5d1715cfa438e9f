#pragma once
// Photon file format v2: a streamed, chunked list of stored photons followed by zero-power
// surface samples (layout: README.md here). Written by mg-emit, read once by mg-layer to build
// layer 0 (and by mg-render --gather photons).
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "formats/common/atomic_file.h"
#include "formats/common/binary_io.h"
#include "formats/common/math.h"

namespace mg {

constexpr char kPhotonMagic[8] = {'M', 'G', 'P', 'H', 'O', 'T', '\r', '\n'};
constexpr uint16_t kPhotonVersionMajor = 2;
constexpr uint16_t kPhotonVersionMinor = 0;
// 2.1 adds shard files (one part of a sharded emission, README.md "Shards"); a whole file is
// still written as 2.0, byte for byte what it was.
constexpr uint16_t kPhotonVersionMinorShard = 1;
// The last major without surface samples: its files are refused with what to do instead.
constexpr uint16_t kPhotonVersionWithoutSamples = 1;

// A decoded photon. On disk it is 24 bytes: position float32x3, normal and direction as
// octahedral int16x2 each, power as RGB9E5 (shared exponent); precisions in README.md.
struct Photon {
    Vec3 position;   // internal frame (see PhotonHeader::origin)
    Vec3 normal;     // unit, the side the photon arrived on (Dot(direction, normal) < 0)
    Vec3 direction;  // unit travel direction
    Rgb power;       // W
};

// A zero-power surface sample: a point of a surface side that photons can reach, spread
// uniformly over the scene's triangles (each record stands for PhotonHeader::sampleArea of
// surface). Its normal is the one a photon stored there would carry: the triangle's geometric
// normal, facing the side the sample stands for (a surface reached on both sides has one record
// per side). On disk 16 bytes: position float32x3, normal octahedral int16x2.
struct SurfaceSample {
    Vec3 position;  // internal frame
    Vec3 normal;    // unit
};

// Everything known before the first photon is written.
struct PhotonHeader {
    uint64_t sceneHash = 0;
    uint64_t emittedCount = 0;  // N: photon paths emitted (each light path counts once)
    Rgb totalPower;             // W, emitted by all lights together
    Bounds3 sceneBounds;        // internal frame
    Vec3d origin;               // world position of the internal origin
    // Parameters used.
    uint64_t seed = 0;
    uint32_t maxBounces = 0;    // 0 = unlimited (Russian roulette only)
    uint32_t chunkPhotons = 0;  // emitted paths per chunk (0: the first chunk covers them all)
    // Set by the writer (the value passed in is ignored): stored power = RGB9E5 value x
    // powerScale, with powerScale = (max(totalPower) / emittedCount) / 256, so that a photon
    // carrying exactly the nominal power is stored exactly (README.md, "Power range").
    float powerScale = 1;
    // Surface samples (2.0): the one-sided area of the scene's triangles they were drawn from,
    // and the area each sample record stands for (0 when the file has none).
    double surfaceArea = 0;
    double sampleArea = 0;
    // Shards (2.1): shardCount 0 = a whole file. Photon shard i < shardCount holds the chunks
    // of paths [shardFirstPath, shardFirstPath + shardPathCount) and the sides they hit; the
    // samples shard (shardIndex == shardCount) holds no paths, only the surface samples.
    // emittedCount and every field above are the whole emission's.
    uint32_t shardIndex = 0;
    uint32_t shardCount = 0;
    uint64_t shardFirstPath = 0;
    uint64_t shardPathCount = 0;
    bool IsShard() const { return shardCount > 0; }
    bool IsSamplesShard() const { return shardCount > 0 && shardIndex == shardCount; }
    // Paths this file's chunks must cover.
    uint64_t CoveredPaths() const { return shardCount > 0 ? shardPathCount : emittedCount; }
    uint64_t FirstPath() const { return shardCount > 0 ? shardFirstPath : 0; }
};

// Known only at the end; the trailer.
struct PhotonTrailer {
    uint64_t storedCount = 0;
    uint64_t chunkCount = 0;
    Rgb storedPower;           // sum of stored powers (first hits plus bounces)
    uint64_t contentHash = 0;  // ContentHasher over every byte before the trailer
    uint64_t pathCount = 0;    // emitted paths the chunks cover (= PhotonHeader::emittedCount)
    uint64_t fileSize = 0;     // bytes, the trailer included
    uint64_t sampleCount = 0;       // surface samples (records) after the photon chunks
    uint64_t sampleChunkCount = 0;  // their chunks
};

// The preamble's version and flags word as read (a writer always writes its own).
struct PhotonFileVersion {
    uint16_t major = kPhotonVersionMajor;
    uint16_t minor = kPhotonVersionMinor;
    uint32_t flags = 0;
};

class PhotonWriter {
  public:
    // Creates path (or "-" for stdout) atomically; writes the header at once.
    PhotonWriter(const std::string &path, const PhotonHeader &header);
    ~PhotonWriter();
    // One chunk; chunks may be empty. Encodes and checksums, then writes. Chunk i covers the
    // next chunkPhotons emitted paths (the last one fewer). Throws FormatError on non-finite
    // positions or vectors, negative or non-finite power, or power beyond the encodable range.
    void WriteChunk(const Photon *photons, size_t count);
    // The same with the covered path range given: firstPath must continue the previous chunk.
    void WriteChunk(const Photon *photons, size_t count, uint64_t firstPath, uint64_t pathCount);
    // Surface samples, after every photon chunk (a photon chunk after them is an error); chunks
    // of at most kMaxSampleChunk. Throws FormatError on non-finite positions or normals, or
    // when the header's sampleArea is not > 0.
    void WriteSampleChunk(const SurfaceSample *samples, size_t count);
    // A photon shard's side hits (2 bits per triangle: 1 front, 2 back), after its photon
    // chunks; required in a photon shard before Close, refused elsewhere.
    void WriteSideHits(const std::vector<uint8_t> &sides);
    // Writes the trailer and renames into place. Returns the trailer. Throws FormatError when
    // the chunks do not cover exactly header.emittedCount paths.
    PhotonTrailer Close();
    // The header as written (powerScale filled in).
    const PhotonHeader &header() const;

  private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

// Where the last chunk NextChunk() returned lies and what it covers.
struct PhotonChunkInfo {
    uint64_t index = 0;
    uint64_t offset = 0;  // of its chunk header in the file
    uint64_t firstPath = 0;
    uint64_t pathCount = 0;
    uint32_t photonCount = 0;
};

// Surface samples per chunk the writer makes and the reader accepts.
constexpr uint32_t kMaxSampleChunk = 1u << 16;

// Streams a photon file chunk by chunk (memory = one chunk), checking every checksum. The
// photon chunks come first, then the surface-sample chunks, then the trailer.
class PhotonReader {
  public:
    explicit PhotonReader(const std::string &path);  // "-" reads stdin
    ~PhotonReader();
    const PhotonHeader &header() const;
    // Puts the next photon chunk's photons in *out (clearing it first); false once the photon
    // chunks end (at the surface samples or the trailer). Throws FormatError with the offset.
    bool NextChunk(std::vector<Photon> *out);
    // After NextChunk returned false: the next chunk of surface samples; false at the trailer,
    // which is then validated (counts, content hash).
    bool NextSampleChunk(std::vector<SurfaceSample> *out);
    // The validated trailer. Reads (and checks) whatever of the file has not been read yet, so
    // a caller that wants only the photons calls NextChunk until false, then this. Throws
    // FormatError like the readers above.
    const PhotonTrailer &trailer() const;
    const std::string &path() const;
    const PhotonChunkInfo &chunkInfo() const;
    const PhotonFileVersion &version() const;
    // A photon shard's side hits (one entry per triangle), read once the photon chunks end.
    const std::vector<uint8_t> &sideHits() const;
    // Every photon and sample chunk's bytes (tag to payload end), as read, also go to `sink`:
    // how a shard set recomputes the content hash of the whole file it stands for.
    void SetChunkHashSink(class ContentHasher *sink);

  private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

// Reads every photon (layer 0 in memory, the photons gather mode, tests); returns the trailer
// too, and the surface samples when `samples` is given. Refuses a shard (photon_set.h reads
// those). `progress` is called with each chunk's
// record count (photons, then samples) as it is read.
std::vector<Photon> ReadAllPhotons(const std::string &path, PhotonHeader *header = nullptr,
                                   PhotonTrailer *trailer = nullptr,
                                   std::vector<SurfaceSample> *samples = nullptr,
                                   const std::function<void(uint64_t)> &progress = {});

// Reads the header and, by seeking to the end, the trailer of a regular file without reading
// the chunks: checks the header, the trailer's CRC and its file size, but not the counts or the
// content hash (PhotonReader does). Throws FormatError, also for pipes and stdin.
PhotonTrailer PeekPhotonTrailer(const std::string &path, PhotonHeader *header = nullptr,
                                PhotonFileVersion *version = nullptr);

// Packs/unpacks RGB9E5 (exposed for tests): relative error <= 2^-9 of the largest channel.
// Negative and NaN channels encode as 0, values beyond 65408 as 65408.
uint32_t EncodeRgb9e5(const Rgb &c);
Rgb DecodeRgb9e5(uint32_t v);
// The same for c / scale (PhotonHeader::powerScale): decode returns the value x scale.
uint32_t EncodeRgb9e5(const Rgb &c, float scale);
Rgb DecodeRgb9e5(uint32_t v, float scale);

}  // namespace mg
