#pragma once
// Photon file format v1: a streamed, chunked list of stored photons (layout: README.md here).
// Written by mg-emit, read once by mg-layer to build layer 0 (and by mg-render --gather photons).
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "formats/common/atomic_file.h"
#include "formats/common/binary_io.h"
#include "stages/core/math.h"

namespace mg {

constexpr char kPhotonMagic[8] = {'M', 'G', 'P', 'H', 'O', 'T', '\r', '\n'};
constexpr uint16_t kPhotonVersionMajor = 1;
constexpr uint16_t kPhotonVersionMinor = 0;

// A decoded photon. On disk it is 24 bytes: position float32x3, normal and direction as
// octahedral int16x2 each, power as RGB9E5 (shared exponent); precisions in README.md.
struct Photon {
    Vec3 position;   // internal frame (see PhotonHeader::origin)
    Vec3 normal;     // unit, the side the photon arrived on (Dot(direction, normal) < 0)
    Vec3 direction;  // unit travel direction
    Rgb power;       // W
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
    uint32_t chunkPhotons = 0;  // emitted paths per chunk
};

// Known only at the end; the trailer.
struct PhotonTrailer {
    uint64_t storedCount = 0;
    uint64_t chunkCount = 0;
    Rgb storedPower;         // sum of stored powers (first hits plus bounces)
    uint64_t contentHash = 0;  // ContentHasher over every byte before the trailer
};

class PhotonWriter {
  public:
    // Creates path (or "-" for stdout) atomically; writes the header at once.
    PhotonWriter(const std::string &path, const PhotonHeader &header);
    ~PhotonWriter();
    // One chunk; chunks may be empty. Encodes and checksums, then writes.
    void WriteChunk(const Photon *photons, size_t count);
    // Writes the trailer and renames into place. Returns the trailer.
    PhotonTrailer Close();

  private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

// Streams a photon file chunk by chunk (memory = one chunk), checking every checksum.
class PhotonReader {
  public:
    explicit PhotonReader(const std::string &path);  // "-" reads stdin
    ~PhotonReader();
    const PhotonHeader &header() const;
    // Appends the next chunk's photons to *out (clearing it first); false at the trailer,
    // which is then validated (counts, content hash). Throws FormatError with the offset.
    bool NextChunk(std::vector<Photon> *out);
    // Valid after NextChunk returned false.
    const PhotonTrailer &trailer() const;
    const std::string &path() const;

  private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

// Reads every photon (the photons gather mode and tests); returns the trailer too.
std::vector<Photon> ReadAllPhotons(const std::string &path, PhotonHeader *header = nullptr,
                                   PhotonTrailer *trailer = nullptr);

// Packs/unpacks RGB9E5 (exposed for tests): relative error <= 2^-9 of the largest channel.
uint32_t EncodeRgb9e5(const Rgb &c);
Rgb DecodeRgb9e5(uint32_t v);

}  // namespace mg
