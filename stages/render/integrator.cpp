#include "stages/render/integrator.h"

#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <atomic>
#include <cmath>
#include <mutex>

#include "stages/core/sampling.h"
#include "stages/core/stats.h"
#include "stages/render/gather_directions.h"

namespace mg {

Rgb DirectIrradiance(const Scene &scene, const RayTracer &tracer, const LightDistribution &lights,
                     const Vec3 &p, const Vec3 &ng, const Vec3 &ns, Rng &rng, int lightSamples,
                     uint64_t *shadowRays, const DirectMis *mis) {
    const float eps = scene.RayEpsilon();
    const Vec3 org = p + ng * eps;
    Rgb e(0, 0, 0);
    for (const PunctualLight &l : scene.lights) {
        Vec3 toLight = l.position - org;
        float d2 = LengthSquared(toLight);
        if (!(d2 > 0)) continue;
        float d = std::sqrt(d2);
        Vec3 wi = toLight / d;
        float cosS = Dot(ns, wi);
        if (cosS <= 0 || Dot(ng, wi) <= 0) continue;
        float falloff = l.type == LightType::kSpot ? l.SpotFalloff(Dot(-wi, l.direction)) : 1.0f;
        if (falloff <= 0) continue;
        ++*shadowRays;
        if (tracer.Occluded(org, wi, 0.0f, d * (1 - 1e-5f))) continue;
        e += l.intensity * (falloff * cosS / d2);
    }
    if (lights.HasEmissiveTriangles() && lightSamples > 0) {
        Rgb sum(0, 0, 0);
        for (int s = 0; s < lightSamples; ++s) {
            LightDistribution::AreaSample a;
            lights.SampleEmitterArea(rng.Uniform(), rng.Uniform(), rng.Uniform(), &a);
            Vec3 toLight = a.point - org;
            float d2 = LengthSquared(toLight);
            if (!(d2 > 0)) continue;
            float d = std::sqrt(d2);
            Vec3 wi = toLight / d;
            float cosS = Dot(ns, wi), cosL = -Dot(a.normal, wi);
            const Material &m = scene.materials[scene.triangleMaterial[a.triangle]];
            if (m.doubleSided) cosL = std::fabs(cosL);
            if (cosS <= 0 || cosL <= 0 || Dot(ng, wi) <= 0) continue;
            ++*shadowRays;
            // Stop short of the emitter itself (its offset scales with the scene).
            if (tracer.Occluded(org, wi, 0.0f, d - 2 * eps)) continue;
            if (mis) {
                // f / p_light x n p_light / (n p_light + M p_gather).
                const float pLight = a.pdfArea * d2 / cosL;
                sum += a.radiance * (cosS * float(lightSamples) /
                                     mis->BalanceDenominator(lightSamples, pLight, wi));
            } else {
                sum += a.radiance * (cosS * cosL / (d2 * a.pdfArea));
            }
        }
        e += sum / float(lightSamples);
    }
    return e;
}

// Radiance leaving the gather hit toward the shading point by path tracing: the unbiased
// reference. Emission is not added at the hits: next-event estimation counts it.
Rgb PathRadiance(const Scene &scene, const RayTracer &tracer, const LightDistribution &lights,
                 SurfacePoint y, Rng &rng, const RenderOptions &o, uint64_t *shadowRays,
                 uint64_t *pathRays) {
    Rgb radiance(0, 0, 0), throughput(1, 1, 1);
    const float eps = scene.RayEpsilon();
    for (int depth = 0; depth < o.maxDepth; ++depth) {
        Rgb e = DirectIrradiance(scene, tracer, lights, y.p, y.ng, y.ns, rng, o.lightSamples,
                                 shadowRays);
        radiance += throughput * y.albedo * e / kPi;
        // Russian roulette on the albedo: with cosine sampling the estimate of
        // rho/pi * integral(L cos) is rho * L(next).
        float q = std::min(MaxComponent(y.albedo), 1.0f);
        if (!(q > 0) || rng.Uniform() >= q) break;
        throughput = throughput * y.albedo / q;
        Vec3 t1, t2;
        OrthonormalBasis(y.ns, &t1, &t2);
        Vec3 dir = ToWorld(CosineHemisphere(rng.Uniform(), rng.Uniform()), t1, t2, y.ns);
        if (Dot(dir, y.ng) <= 0) break;
        RayHit hit;
        ++*pathRays;
        if (!tracer.Intersect(y.p + y.ng * eps, dir, 0.0f, INFINITY, &hit)) break;
        y = MakeSurfacePoint(scene, hit.triangle, hit.u, hit.v, dir,
                             y.p + y.ng * eps + dir * hit.t);
    }
    return radiance;
}

namespace {

constexpr uint64_t kCameraStream = 0x63616d6572617321ull;

struct PixelSample {
    Rgb total, direct, indirect;
    double layerSum = 0;
    uint64_t lookups = 0, estimates = 0, fallbacks = 0;
};

}  // namespace

uint64_t PlanGuide(const Scene &scene, const RayTracer &tracer, GatherGuide *guide,
                   const RenderOptions &o) {
    const int w = o.width, h = o.height;
    int x0 = 0, y0 = 0, x1 = w, y1 = h;
    if (o.crop[2] > o.crop[0] && o.crop[3] > o.crop[1]) {
        x0 = std::max(0, o.crop[0]);
        y0 = std::max(0, o.crop[1]);
        x1 = std::min(w, o.crop[2]);
        y1 = std::min(h, o.crop[3]);
    }
    const Camera &cam = scene.camera;
    const CameraRays cameraRays(cam, w, h);
    const double perHit = double(std::max(1, o.spp)) * std::max(1, o.gatherSamples);
    std::vector<double> usage(guide->anchors(), 0.0);
    std::mutex merge;
    tbb::task_arena arena(o.threads > 0 ? o.threads : tbb::task_arena::automatic);
    arena.execute([&] {
        tbb::parallel_for(tbb::blocked_range<int>(y0, y1, 8), [&](const tbb::blocked_range<int> &rows) {
            EnableFlushToZero();
            std::vector<std::pair<int64_t, double>> found;
            for (int y = rows.begin(); y != rows.end(); ++y)
                for (int x = x0; x < x1; ++x) {
                    const Vec3 dir = cameraRays.Direction(x + 0.5f, y + 0.5f);
                    RayHit hit;
                    if (!tracer.Intersect(cam.position, dir, 0.0f, INFINITY, &hit)) continue;
                    const SurfacePoint sp = MakeSurfacePoint(scene, hit.triangle, hit.u, hit.v, dir,
                                                             cam.position + dir * hit.t);
                    if (MaxComponent(sp.albedo) <= 0) continue;
                    const int64_t a = guide->Anchor(sp.p, sp.ns);
                    if (a >= 0) found.push_back({a, perHit});
                }
            // Sums of whole numbers of rays: exact in double, so the order does not matter.
            std::lock_guard<std::mutex> lock(merge);
            for (const auto &f : found) usage[size_t(f.first)] += f.second;
        });
    });
    guide->Plan(usage);
    uint64_t planned = 0;
    for (double u : usage) planned += u > 0;
    return planned;
}

RenderResult Render(const Scene &scene, const RayTracer &tracer, const LightDistribution &lights,
                    const IrradianceLookup *lookup, const RenderOptions &o,
                    const std::function<void(uint64_t)> &progressRows) {
    double start = NowSeconds();
    RenderResult out;
    const int w = o.width, h = o.height;
    out.width = w;
    out.height = h;
    out.rgb.assign(size_t(w) * h * 3, 0);
    out.direct.assign(size_t(w) * h * 3, 0);
    out.indirect.assign(size_t(w) * h * 3, 0);
    out.layer.assign(size_t(w) * h, 0);
    out.estimates.assign(size_t(w) * h, 0);
    out.fallbacks.assign(size_t(w) * h, 0);
    int x0 = 0, y0 = 0, x1 = w, y1 = h;
    if (o.crop[2] > o.crop[0] && o.crop[3] > o.crop[1]) {
        x0 = std::max(0, o.crop[0]);
        y0 = std::max(0, o.crop[1]);
        x1 = std::min(w, o.crop[2]);
        y1 = std::min(h, o.crop[3]);
    }
    const Camera &cam = scene.camera;
    const CameraRays camera(cam, w, h);
    const float eps = scene.RayEpsilon();
    const std::vector<int> pixelStrata = GatherStrataColumns(o.spp);
    const int M = std::max(1, o.gatherSamples);
    const uint64_t seed = PassSeed(o.seed, o.pass),
                   cameraStream = MixBits(PassSeed(o.cameraSeed, o.pass) ^ kCameraStream);
    std::atomic<bool> stopped{false};
    std::mutex merge;
    tbb::task_arena arena(o.threads > 0 ? o.threads : tbb::task_arena::automatic);
    arena.execute([&] {
        tbb::parallel_for(
            tbb::blocked_range<int>(y0, y1, 1), [&](const tbb::blocked_range<int> &rows) {
                EnableFlushToZero();
                LookupCounters counters;
                uint64_t cameraRays = 0, gatherRays = 0, shadowRays = 0, pathRays = 0,
                         nonFinite = 0, guidedPoints = 0, unguidedPoints = 0;
                PixelGatherStrata strata(M, o.spp);
                std::vector<float> square(2 * size_t(M));
                GatherRays rays;
                LocalGuide local;
                for (int y = rows.begin(); y != rows.end(); ++y) {
                    if (o.stopRequested && (stopped.load() || o.stopRequested())) {
                        stopped.store(true);
                        break;
                    }
                    for (int x = x0; x < x1; ++x) {
                        const size_t pixel = size_t(y) * w + x;
                        if (o.activePixels && !(*o.activePixels)[pixel]) continue;
                        // The camera samples' positions come from their own stream, so that
                        // renders differing only in M, mode or gather sampling share them.
                        Rng rng(seed, pixel), cameraRng(cameraStream, pixel);
                        strata.Shuffle(rng);
                        PixelSample acc;
                        int64_t localAnchor = -2;
                        Vec3 localNormal;
                        bool localValid = false;
                        for (int s = 0; s < o.spp; ++s) {
                            float jx = cameraRng.Uniform(), jy = cameraRng.Uniform(), sx, sy;
                            PixelSamplePosition(o.spp, pixelStrata, s, jx, jy, &sx, &sy);
                            const Vec3 dir = camera.Direction(x + sx, y + sy);
                            RayHit hit;
                            ++cameraRays;
                            if (!tracer.Intersect(cam.position, dir, 0.0f, INFINITY, &hit))
                                continue;
                            SurfacePoint sp = MakeSurfacePoint(scene, hit.triangle, hit.u, hit.v,
                                                               dir, cam.position + dir * hit.t);
                            Rgb le = sp.emission;
                            if (MaxComponent(sp.albedo) <= 0) {
                                acc.total += le;
                                continue;
                            }
                            // With MIS the light samples are weighted against the gather
                            // directions, so they are drawn after them (off: before, as always).
                            const bool mis = o.directMis && lights.HasEmissiveTriangles();
                            Rgb eDirect(0, 0, 0);
                            if (!mis)
                                eDirect = DirectIrradiance(scene, tracer, lights, sp.p, sp.ng,
                                                           sp.ns, rng, o.lightSamples, &shadowRays);
                            // Final gathering: E = 1/M * sum L_j cos_j / p_j = pi/M * sum L_j w_j
                            // with w_j = cos_j / (pi p_j), 1 for cosine-weighted rays.
                            strata.Points(s, rng, square.data());
                            // One table serves a pixel's camera samples that find the same
                            // anchor with the same normal (it is built at the first one's point).
                            bool guided = false;
                            if (o.guide) {
                                const int64_t anchor = o.guide->Anchor(sp.p, sp.ns);
                                if (anchor != localAnchor || !(Dot(sp.ns, localNormal) > 0.999f)) {
                                    localValid = o.guide->Table(anchor, sp.p, sp.ns, &local);
                                    localAnchor = anchor;
                                    localNormal = sp.ns;
                                }
                                guided = localValid;
                            }
                            if (o.guide) ++(guided ? guidedPoints : unguidedPoints);
                            // The gather directions' distribution (and MIS's view of it).
                            DirectMis directMis;
                            directMis.n = sp.ns;
                            directMis.guide = guided ? &local.dist : nullptr;
                            directMis.mix = guided ? local.mix : 0.0f;
                            directMis.gatherRays = M;
                            MapGatherDirections(sp.ns, directMis.guide, directMis.mix,
                                                square.data(), M, &rays);
                            if (mis) {
                                eDirect = DirectIrradiance(scene, tracer, lights, sp.p, sp.ng,
                                                           sp.ns, rng, o.lightSamples, &shadowRays,
                                                           &directMis);
                            }
                            const std::vector<Vec3> &dirs = rays.dirs;
                            Vec3d sumL;
                            const Vec3 org = sp.p + sp.ng * eps;
                            for (int j = 0; j < M; ++j) {
                                // Below the true surface, or outside the shading hemisphere.
                                if (Dot(dirs[j], sp.ng) <= 0 || !(rays.weight[j] > 0)) continue;
                                RayHit g;
                                ++gatherRays;
                                if (!tracer.Intersect(org, dirs[j], 0.0f, INFINITY, &g)) continue;
                                Vec3 yp = org + dirs[j] * g.t;
                                SurfacePoint ys =
                                    MakeSurfacePoint(scene, g.triangle, g.u, g.v, dirs[j], yp);
                                if (mis && MaxComponent(ys.emission) > 0) {
                                    // The emitter this ray found, weighted against the light
                                    // samples: f / (n p_light + M p_gather) (DirectIrradiance).
                                    const float cosL = std::fabs(Dot(ys.ng, dirs[j])),
                                                pLight = lights.EmitterPdfArea(g.triangle) *
                                                         g.t * g.t / std::max(cosL, 1e-8f);
                                    const float cosS = Dot(sp.ns, dirs[j]);
                                    if (cosS > 0)
                                        eDirect += ys.emission *
                                                   (cosS / directMis.BalanceDenominator(
                                                               o.lightSamples, pLight, dirs[j]));
                                }
                                if (MaxComponent(ys.albedo) <= 0) continue;
                                Rgb l;
                                if (o.mode == GatherMode::kPath) {
                                    l = PathRadiance(scene, tracer, lights, ys, rng, o, &shadowRays,
                                                     &pathRays);
                                } else {
                                    uint64_t before = counters.estimatesAveraged,
                                             fb = counters.fallbacks;
                                    double layerBefore = counters.layerSum;
                                    // The footprint follows the density: cosTheta carries pi p.
                                    GatherHit gh{ys.p, ys.ng, dirs[j], g.t,
                                                 o.footprintFollowsPdf ? rays.equivalentCos[j]
                                                                       : rays.cosTheta[j],
                                                 sp.ng};
                                    l = ys.albedo * lookup->Irradiance(gh, &counters) / kPi;
                                    if (o.afterLookup) o.afterLookup();
                                    acc.estimates += counters.estimatesAveraged - before;
                                    acc.fallbacks += counters.fallbacks - fb;
                                    acc.layerSum += counters.layerSum - layerBefore;
                                    ++acc.lookups;
                                }
                                if (!IsFinite(l)) {
                                    ++nonFinite;
                                    continue;
                                }
                                if (guided)
                                    sumL += Vec3d(l) * double(rays.weight[j]);
                                else
                                    sumL += Vec3d(l);
                            }
                            Rgb eIndirect = Rgb(sumL * (kPiD / M));
                            Rgb direct = sp.albedo * eDirect / kPi,
                                indirect = sp.albedo * eIndirect / kPi;
                            if (!IsFinite(direct) || !IsFinite(indirect) || !IsFinite(le)) {
                                ++nonFinite;
                                continue;
                            }
                            acc.direct += direct;
                            acc.indirect += indirect;
                            acc.total += le + direct + indirect;
                        }
                        const float inv = 1.0f / o.spp;
                        for (int c = 0; c < 3; ++c) {
                            out.rgb[3 * pixel + c] = acc.total[c] * inv;
                            out.direct[3 * pixel + c] = acc.direct[c] * inv;
                            out.indirect[3 * pixel + c] = acc.indirect[c] * inv;
                        }
                        out.layer[pixel] = acc.lookups ? float(acc.layerSum / acc.lookups) : 0;
                        out.estimates[pixel] =
                            acc.lookups ? float(double(acc.estimates) / acc.lookups) : 0;
                        out.fallbacks[pixel] = float(acc.fallbacks);
                    }
                    if (progressRows) progressRows(1);
                }
                std::lock_guard<std::mutex> lock(merge);
                out.counters.Add(counters);
                out.cameraRays += cameraRays;
                out.gatherRays += gatherRays;
                out.shadowRays += shadowRays;
                out.pathRays += pathRays;
                out.nonFinite += nonFinite;
                out.guidedPoints += guidedPoints;
                out.unguidedPoints += unguidedPoints;
            });
    });
    out.seconds = NowSeconds() - start;
    out.complete = !stopped.load();
    return out;
}

}  // namespace mg
