#include "tests/support/test_scenes.h"

#include <gtest/gtest.h>
#include <unistd.h>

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

std::string TempPath(const std::string &name) {
    return ::testing::TempDir() + "/mg_" + std::to_string(getpid()) + "_" + name;
}

}  // namespace mg::testing
