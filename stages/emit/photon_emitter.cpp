#include "stages/emit/photon_emitter.h"

#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <stdexcept>

#include "stages/core/rng.h"
#include "stages/core/sampling.h"
#include "stages/core/stats.h"
#include "stages/lights/light_distribution.h"

namespace mg {

uint64_t TracePhotonPaths(const Scene &scene, const RayTracer &tracer,
                          const LightDistribution &lights, const EmitOptions &options,
                          uint64_t first, uint64_t count, std::vector<Photon> *out,
                          SideHits *hits) {
    EnableFlushToZero();
    const float eps = scene.RayEpsilon();
    uint64_t rays = 0;
    for (uint64_t i = first; i < first + count; ++i) {
        Rng rng(options.seed, i);
        EmittedPhoton e = lights.SamplePhoton(rng, options.photons);
        Vec3 org = e.origin, dir = e.direction;
        Rgb power = e.power;
        // A triangle emitter starts just off its surface; a punctual light starts at its point.
        if (LengthSquared(e.surfaceNormal) > 0) org += e.surfaceNormal * eps;
        for (uint32_t bounce = 0; options.maxBounces == 0 || bounce < options.maxBounces; ++bounce) {
            RayHit hit;
            ++rays;
            if (!tracer.Intersect(org, dir, 0.0f, INFINITY, &hit)) break;
            Vec3 p = org + dir * hit.t;
            SurfacePoint sp = MakeSurfacePoint(scene, hit.triangle, hit.u, hit.v, dir, p);
            out->push_back({sp.p, sp.ng, dir, power});
            if (hits) hits->Mark(hit.triangle, sp.frontFace);
            // Russian roulette: survive with max(rho), scale power by rho / max(rho).
            float survive = std::min(MaxComponent(sp.albedo), 1.0f);
            if (!(survive > 0) || rng.Uniform() >= survive) break;
            power = power * sp.albedo / survive;
            Vec3 t1, t2;
            OrthonormalBasis(sp.ng, &t1, &t2);
            dir = ToWorld(CosineHemisphere(rng.Uniform(), rng.Uniform()), t1, t2, sp.ng);
            org = sp.p + sp.ng * eps;
        }
    }
    return rays;
}

uint64_t SurfaceSamplePoints(const Scene &scene, const EmitOptions &options) {
    return options.surfaceSamples == EmitOptions::kAutoSurfaceSamples ? DefaultSurfaceSamples(scene, options.photons)
                                                                     : options.surfaceSamples;
}

void ShardChunkRange(uint64_t chunks, uint32_t index, uint32_t count, uint64_t *first,
                     uint64_t *end) {
    // floor(C i / n) without overflow: C = q n + r.
    const uint64_t q = chunks / count, r = chunks % count;
    auto at = [&](uint64_t i) { return q * i + (r * i) / count; };
    *first = at(index);
    *end = at(uint64_t(index) + 1);
}

PhotonHeader MakePhotonHeader(const Scene &scene, const EmitOptions &options) {
    LightDistribution lights(scene);
    PhotonHeader h;
    h.sceneHash = scene.contentHash;
    h.emittedCount = options.photons;
    h.totalPower = lights.TotalPower();
    h.sceneBounds = scene.bounds;
    h.origin = scene.origin;
    h.seed = options.seed;
    h.maxBounces = options.maxBounces;
    h.chunkPhotons = options.chunkPaths;
    h.surfaceArea = SurfaceArea(scene);
    const uint64_t points = SurfaceSamplePoints(scene, options);
    h.sampleArea = points > 0 && h.surfaceArea > 0 ? h.surfaceArea / double(points) : 0;
    if (options.shardCount > 0) {
        h.shardIndex = options.shardIndex;
        h.shardCount = options.shardCount;
        if (options.shardIndex == options.shardCount) {
            h.shardFirstPath = options.photons;
        } else {
            const uint64_t chunk = std::max<uint32_t>(1, options.chunkPaths);
            uint64_t c0, c1;
            ShardChunkRange((options.photons + chunk - 1) / chunk, options.shardIndex,
                            options.shardCount, &c0, &c1);
            h.shardFirstPath = std::min(options.photons, c0 * chunk);
            h.shardPathCount = std::min(options.photons, c1 * chunk) - h.shardFirstPath;
        }
    }
    return h;
}

EmitStats EmitPhotons(const Scene &scene, const EmitOptions &options, PhotonWriter *writer,
                      const std::function<void(uint64_t)> &progress) {
    double start = NowSeconds();
    RayTracer tracer(scene);
    LightDistribution lights(scene);
    EmitStats stats;
    if (lights.Empty() && options.photons > 0)
        throw std::runtime_error(scene.path + ": the scene has no light with non-zero power");
    const uint64_t n = options.photons, chunk = std::max<uint32_t>(1, options.chunkPaths);
    const uint64_t chunks = (n + chunk - 1) / chunk;
    uint64_t c0 = 0, c1 = chunks;
    if (options.shardCount > 0) ShardChunkRange(chunks, options.shardIndex, options.shardCount, &c0, &c1);
    tbb::task_arena arena(options.threads > 0 ? options.threads : tbb::task_arena::automatic);
    // A wave of chunks is traced in parallel, then written in order: memory stays bounded
    // by the wave size whatever N is.
    const uint64_t wave = std::max(4, 4 * arena.max_concurrency());
    std::vector<std::vector<Photon>> buffers(wave);
    std::vector<uint64_t> rays(wave);
    Vec3d storedPower;
    SideHits hits(scene.TriangleCount());
    for (uint64_t w0 = c0; w0 < c1; w0 += wave) {
        uint64_t w1 = std::min(c1, w0 + wave);
        arena.execute([&] {
            tbb::parallel_for(w0, w1, [&](uint64_t c) {
                auto &buf = buffers[c - w0];
                buf.clear();
                uint64_t first = c * chunk, count = std::min(chunk, n - first);
                rays[c - w0] =
                    TracePhotonPaths(scene, tracer, lights, options, first, count, &buf, &hits);
                if (progress) progress(count);
            });
        });
        for (uint64_t c = w0; c < w1; ++c) {
            const auto &buf = buffers[c - w0];
            writer->WriteChunk(buf.data(), buf.size());
            stats.stored += buf.size();
            stats.raysCast += rays[c - w0];
            for (const auto &p : buf) storedPower += Vec3d(p.power);
        }
    }
    std::vector<std::vector<Photon>>().swap(buffers);
    if (options.shardCount > 0) {
        std::vector<uint8_t> sides(hits.size());
        for (size_t t = 0; t < sides.size(); ++t) sides[t] = hits.Get(uint32_t(t));
        writer->WriteSideHits(sides);
    } else if (writer->header().sampleArea > 0) {
        stats.samples = WriteSurfaceSamples(scene, tracer, hits, SurfaceSamplePoints(scene, options),
                                            options.seed, options.threads, writer);
    }
    stats.storedPower = Rgb(storedPower);
    stats.emitted = writer->header().CoveredPaths();
    stats.seconds = NowSeconds() - start;
    return stats;
}

EmitStats EmitSamplesShard(const Scene &scene, const EmitOptions &options,
                           const std::vector<uint8_t> &sides, PhotonWriter *writer) {
    const double start = NowSeconds();
    if (sides.size() != scene.TriangleCount())
        throw std::runtime_error(scene.path + ": the shards' side hits are of " +
                                 std::to_string(sides.size()) + " triangles, the scene has " +
                                 std::to_string(scene.TriangleCount()));
    RayTracer tracer(scene);
    SideHits hits(scene.TriangleCount());
    for (size_t t = 0; t < sides.size(); ++t) {
        if (sides[t] & 1) hits.Mark(uint32_t(t), true);
        if (sides[t] & 2) hits.Mark(uint32_t(t), false);
    }
    EmitStats stats;
    stats.samples = WriteSurfaceSamples(scene, tracer, hits, SurfaceSamplePoints(scene, options),
                                        options.seed, options.threads, writer);
    stats.seconds = NowSeconds() - start;
    return stats;
}

}  // namespace mg
