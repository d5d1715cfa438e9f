// LoadScene: glTF 2.0 (.gltf/.glb) through tinygltf into the recentred internal frame.
// tinygltf parses; everything it does not check (indices into arrays, accessor ranges,
// node cycles, non-finite numbers) is checked here before use.
#include <sys/stat.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iterator>
#include <new>

#include "formats/common/content_hash.h"
#include "formats/common/format_error.h"
#include "stages/scene/gltf_convert.h"
#include "stages/scene/ray_tracer.h"

namespace mg {

namespace {

using Mat4 = std::array<double, 16>;  // column-major, as glTF stores it

constexpr Mat4 kIdentity = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};

Mat4 Multiply(const Mat4 &a, const Mat4 &b) {
    Mat4 r{};
    for (int c = 0; c < 4; ++c)
        for (int row = 0; row < 4; ++row) {
            double s = 0;
            for (int k = 0; k < 4; ++k) s += a[k * 4 + row] * b[c * 4 + k];
            r[c * 4 + row] = s;
        }
    return r;
}

Vec3d TransformPoint(const Mat4 &m, const Vec3d &p) {
    return {m[0] * p.x + m[4] * p.y + m[8] * p.z + m[12],
            m[1] * p.x + m[5] * p.y + m[9] * p.z + m[13],
            m[2] * p.x + m[6] * p.y + m[10] * p.z + m[14]};
}

Vec3d TransformVector(const Mat4 &m, const Vec3d &v) {
    return {m[0] * v.x + m[4] * v.y + m[8] * v.z, m[1] * v.x + m[5] * v.y + m[9] * v.z,
            m[2] * v.x + m[6] * v.y + m[10] * v.z};
}

// Within kMaxSceneCoordinate of the centre on every axis (false for NaN).
bool Traceable(const Vec3 &v) {
    for (int a = 0; a < 3; ++a)
        if (!(std::fabs(v[a]) <= kMaxSceneCoordinate)) return false;
    return true;
}
std::string Reach(double d) {
    char text[32];
    std::snprintf(text, sizeof text, "%.3g", d);
    return text;
}
// The largest |coordinate| of a box.
std::string Reach(const Bounds3 &b) {
    double m = 0;
    for (int a = 0; a < 3; ++a)
        m = std::max({m, std::fabs(double(b.lower[a])), std::fabs(double(b.upper[a]))});
    return Reach(m);
}

double Determinant3(const Mat4 &m) {
    Vec3d c0(m[0], m[1], m[2]), c1(m[4], m[5], m[6]), c2(m[8], m[9], m[10]);
    return Dot(c0, Cross(c1, c2));
}

// Normals transform by the inverse transpose; the cofactor matrix is that up to a positive
// factor times det's sign, and we normalise anyway.
Vec3d TransformNormal(const Mat4 &m, const Vec3d &n, double det) {
    Vec3d c0(m[0], m[1], m[2]), c1(m[4], m[5], m[6]), c2(m[8], m[9], m[10]);
    Vec3d r0 = Cross(c1, c2), r1 = Cross(c2, c0), r2 = Cross(c0, c1);
    Vec3d out = r0 * n.x + r1 * n.y + r2 * n.z;
    return det < 0 ? -out : out;
}

class Loader {
   public:
    Loader(const tinygltf::Model &model, const std::string &path, const EncodedImages &images,
           const MaterialOptions &materialOptions, Scene *scene)
        : model_(model),
          reader_(model, path),
          images_(images),
          materialOptions_(materialOptions),
          scene_(*scene) {}

    void Run();
    const SceneNotes &notes() const { return notes_; }
    void SetLightScale(double scale) { lightScale_ = scale; }

   private:
    void CheckIndex(int index, size_t size, const std::string &what) const {
        if (index < 0 || size_t(index) >= size)
            reader_.Fail(what + ": index " + std::to_string(index) + " out of range (" +
                         std::to_string(size) + " entries)");
    }
    Mat4 LocalTransform(size_t node) const;
    void VisitNode(int node, const Mat4 &world);
    void AddPrimitive(size_t mesh, size_t prim, const Mat4 &world);
    void AddLight(size_t node, const Mat4 &world);
    void SetCamera(size_t node, const Mat4 &world);
    void Finish();
    void DefaultCamera();

    std::string NodeSubject(size_t node) const {
        return Subject("node", "nodes", node, model_.nodes[node].name);
    }

    const tinygltf::Model &model_;
    GltfReader reader_;
    const EncodedImages &images_;
    const MaterialOptions &materialOptions_;
    Scene &scene_;
    SceneNotes notes_;
    std::vector<Vec3d> world_;  // world-space positions, recentred at the end
    struct PendingLight {
        PunctualLight light;
        Vec3d position;
    };
    std::vector<PendingLight> lights_;
    double lightScale_ = 1;  // W/sr per unit of the file's intensities (LoadOptions::lightUnits)
    struct PendingCamera {
        Camera camera;
        Vec3d position;
    };
    std::vector<PendingCamera> cameras_;
};

Mat4 Loader::LocalTransform(size_t i) const {
    const tinygltf::Node &n = model_.nodes[i];
    std::string jp = Indexed("nodes", i);
    auto finite = [&](const std::vector<double> &v, size_t size, const char *field) {
        if (!v.empty() && v.size() != size)
            reader_.Fail(jp + "." + field + ": expected " + std::to_string(size) + " numbers");
        for (double x : v)
            if (!std::isfinite(x)) reader_.Fail(jp + "." + field + ": not finite");
    };
    finite(n.matrix, 16, "matrix");
    finite(n.translation, 3, "translation");
    finite(n.rotation, 4, "rotation");
    finite(n.scale, 3, "scale");
    if (n.matrix.size() == 16) {
        Mat4 m;
        std::copy(n.matrix.begin(), n.matrix.end(), m.begin());
        return m;
    }
    // T * R * S
    Mat4 m = kIdentity;
    if (n.rotation.size() == 4) {
        double x = n.rotation[0], y = n.rotation[1], z = n.rotation[2], w = n.rotation[3];
        double len = std::sqrt(x * x + y * y + z * z + w * w);
        if (!(len > 0)) reader_.Fail(jp + ".rotation: zero quaternion");
        x /= len, y /= len, z /= len, w /= len;
        m = {1 - 2 * (y * y + z * z),
             2 * (x * y + z * w),
             2 * (x * z - y * w),
             0,
             2 * (x * y - z * w),
             1 - 2 * (x * x + z * z),
             2 * (y * z + x * w),
             0,
             2 * (x * z + y * w),
             2 * (y * z - x * w),
             1 - 2 * (x * x + y * y),
             0,
             0,
             0,
             0,
             1};
    }
    if (n.scale.size() == 3)
        for (int c = 0; c < 3; ++c)
            for (int r = 0; r < 3; ++r) m[c * 4 + r] *= n.scale[c];
    if (n.translation.size() == 3)
        for (int r = 0; r < 3; ++r) m[12 + r] = n.translation[r];
    return m;
}

void Loader::Run() {
    size_t nodeCount = model_.nodes.size();
    std::vector<int> parents(nodeCount, 0);
    for (size_t i = 0; i < nodeCount; ++i)
        for (int c : model_.nodes[i].children) {
            CheckIndex(c, nodeCount, Indexed("nodes", i) + ".children");
            if (++parents[c] > 1) reader_.Fail(Indexed("nodes", c) + ": has more than one parent");
        }

    std::vector<int> roots;
    if (!model_.scenes.empty()) {
        int s = model_.defaultScene >= 0 ? model_.defaultScene : 0;
        CheckIndex(s, model_.scenes.size(), "scene");
        for (int r : model_.scenes[s].nodes) {
            CheckIndex(r, nodeCount, Indexed("scenes", s) + ".nodes");
            roots.push_back(r);
        }
    } else {
        for (size_t i = 0; i < nodeCount; ++i)
            if (parents[i] == 0) roots.push_back(int(i));
    }

    // Depth-first, explicitly stacked (a deep hierarchy must not overflow the C++ stack).
    struct Frame {
        int node;
        Mat4 world;
        size_t nextChild;
    };
    std::vector<char> onPath(nodeCount, 0);
    for (int root : roots) {
        std::vector<Frame> stack;
        Mat4 world = LocalTransform(root);
        VisitNode(root, world);
        onPath[root] = 1;
        stack.push_back({root, world, 0});
        while (!stack.empty()) {
            Frame &f = stack.back();
            const std::vector<int> &children = model_.nodes[f.node].children;
            if (f.nextChild == children.size()) {
                onPath[f.node] = 0;
                stack.pop_back();
                continue;
            }
            int c = children[f.nextChild++];
            if (onPath[c])
                reader_.Fail(Indexed("nodes", c) + ": node cycle (it is its own ancestor)");
            Mat4 childWorld = Multiply(f.world, LocalTransform(c));
            VisitNode(c, childWorld);
            onPath[c] = 1;
            stack.push_back({c, childWorld, 0});  // invalidates f
        }
    }
    // Materials (the default one last) that some triangle uses: only these get textures
    // decoded and notes.
    std::vector<char> used(model_.materials.size() + 1, 0);
    for (uint32_t m : scene_.triangleMaterial) used[m] = 1;
    ConvertMaterials(model_, reader_, images_, used, materialOptions_, &scene_, &notes_);
    Finish();

    if (!model_.animations.empty()) notes_.Add("scene", "animations (the static pose used)");
    // Declared extensions that no material, node or mesh note named.
    for (const std::string &e : model_.extensionsUsed)
        if (e != "KHR_lights_punctual" && e != "KHR_materials_emissive_strength" &&
            !notes_.Mentions(e))
            notes_.Add("scene", "extensionsUsed " + e + " (ignored)");
}

void Loader::VisitNode(int i, const Mat4 &world) {
    const tinygltf::Node &n = model_.nodes[i];
    std::string jp = Indexed("nodes", i);
    if (n.mesh >= 0) {
        CheckIndex(n.mesh, model_.meshes.size(), jp + ".mesh");
        for (size_t p = 0; p < model_.meshes[n.mesh].primitives.size(); ++p)
            AddPrimitive(n.mesh, p, world);
        if (n.skin >= 0) notes_.Add(NodeSubject(i), "skin (the mesh's bind pose used)");
    }
    if (n.camera >= 0) {
        CheckIndex(n.camera, model_.cameras.size(), jp + ".camera");
        SetCamera(i, world);
    }
    for (const auto &ext : n.extensions) {
        if (ext.first == "KHR_lights_punctual")
            AddLight(i, world);
        else
            notes_.Add(NodeSubject(i), ext.first + " (ignored)");
    }
}

void Loader::AddPrimitive(size_t mesh, size_t prim, const Mat4 &world) {
    const tinygltf::Primitive &p = model_.meshes[mesh].primitives[prim];
    std::string jp = Indexed("meshes", mesh) + "." + Indexed("primitives", prim);
    const std::string subject = Subject("mesh", "meshes", mesh, model_.meshes[mesh].name);
    if (p.mode != -1 && p.mode != TINYGLTF_MODE_TRIANGLES) {
        static const char *kModes[] = {"points",       "lines",     "line loops",
                                       "line strips",  "triangles", "triangle strips",
                                       "triangle fans"};
        std::string name = p.mode >= 0 && p.mode <= 6 ? kModes[p.mode] : "unknown";
        notes_.Add(subject, "primitive mode " + std::to_string(p.mode) + " (" + name +
                                "): skipped, triangles only");
        return;
    }
    if (!p.targets.empty()) notes_.Add(subject, "morph targets (the base shape used)");
    for (const auto &ext : p.extensions) notes_.Add(subject, ext.first + " (ignored)");

    auto pos = p.attributes.find("POSITION");
    if (pos == p.attributes.end()) reader_.Fail(jp + ": no POSITION attribute");
    std::vector<float> positions =
        reader_.ReadFloats(pos->second, 3, false, jp + ".attributes.POSITION");
    size_t vertexCount = positions.size() / 3;
    std::vector<float> normals, uvs;
    for (const auto &attr : p.attributes) {
        std::string what = jp + ".attributes." + attr.first;
        size_t count = 0;
        if (attr.first == "NORMAL") {
            normals = reader_.ReadFloats(attr.second, 3, false, what);
            count = normals.size() / 3;
        } else if (attr.first == "TEXCOORD_0") {
            uvs = reader_.ReadFloats(attr.second, 2, true, what);
            count = uvs.size() / 2;
        } else {
            // Vertex colours multiply the base colour in glTF; the other attributes serve
            // features noted elsewhere (skins, texCoord > 0, normal maps) or none.
            if (attr.first.rfind("COLOR_", 0) == 0)
                notes_.Add(subject, "attribute " + attr.first + " (vertex colours not applied)");
            continue;
        }
        if (count != vertexCount)
            reader_.Fail(what + ": " + std::to_string(count) + " elements, POSITION has " +
                         std::to_string(vertexCount));
    }

    std::vector<uint32_t> indices;
    if (p.indices >= 0) {
        std::string what = jp + ".indices";
        indices = reader_.ReadIndices(p.indices, what);
        AccessorView view = reader_.View(p.indices, what);
        for (size_t k = 0; k < indices.size(); ++k)
            if (indices[k] >= vertexCount)
                reader_.Fail(what + ": index " + std::to_string(indices[k]) + " >= vertex count " +
                                 std::to_string(vertexCount),
                             view.ElementOffset(k));
    } else {
        indices.resize(vertexCount);
        for (size_t k = 0; k < vertexCount; ++k) indices[k] = uint32_t(k);
    }
    if (indices.size() % 3 != 0)
        reader_.Fail(jp + ": " + std::to_string(indices.size()) + " indices, not a multiple of 3");
    int material = int(model_.materials.size());  // the default material, appended last
    if (p.material >= 0) {
        CheckIndex(p.material, model_.materials.size(), jp + ".material");
        material = p.material;
    }

    size_t base = world_.size();
    if (base + vertexCount >= uint64_t(UINT32_MAX))
        reader_.Fail(jp + ": more than 2^32 vertices in the scene");
    double det = Determinant3(world);
    for (size_t k = 0; k < vertexCount; ++k) {
        Vec3d w = TransformPoint(
            world, Vec3d(positions[3 * k], positions[3 * k + 1], positions[3 * k + 2]));
        if (!IsFinite(w)) reader_.Fail(jp + ": transformed POSITION is not finite");
        world_.push_back(w);
        Vec3 n;
        if (!normals.empty()) {
            Vec3d nd(normals[3 * k], normals[3 * k + 1], normals[3 * k + 2]);
            Vec3d t = TransformNormal(world, nd, det);
            double len = Length(t);
            if (len > 0 && std::isfinite(len)) n = Vec3(t / len);  // else stays zero
        }
        scene_.normals.push_back(n);
        scene_.uvs.push_back(uvs.empty() ? 0.0f : uvs[2 * k]);
        scene_.uvs.push_back(uvs.empty() ? 0.0f : uvs[2 * k + 1]);
    }
    // A mirroring transform turns counter-clockwise into clockwise (glTF spec, "Meshes"):
    // swap two corners so the front side stays the side glTF means.
    bool flip = det < 0;
    for (size_t t = 0; t + 2 < indices.size(); t += 3) {
        scene_.indices.push_back(uint32_t(base + indices[t]));
        scene_.indices.push_back(uint32_t(base + indices[t + (flip ? 2 : 1)]));
        scene_.indices.push_back(uint32_t(base + indices[t + (flip ? 1 : 2)]));
        scene_.triangleMaterial.push_back(uint32_t(material));
        scene_.triangleSmooth.push_back(normals.empty() ? 0 : 1);
    }
}

void Loader::AddLight(size_t node, const Mat4 &world) {
    std::string jp = Indexed("nodes", node) + ".extensions.KHR_lights_punctual";
    const tinygltf::Value &v = model_.nodes[node].extensions.at("KHR_lights_punctual");
    const tinygltf::Value &index = v.Get("light");
    if (!index.IsNumber()) reader_.Fail(jp + ": no light index");
    // Range first: tinygltf's GetNumberAsInt() converts any double (1e20: undefined).
    const double number = index.GetNumberAsDouble();
    if (!(number >= 0 && number < double(model_.lights.size()) && number == std::floor(number)))
        reader_.Fail(jp + ".light: index " + std::to_string(number) + " out of range (" +
                     std::to_string(model_.lights.size()) + " entries)");
    int li = int(number);
    CheckIndex(li, model_.lights.size(), jp + ".light");
    const tinygltf::Light &gl = model_.lights[li];
    std::string lp = "extensions.KHR_lights_punctual." + Indexed("lights", li);
    PendingLight pl;
    PunctualLight &l = pl.light;
    if (gl.type == "point") {
        l.type = LightType::kPoint;
    } else if (gl.type == "spot") {
        l.type = LightType::kSpot;
    } else if (gl.type == "directional") {
        reader_.Fail(lp + ": directional lights are not supported");
    } else {
        reader_.Fail(lp + ": unknown light type '" + gl.type + "'");
    }
    Rgb colour(1, 1, 1);
    if (gl.color.size() == 3)
        colour = Rgb(float(gl.color[0]), float(gl.color[1]), float(gl.color[2]));
    l.intensity = colour * float(gl.intensity * lightScale_);
    if (!IsFinite(l.intensity) || std::min({l.intensity.x, l.intensity.y, l.intensity.z}) < 0)
        reader_.Fail(lp + ": intensity x color must be finite and non-negative");
    if (l.type == LightType::kSpot) {
        double outer = gl.spot.outerConeAngle, inner = gl.spot.innerConeAngle;
        if (!std::isfinite(outer) || !std::isfinite(inner) || outer <= 0 || outer > kPiD / 2 ||
            inner < 0 || inner > outer)
            reader_.Fail(lp + ".spot: need 0 <= innerConeAngle <= outerConeAngle <= pi/2");
        l.cosInner = float(std::cos(inner));
        l.cosOuter = float(std::cos(outer));
    }
    // Photon power (4 pi I for a point light) must be a float too, or the light CDF is NaN.
    if (!IsFinite(l.Power()))
        reader_.Fail(lp + ": intensity x color overflows float in the light's power");
    if (gl.range > 0)
        notes_.Add(NodeSubject(node), "light " + Indexed("lights", li) + " range " +
                                          std::to_string(gl.range) +
                                          " (inverse-square falloff to infinity used)");
    pl.position = TransformPoint(world, Vec3d(0, 0, 0));
    Vec3d dir = TransformVector(world, Vec3d(0, 0, -1));
    if (!(Length(dir) > 0)) reader_.Fail(Indexed("nodes", node) + ": degenerate transform");
    l.direction = Vec3(Normalize(dir));
    // A finite but huge transform can overflow inside Normalize (to zero or NaN).
    if (!IsFinite(pl.position) || !(std::fabs(Length(l.direction) - 1) < 1e-3f))
        reader_.Fail(Indexed("nodes", node) + ": degenerate transform");
    lights_.push_back(pl);
}

void Loader::SetCamera(size_t node, const Mat4 &world) {
    int ci = model_.nodes[node].camera;
    const tinygltf::Camera &gc = model_.cameras[ci];
    // Every camera node is listed (mg-render --camera picks one); orthographic ones are
    // listed by name and refused there.
    Camera c;
    const std::string &name = !model_.nodes[node].name.empty() ? model_.nodes[node].name : gc.name;
    c.name = (name.empty() ? std::string() : "'" + Printable(name) + "' ") + "(" +
             Indexed("cameras", ci) + ", " + Indexed("nodes", node) + ")";
    c.fromFile = true;
    if (gc.type != "perspective") {
        c.orthographic = true;
        notes_.Add(NodeSubject(node), gc.type + " camera " + Indexed("cameras", ci) +
                                          " (not rendered: only perspective cameras are)");
        cameras_.push_back({c, TransformPoint(world, Vec3d(0, 0, 0))});
        return;
    }
    const tinygltf::PerspectiveCamera &pc = gc.perspective;
    std::string jp = Indexed("cameras", ci) + ".perspective";
    if (!std::isfinite(pc.yfov) || pc.yfov <= 0 || pc.yfov >= kPiD)
        reader_.Fail(jp + ".yfov: must lie in (0, pi)");
    if (!std::isfinite(pc.aspectRatio) || pc.aspectRatio < 0)
        reader_.Fail(jp + ".aspectRatio: must be positive");
    Vec3d f = TransformVector(world, Vec3d(0, 0, -1));
    Vec3d u = TransformVector(world, Vec3d(0, 1, 0));
    Vec3d r = Cross(f, u);
    if (!(Length(r) > 0) || !IsFinite(r))
        reader_.Fail(Indexed("nodes", node) + ": degenerate camera transform");
    f = Normalize(f);
    r = Normalize(Cross(f, u));
    u = Cross(r, f);  // orthonormal even under shear or non-uniform scale
    // A finite but huge transform can overflow inside Normalize (to zero or NaN).
    if (!IsFinite(f) || !IsFinite(r) || !(std::fabs(Length(f) - 1) < 1e-6) ||
        !(std::fabs(Length(r) - 1) < 1e-6))
        reader_.Fail(Indexed("nodes", node) + ": degenerate camera transform");
    c.forward = Vec3(f);
    c.up = Vec3(u);
    c.right = Vec3(r);
    c.yfov = float(pc.yfov);
    c.aspect = float(pc.aspectRatio);
    cameras_.push_back({c, TransformPoint(world, Vec3d(0, 0, 0))});
}

void Loader::Finish() {
    Vec3d lo(INFINITY, INFINITY, INFINITY), hi(-INFINITY, -INFINITY, -INFINITY);
    for (uint32_t i : scene_.indices) {
        lo = Min(lo, world_[i]);
        hi = Max(hi, world_[i]);
    }
    scene_.origin = scene_.indices.empty() ? Vec3d() : (lo + hi) * 0.5;
    scene_.positions.resize(world_.size());
    for (size_t i = 0; i < world_.size(); ++i) {
        scene_.positions[i] = Vec3(world_[i] - scene_.origin);
        if (!IsFinite(scene_.positions[i]))
            reader_.Fail("POSITION: a vertex lies beyond float range of the scene centre");
    }
    for (uint32_t i : scene_.indices) scene_.bounds.Extend(scene_.positions[i]);
    // Within the traceable range, so also a diagonal that fits a float (every stage scales
    // offsets and the default camera by it).
    if (!scene_.bounds.Empty() &&
        (!Traceable(scene_.bounds.lower) || !Traceable(scene_.bounds.upper)))
        reader_.Fail("POSITION: the geometry reaches " + Reach(scene_.bounds) +
                     " from the scene centre, beyond the " + Reach(kMaxSceneCoordinate) +
                     " that can be ray traced (scale the scene down)");
    for (uint32_t t = 0; t < scene_.TriangleCount(); ++t)
        if (scene_.materials[scene_.triangleMaterial[t]].IsEmissive() && scene_.TriangleArea(t) > 0)
            scene_.emissiveTriangles.push_back(t);
    for (PendingLight &pl : lights_) {
        pl.light.position = Vec3(pl.position - scene_.origin);
        if (!Traceable(pl.light.position))
            reader_.Fail("KHR_lights_punctual: a light lies beyond " + Reach(kMaxSceneCoordinate) +
                         " of the scene centre (the range that can be ray traced)");
        scene_.lights.push_back(pl.light);
    }
    for (PendingCamera &pc : cameras_) {
        pc.camera.position = Vec3(pc.position - scene_.origin);
        if (!Traceable(pc.camera.position))
            reader_.Fail("camera " + pc.camera.name + ": lies beyond " +
                         Reach(kMaxSceneCoordinate) +
                         " of the scene centre (the range that can be ray traced)");
        scene_.cameras.push_back(pc.camera);
    }
    DefaultCamera();
    SelectCamera(&scene_, "");  // the first perspective camera, if any
}

// Outside the bounding sphere on the +Z side, a little above, looking at the centre.
void Loader::DefaultCamera() {
    Camera &c = scene_.camera;
    c = Camera();
    c.name = "the default framing";
    c.yfov = 50 * kPi / 180;
    c.aspect = 0;
    c.fromFile = false;
    Vec3 centre = scene_.bounds.Empty() ? Vec3() : scene_.bounds.Center();
    float radius = 0.5f * scene_.Diagonal();
    if (!(radius > 0)) radius = 1;
    Vec3 away = Normalize(Vec3(0, 0.3f, 1));
    c.position = centre + away * (1.1f * radius / std::sin(0.5f * c.yfov));
    c.forward = -away;
    c.right = Normalize(Cross(c.forward, Vec3(0, 1, 0)));
    c.up = Cross(c.right, c.forward);
}

// tinygltf's image-loader hook: keeps the encoded bytes, decodes nothing (ConvertMaterials
// decodes the images that used materials reference, with image_decoder.h; tinygltf's own
// loader would run stb_image on every image). A bufferView image is skipped here: tinygltf
// passes it without checking the view against the buffer, and ConvertMaterials reads it
// through the checked view.
bool KeepImageBytes(tinygltf::Image *image, const int index, std::string *, std::string *, int,
                    int, const unsigned char *bytes, int size, void *user) {
    if (image->bufferView >= 0 || index < 0) return true;
    auto *images = static_cast<EncodedImages *>(user);
    if (images->bytes.size() <= size_t(index)) {
        images->bytes.resize(size_t(index) + 1);
        images->delivered.resize(size_t(index) + 1, 0);
    }
    images->bytes[index].assign(bytes, bytes + std::max(size, 0));
    images->delivered[index] = 1;
    return true;
}

// tinygltf's existence check opens the file, which blocks on a FIFO: stat instead.
bool RegularFileExists(const std::string &path, void *) {
    struct stat st {};
    return stat(path.c_str(), &st) == 0 && S_ISREG(st.st_mode);
}

// tinygltf reads buffers and images through this, so every file a scene uses is hashed. Only
// regular files up to 4 GiB: a URI naming a FIFO or a device would block or never end.
bool HashingReadWholeFile(std::vector<unsigned char> *out, std::string *err,
                          const std::string &path, void *user) {
    struct stat st {};
    if (stat(path.c_str(), &st) != 0 || !S_ISREG(st.st_mode) ||
        uint64_t(st.st_size) >= (uint64_t(1) << 32)) {
        if (err) *err += Printable(path) + ": not a regular file of at most 4 GiB\n";
        return false;
    }
    if (!tinygltf::ReadWholeFile(out, err, path, nullptr)) return false;
    auto *hasher = static_cast<ContentHasher *>(user);
    hasher->UpdateU64(out->size());
    hasher->Update(out->data(), out->size());
    return true;
}

std::string OneLine(std::string s) {
    while (!s.empty() && (s.back() == '\n' || s.back() == ' ')) s.pop_back();
    for (char &c : s)
        if (c == '\n') c = ';';
    return s;
}

}  // namespace

void SceneNotes::Add(const std::string &subject, const std::string &what) {
    const std::string s = Printable(subject), w = Printable(what);
    for (Entry &e : entries_) {
        if (e.subject != s) continue;
        for (const std::string &item : e.items)
            if (item == w) return;
        e.items.push_back(w);
        return;
    }
    entries_.push_back({s, {w}});
}

bool SceneNotes::Mentions(const std::string &text) const {
    for (const Entry &e : entries_)
        for (const std::string &item : e.items)
            if (item.find(text) != std::string::npos) return true;
    return false;
}

std::vector<std::string> SceneNotes::Lines() const {
    std::vector<std::string> lines;
    for (const Entry &e : entries_) {
        std::string line = e.subject + ": ";
        for (size_t i = 0; i < e.items.size(); ++i) line += (i ? "; " : "") + e.items[i];
        lines.push_back(line);
    }
    return lines;
}

std::string Subject(const char *kind, const char *array, size_t index, const std::string &name) {
    if (name.empty()) return Indexed(array, index);
    return std::string(kind) + " '" + name + "' (" + Indexed(array, index) + ")";
}

std::string Printable(const std::string &s) {
    constexpr size_t kMax = 200;
    std::string out;
    for (char c : s.substr(0, kMax)) out += (unsigned char)c < 32 || c == 127 ? '?' : c;
    return s.size() > kMax ? out + "..." : out;
}

Scene LoadScene(const std::string &path, const LoadOptions &options) {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw FormatError(path, FormatError::kNoOffset, "cannot open file");
    std::vector<unsigned char> bytes((std::istreambuf_iterator<char>(in)),
                                     std::istreambuf_iterator<char>());
    if (in.bad()) throw FormatError(path, FormatError::kNoOffset, "read error");
    if (bytes.empty()) throw FormatError(path, 0, "empty file");
    if (bytes.size() >= (uint64_t(1) << 32))
        throw FormatError(path, FormatError::kNoOffset, "file larger than 4 GiB");

    ContentHasher hasher;
    hasher.UpdateU64(bytes.size());
    hasher.Update(bytes.data(), bytes.size());

    tinygltf::TinyGLTF gltf;
    tinygltf::FsCallbacks fs{&RegularFileExists, &tinygltf::ExpandFilePath,
                             &HashingReadWholeFile, &tinygltf::WriteWholeFile, &hasher};
    gltf.SetFsCallbacks(fs);
    EncodedImages images;
    gltf.SetImageLoader(&KeepImageBytes, &images);
    size_t slash = path.find_last_of('/');
    std::string baseDir = slash == std::string::npos ? "." : path.substr(0, slash);
    if (baseDir.empty()) baseDir = "/";

    tinygltf::Model model;
    std::string err, warn;
    bool glb = bytes.size() >= 4 && std::memcmp(bytes.data(), "glTF", 4) == 0;
    bool ok = false;
    try {
        ok = glb ? gltf.LoadBinaryFromMemory(&model, &err, &warn, bytes.data(),
                                             unsigned(bytes.size()), baseDir)
                 : gltf.LoadASCIIFromString(&model, &err, &warn,
                                            reinterpret_cast<const char *>(bytes.data()),
                                            unsigned(bytes.size()), baseDir);
    } catch (const std::bad_alloc &) {
        throw;
    } catch (const std::exception &e) {
        // tinygltf can throw on malformed input (fuzz_scene: std::out_of_range from a GLB):
        // the file's fault, so a format error like any other.
        throw FormatError(path, FormatError::kNoOffset, "glTF: " + OneLine(e.what()));
    }
    if (!ok) {
        std::string why = OneLine(err.empty() ? warn : err);
        bool json = why.find("json.exception") != std::string::npos;
        throw FormatError(path, FormatError::kNoOffset, (json ? "invalid JSON: " : "glTF: ") + why);
    }

    // The glTF specification: a loader must refuse a scene that requires an extension it does
    // not implement (rendering without it gives a wrong image).
    for (const std::string &e : model.extensionsRequired)
        if (e != "KHR_lights_punctual" && e != "KHR_materials_emissive_strength")
            throw FormatError(path, FormatError::kNoOffset,
                              "extensionsRequired: " + Printable(e) +
                                  " is not implemented (only KHR_lights_punctual and "
                                  "KHR_materials_emissive_strength are)");

    Scene scene;
    scene.path = path;
    MaterialOptions materialOptions;
    materialOptions.allowMissingTextures = options.allowMissingTextures;
    materialOptions.memoryBudget = options.memoryBudget;
    Loader loader(model, path, images, materialOptions, &scene);
    loader.SetLightScale(WattsPerSrPerUnit(options.lightUnits));
    loader.Run();
    scene.fileHash = hasher.Digest();
    scene.contentHash = SceneContentHash(scene);
    scene.ignored = loader.notes().Lines();
    if (!options.quiet)
        for (const std::string &line : scene.ignored)
            std::fprintf(stderr, "%s: note: %s: %s\n", options.program.c_str(), path.c_str(),
                         line.c_str());
    return scene;
}

// From inside when enclosed (scene.h); DefaultCamera made the framing it replaces.
bool FrameFromInsideWhenEnclosed(Scene *scene, const RayTracer &tracer) {
    if (scene->bounds.Empty()) return false;
    const Vec3 centre = scene->bounds.Center();
    const float eps = scene->RayEpsilon();
    RayHit hit;
    for (int axis = 0; axis < 3; ++axis)
        for (float sign : {-1.0f, 1.0f}) {
            Vec3 d(0, 0, 0);
            d[axis] = sign;
            if (!tracer.Intersect(centre, d, eps, 1e30f, &hit)) return false;
        }
    const Vec3 away = Normalize(Vec3(0, 0.3f, 1));
    if (!tracer.Intersect(centre, away, eps, 1e30f, &hit)) return false;
    Camera &c = scene->camera;
    c.position = centre + away * (0.8f * hit.t);
    c.forward = -away;
    c.right = Normalize(Cross(c.forward, Vec3(0, 1, 0)));
    c.up = Cross(c.right, c.forward);
    c.yfov = 60 * kPi / 180;
    c.name = "the default framing, from inside";
    return true;
}

}  // namespace mg
