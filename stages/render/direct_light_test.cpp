// The emissive-area light samples of a pixel stratified as one set (DirectIrradiance with
// PixelGatherStrata's points): the same mean as independent samples, the closed-form
// irradiance under an unoccluded square emitter (Lambert's polygon formula), and a measured
// cut in the pixel's variance, also where an occluder casts a penumbra. And their MIS with the
// gather rays (direct_mis.h): the closed form kept, and no noise added where the light samples
// are the better technique.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <vector>

#include "stages/core/rng.h"
#include "stages/lights/light_distribution.h"
#include "stages/core/sampling.h"
#include "stages/render/direct_mis.h"
#include "stages/render/gather_directions.h"
#include "stages/render/integrator.h"
#include "stages/scene/ray_tracer.h"
#include "tests/support/test_scenes.h"

namespace mg {
namespace {

constexpr float kHeight = 1.0f, kHalf = 0.5f;  // the emitter: a 1 × 1 square at y = 1
constexpr double kRadiance = 2.0;

// Irradiance at p (normal +y) from the emitter's polygon, radiance kRadiance:
// E = L/2 |Σ_i angle(v_i, v_i+1) · n·unit(v_i × v_i+1)| (Lambert).
double ClosedFormIrradiance(const Vec3 &p) {
    const double corners[4][3] = {{-kHalf, kHeight, -kHalf}, {kHalf, kHeight, -kHalf},
                                  {kHalf, kHeight, kHalf}, {-kHalf, kHeight, kHalf}};
    double sum = 0;
    for (int i = 0; i < 4; ++i) {
        const double *a = corners[i], *b = corners[(i + 1) % 4];
        const double u[3] = {a[0] - p.x, a[1] - p.y, a[2] - p.z},
                     v[3] = {b[0] - p.x, b[1] - p.y, b[2] - p.z};
        const double lu = std::sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2]),
                     lv = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
        const double c[3] = {u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2],
                             u[0] * v[1] - u[1] * v[0]};
        const double lc = std::sqrt(c[0] * c[0] + c[1] * c[1] + c[2] * c[2]);
        const double angle = std::acos((u[0] * v[0] + u[1] * v[1] + u[2] * v[2]) / (lu * lv));
        sum += angle * c[1] / lc;
    }
    return kRadiance / 2 * std::fabs(sum);
}

struct PixelStats {
    double mean = 0, variance = 0;
};

// The mean and sample variance of `trials` pixels, pixel(rng) drawing each from its own stream.
template <typename F>
PixelStats OverPixels(int trials, uint64_t seed, F &&pixel) {
    double sum = 0, sum2 = 0;
    for (int t = 0; t < trials; ++t) {
        Rng rng(seed, uint64_t(t));
        const double v = pixel(rng);
        sum += v;
        sum2 += v * v;
    }
    PixelStats out;
    out.mean = sum / trials;
    out.variance = (sum2 / trials - out.mean * out.mean) * trials / (trials - 1);
    return out;
}

// `trials` pixels of spp camera samples at p, each sample with `lightSamples` area samples:
// stratified over the pixel (a new shuffle per pixel) or independent.
PixelStats Pixels(const Scene &scene, const Vec3 &p, int spp, int lightSamples, bool stratified,
                  int trials) {
    RayTracer tracer(scene);
    LightDistribution lights(scene);
    PixelGatherStrata strata(lightSamples, spp);
    std::vector<float> square(2 * size_t(lightSamples));
    const Vec3 n(0, 1, 0);
    uint64_t rays = 0;
    return OverPixels(trials, 7, [&](Rng &rng) {
        strata.Shuffle(rng);
        double pixel = 0;
        for (int s = 0; s < spp; ++s) {
            strata.Points(s, rng, square.data());
            pixel += DirectIrradiance(scene, tracer, lights, p, n, n, rng, lightSamples, &rays,
                                      nullptr, stratified ? square.data() : nullptr)
                         .x;
        }
        return pixel / spp;
    });
}

Scene Emitter(bool occluder) {
    Scene s;
    const float L = float(kRadiance);
    // Facing down (Cross(u, v) = −y).
    testing::AddQuad(&s, {0, kHeight, 0}, {kHalf, 0, 0}, {0, 0, kHalf}, Rgb(0, 0, 0),
                     Rgb(L, L, L));
    // A blocker half way up, its edge under the emitter's middle: a penumbra at the origin.
    if (occluder)
        testing::AddQuad(&s, {-0.25f, 0.5f, 0}, {0.25f, 0, 0}, {0, 0, 0.5f}, Rgb(0.5f, 0.5f, 0.5f),
                         Rgb(0, 0, 0));
    testing::FinishScene(&s);
    return s;
}

TEST(StratifiedLightSamples, KeepTheClosedFormAndCutThePixelVariance) {
    const Scene scene = Emitter(false);
    for (const Vec3 &p : {Vec3(0, 0, 0), Vec3(0.4f, 0, 0.2f), Vec3(1.2f, 0, -0.3f)}) {
        const double want = ClosedFormIrradiance(p);
        const PixelStats strat = Pixels(scene, p, 16, 4, true, 4000),
                         indep = Pixels(scene, p, 16, 4, false, 4000);
        const double seS = std::sqrt(strat.variance / 4000), seI = std::sqrt(indep.variance / 4000);
        std::printf("p (%.1f, %.1f): closed form %.6f, stratified %.6f (se %.2g), independent "
                    "%.6f (se %.2g), variance ratio %.1f\n",
                    p.x, p.z, want, strat.mean, seS, indep.mean, seI,
                    indep.variance / strat.variance);
        EXPECT_NEAR(strat.mean, want, 4 * seS + 1e-4 * want);
        EXPECT_NEAR(indep.mean, want, 4 * seI + 1e-4 * want);
        // Measured 5.9 (under the centre), 21.7 and 26.2: 64 stratified points over the square.
        EXPECT_GT(indep.variance, 3 * strat.variance);
    }
}

TEST(StratifiedLightSamples, SameMeanAndLessVarianceInAPenumbra) {
    const Scene scene = Emitter(true);
    const Vec3 p(0, 0, 0);
    const PixelStats strat = Pixels(scene, p, 16, 4, true, 4000),
                     indep = Pixels(scene, p, 16, 4, false, 4000);
    const double se = std::sqrt(strat.variance / 4000 + indep.variance / 4000);
    std::printf("penumbra: stratified %.6f, independent %.6f (se of the difference %.2g), "
                "unoccluded %.6f, variance ratio %.1f\n",
                strat.mean, indep.mean, se, ClosedFormIrradiance(p),
                indep.variance / strat.variance);
    EXPECT_NEAR(strat.mean, indep.mean, 4 * se);
    EXPECT_LT(strat.mean, 0.9 * ClosedFormIrradiance(p));  // the blocker does block
    EXPECT_GT(indep.variance, 4 * strat.variance);  // measured 12.5
}

// Direct light at p (normal +y) by MIS: n stratified light samples weighted against M cosine
// gather rays, which add the emission they find with the complementary weight, as the renderer
// does (PixelRenderer::AddEmissionFound). `balance` weighs both by the balance heuristic
// instead (1 / (n p_l + M p_g)), the renderer's rule before the power heuristic.
PixelStats MisPixels(const Scene &scene, const Vec3 &p, int spp, int lightSamples, int M,
                     bool balance, int trials) {
    RayTracer tracer(scene);
    LightDistribution lights(scene);
    PixelGatherStrata strata(lightSamples, spp);
    std::vector<float> square(2 * size_t(lightSamples));
    const Vec3 n(0, 1, 0);
    Vec3 t1, t2;
    OrthonormalBasis(n, &t1, &t2);
    DirectMis mis;
    mis.n = n;
    mis.gatherRays = M;
    const Vec3 o = p + n * scene.RayEpsilon();
    uint64_t rays = 0;
    return OverPixels(trials, 11, [&](Rng &rng) {
        strata.Shuffle(rng);
        double pixel = 0;
        for (int s = 0; s < spp; ++s) {
            strata.Points(s, rng, square.data());
            if (balance) {
                // The light samples by hand with balance weights.
                double e = 0;
                for (int k = 0; k < lightSamples; ++k) {
                    LightDistribution::AreaSample a;
                    lights.SampleEmitterArea(square[2 * k], square[2 * k + 1], &a);
                    const Vec3 d = a.point - o;
                    const float d2 = Dot(d, d), len = std::sqrt(d2);
                    const Vec3 wi = d / len;
                    const float cosS = wi.y, cosL = -Dot(a.normal, wi);
                    if (cosS <= 0 || cosL <= 0 || tracer.Occluded(o, wi, 0, len * 0.999f))
                        continue;
                    const float pl = a.pdfArea * d2 / cosL;
                    e += a.radiance.x * cosS / (lightSamples * pl + mis.GatherDensity(wi));
                }
                pixel += e;
            } else {
                pixel += DirectIrradiance(scene, tracer, lights, p, n, n, rng, lightSamples, &rays,
                                          &mis, square.data())
                             .x;
            }
            for (int j = 0; j < M; ++j) {
                const Vec3 dir = ToWorld(CosineHemisphere(rng.Uniform(), rng.Uniform()), t1, t2, n);
                RayHit hit;
                if (!tracer.Intersect(o, dir, 0.0f, INFINITY, &hit)) continue;
                const SurfacePoint y =
                    MakeSurfacePoint(scene, hit.triangle, hit.u, hit.v, dir, o + dir * hit.t);
                if (!(y.emission.x > 0)) continue;
                const float pl = lights.EmitterPdfSolidAngle(hit.triangle, y.ng, dir, hit.t);
                pixel += y.emission.x * dir.y *
                         (balance ? 1 / (lightSamples * pl + mis.GatherDensity(dir))
                                  : mis.GatherFactor(lightSamples, pl, dir));
            }
        }
        return pixel / spp;
    });
}

// The power heuristic's weights add up to one (the closed form is kept, as with the balance
// heuristic), and where the stratified light samples are the better technique (off to the
// side of the emitter: y = M p_g / (n p_l) ≈ 0.2) it leaves the rare gather hits a share y²
// instead of y: the balance heuristic's pixel variance is several times its own there.
// (Neither beats the stratified light samples alone at a single point; the gather rays are
// for points near large emitters, UniformBoxTest.DirectMisKeepsTheClosedFormDirectLight.)
TEST(DirectMis, PowerHeuristicKeepsTheClosedFormWithLessNoiseThanBalance) {
    const Scene scene = Emitter(false);
    constexpr int kTrials = 3000, kSpp = 4, kLight = 16, kM = 64;
    for (const Vec3 &p : {Vec3(0, 0, 0), Vec3(1.2f, 0, -0.3f)}) {
        const double want = ClosedFormIrradiance(p);
        const PixelStats light = Pixels(scene, p, kSpp, kLight, true, kTrials),
                         power = MisPixels(scene, p, kSpp, kLight, kM, false, kTrials),
                         balance = MisPixels(scene, p, kSpp, kLight, kM, true, kTrials);
        const double se = std::sqrt(power.variance / kTrials);
        std::printf("p (%.1f, %.1f): closed form %.6f, power MIS %.6f (se %.2g), balance %.6f; "
                    "variance over the light samples': power %.2f, balance %.2f\n",
                    p.x, p.z, want, power.mean, se, balance.mean, power.variance / light.variance,
                    balance.variance / light.variance);
        EXPECT_NEAR(power.mean, want, 4 * se + 1e-4 * want);
        EXPECT_NEAR(balance.mean, want, 4 * std::sqrt(balance.variance / kTrials) + 1e-4 * want);
        if (p.x > 1) {
            // Measured: 4.5 and 18 times the light samples' variance alone.
            EXPECT_GT(balance.variance, 2.5 * power.variance);
        }
    }
}

}  // namespace
}  // namespace mg
