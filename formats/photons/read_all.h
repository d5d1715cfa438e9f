#pragma once
// What ReadAllPhotons (one file) and ReadAllPhotonSet (the shards of one emission) share
// (internal to formats/photons): drain a reader's photon chunks, then its surface samples,
// then its checked trailer, into memory.
#include <functional>
#include <vector>

#include "formats/photons/photon_file.h"

namespace mg {

// Reader: NextChunk, NextSampleChunk, header() and trailer() as PhotonReader has them.
template <class Reader>
std::vector<Photon> ReadAllFrom(Reader &reader, PhotonHeader *header, PhotonTrailer *trailer,
                                std::vector<SurfaceSample> *samples,
                                const std::function<void(uint64_t)> &progress) {
    std::vector<Photon> all, chunk;
    while (reader.NextChunk(&chunk)) {
        all.insert(all.end(), chunk.begin(), chunk.end());
        if (progress) progress(chunk.size());
    }
    if (samples) {
        samples->clear();
        std::vector<SurfaceSample> part;
        while (reader.NextSampleChunk(&part)) {
            samples->insert(samples->end(), part.begin(), part.end());
            if (progress) progress(part.size());
        }
    }
    const PhotonTrailer &t = reader.trailer();  // reads and checks the rest of the input
    if (header) *header = reader.header();
    if (trailer) *trailer = t;
    return all;
}

}  // namespace mg
