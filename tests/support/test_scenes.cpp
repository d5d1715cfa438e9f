#include "tests/support/test_scenes.h"
#include "tests/support/scratch_dir.h"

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
    return mg::test::ScratchPath(name);
}

}  // namespace mg::testing
