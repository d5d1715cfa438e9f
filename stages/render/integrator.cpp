#include "stages/render/integrator.h"

#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <atomic>
#include <cmath>
#include <mutex>

#include "stages/core/sampling.h"
#include "stages/core/stats.h"
#include "stages/render/emission_samples.h"
#include "stages/render/gather_directions.h"

namespace mg {

Rgb DirectIrradiance(const Scene &scene, const RayTracer &tracer, const LightDistribution &lights,
                     const Vec3 &p, const Vec3 &ng, const Vec3 &ns, Rng &rng, int lightSamples,
                     uint64_t *shadowRays, const DirectMis *mis, const float *square) {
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
            if (square)
                lights.SampleEmitterArea(square[2 * s], square[2 * s + 1], &a);
            else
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
                const float pLight = a.pdfArea * d2 / cosL;
                sum += a.radiance * (cosS * mis->LightFactor(lightSamples, pLight, wi));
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
constexpr uint64_t kEmissionStream = 0x656d697373696f6eull;

// The pixels rendered: the crop window when one is set, else the whole image.
struct PixelWindow {
    int x0, y0, x1, y1;  // x1, y1 exclusive
};
PixelWindow WindowOf(const RenderOptions &o) {
    if (!(o.crop[2] > o.crop[0] && o.crop[3] > o.crop[1])) return {0, 0, o.width, o.height};
    return {std::max(0, o.crop[0]), std::max(0, o.crop[1]), std::min(o.width, o.crop[2]),
            std::min(o.height, o.crop[3])};
}

// Render's result before the first pixel: every channel zero.
RenderResult BlankResult(int w, int h) {
    RenderResult out;
    out.width = w;
    out.height = h;
    out.rgb.assign(size_t(w) * h * 3, 0);
    out.direct.assign(size_t(w) * h * 3, 0);
    out.indirect.assign(size_t(w) * h * 3, 0);
    out.layer.assign(size_t(w) * h, 0);
    out.estimates.assign(size_t(w) * h, 0);
    out.fallbacks.assign(size_t(w) * h, 0);
    return out;
}

// What every rendering thread reads and none changes.
struct RenderInputs {
    const Scene &scene;
    const RayTracer &tracer;
    const LightDistribution &lights;
    const IrradianceLookup *lookup;
    const RenderOptions &o;
    CameraRays camera;
    std::vector<int> pixelStrata;  // GatherStrataColumns(spp): the camera samples' layout
    int M;                         // gather rays per camera hit
    float eps;                     // the scene's ray offset
    uint64_t seed, cameraStream;   // of this pass
    // Emission sampled apart (emission_samples.h): the pixels that do it (empty: none), the
    // layout of their o.emissionSamples camera rays and their stream in this pass.
    std::vector<uint8_t> emitterPixels;
    std::vector<int> emissionStrata;
    uint64_t emissionStream;
};

// One pixel's sums over its camera samples, and its lookups (its layer, estimates and
// fallbacks channels).
struct PixelSample {
    Rgb total, direct, indirect;
    LookupCounters lookups;
};

// A rendering thread's counts, added to the result when its rows are done.
struct ThreadTally {
    LookupCounters counters;
    uint64_t cameraRays = 0, gatherRays = 0, shadowRays = 0, pathRays = 0, nonFinite = 0,
             guidedPoints = 0, unguidedPoints = 0;
    void AddTo(RenderResult *out) const {
        out->counters.Add(counters);
        out->cameraRays += cameraRays;
        out->gatherRays += gatherRays;
        out->shadowRays += shadowRays;
        out->pathRays += pathRays;
        out->nonFinite += nonFinite;
        out->guidedPoints += guidedPoints;
        out->unguidedPoints += unguidedPoints;
    }
};

// A camera hit that gathers, and how its gather directions are distributed.
struct ShadingPoint {
    SurfacePoint surface;
    DirectMis gather;     // the gather directions' distribution (and MIS's view of it)
    bool guided = false;  // drawn from a guide table (weights cos / (pi p)), else by cosine
    // Direct light by MIS of the light samples with the gather rays, which then add the
    // emission they hit.
    bool mis = false;
};

// One rendering thread: the pixels it renders and its reusable buffers.
class PixelRenderer {
   public:
    explicit PixelRenderer(const RenderInputs &in)
        : in_(in), o_(in.o), strata_(in.M, in.o.spp), square_(2 * size_t(in.M)),
          areaSamples_(in.o.lightSamples > 0 && in.lights.HasEmissiveTriangles()),
          lightStrata_(std::max(in.o.lightSamples, 1), in.o.spp),
          lightSquare_(2 * size_t(std::max(in.o.lightSamples, 1))) {}

    // Rows [y0, y1) of the window; false when stopRequested ended them early.
    bool RenderRows(int y0, int y1, const PixelWindow &window, std::atomic<bool> *stopped,
                    const std::function<void(uint64_t)> &progressRows, RenderResult *out) {
        for (int y = y0; y != y1; ++y) {
            if (o_.stopRequested && (stopped->load() || o_.stopRequested())) {
                stopped->store(true);
                return false;
            }
            for (int x = window.x0; x < window.x1; ++x) {
                const size_t pixel = size_t(y) * o_.width + x;
                if (!o_.activePixels || (*o_.activePixels)[pixel]) RenderPixel(x, y, out);
            }
            if (progressRows) progressRows(1);
        }
        return true;
    }

    const ThreadTally &tally() const { return tally_; }

   private:
    void RenderPixel(int x, int y, RenderResult *out);
    void CameraSample(int x, int y, int s, Rng &rng, Rng &cameraRng, PixelSample *acc);
    void MapDirections(ShadingPoint *sp);
    Rgb GatherIrradiance(const ShadingPoint &sp, Rng &rng, Rgb *eDirect, LookupCounters *lookups);
    void AddEmissionFound(const ShadingPoint &sp, const Vec3 &dir, const RayHit &g,
                          const SurfacePoint &ys, Rgb *eDirect) const;
    Rgb GatherHitRadiance(const ShadingPoint &sp, int j, const RayHit &g, const SurfacePoint &ys,
                          Rng &rng, LookupCounters *lookups);
    void WritePixel(size_t pixel, const PixelSample &acc, RenderResult *out) const;

    const RenderInputs &in_;
    const RenderOptions &o_;
    ThreadTally tally_;
    PixelGatherStrata strata_;
    std::vector<float> square_;  // one camera sample's 2 M points of the unit square
    // The emissive-area light samples, stratified over the pixel as the gathers are (only
    // where there are some: scenes lit by punctual lights draw what they did).
    bool areaSamples_;
    PixelGatherStrata lightStrata_;
    std::vector<float> lightSquare_;  // one camera sample's light points
    GatherRays rays_;            // one camera sample's gather directions
    // The guide table of the pixel's last camera sample, its anchor (-2: none yet) and normal.
    LocalGuide table_;
    int64_t tableAnchor_ = -2;
    Vec3 tableNormal_;
    bool tableValid_ = false;
    bool emissionApart_ = false;  // this pixel's emission is sampled apart (RenderPixel)
};

void PixelRenderer::RenderPixel(int x, int y, RenderResult *out) {
    const size_t pixel = size_t(y) * o_.width + x;
    // The camera samples' positions come from their own stream, so that renders differing only
    // in M, mode or gather sampling share them.
    Rng rng(in_.seed, pixel), cameraRng(in_.cameraStream, pixel);
    strata_.Shuffle(rng);
    if (areaSamples_) lightStrata_.Shuffle(rng);
    tableAnchor_ = -2;
    tableNormal_ = Vec3();
    tableValid_ = false;
    PixelSample acc;
    // Emission apart: its own samples, and none from the shaded ones.
    emissionApart_ = !in_.emitterPixels.empty() && in_.emitterPixels[pixel];
    if (emissionApart_) {
        Rng emissionRng(in_.emissionStream, pixel);
        acc.total += PixelEmission(in_.scene, in_.tracer, in_.camera, in_.emissionStrata,
                                   o_.emissionSamples, x, y, emissionRng) *
                     float(o_.spp);
    }
    for (int s = 0; s < o_.spp; ++s) CameraSample(x, y, s, rng, cameraRng, &acc);
    WritePixel(pixel, acc, out);
    tally_.counters.Add(acc.lookups);
}

// Camera sample s of pixel (x, y): emitted, direct and indirect light at its hit.
void PixelRenderer::CameraSample(int x, int y, int s, Rng &rng, Rng &cameraRng, PixelSample *acc) {
    float jx = cameraRng.Uniform(), jy = cameraRng.Uniform(), sx, sy;
    PixelSamplePosition(o_.spp, in_.pixelStrata, s, jx, jy, &sx, &sy);
    const Camera &cam = in_.scene.camera;
    const Vec3 dir = in_.camera.Direction(x + sx, y + sy);
    RayHit hit;
    ++tally_.cameraRays;
    if (!in_.tracer.Intersect(cam.position, dir, 0.0f, INFINITY, &hit)) return;
    ShadingPoint sp;
    sp.surface =
        MakeSurfacePoint(in_.scene, hit.triangle, hit.u, hit.v, dir, cam.position + dir * hit.t);
    const SurfacePoint &p = sp.surface;
    const Rgb le = emissionApart_ ? Rgb(0, 0, 0) : p.emission;
    if (MaxComponent(p.albedo) <= 0) {
        acc->total += le;
        return;
    }
    // With MIS the light samples are weighted against the gather directions, so they are drawn
    // after them (off: before, as always).
    sp.mis = o_.directMis && in_.lights.HasEmissiveTriangles();
    Rgb eDirect(0, 0, 0);
    const float *lightSquare = nullptr;
    if (areaSamples_) {
        lightStrata_.Points(s, rng, lightSquare_.data());
        lightSquare = lightSquare_.data();
    }
    if (!sp.mis)
        eDirect = DirectIrradiance(in_.scene, in_.tracer, in_.lights, p.p, p.ng, p.ns, rng,
                                   o_.lightSamples, &tally_.shadowRays, nullptr, lightSquare);
    strata_.Points(s, rng, square_.data());
    MapDirections(&sp);
    if (sp.mis)
        eDirect = DirectIrradiance(in_.scene, in_.tracer, in_.lights, p.p, p.ng, p.ns, rng,
                                   o_.lightSamples, &tally_.shadowRays, &sp.gather, lightSquare);
    const Rgb eIndirect = GatherIrradiance(sp, rng, &eDirect, &acc->lookups);
    const Rgb direct = p.albedo * eDirect / kPi, indirect = p.albedo * eIndirect / kPi;
    if (!IsFinite(direct) || !IsFinite(indirect) || !IsFinite(le)) {
        ++tally_.nonFinite;
        return;
    }
    acc->direct += direct;
    acc->indirect += indirect;
    acc->total += le + direct + indirect;
}

// The shading point's gather directions into rays_, from the points in square_: guided when
// the guide has a table there. One table serves a pixel's camera samples that find the same
// anchor with the same normal (it is built at the first one's point).
void PixelRenderer::MapDirections(ShadingPoint *sp) {
    const SurfacePoint &p = sp->surface;
    if (o_.guide) {
        const int64_t anchor = o_.guide->Anchor(p.p, p.ns);
        if (anchor != tableAnchor_ || !(Dot(p.ns, tableNormal_) > 0.999f)) {
            tableValid_ = o_.guide->Table(anchor, p.p, p.ns, &table_);
            tableAnchor_ = anchor;
            tableNormal_ = p.ns;
        }
        sp->guided = tableValid_;
        ++(sp->guided ? tally_.guidedPoints : tally_.unguidedPoints);
    }
    DirectMis &d = sp->gather;
    d.n = p.ns;
    d.guide = sp->guided ? &table_.dist : nullptr;
    d.mix = sp->guided ? table_.mix : 0.0f;
    d.gatherRays = in_.M;
    MapGatherDirections(p.ns, d.guide, d.mix, square_.data(), in_.M, &rays_);
}

// Final gathering: E = 1/M * sum L_j cos_j / p_j = pi/M * sum L_j w_j with
// w_j = cos_j / (pi p_j), 1 for cosine-weighted rays. With MIS the emission the rays find is
// added to *eDirect.
Rgb PixelRenderer::GatherIrradiance(const ShadingPoint &sp, Rng &rng, Rgb *eDirect,
                                    LookupCounters *lookups) {
    const SurfacePoint &p = sp.surface;
    const std::vector<Vec3> &dirs = rays_.dirs;
    Vec3d sumL;
    const Vec3 org = p.p + p.ng * in_.eps;
    for (int j = 0; j < in_.M; ++j) {
        // Below the true surface, or outside the shading hemisphere.
        if (Dot(dirs[j], p.ng) <= 0 || !(rays_.weight[j] > 0)) continue;
        RayHit g;
        ++tally_.gatherRays;
        if (!in_.tracer.Intersect(org, dirs[j], 0.0f, INFINITY, &g)) continue;
        const SurfacePoint ys =
            MakeSurfacePoint(in_.scene, g.triangle, g.u, g.v, dirs[j], org + dirs[j] * g.t);
        if (sp.mis && MaxComponent(ys.emission) > 0) AddEmissionFound(sp, dirs[j], g, ys, eDirect);
        if (MaxComponent(ys.albedo) <= 0) continue;
        const Rgb l = GatherHitRadiance(sp, j, g, ys, rng, lookups);
        if (!IsFinite(l)) {
            ++tally_.nonFinite;
            continue;
        }
        sumL += sp.guided ? Vec3d(l) * double(rays_.weight[j]) : Vec3d(l);
    }
    return Rgb(sumL * (kPiD / in_.M));
}

// The emitter a gather ray found, weighted against the light samples:
// f / (M p_gather) times the gather rays' MIS weight (direct_mis.h).
void PixelRenderer::AddEmissionFound(const ShadingPoint &sp, const Vec3 &dir, const RayHit &g,
                                     const SurfacePoint &ys, Rgb *eDirect) const {
    const float pLight = in_.lights.EmitterPdfSolidAngle(g.triangle, ys.ng, dir, g.t);
    const float cosS = Dot(sp.surface.ns, dir);
    if (cosS > 0)
        *eDirect +=
            ys.emission * (cosS * sp.gather.GatherFactor(o_.lightSamples, pLight, dir));
}

// Radiance leaving gather hit ys (of ray j) toward the shading point: path traced, or the
// albedo times the lookup's irradiance.
Rgb PixelRenderer::GatherHitRadiance(const ShadingPoint &sp, int j, const RayHit &g,
                                     const SurfacePoint &ys, Rng &rng, LookupCounters *lookups) {
    if (o_.mode == GatherMode::kPath)
        return PathRadiance(in_.scene, in_.tracer, in_.lights, ys, rng, o_, &tally_.shadowRays,
                            &tally_.pathRays);
    // The footprint follows the density: cosTheta carries pi p.
    const float cosTheta = o_.footprintFollowsPdf ? rays_.equivalentCos[j] : rays_.cosTheta[j];
    const LookupResult found =
        in_.lookup->Irradiance(GatherHit{ys.p, ys.ng, rays_.dirs[j], g.t, cosTheta, sp.surface.ng});
    if (o_.afterLookup) o_.afterLookup();
    lookups->Add(found);
    return ys.albedo * found.irradiance / kPi;
}

// The pixel's mean over its camera samples, and its lookups' means.
void PixelRenderer::WritePixel(size_t pixel, const PixelSample &acc, RenderResult *out) const {
    const float inv = 1.0f / o_.spp;
    for (int c = 0; c < 3; ++c) {
        out->rgb[3 * pixel + c] = acc.total[c] * inv;
        out->direct[3 * pixel + c] = acc.direct[c] * inv;
        out->indirect[3 * pixel + c] = acc.indirect[c] * inv;
    }
    const LookupCounters &l = acc.lookups;
    out->layer[pixel] = l.lookups ? float(l.layerSum / l.lookups) : 0;
    out->estimates[pixel] = l.lookups ? float(double(l.estimatesAveraged) / l.lookups) : 0;
    out->fallbacks[pixel] = float(l.fallbacks);
}

}  // namespace

uint64_t PlanGuide(const Scene &scene, const RayTracer &tracer, GatherGuide *guide,
                   const RenderOptions &o) {
    const PixelWindow window = WindowOf(o);
    const Camera &cam = scene.camera;
    const CameraRays cameraRays(cam, o.width, o.height);
    const double perHit = double(std::max(1, o.spp)) * std::max(1, o.gatherSamples);
    std::vector<double> usage(guide->anchors(), 0.0);
    std::mutex merge;
    tbb::task_arena arena(o.threads > 0 ? o.threads : tbb::task_arena::automatic);
    arena.execute([&] {
        tbb::parallel_for(
            tbb::blocked_range<int>(window.y0, window.y1, 8),
            [&](const tbb::blocked_range<int> &rows) {
                EnableFlushToZero();
                std::vector<std::pair<int64_t, double>> found;
                for (int y = rows.begin(); y != rows.end(); ++y)
                    for (int x = window.x0; x < window.x1; ++x) {
                        const Vec3 dir = cameraRays.Direction(x + 0.5f, y + 0.5f);
                        RayHit hit;
                        if (!tracer.Intersect(cam.position, dir, 0.0f, INFINITY, &hit)) continue;
                        const SurfacePoint sp = MakeSurfacePoint(scene, hit.triangle, hit.u, hit.v,
                                                                 dir, cam.position + dir * hit.t);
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
    const double start = NowSeconds();
    RenderResult out = BlankResult(o.width, o.height);
    const PixelWindow window = WindowOf(o);
    const RenderInputs in{scene,
                          tracer,
                          lights,
                          lookup,
                          o,
                          CameraRays(scene.camera, o.width, o.height),
                          GatherStrataColumns(o.spp),
                          std::max(1, o.gatherSamples),
                          scene.RayEpsilon(),
                          PassSeed(o.seed, o.pass),
                          MixBits(PassSeed(o.cameraSeed, o.pass) ^ kCameraStream),
                          o.emissionSamples > 0
                              ? EmitterPixels(scene, tracer, o.width, o.height, window.x0,
                                              window.y0, window.x1, window.y1, o.threads)
                              : std::vector<uint8_t>(),
                          GatherStrataColumns(std::max(1, o.emissionSamples)),
                          MixBits(PassSeed(o.cameraSeed, o.pass) ^ kEmissionStream)};
    // Rows are handed out one at a time; each thread merges its tallies when its rows are done.
    std::atomic<bool> stopped{false};
    std::mutex merge;
    tbb::task_arena arena(o.threads > 0 ? o.threads : tbb::task_arena::automatic);
    arena.execute([&] {
        tbb::parallel_for(tbb::blocked_range<int>(window.y0, window.y1, 1),
                          [&](const tbb::blocked_range<int> &rows) {
                              EnableFlushToZero();
                              PixelRenderer renderer(in);
                              renderer.RenderRows(rows.begin(), rows.end(), window, &stopped,
                                                  progressRows, &out);
                              std::lock_guard<std::mutex> lock(merge);
                              renderer.tally().AddTo(&out);
                          });
    });
    out.seconds = NowSeconds() - start;
    out.complete = !stopped.load();
    return out;
}

}  // namespace mg
