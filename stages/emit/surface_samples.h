#pragma once
// Zero-power surface samples (formats/photons/README.md, "Surface samples"): points spread
// uniformly over every triangle, one record per side that photons can reach, so that layer 0 can
// divide the power it accepts by the area that passes the same acceptance tests
// (stages/layer/README.md, "The area estimate").
//
// - Count: a triangle gets floor(F_t) - floor(F_{t-1}) points, F_t = u0 + N (area of triangles
//   0..t) / (total area), u0 a seeded offset: the total is N (+-1), each triangle's expected
//   count is exact, and consecutive triangles of a mesh share the rounding (error diffusion), so
//   a small region made of tiny triangles still gets its share to within one sample.
// - Placement: the R2 sequence (Roberts' plastic-number lattice) with a seeded shift per
//   triangle, mapped to the triangle by Heitz's area-preserving low-distortion map, so the count
//   inside a disc varies far less than for independent random points. alphaMode MASK drops the
//   points the mask cuts away, exactly as a ray there would pass.
// - Sides: each point gets one record per side of its triangle that photons reach: a side that
//   stored a photon, or whose probe rays (cosine-distributed from random points of the triangle,
//   kReachProbes of them) hit a side that stored one. The inside of a closed object is never
//   reached, so it is not area the photons could have landed on (two-sided samples would count
//   the inner face of a slab thinner than r_0 and halve its estimate). A record's normal is the
//   triangle's geometric normal facing that side: what a photon stored there would carry.
// Same seed, same scene -> same records in the same order, whatever the thread count.
#include <atomic>
#include <cstdint>
#include <memory>
#include <vector>

#include "formats/photons/photon_file.h"
#include "stages/scene/ray_tracer.h"
#include "stages/scene/scene.h"

namespace mg {

// Samples (points) per default-r_0 disc when mg-emit is not told a count: measured in
// docs/RESULTS.md ("Surface samples"); r_0 = kDefaultRadiusFraction x the scene diagonal.
constexpr double kDefaultSamplesPerDisc = 512;
// Probe rays per triangle side that stored no photon.
constexpr int kReachProbes = 8;
// Probe rays per record of a reached side: a point whose probes all miss the sides that stored
// photons (the floor under a block, a face in contact) is dropped.
constexpr int kPointProbes = 4;

// The one-sided area of every triangle (alpha-masked ones included), in double.
double SurfaceArea(const Scene &scene);
// The default point count: kDefaultSamplesPerDisc per disc of the default r_0.
uint64_t DefaultSurfaceSamples(const Scene &scene, uint64_t photonPaths);

// Which sides of each triangle stored a photon: bit 0 the counter-clockwise (front) side, bit 1
// the back. Set from many threads while photons are traced (a set: the result is the same in
// any order).
class SideHits {
   public:
    explicit SideHits(size_t triangles);
    void Mark(uint32_t triangle, bool frontFace) {
        flags_[triangle].fetch_or(frontFace ? 1 : 2, std::memory_order_relaxed);
    }
    uint8_t Get(uint32_t triangle) const { return flags_[triangle].load(std::memory_order_relaxed); }
    size_t size() const { return size_; }

   private:
    std::unique_ptr<std::atomic<uint8_t>[]> flags_;
    size_t size_ = 0;
};

struct SurfaceSampleStats {
    uint64_t points = 0;          // sample points placed (after the alpha mask)
    uint64_t records = 0;         // records written (one per reached side)
    uint64_t maskedPoints = 0;    // points cut away by alphaMode MASK
    uint64_t sidesHit = 0;        // triangle sides that stored a photon
    uint64_t sidesProbed = 0;     // sides with points and no photon, probed
    uint64_t sidesReachedByProbe = 0;
    uint64_t probeRays = 0;
    uint64_t pointProbeRays = 0, droppedByPointProbes = 0;
    double seconds = 0;
};

// Places `points` samples (header.sampleArea each) and writes them after the photon chunks.
SurfaceSampleStats WriteSurfaceSamples(const Scene &scene, const RayTracer &tracer,
                                       const SideHits &hits, uint64_t points, uint64_t seed,
                                       int threads, PhotonWriter *writer);

// Heitz's low-distortion map of the unit square onto the triangle u, v >= 0, u + v <= 1
// (area-preserving; exposed for tests).
inline void SquareToTriangle(float x, float y, float *u, float *v) {
    if (y > x) {
        *u = 0.5f * x;
        *v = y - *u;
    } else {
        *v = 0.5f * y;
        *u = x - *v;
    }
}

}  // namespace mg
