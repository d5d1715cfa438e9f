#include "tools/bench/ray_cast_rate.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <atomic>
#include <vector>

#include "stages/core/rng.h"
#include "stages/core/sampling.h"
#include "stages/core/stats.h"

namespace mg::bench {

RayCastRate CastRandomRays(const Scene &scene, const RayTracer &tracer, RaySource source,
                           uint64_t rays, int threads, uint64_t seed) {
    // Area CDF for surface points (built before the clock starts).
    std::vector<double> cdf;
    if (source == RaySource::kSurface) {
        double sum = 0;
        for (uint32_t t = 0; t < scene.TriangleCount(); ++t)
            cdf.push_back(sum += scene.TriangleArea(t));
    }
    const Bounds3 &b = scene.bounds;
    const Vec3 extent = b.Diagonal(), centre = b.Center();
    const float eps = scene.RayEpsilon();
    std::atomic<uint64_t> hits{0};
    RayCastRate out;
    out.rays = rays;
    double start = NowSeconds();
    tbb::task_arena arena(threads > 0 ? threads : tbb::task_arena::automatic);
    arena.execute([&] {
        tbb::parallel_for(
            tbb::blocked_range<uint64_t>(0, rays, 4096),
            [&](const tbb::blocked_range<uint64_t> &r) {
                EnableFlushToZero();
                uint64_t h = 0;
                for (uint64_t i = r.begin(); i != r.end(); ++i) {
                    Rng rng(seed, i);
                    Vec3 org, dir;
                    if (source == RaySource::kInterior || cdf.empty()) {
                        org = b.lower + Vec3(extent.x * rng.Uniform(), extent.y * rng.Uniform(),
                                             extent.z * rng.Uniform());
                        dir = UniformSphere(rng.Uniform(), rng.Uniform());
                    } else {
                        double u = rng.UniformD() * cdf.back();
                        uint32_t tri = uint32_t(std::min<size_t>(
                            std::upper_bound(cdf.begin(), cdf.end(), u) - cdf.begin(),
                            cdf.size() - 1));
                        float b1, b2;
                        UniformTriangle(rng.Uniform(), rng.Uniform(), &b1, &b2);
                        Vec3 p = scene.Vertex(tri, 0) * (1 - b1 - b2) + scene.Vertex(tri, 1) * b1 +
                                 scene.Vertex(tri, 2) * b2;
                        Vec3 n = scene.GeometricNormal(tri);
                        if (Dot(n, centre - p) < 0) n = -n;
                        Vec3 t1, t2;
                        OrthonormalBasis(n, &t1, &t2);
                        dir = ToWorld(CosineHemisphere(rng.Uniform(), rng.Uniform()), t1, t2, n);
                        org = p + n * eps;
                    }
                    RayHit hit;
                    h += tracer.Intersect(org, dir, 0.0f, INFINITY, &hit);
                }
                hits += h;
            });
    });
    out.seconds = NowSeconds() - start;
    out.hits = hits;
    return out;
}

}  // namespace mg::bench
