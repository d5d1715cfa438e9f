#pragma once
// The scene as every stage sees it: triangles, Lambertian materials, emission, punctual
// lights and a camera, loaded from glTF 2.0 by tinygltf (scene_loader.cpp).
//
// Geometry is stored in an internal frame recentred on the scene's bounding-box centre:
// world = internal + origin, with the subtraction done in double precision, so that a scene
// 10^5 units from the world origin keeps float precision. Files written by the stages store
// internal-frame positions and record `origin` in their headers.
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "stages/core/math.h"

namespace mg {

enum class AlphaMode : uint8_t { kOpaque, kMask, kBlend };

// A decoded image in linear RGB (sRGB-decoded for base colour) plus alpha; wrap = repeat.
struct Texture {
    int width = 0, height = 0;
    std::vector<float> rgba;  // width*height*4, row 0 at v = 0 (glTF convention: top row)
    Rgb SampleRgb(float u, float v) const;    // bilinear
    float SampleAlpha(float u, float v) const;  // nearest
};

struct Material {
    std::string name;
    Rgb baseColor{1, 1, 1};    // linear, glTF baseColorFactor (default 1)
    float baseAlpha = 1;       // baseColorFactor alpha
    int baseColorTexture = -1; // index into Scene::textures, or -1
    Rgb emission{0, 0, 0};     // radiance: emissiveFactor x KHR_materials_emissive_strength
    bool doubleSided = false;  // emission only: every surface reflects on both sides
    AlphaMode alphaMode = AlphaMode::kOpaque;
    float alphaCutoff = 0.5f;
    bool IsEmissive() const { return MaxComponent(emission) > 0; }
};

enum class LightType : uint8_t { kPoint, kSpot };

// KHR_lights_punctual; intensity read as radiant intensity (W/sr) times colour.
struct PunctualLight {
    LightType type = LightType::kPoint;
    Vec3 position;
    Vec3 direction{0, 0, -1};  // spot axis (unit), the node's -Z
    Rgb intensity{0, 0, 0};    // W/sr
    float cosInner = 1, cosOuter = 0;  // spot only
    // glTF's recommended falloff: t = clamp((cos - cosOuter)/(cosInner - cosOuter)), t^2.
    float SpotFalloff(float cosTheta) const;
    // ALGORITHM.md §1: point 4*pi*I; spot 2*pi*I*((1-cosInner) + (cosInner-cosOuter)/3).
    Rgb Power() const;
};

struct Camera {
    std::string name;  // "'Name' (cameras[1], nodes[4])", or "the default framing"
    bool orthographic = false;  // listed in Scene::cameras, never rendered (not supported)
    Vec3 position;
    Vec3 forward{0, 0, -1}, up{0, 1, 0}, right{1, 0, 0};  // orthonormal
    float yfov = 0.8f;      // radians
    float aspect = 1.0f;    // width / height, from the file (0 when the file leaves it open)
    bool fromFile = false;  // false: the default framing of the scene's bounds
};

// The pinhole camera's ray directions through image positions (px, py), in pixels of a w x h
// image with row 0 at the top: one definition for the render, the guide's pre-pass and
// mg-bench map, so that each sees exactly the others' rays.
class CameraRays {
   public:
    CameraRays(const Camera &cam, int w, int h)
        : cam_(cam), w_(w), h_(h), tanY_(std::tan(0.5f * cam.yfov)), aspect_(float(w) / float(h)) {}
    Vec3 Direction(float px, float py) const {
        const float ndcX = (2 * px / w_ - 1) * tanY_ * aspect_;
        const float ndcY = (1 - 2 * py / h_) * tanY_;
        return Normalize(cam_.forward + cam_.right * ndcX + cam_.up * ndcY);
    }

   private:
    const Camera &cam_;
    int w_, h_;
    float tanY_, aspect_;
};

// The farthest a vertex, a punctual light or a camera may lie from the scene's centre along any
// axis (the internal frame); the loader refuses a scene beyond it. Embree 3 traces only rays
// whose components lie within +-1.8e18 (ray_tracer.cpp), and the default camera stands about
// 2.6 bounding radii from the centre, so every ray of such a scene can be traced.
constexpr float kMaxSceneCoordinate = 1e17f;

struct Scene {
    std::string path;
    // What photon and layer files record and are checked against: SceneContentHash, the
    // parsed geometry, materials, textures and lights, not the camera nor the file's bytes.
    uint64_t contentHash = 0;
    uint64_t fileHash = 0;  // every byte of the .gltf/.glb and the buffers and images it read
    Vec3d origin;              // world position of the internal frame's origin

    // Triangles (internal frame). Per-vertex attributes share one index space.
    std::vector<Vec3> positions;
    std::vector<Vec3> normals;  // per vertex; zero vectors where the mesh had no NORMAL
    std::vector<float> uvs;     // 2 per vertex; zeros where the mesh had no TEXCOORD_0
    std::vector<uint32_t> indices;           // 3 per triangle
    std::vector<uint32_t> triangleMaterial;  // per triangle
    std::vector<uint8_t> triangleSmooth;     // per triangle: 1 when vertex normals exist

    std::vector<Material> materials;  // always at least one (a default white material)
    std::vector<Texture> textures;
    std::vector<PunctualLight> lights;
    std::vector<uint32_t> emissiveTriangles;  // triangles whose material emits
    Camera camera;                // the one rendered: cameras[cameraIndex], or the default
    std::vector<Camera> cameras;  // every camera node of the scene, in traversal order
    int cameraIndex = -1;         // -1: no perspective camera, the default framing
    Bounds3 bounds;  // of all triangles (internal frame)

    // What the scene uses that is not modelled, one line per material, node or mesh (by
    // name), each feature once with what is used instead:
    // "material 'steel' (materials[3]): metallic 1 (diffuse with the base colour used)".
    std::vector<std::string> ignored;

    size_t TriangleCount() const { return indices.size() / 3; }
    float Diagonal() const { return Length(bounds.Diagonal()); }
    // Self-intersection offset: scales with the scene (never an absolute constant).
    float RayEpsilon() const { return 1e-5f * std::max(Diagonal(), 1e-30f); }

    Vec3 Vertex(uint32_t tri, int k) const { return positions[indices[3 * tri + k]]; }
    Vec3 GeometricNormal(uint32_t tri) const;  // unit, counter-clockwise front side
    float TriangleArea(uint32_t tri) const;
};

// How KHR_lights_punctual intensities are read (--light-units), as Blender's glTF importer
// offers: W/sr as they are (its "Unitless", COMPAT; our converted scenes), candela at 683 lm/W
// (its "Standard", SPEC, what its exporter writes by default: W/sr = cd / 683), or a Blender
// light's power in watts (its "Raw": W/sr = W / 4 pi).
enum class LightUnits : uint8_t { kWattsPerSr, kCandela, kBlenderWatts };
bool ParseLightUnits(const std::string &name, LightUnits *out);  // "W/sr", "candela", "watts"
const char *LightUnitsName(LightUnits units);
double WattsPerSrPerUnit(LightUnits units);  // 1, 1/683, 1/(4 pi)

struct LoadOptions {
    bool quiet = false;  // do not print Scene::ignored to stderr
    bool allowMissingTextures = false;  // a texture file that cannot be read: a note, not an error
    uint64_t memoryBudget = 0;  // decoded textures must fit in it (0: only the fixed image limit)
    std::string program = "mg";  // prefix of the notes: "<program>: note: <path>: <line>"
    LightUnits lightUnits = LightUnits::kWattsPerSr;  // punctual intensities (scene hash too)
};

// The scene hash (stages/scene/README.md, "The scene hash"): geometry (positions in the
// internal frame and its origin, normals, texture coordinates, indices, per-triangle material
// and smoothness), materials (base colour, alpha, texture, emission, sidedness, alpha mode),
// decoded textures and lights. Not the camera, names, notes, or the JSON's formatting.
uint64_t SceneContentHash(const Scene &scene);

// Makes scene->camera the camera `which` names: "" = the first perspective one (the
// default framing without one), a number N = scene->cameras[N], anything else a camera's
// node or camera name. Returns "" or why it cannot (unknown, orthographic), listing cameras.
std::string SelectCamera(Scene *scene, const std::string &which);

// The default framing of a scene without a camera looks from outside its bounds, from where an
// enclosed room is black. When rays from the bounds' centre along the six axes all hit geometry,
// this moves the camera inside: toward the default view's side, 80 % of the way to the first
// wall, looking back at the centre with a 60 deg field. Returns whether it moved. (mg-render)
class RayTracer;
bool FrameFromInsideWhenEnclosed(Scene *scene, const RayTracer &tracer);

// Loads a .gltf or .glb. Throws FormatError(path, offset or none, "<json path>: <what>") on
// malformed input: missing file, bad JSON, buffers/accessors/indices out of range,
// NaN/Inf positions, unsupported light types, an extensionsRequired entry not implemented, a
// used material's albedo above 1 or its base-colour image missing (unless allowed), not PNG
// or JPEG, damaged, or too large. Never crashes.
Scene LoadScene(const std::string &path, const LoadOptions &options = {});

// A surface point found by a ray.
struct SurfacePoint {
    Vec3 p;
    Vec3 ng;  // unit geometric normal, flipped to face the incoming ray
    Vec3 ns;  // unit shading normal, in the same hemisphere as ng
    bool frontFace = true;  // the ray hit the counter-clockwise side
    uint32_t triangle = 0;
    uint32_t material = 0;
    Rgb albedo;    // base colour x texture
    Rgb emission;  // radiance leaving toward the ray (zero on an emitter's back side)
};

// Fills a SurfacePoint from a hit (triangle, barycentrics u,v as Embree reports them).
SurfacePoint MakeSurfacePoint(const Scene &scene, uint32_t triangle, float u, float v,
                              const Vec3 &rayDir, const Vec3 &hitPoint);
// Interpolated texture coordinates at barycentrics (u, v).
void TexCoordsAt(const Scene &scene, uint32_t triangle, float u, float v, float *s, float *t);
// Base colour times texture at a point (used by the alpha test too).
Rgb AlbedoAt(const Scene &scene, uint32_t triangle, float u, float v);
// True when alphaMode MASK cuts the surface away at (u, v).
bool AlphaCutout(const Scene &scene, uint32_t triangle, float u, float v);

}  // namespace mg
