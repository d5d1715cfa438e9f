#pragma once
// mg-emit's check before it writes a byte: the photon file's size, from the path count and the
// stored photons per path measured on the first chunk, against the free space of the file
// system that will hold it (so --photons 1e12 is refused at once, not after hours of writing).
#include <cstdint>
#include <string>

#include "stages/emit/photon_emitter.h"
#include "stages/scene/scene.h"

namespace mg {

struct PhotonFileEstimate {
    uint64_t paths = 0, chunks = 0;
    uint64_t sampledPaths = 0;  // traced to measure storedPerPath
    double storedPerPath = 0;
    double bytes = 0;  // the whole file
};

// Bytes of a photon file (formats/photons/README.md) with `chunks` chunks holding `stored`
// photons in all: header, chunk headers, records, trailer.
double PhotonFileBytes(uint64_t chunks, double stored);
// Bytes of `samples` surface-sample records and their chunk headers (photon format 2.0).
double SurfaceSampleBytes(double samples);

// Traces the first chunk of paths (the same paths EmitPhotons starts with) and extrapolates.
PhotonFileEstimate EstimatePhotonFile(const Scene &scene, const EmitOptions &options);

// Bytes an unprivileged writer may still use on the file system of the directory that will
// hold `path` (statvfs), or a negative number when that cannot be found out.
double FreeBytesFor(const std::string &path);

// Throws std::runtime_error naming `path`, the estimate and how it was measured when the
// estimate exceeds `freeBytes` (ignored when negative).
void CheckPhotonFileFits(const std::string &path, const PhotonFileEstimate &estimate,
                         double freeBytes);

}  // namespace mg
