#include "tests/support/test_scenes.h"
#include "tests/support/scratch_dir.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <array>
#include <cmath>
#include <map>
#include <vector>

namespace mg::testing {

uint32_t AddQuad(Scene *scene, const Vec3 &c, const Vec3 &u, const Vec3 &v, const Rgb &albedo,
                 const Rgb &emission, bool emissiveDoubleSided) {
    Material m;
    m.name = "quad" + std::to_string(scene->materials.size());
    m.baseColor = albedo;
    m.emission = emission;
    m.doubleSided = emissiveDoubleSided;
    uint32_t mat = uint32_t(scene->materials.size());
    scene->materials.push_back(m);
    uint32_t base = uint32_t(scene->positions.size());
    // Corners c-u-v, c+u-v, c+u+v, c-u+v: counter-clockwise seen from the side Cross(u, v).
    Vec3 corners[4] = {c - u - v, c + u - v, c + u + v, c - u + v};
    Vec3 n = Normalize(Cross(u, v));
    for (const Vec3 &p : corners) {
        scene->positions.push_back(p);
        scene->normals.push_back(n);
        scene->uvs.push_back(0);
        scene->uvs.push_back(0);
    }
    uint32_t tris[6] = {0, 1, 2, 0, 2, 3};
    for (uint32_t t : tris) scene->indices.push_back(base + t);
    for (int k = 0; k < 2; ++k) {
        scene->triangleMaterial.push_back(mat);
        scene->triangleSmooth.push_back(0);
    }
    return mat;
}

uint32_t AddBox(Scene *scene, const Vec3 &c, const Vec3 &h, const Rgb &albedo) {
    // Six outward quads sharing one material (the first AddQuad makes it).
    const Vec3 x(h.x, 0, 0), y(0, h.y, 0), z(0, 0, h.z);
    const uint32_t mat = AddQuad(scene, c + y, z, x, albedo, Rgb(0, 0, 0));  // top, +y
    const size_t first = scene->triangleMaterial.size();
    AddQuad(scene, c - y, x, z, albedo, Rgb(0, 0, 0));  // bottom, -y
    AddQuad(scene, c + x, y, z, albedo, Rgb(0, 0, 0));  // +x
    AddQuad(scene, c - x, z, y, albedo, Rgb(0, 0, 0));  // -x
    AddQuad(scene, c + z, x, y, albedo, Rgb(0, 0, 0));  // +z
    AddQuad(scene, c - z, y, x, albedo, Rgb(0, 0, 0));  // -z
    for (size_t t = first; t < scene->triangleMaterial.size(); ++t) scene->triangleMaterial[t] = mat;
    scene->materials.resize(mat + 1);
    return mat;
}

void FinishScene(Scene *scene) {
    scene->bounds = Bounds3();
    for (const Vec3 &p : scene->positions) scene->bounds.Extend(p);
    scene->emissiveTriangles.clear();
    for (uint32_t t = 0; t < scene->TriangleCount(); ++t)
        if (scene->materials[scene->triangleMaterial[t]].IsEmissive() && scene->TriangleArea(t) > 0)
            scene->emissiveTriangles.push_back(t);
    if (scene->path.empty()) scene->path = "<test scene>";
}

Scene MakeClosedBox(float h, const Rgb &albedo, const Rgb &emission) {
    Scene s;
    s.path = "<closed box>";
    s.contentHash = 0x1234;
    // Each face: centre at h along an axis, u x v pointing inward.
    AddQuad(&s, {0, -h, 0}, {h, 0, 0}, {0, 0, -h}, albedo, emission, false);  // floor, normal +y
    AddQuad(&s, {0, h, 0}, {h, 0, 0}, {0, 0, h}, albedo, emission, false);    // ceiling, -y
    AddQuad(&s, {-h, 0, 0}, {0, h, 0}, {0, 0, h}, albedo, emission, false);   // left, +x
    AddQuad(&s, {h, 0, 0}, {0, 0, h}, {0, h, 0}, albedo, emission, false);    // right, -x
    AddQuad(&s, {0, 0, -h}, {h, 0, 0}, {0, h, 0}, albedo, emission, false);   // back, +z
    AddQuad(&s, {0, 0, h}, {0, h, 0}, {h, 0, 0}, albedo, emission, false);    // front, -z
    FinishScene(&s);
    return s;
}

Scene MakeSphereInterior(float radius, int subdivisions, const Rgb &albedo) {
    Scene s;
    s.path = "<sphere interior>";
    s.contentHash = 0x5f3e7e;
    Material m;
    m.name = "sphere";
    m.baseColor = albedo;
    s.materials.push_back(m);
    // The icosahedron, then each triangle cut in four with midpoints pushed onto the sphere.
    const double t = (1 + std::sqrt(5.0)) / 2;
    std::vector<Vec3d> v = {{-1, t, 0}, {1, t, 0}, {-1, -t, 0}, {1, -t, 0}, {0, -1, t}, {0, 1, t},
                            {0, -1, -t}, {0, 1, -t}, {t, 0, -1}, {t, 0, 1}, {-t, 0, -1}, {-t, 0, 1}};
    for (Vec3d &p : v) p = p / Length(p);
    std::vector<std::array<int, 3>> f = {
        {0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11}, {1, 5, 9}, {5, 11, 4},
        {11, 10, 2}, {10, 7, 6}, {7, 1, 8},  {3, 9, 4},  {3, 4, 2},   {3, 2, 6}, {3, 6, 8},
        {3, 8, 9},  {4, 9, 5},  {2, 4, 11},  {6, 2, 10}, {8, 6, 7},   {9, 8, 1}};
    for (int level = 0; level < subdivisions; ++level) {
        std::map<std::pair<int, int>, int> mid;
        auto midpoint = [&](int a, int b) {
            const auto key = std::minmax(a, b);
            auto it = mid.find(key);
            if (it != mid.end()) return it->second;
            Vec3d p = v[a] + v[b];
            v.push_back(p / Length(p));
            return mid[key] = int(v.size()) - 1;
        };
        std::vector<std::array<int, 3>> next;
        for (const auto &tri : f) {
            const int a = midpoint(tri[0], tri[1]), b = midpoint(tri[1], tri[2]),
                      c = midpoint(tri[2], tri[0]);
            next.push_back({tri[0], a, c});
            next.push_back({tri[1], b, a});
            next.push_back({tri[2], c, b});
            next.push_back({a, b, c});
        }
        f.swap(next);
    }
    for (const Vec3d &p : v) {
        s.positions.push_back(Vec3(p * double(radius)));
        s.normals.push_back(Vec3(-p));
        s.uvs.push_back(0);
        s.uvs.push_back(0);
    }
    // The icosahedron's faces are counter-clockwise seen from outside: swap two corners so
    // that the inside is the front.
    for (const auto &tri : f) {
        s.indices.push_back(uint32_t(tri[0]));
        s.indices.push_back(uint32_t(tri[2]));
        s.indices.push_back(uint32_t(tri[1]));
        s.triangleMaterial.push_back(0);
        s.triangleSmooth.push_back(0);
    }
    FinishScene(&s);
    return s;
}

std::string TempPath(const std::string &name) {
    return mg::test::ScratchPath(name);
}

}  // namespace mg::testing
