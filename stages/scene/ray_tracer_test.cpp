// RayTracer on closed-form geometry, and loading the bundled and shared scenes.
#include "stages/scene/ray_tracer.h"

#include <gtest/gtest.h>

#include <filesystem>

#include "stages/scene/test_gltf.h"

namespace mg {
namespace {

LoadOptions Quiet() {
    LoadOptions o;
    o.quiet = true;
    return o;
}

// Two parallel triangles facing +Z at z = 0 and z = -2 (world), 1e5 units from the origin.
Scene TwoTriangles() {
    test::TestGltf g;
    int p = g.Floats({0, 0, 0, 2, 0, 0, 0, 2, 0, 0, 0, -2, 2, 0, -2, 0, 2, -2}, 3);
    std::string dir = test::TestDir();
    return LoadScene(
        g.Write(dir, "t", test::OneMesh(p, -1, -1, -1, -1, ",\"translation\":[1e5,0,0]")), Quiet());
}

TEST(RayTracer, HitsKnownTriangleAtKnownDistance) {
    Scene s = TwoTriangles();
    RayTracer rt(s);
    Vec3 org = Vec3(Vec3d(1e5 + 0.5, 0.25, 3) - s.origin);
    RayHit hit;
    ASSERT_TRUE(rt.Intersect(org, Vec3(0, 0, -1), 0, 100, &hit));
    EXPECT_EQ(hit.triangle, 0u);
    EXPECT_NEAR(hit.t, 3, 1e-5);
    EXPECT_NEAR(hit.u, 0.25, 1e-5);  // (0.5, 0.25) = u * (2,0) + v * (0,2)
    EXPECT_NEAR(hit.v, 0.125, 1e-5);
    SurfacePoint sp = MakeSurfacePoint(s, hit.triangle, hit.u, hit.v, Vec3(0, 0, -1),
                                       org + Vec3(0, 0, -1) * hit.t);
    EXPECT_TRUE(sp.frontFace);
    EXPECT_EQ(sp.ng, Vec3(0, 0, 1));
    // tmin past the first triangle: the second one, 5 away.
    ASSERT_TRUE(rt.Intersect(org, Vec3(0, 0, -1), 3.5f, 100, &hit));
    EXPECT_EQ(hit.triangle, 1u);
    EXPECT_NEAR(hit.t, 5, 1e-5);
    // Outside both triangles, and pointing away.
    EXPECT_FALSE(rt.Intersect(org + Vec3(5, 0, 0), Vec3(0, 0, -1), 0, 100, &hit));
    EXPECT_FALSE(rt.Intersect(org, Vec3(0, 0, 1), 0, 100, &hit));
}

TEST(RayTracer, Occluded) {
    Scene s = TwoTriangles();
    RayTracer rt(s);
    Vec3 org = Vec3(Vec3d(1e5 + 0.5, 0.25, 3) - s.origin);
    EXPECT_TRUE(rt.Occluded(org, Vec3(0, 0, -1), 0, 10));
    EXPECT_FALSE(rt.Occluded(org, Vec3(0, 0, -1), 0, 2.9f));  // stops short
    EXPECT_TRUE(rt.Occluded(org, Vec3(0, 0, -1), 3.5f, 10));  // the back triangle
    EXPECT_FALSE(rt.Occluded(org, Vec3(0, 0, -1), 5.5f, 10));
    EXPECT_FALSE(rt.Occluded(org, Vec3(0, 0, 1), 0, 10));
}

TEST(RayTracer, FlushToZero) {
    EnableFlushToZero();
    volatile float tiny = 1e-38f;
    volatile float r = tiny * 1e-3f;  // denormal result, flushed
    EXPECT_EQ(r, 0.0f);
}

// A scene whose camera centre ray hits something and whose lights have positive power.
void CheckLoadsAndRenders(const std::string &path, size_t minTriangles) {
    Scene s = LoadScene(path, Quiet());
    EXPECT_GE(s.TriangleCount(), minTriangles) << path;
    EXPECT_TRUE(s.camera.fromFile) << path;
    EXPECT_FALSE(s.lights.empty() && s.emissiveTriangles.empty()) << path;
    for (const PunctualLight &l : s.lights) EXPECT_GT(MaxComponent(l.Power()), 0) << path;
    EXPECT_LT(Length(s.bounds.Center()), 1e-3f * s.Diagonal()) << path;
    RayTracer rt(s);
    RayHit hit;
    EXPECT_TRUE(rt.Intersect(s.camera.position, s.camera.forward, 0, 1e30f, &hit)) << path;
}

TEST(BundledScenes, RoomSpot) {
    std::string path = std::string(MG_SOURCE_DIR) + "/scenes/room-spot.gltf";
    CheckLoadsAndRenders(path, 32);
    Scene s = LoadScene(path, Quiet());
    ASSERT_EQ(s.lights.size(), 1u);
    EXPECT_EQ(s.lights[0].type, LightType::kSpot);
    EXPECT_NEAR(s.lights[0].Power().x, 0.514394, 1e-5);  // scenes/README.md
    EXPECT_NEAR(s.lights[0].direction.y, 1, 1e-6);
    EXPECT_TRUE(s.ignored.empty());
    // The room is closed: every ray from the camera hits a wall.
    RayTracer rt(s);
    RayHit hit;
    for (int i = 0; i < 64; ++i) {
        Vec3 d = Normalize(Vec3(std::cos(i * 0.7f), std::sin(i * 1.3f), std::cos(i * 2.1f)));
        EXPECT_TRUE(rt.Intersect(s.camera.position, d, 0, 1e30f, &hit));
    }
}

TEST(BundledScenes, RoomArea) {
    std::string path = std::string(MG_SOURCE_DIR) + "/scenes/room-area.gltf";
    CheckLoadsAndRenders(path, 34);
    Scene s = LoadScene(path, Quiet());
    ASSERT_EQ(s.emissiveTriangles.size(), 2u);
    double power = 0;
    for (uint32_t t : s.emissiveTriangles) {
        EXPECT_LT(s.GeometricNormal(t).y, -0.999f);  // faces down
        power += kPiD * s.materials[s.triangleMaterial[t]].emission.x * s.TriangleArea(t);
    }
    EXPECT_NEAR(power, 0.514394, 1e-5);  // equals the spot's
}

void SharedScene(const std::string &relative, size_t minTriangles) {
    std::string path = "/work/shared/scenes/" + relative;
    if (!std::filesystem::exists(path)) GTEST_SKIP() << path << " not present";
    CheckLoadsAndRenders(path, minTriangles);
}

TEST(SharedScenes, CornellBoxSpot) { SharedScene("cornell-box/cornell-box-spot.gltf", 34); }
TEST(SharedScenes, CornellBox) { SharedScene("cornell-box/cornell-box.gltf", 36); }
TEST(SharedScenes, LivingRoomSpot) { SharedScene("living-room/living-room-spot.gltf", 143163); }
TEST(SharedScenes, ModernHall) { SharedScene("modern-hall/modern-hall.gltf", 31051); }

}  // namespace
}  // namespace mg
