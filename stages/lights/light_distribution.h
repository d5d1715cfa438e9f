#pragma once
// The one light definition that photon emission and direct lighting both sample
// (ALGORITHM.md §0: the two halves of the image must agree in absolute units).
// Lights are punctual lights and emissive triangles; each is chosen in proportion to its
// power (sum of RGB), so every emitted photon carries the same scalar power.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include "stages/core/math.h"
#include "stages/core/rng.h"
#include "stages/scene/scene.h"

namespace mg {

struct LightSource {
    enum Kind : uint8_t { kPunctual, kTriangle } kind;
    uint32_t index;  // into Scene::lights or the triangle id
    Rgb power;       // W
};

// A photon leaving a light.
struct EmittedPhoton {
    Vec3 origin;
    Vec3 direction;
    Vec3 surfaceNormal;  // emitting side of a triangle; zero for punctual lights
    Rgb power;
};

class LightDistribution {
  public:
    explicit LightDistribution(const Scene &scene);

    const std::vector<LightSource> &sources() const { return sources_; }
    Rgb TotalPower() const { return totalPower_; }
    bool Empty() const { return sources_.empty(); }

    // Samples one photon for a budget of `photonCount` photons: power = Phi_total/N in
    // scalar terms, coloured by the chosen light.
    EmittedPhoton SamplePhoton(Rng &rng, uint64_t photonCount) const;

    // Power of a single emissive triangle: pi * L * area (twice for double-sided emitters).
    static Rgb TrianglePower(const Scene &scene, uint32_t tri);

    // Emissive-triangle area sampling for direct light: picks a triangle in proportion to
    // its power among triangles only; returns false when the scene has none.
    struct AreaSample {
        Vec3 point;
        Vec3 normal;    // front (emitting) normal
        Rgb radiance;   // leaving the front side
        float pdfArea;  // per unit area, including the triangle choice
        uint32_t triangle;
    };
    bool SampleEmitterArea(float u0, float u1, float u2, AreaSample *out) const;
    // The same density from one point (u, v) of the unit square: u picks the triangle and,
    // rescaled within its share of the CDF, places the point on it with v. A stratified set of
    // (u, v) is then stratified over the emitters' area too (the map is continuous on each
    // triangle's share), which three independent numbers are not.
    bool SampleEmitterArea(float u, float v, AreaSample *out) const;
    // SampleEmitterArea's density per unit area at a point of emissive triangle tri (0 for a
    // triangle it never picks): what multiple importance sampling needs for a direction that
    // another technique found the emitter along.
    float EmitterPdfArea(uint32_t tri) const;
    // The same density per unit solid angle for a ray along unit `dir` that hit emissive
    // triangle tri (geometric normal ng) at distance t: p_A t² / |ng · dir|.
    float EmitterPdfSolidAngle(uint32_t tri, const Vec3 &ng, const Vec3 &dir, float t) const {
        return EmitterPdfArea(tri) * t * t / std::max(std::fabs(Dot(ng, dir)), 1e-8f);
    }
    bool HasEmissiveTriangles() const { return !triangleCdf_.empty(); }

  private:
    static size_t SampleCdf(const std::vector<double> &cdf, double u);
    const Scene &scene_;
    std::vector<LightSource> sources_;
    std::vector<double> cdf_;          // over sources_, normalised
    std::vector<uint32_t> emitters_;   // emissive triangle ids with non-zero power
    std::vector<double> triangleCdf_;  // over emitters_, normalised
    double triangleTotal_ = 0;         // scalar power of all emissive triangles
    Rgb totalPower_;
    double totalScalar_ = 0;
};

}  // namespace mg
