#pragma once
// The raw Embree rate on a scene, measured in-process with RayTracer: the yardstick for
// mg-emit's rays per second (same scene, same thread count, same run).
#include <cstdint>

#include "stages/scene/ray_tracer.h"

namespace mg::bench {

enum class RaySource {
    kInterior,  // uniform points in the scene bounds, uniform directions
    kSurface,   // area-uniform points on the triangles, cosine directions about the normal
                // turned toward the bounds' centre: the shape of photon bounce rays in a room
};

struct RayCastRate {
    uint64_t rays = 0, hits = 0;
    double seconds = 0;
    double RaysPerSecond() const { return rays / (seconds > 0 ? seconds : 1e-9); }
};

// Casts `rays` closest-hit rays on `threads` TBB workers (0 = all cores). Ray i draws from
// the random stream (seed, i), so the rays do not depend on the thread count.
RayCastRate CastRandomRays(const Scene &scene, const RayTracer &tracer, RaySource source,
                           uint64_t rays, int threads, uint64_t seed = 7);

}  // namespace mg::bench
