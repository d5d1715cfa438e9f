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
#include "stages/emit/surface_samples.h"
#include "stages/scene/ray_tracer.h"
#include "stages/scene/scene.h"

namespace mg {

struct EmitOptions {
    uint64_t photons = 1000000;  // emitted paths N
    uint64_t seed = 1;
    uint32_t maxBounces = 64;    // a safety cap for albedo-1 scenes; RR ends paths first
    uint32_t chunkPaths = 16384; // emitted paths per file chunk
    int threads = 0;             // 0 = all cores
    // Surface-sample points written after the photons (surface_samples.h); kAutoSurfaceSamples:
    // DefaultSurfaceSamples(scene); 0: none (mg-layer then offers only --estimate paper).
    static constexpr uint64_t kAutoSurfaceSamples = ~uint64_t(0);
    uint64_t surfaceSamples = kAutoSurfaceSamples;
    // Shard shardIndex of shardCount (0: the whole emission): photon shard i < shardCount
    // traces the chunks [C i / n, C (i+1) / n) of the C chunks (so the shards' chunks are the
    // whole file's) and records the sides they hit; shardIndex == shardCount is the samples
    // shard (EmitSamplesShard), written from the photon shards' hits.
    uint32_t shardIndex = 0;
    uint32_t shardCount = 0;
};

// The chunks [*first, *end) of photon shard `index` of `count`, out of `chunks`.
void ShardChunkRange(uint64_t chunks, uint32_t index, uint32_t count, uint64_t *first,
                     uint64_t *end);

// The point count options.surfaceSamples asks for on this scene.
uint64_t SurfaceSamplePoints(const Scene &scene, const EmitOptions &options);

struct EmitStats {
    uint64_t emitted = 0, stored = 0, raysCast = 0;
    Rgb storedPower;
    double seconds = 0;  // photons and samples
    SurfaceSampleStats samples;
};

// Traces photon paths [first, first+count) and appends their stored photons, in path order;
// marks in `hits` (when given) the triangle sides they were stored on. Returns the rays cast.
uint64_t TracePhotonPaths(const Scene &scene, const RayTracer &tracer,
                          const class LightDistribution &lights, const EmitOptions &options,
                          uint64_t first, uint64_t count, std::vector<Photon> *out,
                          SideHits *hits = nullptr);

// Emits options.photons paths and streams them into `writer`, chunk by chunk, with at most a
// bounded number of chunks in flight, then the surface samples (WriteSurfaceSamples, with the
// sides the photons reached). `progress(done)` is called as paths finish.
EmitStats EmitPhotons(const Scene &scene, const EmitOptions &options, PhotonWriter *writer,
                      const std::function<void(uint64_t)> &progress = {});

// The samples shard: the surface samples of the whole emission, from the photon shards' side
// hits ORed (`sides`, one entry per triangle; exactly the hits one unsharded run records).
EmitStats EmitSamplesShard(const Scene &scene, const EmitOptions &options,
                           const std::vector<uint8_t> &sides, PhotonWriter *writer);

PhotonHeader MakePhotonHeader(const Scene &scene, const EmitOptions &options);

}  // namespace mg
