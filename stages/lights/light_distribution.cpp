#include "stages/lights/light_distribution.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "stages/core/sampling.h"

namespace mg {

Rgb LightDistribution::TrianglePower(const Scene &scene, uint32_t tri) {
    const Material &m = scene.materials[scene.triangleMaterial[tri]];
    float sides = m.doubleSided ? 2.0f : 1.0f;
    return m.emission * (kPi * scene.TriangleArea(tri) * sides);
}

LightDistribution::LightDistribution(const Scene &scene) : scene_(scene) {
    for (uint32_t i = 0; i < scene.lights.size(); ++i) {
        Rgb p = scene.lights[i].Power();
        if (!IsFinite(p))
            throw std::runtime_error(scene.path + ": light " + std::to_string(i) +
                                     ": power overflows float");
        if (MaxComponent(p) > 0) sources_.push_back({LightSource::kPunctual, i, p});
    }
    for (uint32_t tri : scene.emissiveTriangles) {
        Rgb p = TrianglePower(scene, tri);
        // Dropping an emitter whose power overflows would render a wrong image silently.
        if (!IsFinite(p))
            throw std::runtime_error(scene.path + ": emissive triangle " + std::to_string(tri) +
                                     ": power (pi x radiance x area) overflows float");
        if (!(MaxComponent(p) > 0)) continue;
        sources_.push_back({LightSource::kTriangle, tri, p});
        emitters_.push_back(tri);
        triangleTotal_ += double(p.x) + p.y + p.z;
        triangleCdf_.push_back(triangleTotal_);
    }
    double acc = 0;
    for (const auto &s : sources_) {
        totalPower_ += s.power;
        acc += double(s.power.x) + s.power.y + s.power.z;
        cdf_.push_back(acc);
    }
    totalScalar_ = acc;
    for (auto &c : cdf_) c /= acc;
    for (auto &c : triangleCdf_) c /= triangleTotal_;
}

size_t LightDistribution::SampleCdf(const std::vector<double> &cdf, double u) {
    size_t i = std::upper_bound(cdf.begin(), cdf.end(), u) - cdf.begin();
    return std::min(i, cdf.size() - 1);
}

EmittedPhoton LightDistribution::SamplePhoton(Rng &rng, uint64_t photonCount) const {
    const LightSource &src = sources_[SampleCdf(cdf_, rng.UniformD())];
    double scalar = double(src.power.x) + src.power.y + src.power.z;
    // Equal scalar power per photon, coloured by the light: Phi_l / (N p_l).
    Rgb power = src.power * float(totalScalar_ / (scalar * double(photonCount)));
    EmittedPhoton out{};
    out.power = power;
    if (src.kind == LightSource::kPunctual) {
        const PunctualLight &l = scene_.lights[src.index];
        out.origin = l.position;
        if (l.type == LightType::kPoint) {
            out.direction = UniformSphere(rng.Uniform(), rng.Uniform());
            return out;
        }
        // Spot: uniform directions in the outer cone, accepted with probability t^2 (the
        // glTF falloff), so the photon density follows the falloff exactly.
        Vec3 t1, t2;
        OrthonormalBasis(l.direction, &t1, &t2);
        for (int attempt = 0; attempt < 4096; ++attempt) {
            float cosT = 1 - rng.Uniform() * (1 - l.cosOuter);
            float sinT = std::sqrt(std::max(0.0f, 1 - cosT * cosT));
            float phi = 2 * kPi * rng.Uniform();
            Vec3 d = ToWorld({sinT * std::cos(phi), sinT * std::sin(phi), cosT}, t1, t2, l.direction);
            if (rng.Uniform() < l.SpotFalloff(cosT)) {
                out.direction = d;
                return out;
            }
        }
        out.direction = l.direction;
        return out;
    }
    uint32_t tri = src.index;
    const Material &m = scene_.materials[scene_.triangleMaterial[tri]];
    float b1, b2;
    UniformTriangle(rng.Uniform(), rng.Uniform(), &b1, &b2);
    Vec3 p0 = scene_.Vertex(tri, 0), p1 = scene_.Vertex(tri, 1), p2 = scene_.Vertex(tri, 2);
    Vec3 n = scene_.GeometricNormal(tri);
    if (m.doubleSided && rng.Uniform() < 0.5f) n = -n;
    Vec3 t1, t2;
    OrthonormalBasis(n, &t1, &t2);
    out.origin = p0 * (1 - b1 - b2) + p1 * b1 + p2 * b2;
    out.direction = ToWorld(CosineHemisphere(rng.Uniform(), rng.Uniform()), t1, t2, n);
    out.surfaceNormal = n;
    return out;
}

bool LightDistribution::SampleEmitterArea(float u0, float u1, float u2, AreaSample *out) const {
    if (triangleCdf_.empty()) return false;
    size_t k = SampleCdf(triangleCdf_, u0);
    uint32_t tri = emitters_[k];
    double prob = triangleCdf_[k] - (k ? triangleCdf_[k - 1] : 0.0);
    float b1, b2;
    UniformTriangle(u1, u2, &b1, &b2);
    Vec3 p0 = scene_.Vertex(tri, 0), p1 = scene_.Vertex(tri, 1), p2 = scene_.Vertex(tri, 2);
    out->point = p0 * (1 - b1 - b2) + p1 * b1 + p2 * b2;
    out->normal = scene_.GeometricNormal(tri);
    out->radiance = scene_.materials[scene_.triangleMaterial[tri]].emission;
    out->pdfArea = float(prob / double(scene_.TriangleArea(tri)));
    out->triangle = tri;
    return true;
}

bool LightDistribution::SampleEmitterArea(float u, float v, AreaSample *out) const {
    if (triangleCdf_.empty()) return false;
    const size_t k = SampleCdf(triangleCdf_, u);
    const double lo = k ? triangleCdf_[k - 1] : 0.0, width = triangleCdf_[k] - lo;
    const float w = width > 0 ? float((double(u) - lo) / width) : 0.5f;
    return SampleEmitterArea(u, std::clamp(w, 0.0f, std::nextafter(1.0f, 0.0f)), v, out);
}

float LightDistribution::EmitterPdfArea(uint32_t tri) const {
    if (!(triangleTotal_ > 0) || tri >= scene_.triangleMaterial.size()) return 0;
    const Rgb p = TrianglePower(scene_, tri);
    if (!(MaxComponent(p) > 0)) return 0;
    return float((double(p.x) + p.y + p.z) / triangleTotal_ / double(scene_.TriangleArea(tri)));
}

}  // namespace mg
