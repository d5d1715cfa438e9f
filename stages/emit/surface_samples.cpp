#include "stages/emit/surface_samples.h"

#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>

#include "stages/core/defaults.h"
#include "stages/core/rng.h"
#include "stages/core/sampling.h"
#include "stages/core/stats.h"

namespace mg {

namespace {

// Salts that keep the samples' random streams apart from the photon paths' (seed, path).
constexpr uint64_t kOffsetSalt = 0x5eed0ff5e7a11ce5ull;
constexpr uint64_t kShiftSalt = 0x5a3b1e5b1f7ed0c5ull;
constexpr uint64_t kProbeSalt = 0x9b0be5ca77e12d0full;
constexpr uint64_t kPointProbeSalt = 0x7015ca1eb0b5e1dull;

// The R2 sequence's steps: 1/g and 1/g^2, g the plastic number (g^3 = g + 1).
constexpr double kPlastic = 1.32471795724474602596;
constexpr double kStepX = 1 / kPlastic, kStepY = 1 / (kPlastic * kPlastic);

double TriangleAreaD(const Scene &scene, uint32_t t) {
    const Vec3d a(scene.Vertex(t, 0)), b(scene.Vertex(t, 1)), c(scene.Vertex(t, 2));
    return 0.5 * Length(Cross(b - a, c - a));
}

// Whether one of `probes` cosine-distributed rays from point p, off side n, hits a side that
// stored a photon or leaves the scene. A point that sees open space is exposed, not enclosed:
// dropping it for that took a third of the samples of the Cornell box's short box, whose front
// face looks out of the open box, and made its estimates 1.5x too bright (docs/BIAS.md, cause 9).
bool PointReaches(const Scene &scene, const RayTracer &tracer, const SideHits &hits, const Vec3 &p,
                  const Vec3 &n, int probes, Rng &rng, uint64_t *rays) {
    Vec3 t1, t2;
    OrthonormalBasis(n, &t1, &t2);
    const Vec3 org = p + n * scene.RayEpsilon();
    for (int k = 0; k < probes; ++k) {
        const Vec3 dir = ToWorld(CosineHemisphere(rng.Uniform(), rng.Uniform()), t1, t2, n);
        RayHit hit;
        ++*rays;
        if (!tracer.Intersect(org, dir, 0.0f, INFINITY, &hit)) return true;
        const bool front = Dot(dir, scene.GeometricNormal(hit.triangle)) < 0;
        if (hits.Get(hit.triangle) & (front ? 1 : 2)) return true;
    }
    return false;
}

// Whether a probe ray from side `side` (1 front, 2 back) of triangle t reaches a side that
// stored a photon.
bool ProbeReaches(const Scene &scene, const RayTracer &tracer, const SideHits &hits, uint32_t t,
                  uint8_t side, uint64_t seed, uint64_t *rays) {
    const Vec3 n = scene.GeometricNormal(t) * (side == 1 ? 1.0f : -1.0f);
    const Vec3 v0 = scene.Vertex(t, 0), e1 = scene.Vertex(t, 1) - v0, e2 = scene.Vertex(t, 2) - v0;
    Vec3 t1, t2;
    OrthonormalBasis(n, &t1, &t2);
    const float eps = scene.RayEpsilon();
    Rng rng(seed ^ kProbeSalt, 2 * uint64_t(t) + (side == 1 ? 0 : 1));
    for (int k = 0; k < kReachProbes; ++k) {
        float u, v;
        UniformTriangle(rng.Uniform(), rng.Uniform(), &u, &v);
        const Vec3 org = v0 + e1 * u + e2 * v + n * eps;
        const Vec3 dir = ToWorld(CosineHemisphere(rng.Uniform(), rng.Uniform()), t1, t2, n);
        RayHit hit;
        ++*rays;
        if (!tracer.Intersect(org, dir, 0.0f, INFINITY, &hit)) continue;
        const bool front = Dot(dir, scene.GeometricNormal(hit.triangle)) < 0;
        if (hits.Get(hit.triangle) & (front ? 1 : 2)) return true;
    }
    return false;
}

}  // namespace

SideHits::SideHits(size_t triangles)
    : flags_(new std::atomic<uint8_t>[triangles]), size_(triangles) {
    for (size_t i = 0; i < triangles; ++i) flags_[i].store(0, std::memory_order_relaxed);
}

double SurfaceArea(const Scene &scene) {
    double area = 0;
    for (uint32_t t = 0; t < scene.TriangleCount(); ++t) area += TriangleAreaD(scene, t);
    return area;
}

uint64_t DefaultSurfaceSamples(const Scene &scene, uint64_t photonPaths) {
    const double r0 = double(DefaultRadius0(scene.Diagonal(), photonPaths));
    const double area = SurfaceArea(scene);
    if (!(r0 > 0) || !(area > 0)) return 0;
    const double n = kDefaultSamplesPerDisc * area / (kPiD * r0 * r0);
    return uint64_t(std::min(std::llround(n), 1ll << 32));
}

SurfaceSampleStats WriteSurfaceSamples(const Scene &scene, const RayTracer &tracer,
                                       const SideHits &hits, uint64_t points, uint64_t seed,
                                       int threads, PhotonWriter *writer) {
    const double start = NowSeconds();
    SurfaceSampleStats stats;
    const uint32_t triangles = uint32_t(scene.TriangleCount());
    const double total = SurfaceArea(scene);
    if (points == 0 || !(total > 0)) return stats;

    // Counts by error diffusion along the triangle order (serial, in double: deterministic).
    std::vector<uint32_t> count(triangles, 0);
    {
        const double perArea = double(points) / total;
        double f = Rng(seed ^ kOffsetSalt, 0).UniformD(), before = std::floor(f);
        for (uint32_t t = 0; t < triangles; ++t) {
            f += TriangleAreaD(scene, t) * perArea;
            const double now = std::floor(f);
            count[t] = uint32_t(now - before);
            before = now;
        }
    }

    // Reached sides: stored a photon, or (for triangles that get points) probes reach one.
    std::vector<uint8_t> reach(triangles);
    std::vector<uint64_t> probeRays(triangles, 0);
    std::vector<uint8_t> probed(triangles, 0);
    tbb::task_arena arena(threads > 0 ? threads : tbb::task_arena::automatic);
    arena.execute([&] {
        tbb::parallel_for(tbb::blocked_range<uint32_t>(0, triangles, 256), [&](auto range) {
            EnableFlushToZero();
            for (uint32_t t = range.begin(); t != range.end(); ++t) {
                reach[t] = hits.Get(t);
                if (count[t] == 0) continue;
                for (uint8_t side : {uint8_t(1), uint8_t(2)}) {
                    if (reach[t] & side) continue;
                    probed[t] |= side;
                    if (ProbeReaches(scene, tracer, hits, t, side, seed, &probeRays[t]))
                        reach[t] |= side;
                }
            }
        });
    });
    for (uint32_t t = 0; t < triangles; ++t) {
        const uint8_t h = hits.Get(t);
        stats.sidesHit += (h & 1) + (h >> 1 & 1);
        stats.sidesProbed += (probed[t] & 1) + (probed[t] >> 1 & 1);
        const uint8_t byProbe = reach[t] & probed[t];
        stats.sidesReachedByProbe += (byProbe & 1) + (byProbe >> 1 & 1);
        stats.probeRays += probeRays[t];
    }

    // Points and records, in triangle order (blocks of triangles in parallel, appended in
    // order), written in chunks of kMaxSampleChunk records.
    const char *env = std::getenv("MG_POINT_PROBES");
    const int pointProbes = env ? std::atoi(env) : kPointProbes;
    std::vector<SurfaceSample> chunk;
    chunk.reserve(kMaxSampleChunk);
    auto put = [&](const SurfaceSample &s) {
        chunk.push_back(s);
        if (chunk.size() == kMaxSampleChunk) {
            writer->WriteSampleChunk(chunk.data(), chunk.size());
            chunk.clear();
        }
    };
    struct Block {
        std::vector<SurfaceSample> records;
        uint64_t points = 0, masked = 0, rays = 0, dropped = 0;
    };
    constexpr uint32_t kBlock = 256, kWave = 256;
    std::vector<Block> blocks(kWave);
    for (uint32_t w0 = 0; w0 < triangles; w0 += kBlock * kWave) {
        const uint32_t nBlocks = std::min<uint32_t>(kWave, (triangles - w0 + kBlock - 1) / kBlock);
        arena.execute([&] {
            tbb::parallel_for(uint32_t(0), nBlocks, [&](uint32_t b) {
                EnableFlushToZero();
                Block &block = blocks[b];
                block = Block();
                const uint32_t t0 = w0 + b * kBlock, t1 = std::min(triangles, t0 + kBlock);
                for (uint32_t t = t0; t < t1; ++t) {
                    if (count[t] == 0 || reach[t] == 0) continue;
                    const Vec3 v0 = scene.Vertex(t, 0), e1 = scene.Vertex(t, 1) - v0,
                               e2 = scene.Vertex(t, 2) - v0;
                    const Vec3 n = scene.GeometricNormal(t);
                    Rng rng(seed ^ kShiftSalt, t), probes(seed ^ kPointProbeSalt, t);
                    const double sx = rng.UniformD(), sy = rng.UniformD();
                    for (uint32_t k = 1; k <= count[t]; ++k) {
                        double x = sx + k * kStepX, y = sy + k * kStepY;
                        x -= std::floor(x);
                        y -= std::floor(y);
                        float u, v;
                        SquareToTriangle(float(x), float(y), &u, &v);
                        if (AlphaCutout(scene, t, u, v)) {
                            ++block.masked;
                            continue;
                        }
                        const Vec3 p = v0 + e1 * u + e2 * v;
                        ++block.points;
                        for (uint8_t side : {uint8_t(1), uint8_t(2)}) {
                            if (!(reach[t] & side)) continue;
                            const Vec3 ns = side == 1 ? n : -n;
                            if (pointProbes > 0 &&
                                !PointReaches(scene, tracer, hits, p, ns, pointProbes, probes,
                                              &block.rays)) {
                                ++block.dropped;
                                continue;
                            }
                            block.records.push_back({p, ns});
                        }
                    }
                }
            });
        });
        for (uint32_t b = 0; b < nBlocks; ++b) {
            for (const SurfaceSample &r : blocks[b].records) put(r);
            stats.points += blocks[b].points;
            stats.maskedPoints += blocks[b].masked;
            stats.records += blocks[b].records.size();
            stats.pointProbeRays += blocks[b].rays;
            stats.droppedByPointProbes += blocks[b].dropped;
        }
    }
    if (!chunk.empty()) writer->WriteSampleChunk(chunk.data(), chunk.size());
    stats.seconds = NowSeconds() - start;
    return stats;
}

}  // namespace mg
