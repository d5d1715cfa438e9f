#pragma once
// Photon emission (ALGORITHM.md §1): photons leave the lights in proportion to power, are
// traced with Embree and stored at every diffuse hit, first hits included. Photon path i
// draws from the random stream (seed, i), and chunks are written in path order, so the
// output bytes do not depend on the thread count.
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "formats/photons/photon_file.h"
#include "stages/scene/ray_tracer.h"
#include "stages/scene/scene.h"

namespace mg {

struct EmitOptions {
    uint64_t photons = 1000000;  // emitted paths N
    uint64_t seed = 1;
    uint32_t maxBounces = 64;    // a safety cap for albedo-1 scenes; RR ends paths first
    uint32_t chunkPaths = 16384; // emitted paths per file chunk
    int threads = 0;             // 0 = all cores
};

struct EmitStats {
    uint64_t emitted = 0, stored = 0, raysCast = 0;
    Rgb storedPower;
    double seconds = 0;
};

// Traces photon paths [first, first+count) and appends their stored photons, in path order.
// Returns the number of rays cast.
uint64_t TracePhotonPaths(const Scene &scene, const RayTracer &tracer,
                          const class LightDistribution &lights, const EmitOptions &options,
                          uint64_t first, uint64_t count, std::vector<Photon> *out);

// Emits options.photons paths and streams them into `writer`, chunk by chunk, with at most a
// bounded number of chunks in flight. `progress(done)` is called as paths finish.
EmitStats EmitPhotons(const Scene &scene, const EmitOptions &options, PhotonWriter *writer,
                      const std::function<void(uint64_t)> &progress = {});

PhotonHeader MakePhotonHeader(const Scene &scene, const EmitOptions &options);

}  // namespace mg
