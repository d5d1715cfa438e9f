// Scene helpers: texture lookups, light falloff and power, per-hit surface data.
#include "stages/scene/scene.h"

#include <cmath>

#include "formats/common/content_hash.h"

namespace mg {

// Texture Methods
namespace {

int Wrap(int i, int n) {
    int r = i % n;
    return r < 0 ? r + n : r;
}

// Texel coordinate in [0, n) for a repeating coordinate; robust to huge and non-finite input.
float WrapCoord(float x) {
    if (!std::isfinite(x)) return 0;
    return x - std::floor(x);
}

}  // namespace

Rgb Texture::SampleRgb(float u, float v) const {
    if (width <= 0 || height <= 0) return Rgb(1, 1, 1);
    float x = WrapCoord(u) * width - 0.5f, y = WrapCoord(v) * height - 0.5f;
    float fx = std::floor(x), fy = std::floor(y);
    float ax = x - fx, ay = y - fy;
    int x0 = Wrap(int(fx), width), y0 = Wrap(int(fy), height);
    int x1 = Wrap(x0 + 1, width), y1 = Wrap(y0 + 1, height);
    auto texel = [&](int tx, int ty) {
        const float *p = &rgba[(size_t(ty) * width + tx) * 4];
        return Rgb(p[0], p[1], p[2]);
    };
    return (texel(x0, y0) * (1 - ax) + texel(x1, y0) * ax) * (1 - ay) +
           (texel(x0, y1) * (1 - ax) + texel(x1, y1) * ax) * ay;
}

float Texture::SampleAlpha(float u, float v) const {
    if (width <= 0 || height <= 0) return 1;
    int x = std::min(int(WrapCoord(u) * width), width - 1);
    int y = std::min(int(WrapCoord(v) * height), height - 1);
    return rgba[(size_t(y) * width + x) * 4 + 3];
}

// PunctualLight Methods
float PunctualLight::SpotFalloff(float cosTheta) const {
    float range = cosInner - cosOuter;
    if (!(range > 1e-7f)) return cosTheta >= cosOuter ? 1.0f : 0.0f;  // hard-edged cone
    float t = std::clamp((cosTheta - cosOuter) / range, 0.0f, 1.0f);
    return t * t;
}

Rgb PunctualLight::Power() const {
    if (type == LightType::kPoint) return intensity * (4 * kPi);
    float solidAngle = 2 * kPi * ((1 - cosInner) + (cosInner - cosOuter) / 3);
    return intensity * solidAngle;
}

// Light Units
bool ParseLightUnits(const std::string &name, LightUnits *out) {
    if (name == "W/sr" || name == "w/sr") *out = LightUnits::kWattsPerSr;
    else if (name == "candela" || name == "cd") *out = LightUnits::kCandela;
    else if (name == "watts" || name == "W") *out = LightUnits::kBlenderWatts;
    else return false;
    return true;
}

const char *LightUnitsName(LightUnits units) {
    switch (units) {
        case LightUnits::kCandela: return "candela";
        case LightUnits::kBlenderWatts: return "watts";
        default: return "W/sr";
    }
}

double WattsPerSrPerUnit(LightUnits units) {
    switch (units) {
        case LightUnits::kCandela: return 1.0 / 683.0;  // the luminous efficacy Blender uses
        case LightUnits::kBlenderWatts: return 1.0 / (4 * 3.14159265358979323846);
        default: return 1.0;
    }
}

// Scene Methods
Vec3 Scene::GeometricNormal(uint32_t tri) const {
    Vec3 n = Cross(Vertex(tri, 1) - Vertex(tri, 0), Vertex(tri, 2) - Vertex(tri, 0));
    return Normalize(n);  // (0,0,1) for a degenerate triangle: never NaN
}

float Scene::TriangleArea(uint32_t tri) const {
    return 0.5f * Length(Cross(Vertex(tri, 1) - Vertex(tri, 0), Vertex(tri, 2) - Vertex(tri, 0)));
}

// Surface Queries
void TexCoordsAt(const Scene &scene, uint32_t triangle, float u, float v, float *s, float *t) {
    const uint32_t *idx = &scene.indices[3 * triangle];
    float w = 1 - u - v;
    *s = w * scene.uvs[2 * idx[0]] + u * scene.uvs[2 * idx[1]] + v * scene.uvs[2 * idx[2]];
    *t = w * scene.uvs[2 * idx[0] + 1] + u * scene.uvs[2 * idx[1] + 1] +
         v * scene.uvs[2 * idx[2] + 1];
}

Rgb AlbedoAt(const Scene &scene, uint32_t triangle, float u, float v) {
    const Material &m = scene.materials[scene.triangleMaterial[triangle]];
    if (m.baseColorTexture < 0) return m.baseColor;
    float s, t;
    TexCoordsAt(scene, triangle, u, v, &s, &t);
    return m.baseColor * scene.textures[m.baseColorTexture].SampleRgb(s, t);
}

bool AlphaCutout(const Scene &scene, uint32_t triangle, float u, float v) {
    const Material &m = scene.materials[scene.triangleMaterial[triangle]];
    if (m.alphaMode != AlphaMode::kMask) return false;
    float alpha = m.baseAlpha;
    if (m.baseColorTexture >= 0) {
        float s, t;
        TexCoordsAt(scene, triangle, u, v, &s, &t);
        alpha *= scene.textures[m.baseColorTexture].SampleAlpha(s, t);
    }
    return alpha < m.alphaCutoff;
}

SurfacePoint MakeSurfacePoint(const Scene &scene, uint32_t triangle, float u, float v,
                              const Vec3 &rayDir, const Vec3 &hitPoint) {
    SurfacePoint sp;
    sp.p = hitPoint;
    sp.triangle = triangle;
    sp.material = scene.triangleMaterial[triangle];
    Vec3 n = scene.GeometricNormal(triangle);
    sp.frontFace = Dot(rayDir, n) < 0;
    sp.ng = sp.frontFace ? n : -n;
    sp.ns = sp.ng;
    if (scene.triangleSmooth[triangle]) {
        const uint32_t *idx = &scene.indices[3 * triangle];
        Vec3 ns = scene.normals[idx[0]] * (1 - u - v) + scene.normals[idx[1]] * u +
                  scene.normals[idx[2]] * v;
        float len = Length(ns);
        if (len > 0 && std::isfinite(len)) {
            ns /= len;
            sp.ns = Dot(ns, sp.ng) < 0 ? -ns : ns;
        }
    }
    const Material &m = scene.materials[sp.material];
    sp.albedo = AlbedoAt(scene, triangle, u, v);
    sp.emission = (sp.frontFace || m.doubleSided) ? m.emission : Rgb(0, 0, 0);
    return sp;
}

// Scene Content Hash
namespace {

template <typename T>
void HashVector(ContentHasher *h, const std::vector<T> &v) {
    h->UpdateU64(v.size());
    h->Update(v.data(), v.size() * sizeof(T));
}
void HashFloats(ContentHasher *h, std::initializer_list<float> values) {
    for (float f : values) h->Update(&f, sizeof f);
}

}  // namespace

uint64_t SceneContentHash(const Scene &scene) {
    // What photons and layers depend on, as the stages model it (stages/scene/README.md,
    // "The scene hash"): no camera, no names, no JSON text. A tag first, so that no hash of
    // the older definition (every byte of the files) can equal one of these.
    static const char kTag[] = "mipgather scene content 1";
    ContentHasher h;
    h.Update(kTag, sizeof kTag - 1);
    h.Update(&scene.origin.x, sizeof(double));
    h.Update(&scene.origin.y, sizeof(double));
    h.Update(&scene.origin.z, sizeof(double));
    HashVector(&h, scene.positions);
    HashVector(&h, scene.normals);
    HashVector(&h, scene.uvs);
    HashVector(&h, scene.indices);
    HashVector(&h, scene.triangleMaterial);
    HashVector(&h, scene.triangleSmooth);
    h.UpdateU64(scene.materials.size());
    for (const Material &m : scene.materials) {
        HashFloats(&h, {m.baseColor.x, m.baseColor.y, m.baseColor.z, m.baseAlpha, m.emission.x,
                        m.emission.y, m.emission.z, m.alphaCutoff});
        h.UpdateU64(uint64_t(int64_t(m.baseColorTexture)));
        h.UpdateU64(uint64_t(m.doubleSided) | uint64_t(m.alphaMode) << 8);
    }
    h.UpdateU64(scene.textures.size());
    for (const Texture &t : scene.textures) {
        h.UpdateU64(uint64_t(uint32_t(t.width)) << 32 | uint32_t(t.height));
        HashVector(&h, t.rgba);
    }
    h.UpdateU64(scene.lights.size());
    for (const PunctualLight &l : scene.lights) {
        h.UpdateU64(uint64_t(l.type));
        HashFloats(&h, {l.position.x, l.position.y, l.position.z, l.direction.x, l.direction.y,
                        l.direction.z, l.intensity.x, l.intensity.y, l.intensity.z, l.cosInner,
                        l.cosOuter});
    }
    return h.Digest();
}

// Camera Selection
std::string SelectCamera(Scene *scene, const std::string &which) {
    auto list = [&] {
        std::string names;
        for (size_t i = 0; i < scene->cameras.size(); ++i)
            names += (i ? ", " : "") + std::to_string(i) + " = " + scene->cameras[i].name +
                     (scene->cameras[i].orthographic ? " orthographic" : "");
        return names.empty() ? std::string("the scene has no camera") : "cameras: " + names;
    };
    int index = -1;
    if (which.empty()) {
        for (size_t i = 0; i < scene->cameras.size() && index < 0; ++i)
            if (!scene->cameras[i].orthographic) index = int(i);
        if (index < 0) return "";  // the default framing stays
    } else if (which.find_first_not_of("0123456789") == std::string::npos && which.size() < 9) {
        index = std::stoi(which);
        if (size_t(index) >= scene->cameras.size())
            return "--camera " + which + ": out of range (" + list() + ")";
    } else {
        for (size_t i = 0; i < scene->cameras.size() && index < 0; ++i) {
            const std::string &n = scene->cameras[i].name;
            if (n.rfind("'" + which + "' (", 0) == 0) index = int(i);
        }
        if (index < 0) return "--camera '" + which + "': no camera of that name (" + list() + ")";
    }
    if (scene->cameras[index].orthographic)
        return "--camera " + which + ": camera " + scene->cameras[index].name +
               " is orthographic, which mg-render does not support (" + list() + ")";
    scene->camera = scene->cameras[index];
    scene->cameraIndex = index;
    return "";
}

}  // namespace mg
