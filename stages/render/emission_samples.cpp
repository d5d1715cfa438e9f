#include "stages/render/emission_samples.h"

#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>


namespace mg {

std::vector<uint8_t> EmitterPixels(const Scene &scene, const RayTracer &tracer, int w, int h,
                                   int x0, int y0, int x1, int y1, int threads) {
    if (!std::any_of(scene.materials.begin(), scene.materials.end(),
                     [](const Material &m) { return m.IsEmissive(); }))
        return {};
    // Centre rays of the crop and a one-pixel border, then each pixel looks at its 3 x 3 block.
    const int bx0 = std::max(0, x0 - 1), by0 = std::max(0, y0 - 1), bx1 = std::min(w, x1 + 1),
              by1 = std::min(h, y1 + 1);
    const Camera &cam = scene.camera;
    const CameraRays camera(cam, w, h);
    std::vector<Rgb> seen(size_t(w) * h, Rgb(0, 0, 0));
    std::vector<uint8_t> out(size_t(w) * h, 0);
    tbb::task_arena arena(threads > 0 ? threads : tbb::task_arena::automatic);
    arena.execute([&] {
        tbb::parallel_for(tbb::blocked_range<int>(by0, by1, 8), [&](const tbb::blocked_range<int> &rows) {
            EnableFlushToZero();
            for (int y = rows.begin(); y != rows.end(); ++y)
                for (int x = bx0; x < bx1; ++x) {
                    const Vec3 dir = camera.Direction(x + 0.5f, y + 0.5f);
                    RayHit hit;
                    if (!tracer.Intersect(cam.position, dir, 0.0f, INFINITY, &hit)) continue;
                    const SurfacePoint sp = MakeSurfacePoint(scene, hit.triangle, hit.u, hit.v, dir,
                                                             cam.position + dir * hit.t);
                    seen[size_t(y) * w + x] = sp.emission;
                }
        });
    });
    // An edge: the block's centres see different emission (an emitter's inside, all alike,
    // is left to the shaded samples: their emission there does not vary).
    for (int y = y0; y < y1; ++y)
        for (int x = x0; x < x1; ++x) {
            const Rgb &c = seen[size_t(y) * w + x];
            bool edge = false;
            for (int j = std::max(0, y - 1); j <= std::min(h - 1, y + 1); ++j)
                for (int i = std::max(0, x - 1); i <= std::min(w - 1, x + 1); ++i) {
                    const Rgb &o = seen[size_t(j) * w + i];
                    edge |= o[0] != c[0] || o[1] != c[1] || o[2] != c[2];
                }
            out[size_t(y) * w + x] = edge;
        }
    return out;
}

Rgb PixelEmission(const Scene &scene, const RayTracer &tracer, const CameraRays &camera,
                  const std::vector<int> &strata, int samples, int x, int y, Rng &rng) {
    const Camera &cam = scene.camera;
    Rgb sum(0, 0, 0);
    for (int s = 0; s < samples; ++s) {
        float jx = rng.Uniform(), jy = rng.Uniform(), sx, sy;
        PixelSamplePosition(samples, strata, s, jx, jy, &sx, &sy);
        const Vec3 dir = camera.Direction(x + sx, y + sy);
        RayHit hit;
        if (!tracer.Intersect(cam.position, dir, 0.0f, INFINITY, &hit)) continue;
        sum += MakeSurfacePoint(scene, hit.triangle, hit.u, hit.v, dir, cam.position + dir * hit.t)
                   .emission;
    }
    return sum / float(samples);
}

}  // namespace mg
