#pragma once
// Embree 3 over a Scene: closest-hit and shadow queries for single rays, thread-safe.
// Debian's Embree has ray masks on: every ray sets mask = 0xFFFFFFFF. alphaMode MASK is
// honoured for every ray (camera, gather, shadow, photon) by an Embree filter function.
#include <cstdint>
#include <memory>

#include "stages/core/math.h"
#include "stages/scene/scene.h"

namespace mg {

struct RayHit {
    float t = 0;
    uint32_t triangle = 0;
    float u = 0, v = 0;  // barycentrics of vertices 1 and 2
};

class RayTracer {
  public:
    explicit RayTracer(const Scene &scene);
    ~RayTracer();
    RayTracer(const RayTracer &) = delete;
    RayTracer &operator=(const RayTracer &) = delete;

    // Closest hit with t in (tmin, tmax), t finite; false when nothing is hit. A ray Embree
    // cannot trace (a component of org or dir beyond 1.8e18, NaN, or NaN bounds) hits nothing.
    bool Intersect(const Vec3 &org, const Vec3 &dir, float tmin, float tmax, RayHit *hit) const;
    // True when anything blocks (tmin, tmax), and for a ray Embree cannot trace.
    bool Occluded(const Vec3 &org, const Vec3 &dir, float tmin, float tmax) const;

    const Scene &scene() const { return scene_; }

  private:
    struct Impl;
    const Scene &scene_;
    std::unique_ptr<Impl> impl_;
};

// Sets flush-to-zero and denormals-are-zero on the calling thread (Embree's advice); cheap,
// call it at the top of every parallel body that traces.
void EnableFlushToZero();

}  // namespace mg
