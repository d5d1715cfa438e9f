#pragma once
// One emission read as a whole: a whole photon file, or the shards of a sharded one (mg-emit
// --shard, README.md "Shards") given in any order. The shards' chunks, read in path order, are
// the whole file's chunks, so the set reads as the file one unsharded run would have written:
// the same photons and samples in the same order, and its trailer (counts, power sum, content
// hash, size) recomputed for that file, which is what a layer records as its parent.
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "formats/photons/photon_file.h"

namespace mg {

struct PhotonSetPart {
    std::string path;
    PhotonHeader header;
};

// Reads every file's header and checks that they form one emission: a single whole file, or
// photon shards 0..N-1 of the same emission (scene, seed, count and every other header field
// equal), each once, whose path ranges tile [0, emittedCount), plus the samples shard N/N when
// the emission has samples and `requireSamples`. Returns the parts in shard order. Throws
// FormatError (the offending file and field) otherwise.
std::vector<PhotonSetPart> OrderPhotonSet(const std::vector<std::string> &paths,
                                          bool requireSamples = true);

// The whole emission's header and, from the parts' trailers (PeekPhotonTrailer: regular files),
// its counts; contentHash and fileSize are 0 for a shard set (known once read).
PhotonTrailer PeekPhotonSet(const std::vector<std::string> &paths, PhotonHeader *header = nullptr);

class PhotonSetReader {
   public:
    // "-" is allowed as the one path of a whole file.
    explicit PhotonSetReader(const std::vector<std::string> &paths, bool requireSamples = true);
    ~PhotonSetReader();
    // The whole emission's header (shard fields 0).
    const PhotonHeader &header() const;
    // As PhotonReader's: photon chunks in path order, then the samples; each part's own
    // trailer is checked as its end is reached.
    bool NextChunk(std::vector<Photon> *out);
    bool NextSampleChunk(std::vector<SurfaceSample> *out);
    // Reads and checks the rest; the trailer of the whole file.
    const PhotonTrailer &trailer();
    // The photon shards' side hits ORed (empty for a whole file); complete once NextChunk
    // returned false.
    const std::vector<uint8_t> &sideHits() const;
    const std::string &path() const;  // the first part's
    size_t parts() const;

   private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

// ReadAllPhotons over a set.
std::vector<Photon> ReadAllPhotonSet(const std::vector<std::string> &paths,
                                     PhotonHeader *header = nullptr,
                                     PhotonTrailer *trailer = nullptr,
                                     std::vector<SurfaceSample> *samples = nullptr,
                                     const std::function<void(uint64_t)> &progress = {});

}  // namespace mg
