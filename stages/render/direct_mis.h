#pragma once
// Direct light from emissive triangles by multiple importance sampling of the n light samples
// with the M gather rays (ALGORITHM.md §0), with the power heuristic (β = 2). With
// y = M p_gather / (n p_light) (densities per solid angle) the light samples weigh 1 / (1 + y²)
// and the gather rays y² / (1 + y²): the two add up to one, so the direct light stays unbiased.
//
// Why not the balance heuristic (weights 1 / (1 + y) and y / (1 + y)): the light samples are
// one stratified set per pixel, far better than the independent samples the balance heuristic
// is tuned for, and the few gather rays that hit an emitter are rare, bright and unstratified.
// Where the light samples are the better technique (y < 1) the power heuristic leaves the
// gather rays a share of y² instead of y. Measured (pair noise, 96², 4 spp, M = 64, cosine):
// the Cornell box 1.13e-4 → 8.6e-5 (light samples alone: 8.7e-5), room-area 4.3e-5 → 2.0e-5
// (1.5e-5), the modern hall 8.1e-4 → 8.0–8.2e-4 (light samples alone: 5.3e-2: next to its large
// emitters p_light ∝ d² / cos vanishes and the gather rays must carry the light).
#include "stages/core/math.h"
#include "stages/render/gather_directions.h"
#include "stages/render/guide_distribution.h"

namespace mg {

// The gather rays' share of an emitter's light in a direction where the n light samples have
// density pLight and the M gather rays mGather / M (nLight = n pLight, mGather = M p_gather).
inline float GatherMisWeight(float nLight, float mGather) {
    const float l2 = nLight * nLight, g2 = mGather * mGather;
    return g2 > 0 ? g2 / (l2 + g2) : 0.0f;
}

// The gather directions of one shading point as the light samples' MIS sees them.
struct DirectMis {
    Vec3 n;                                    // the gather directions' normal (shading normal)
    const GuideDistribution *guide = nullptr;  // their guide (null: cosine)
    float mix = 0;                             // its share
    int gatherRays = 0;                        // M

    float GatherDensity(const Vec3 &w) const {  // M p_gather(w)
        return float(gatherRays) * GatherPiPdf(n, guide, mix, w) / kPi;
    }
    // A light sample in direction w, density pLight, adds f · LightFactor (before the mean
    // over the n samples): f / p_light times its weight 1 / (1 + y²).
    float LightFactor(int lightSamples, float pLight, const Vec3 &w) const {
        const float nl = float(lightSamples) * pLight, mg = GatherDensity(w);
        return float(lightSamples) * nl / (nl * nl + mg * mg);
    }
    // A gather ray that finds an emitter in direction w adds f · GatherFactor: f / (M p_gather)
    // times its weight y² / (1 + y²).
    float GatherFactor(int lightSamples, float pLight, const Vec3 &w) const {
        const float nl = float(lightSamples) * pLight, mg = GatherDensity(w);
        return mg / (nl * nl + mg * mg);
    }
};

}  // namespace mg
