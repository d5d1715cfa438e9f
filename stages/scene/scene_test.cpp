// LoadScene and the scene helpers, on small hand-built glTF files with known answers.
#include "stages/scene/scene.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <png.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

#include "formats/common/format_error.h"
#include "stages/scene/ray_tracer.h"
#include "stages/scene/test_gltf.h"

namespace mg {
namespace {

using test::OneMesh;
using test::TestDir;
using test::TestGltf;
using ::testing::HasSubstr;

const std::vector<float> kTriangle = {0, 0, 0, 1, 0, 0, 0, 1, 0};  // CCW seen from +Z

LoadOptions Quiet() {
    LoadOptions o;
    o.quiet = true;
    return o;
}

Vec3d World(const Scene &s, uint32_t tri, int k) { return Vec3d(s.Vertex(tri, k)) + s.origin; }

void ExpectNear(const Vec3d &a, const Vec3d &b, double tol = 1e-5) {
    EXPECT_NEAR(a.x, b.x, tol);
    EXPECT_NEAR(a.y, b.y, tol);
    EXPECT_NEAR(a.z, b.z, tol);
}

// Loads a file expected to fail; returns the message after checking it names the file.
std::string LoadError(const std::string &path) {
    try {
        LoadScene(path, Quiet());
    } catch (const FormatError &e) {
        EXPECT_THAT(e.what(), HasSubstr(path));
        EXPECT_EQ(e.path(), path);
        return e.what();
    }
    ADD_FAILURE() << "no FormatError for " << path;
    return "";
}

Scene LoadTriangleWithNode(const std::string &nodeExtra) {
    TestGltf g;
    int p = g.Floats(kTriangle, 3);
    return LoadScene(g.Write(TestDir(), "t", OneMesh(p, -1, -1, -1, -1, nodeExtra)), Quiet());
}

// Transforms
TEST(SceneLoader, TrsTransform) {
    // T (1,2,3) * R (90 deg about Z) * S (2): (1,0,0) -> (2,0,0) -> (0,2,0) -> (1,4,3).
    double h = std::sqrt(0.5);
    Scene s =
        LoadTriangleWithNode(",\"translation\":[1,2,3],\"rotation\":[0,0," + std::to_string(h) +
                             "," + std::to_string(h) + "],\"scale\":[2,2,2]");
    ASSERT_EQ(s.TriangleCount(), 1u);
    ExpectNear(World(s, 0, 0), {1, 2, 3});
    ExpectNear(World(s, 0, 1), {1, 4, 3});
    ExpectNear(World(s, 0, 2), {-1, 2, 3});
}

TEST(SceneLoader, MatrixTransform) {
    // Column-major: scale y by 3, translate by (5, 0, -1).
    Scene s = LoadTriangleWithNode(",\"matrix\":[1,0,0,0, 0,3,0,0, 0,0,1,0, 5,0,-1,1]");
    ExpectNear(World(s, 0, 1), {6, 0, -1});
    ExpectNear(World(s, 0, 2), {5, 3, -1});
}

TEST(SceneLoader, NestedHierarchy) {
    TestGltf g;
    int p = g.Floats(kTriangle, 3);
    // root (translate x+10) -> middle (scale 2) -> leaf (translate y+1, holds the mesh)
    std::string members =
        "\"meshes\":[{\"primitives\":[{\"attributes\":{\"POSITION\":" + std::to_string(p) +
        "}}]}],\"nodes\":[{\"children\":[1],\"translation\":[10,0,0]},"
        "{\"children\":[2],\"scale\":[2,2,2]},{\"mesh\":0,\"translation\":[0,1,0]}],"
        "\"scenes\":[{\"nodes\":[0]}],\"scene\":0";
    Scene s = LoadScene(g.Write(TestDir(), "t", members), Quiet());
    ExpectNear(World(s, 0, 0), {10, 2, 0});
    ExpectNear(World(s, 0, 1), {12, 2, 0});
    ExpectNear(World(s, 0, 2), {10, 4, 0});
}

TEST(SceneLoader, MirrorTransformKeepsFrontSide) {
    // Scale x by -1: the geometric front must still be +Z, like the transformed normal.
    TestGltf g;
    int p = g.Floats(kTriangle, 3);
    int n = g.Floats({0, 0, 1, 0, 0, 1, 0, 0, 1}, 3);
    Scene s = LoadScene(g.Write(TestDir(), "t", OneMesh(p, -1, n, -1, -1, ",\"scale\":[-1,1,1]")),
                        Quiet());
    EXPECT_NEAR(s.GeometricNormal(0).z, 1, 1e-6);
    EXPECT_NEAR(s.normals[0].z, 1, 1e-6);
}

// Index types
template <typename T>
void CheckIndexType() {
    TestGltf g;
    // A unit quad in the z = 0 plane, two triangles.
    int p = g.Floats({0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0}, 3);
    int i = g.Indices(std::vector<T>{0, 1, 2, 0, 2, 3});
    Scene s = LoadScene(g.Write(TestDir(), "t", OneMesh(p, i)), Quiet());
    ASSERT_EQ(s.TriangleCount(), 2u);
    EXPECT_EQ(s.indices, (std::vector<uint32_t>{0, 1, 2, 0, 2, 3}));
    ExpectNear(World(s, 1, 2), {0, 1, 0});
    EXPECT_NEAR(s.TriangleArea(0) + s.TriangleArea(1), 1.0, 1e-6);
}

TEST(SceneLoader, IndicesU8) { CheckIndexType<uint8_t>(); }
TEST(SceneLoader, IndicesU16) { CheckIndexType<uint16_t>(); }
TEST(SceneLoader, IndicesU32) { CheckIndexType<uint32_t>(); }

TEST(SceneLoader, NonIndexed) {
    TestGltf g;
    int p = g.Floats({0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1, 1, 0, 1, 0, 1, 1}, 3);
    Scene s = LoadScene(g.Write(TestDir(), "t", OneMesh(p)), Quiet());
    ASSERT_EQ(s.TriangleCount(), 2u);
    ExpectNear(World(s, 1, 0), {0, 0, 1});
    ExpectNear(World(s, 1, 2), {0, 1, 1});
}

// Normals
TEST(SceneLoader, MissingNormalsGiveFlatShading) {
    Scene s = LoadTriangleWithNode("");
    ASSERT_EQ(s.triangleSmooth.size(), 1u);
    EXPECT_EQ(s.triangleSmooth[0], 0);
    // Seen from -Z the ray hits the back side: ng and ns both face the ray.
    SurfacePoint sp = MakeSurfacePoint(s, 0, 0.2f, 0.2f, Vec3(0, 0, 1), Vec3());
    EXPECT_FALSE(sp.frontFace);
    EXPECT_EQ(sp.ng, Vec3(0, 0, -1));
    EXPECT_EQ(sp.ns, sp.ng);
}

TEST(SceneLoader, VertexNormalsInterpolatedAndFlipped) {
    TestGltf g;
    int p = g.Floats(kTriangle, 3);
    float a = std::sqrt(0.5f);
    int n = g.Floats({a, 0, a, a, 0, a, a, 0, a}, 3);
    Scene s = LoadScene(g.Write(TestDir(), "t", OneMesh(p, -1, n)), Quiet());
    EXPECT_EQ(s.triangleSmooth[0], 1);
    SurfacePoint front = MakeSurfacePoint(s, 0, 0.3f, 0.3f, Vec3(0, 0, -1), Vec3());
    EXPECT_TRUE(front.frontFace);
    EXPECT_NEAR(front.ns.x, a, 1e-6);
    EXPECT_NEAR(front.ns.z, a, 1e-6);
    SurfacePoint back = MakeSurfacePoint(s, 0, 0.3f, 0.3f, Vec3(0, 0, 1), Vec3());
    EXPECT_NEAR(back.ns.x, -a, 1e-6);
    EXPECT_NEAR(back.ns.z, -a, 1e-6);
}

TEST(SceneLoader, DegenerateTriangleHasFiniteNormalAndDoesNotEmit) {
    TestGltf g;
    int p = g.Floats({0, 0, 0, 1, 0, 0, 2, 0, 0, /*good*/ 0, 0, 0, 1, 0, 0, 0, 1, 0}, 3);
    std::string mat = ",\"materials\":[{\"emissiveFactor\":[1,1,1]}]";
    Scene s = LoadScene(g.Write(TestDir(), "t", OneMesh(p, -1, -1, -1, 0) + mat), Quiet());
    ASSERT_EQ(s.TriangleCount(), 2u);
    EXPECT_EQ(s.TriangleArea(0), 0.0f);
    EXPECT_TRUE(IsFinite(s.GeometricNormal(0)));
    EXPECT_EQ(s.emissiveTriangles, std::vector<uint32_t>{1});
    SurfacePoint sp = MakeSurfacePoint(s, 0, 0.3f, 0.3f, Vec3(0, 0, -1), Vec3());
    EXPECT_TRUE(IsFinite(sp.ng) && IsFinite(sp.ns));
}

// Materials
TEST(SceneLoader, BaseColorFactorAndDefaultMaterial) {
    TestGltf g;
    int p = g.Floats({0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1, 1, 0, 1, 0, 1, 1}, 3);
    // Two primitives: one with a material, one without.
    std::string members =
        "\"meshes\":[{\"primitives\":[{\"attributes\":{\"POSITION\":" + std::to_string(p) +
        "},\"material\":0}]}],\"nodes\":[{\"mesh\":0}],"
        "\"materials\":[{\"name\":\"paint\",\"pbrMetallicRoughness\":"
        "{\"baseColorFactor\":[0.25,0.5,0.75,0.8]},\"doubleSided\":true}]";
    Scene s = LoadScene(g.Write(TestDir(), "t", members), Quiet());
    ASSERT_EQ(s.materials.size(), 2u);  // glTF's one + the default
    const Material &m = s.materials[s.triangleMaterial[0]];
    EXPECT_EQ(m.name, "paint");
    EXPECT_EQ(m.baseColor, Rgb(0.25f, 0.5f, 0.75f));
    EXPECT_FLOAT_EQ(m.baseAlpha, 0.8f);
    EXPECT_TRUE(m.doubleSided);
    EXPECT_EQ(AlbedoAt(s, 1, 0.2f, 0.2f), Rgb(0.25f, 0.5f, 0.75f));
    EXPECT_EQ(s.materials.back().baseColor, Rgb(1, 1, 1));
}

// A 2x2 RGBA PNG: left column opaque, right column transparent.
//   (0,0) = (255,128,0,255)  (1,0) = (0,0,255,0)
//   (0,1) = (0,255,0,255)    (1,1) = (255,255,255,0)
std::string WriteTestPng(const std::string &dir) {
    const unsigned char pixels[] = {255, 128, 0, 255, 0,   0,   255, 0,
                                    0,   255, 0, 255, 255, 255, 255, 0};
    png_image image{};
    image.version = PNG_IMAGE_VERSION;
    image.width = 2;
    image.height = 2;
    image.format = PNG_FORMAT_RGBA;
    std::string path = dir + "/tex.png";
    EXPECT_TRUE(png_image_write_to_file(&image, path.c_str(), 0, pixels, 0, nullptr));
    return path;
}

float Srgb(int c) {
    float x = c / 255.0f;
    return x <= 0.04045f ? x / 12.92f : std::pow((x + 0.055f) / 1.055f, 2.4f);
}

// A unit quad in z = 0 with uv = xy, textured, optionally alpha-masked; and a wall behind it.
std::string TexturedQuad(const std::string &dir, const std::string &materialExtra) {
    WriteTestPng(dir);
    TestGltf g;
    int p = g.Floats({0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0}, 3);
    int uv = g.Floats({0, 0, 1, 0, 1, 1, 0, 1}, 2);
    int i = g.Indices(std::vector<uint16_t>{0, 1, 2, 0, 2, 3});
    int wall = g.Floats({-1, -1, -1, 2, -1, -1, 2, 2, -1, -1, -1, -1, 2, 2, -1, -1, 2, -1}, 3);
    std::string members =
        "\"meshes\":[{\"primitives\":[{\"attributes\":{\"POSITION\":" + std::to_string(p) +
        ",\"TEXCOORD_0\":" + std::to_string(uv) + "},\"indices\":" + std::to_string(i) +
        ",\"material\":0}]},{\"primitives\":[{\"attributes\":{\"POSITION\":" +
        std::to_string(wall) +
        "}}]}],\"nodes\":[{\"mesh\":0},{\"mesh\":1}],\"scenes\":[{\"nodes\":[0,1]}],"
        "\"images\":[{\"uri\":\"tex.png\"}],\"textures\":[{\"source\":0}],"
        "\"materials\":[{\"pbrMetallicRoughness\":{\"baseColorFactor\":[0.5,1,1,1],"
        "\"baseColorTexture\":{\"index\":0}}" +
        materialExtra + "}]";
    return g.Write(dir, "t", members, true);
}

TEST(SceneLoader, BaseColorTextureIsSrgbDecodedAndSampled) {
    Scene s = LoadScene(TexturedQuad(TestDir(), ""), Quiet());
    ASSERT_EQ(s.textures.size(), 1u);
    EXPECT_EQ(s.textures[0].width, 2);
    // Triangle 0 has uv (0,0), (1,0), (1,1), so uv = (u + v, v): texel (0,0)'s centre
    // (0.25, 0.25) is u = 0, v = 0.25.
    Rgb a = AlbedoAt(s, 0, 0.0f, 0.25f);
    EXPECT_NEAR(a.x, 0.5f * 1.0f, 1e-5);
    EXPECT_NEAR(a.y, Srgb(128), 1e-5);
    EXPECT_NEAR(a.z, 0.0f, 1e-6);
    // Texel (1,1) centre, uv (0.75, 0.75): u = 0, v = 0.75.
    Rgb b = AlbedoAt(s, 0, 0.0f, 0.75f);
    EXPECT_NEAR(b.x, 0.5f, 1e-5);
    EXPECT_NEAR(b.y, 1.0f, 1e-5);
    EXPECT_NEAR(s.textures[0].SampleAlpha(0.75f, 0.25f), 0.0f, 1e-6);
    EXPECT_NEAR(s.textures[0].SampleAlpha(0.25f, 0.75f), 1.0f, 1e-6);
    // Bilinear halfway between texels (0,0) and (1,0), and wrap-around.
    Rgb mid = s.textures[0].SampleRgb(0.5f, 0.25f);
    EXPECT_NEAR(mid.z, 0.5f, 1e-5);
    EXPECT_NEAR(s.textures[0].SampleRgb(1.25f, -0.75f).y, Srgb(128), 1e-5);
}

TEST(SceneLoader, AlphaMaskCutsRays) {
    Scene s =
        LoadScene(TexturedQuad(TestDir(), ",\"alphaMode\":\"MASK\",\"alphaCutoff\":0.5"), Quiet());
    const Material &m = s.materials[0];
    EXPECT_EQ(m.alphaMode, AlphaMode::kMask);
    EXPECT_FLOAT_EQ(m.alphaCutoff, 0.5f);
    RayTracer rt(s);
    Vec3 down(0, 0, -1);
    auto at = [&](float x, float y) { return Vec3d(x, y, 5) - s.origin; };
    RayHit hit;
    // Opaque half (u < 0.5): the quad at z = 0, 5 units away.
    ASSERT_TRUE(rt.Intersect(Vec3(at(0.25f, 0.6f)), down, 0, 100, &hit));
    EXPECT_NEAR(hit.t, 5, 1e-4);
    EXPECT_EQ(s.triangleMaterial[hit.triangle], 0u);
    // Transparent half: through the quad to the wall at z = -1.
    ASSERT_TRUE(rt.Intersect(Vec3(at(0.75f, 0.6f)), down, 0, 100, &hit));
    EXPECT_NEAR(hit.t, 6, 1e-4);
    EXPECT_TRUE(rt.Occluded(Vec3(at(0.25f, 0.6f)), down, 0, 5.5f));
    EXPECT_FALSE(rt.Occluded(Vec3(at(0.75f, 0.6f)), down, 0, 5.5f));
}

TEST(SceneLoader, EmissionTimesStrengthOneSided) {
    TestGltf g;
    int p = g.Floats(kTriangle, 3);
    std::string mat =
        ",\"extensionsUsed\":[\"KHR_materials_emissive_strength\"],\"materials\":"
        "[{\"pbrMetallicRoughness\":{\"metallicFactor\":0},\"emissiveFactor\":[1,0.5,0.25],"
        "\"extensions\":{\"KHR_materials_emissive_strength\":"
        "{\"emissiveStrength\":4}}}]";
    Scene s = LoadScene(g.Write(TestDir(), "t", OneMesh(p, -1, -1, -1, 0) + mat), Quiet());
    EXPECT_EQ(s.materials[0].emission, Rgb(4, 2, 1));
    EXPECT_EQ(s.emissiveTriangles, std::vector<uint32_t>{0});
    EXPECT_TRUE(s.ignored.empty());
    SurfacePoint front = MakeSurfacePoint(s, 0, 0.2f, 0.2f, Vec3(0, 0, -1), Vec3());
    SurfacePoint back = MakeSurfacePoint(s, 0, 0.2f, 0.2f, Vec3(0, 0, 1), Vec3());
    EXPECT_EQ(front.emission, Rgb(4, 2, 1));
    EXPECT_EQ(back.emission, Rgb(0, 0, 0));
}

// Lights
TEST(SceneLoader, PointAndSpotLights) {
    TestGltf g;
    int p = g.Floats(kTriangle, 3);  // world bbox centre (0.5, 0.5, 0)
    double h = std::sqrt(0.5);
    std::string hs = std::to_string(h);
    std::string members =
        "\"meshes\":[{\"primitives\":[{\"attributes\":{\"POSITION\":" + std::to_string(p) +
        "}}]}],\"nodes\":[{\"mesh\":0},"
        "{\"translation\":[1,2,3],\"extensions\":{\"KHR_lights_punctual\":{\"light\":0}}},"
        "{\"translation\":[0,0.5,0],\"rotation\":[" +
        hs + ",0,0," + hs +
        "],\"extensions\":{\"KHR_lights_punctual\":{\"light\":1}}}],"
        "\"scenes\":[{\"nodes\":[0,1,2]}],\"extensionsUsed\":[\"KHR_lights_punctual\"],"
        "\"extensions\":{\"KHR_lights_punctual\":{\"lights\":["
        "{\"type\":\"point\",\"color\":[1,0.5,0.25],\"intensity\":10},"
        "{\"type\":\"spot\",\"intensity\":3,\"spot\":{\"innerConeAngle\":0.2,"
        "\"outerConeAngle\":0.5}}]}}";
    Scene s = LoadScene(g.Write(TestDir(), "t", members), Quiet());
    ASSERT_EQ(s.lights.size(), 2u);
    const PunctualLight &pt = s.lights[0];
    EXPECT_EQ(pt.type, LightType::kPoint);
    ExpectNear(Vec3d(pt.position) + s.origin, {1, 2, 3});
    EXPECT_EQ(pt.intensity, Rgb(10, 5, 2.5f));
    EXPECT_NEAR(pt.Power().x, 40 * kPiD, 1e-4);

    const PunctualLight &sp = s.lights[1];
    EXPECT_EQ(sp.type, LightType::kSpot);
    ExpectNear(Vec3d(sp.position) + s.origin, {0, 0.5, 0});
    ExpectNear(Vec3d(sp.direction), {0, 1, 0}, 1e-6);  // -Z turned up by +90 deg about X
    EXPECT_NEAR(sp.cosInner, std::cos(0.2), 1e-6);
    EXPECT_NEAR(sp.cosOuter, std::cos(0.5), 1e-6);
    EXPECT_EQ(sp.intensity, Rgb(3, 3, 3));
    double ci = std::cos(0.2), co = std::cos(0.5);
    EXPECT_NEAR(sp.Power().y, 2 * kPiD * 3 * ((1 - ci) + (ci - co) / 3), 1e-5);
    EXPECT_FLOAT_EQ(sp.SpotFalloff(1.0f), 1.0f);
    EXPECT_FLOAT_EQ(sp.SpotFalloff(float(co) - 0.01f), 0.0f);
    EXPECT_NEAR(sp.SpotFalloff(float(0.5 * (ci + co))), 0.25f, 1e-4);
}

// --light-units: Blender's importer conversions (candela at 683 lm/W; a Blender light's watts
// over 4 pi), which the scene hash follows.
TEST(SceneLoader, LightUnits) {
    TestGltf g;
    int p = g.Floats(kTriangle, 3);
    std::string members =
        OneMesh(p) + ",\"extensions\":{\"KHR_lights_punctual\":{\"lights\":[{\"type\":"
                     "\"point\",\"intensity\":683}]}}";
    members.replace(members.find("\"nodes\":[{\"mesh\":0}]"), 20,
                    "\"nodes\":[{\"mesh\":0},{\"extensions\":{\"KHR_lights_punctual\":{\"light\":0}}}]");
    members.replace(members.find("\"scenes\":[{\"nodes\":[0]}]"), 24, "\"scenes\":[{\"nodes\":[0,1]}]");
    const std::string path = g.Write(TestDir(), "t", members);
    LoadOptions o = Quiet();
    const Scene wsr = LoadScene(path, o);
    ASSERT_EQ(wsr.lights.size(), 1u);
    EXPECT_FLOAT_EQ(wsr.lights[0].intensity.x, 683);
    o.lightUnits = LightUnits::kCandela;
    const Scene cd = LoadScene(path, o);
    EXPECT_FLOAT_EQ(cd.lights[0].intensity.x, 1);
    o.lightUnits = LightUnits::kBlenderWatts;
    const Scene w = LoadScene(path, o);
    EXPECT_NEAR(w.lights[0].intensity.x, 683 / (4 * kPiD), 1e-4);
    EXPECT_NE(cd.contentHash, wsr.contentHash);
    EXPECT_NE(w.contentHash, wsr.contentHash);
    LightUnits u;
    EXPECT_TRUE(ParseLightUnits("candela", &u) && u == LightUnits::kCandela);
    EXPECT_FALSE(ParseLightUnits("lumen", &u));
}

TEST(SceneLoader, DirectionalLightIsAnError) {
    TestGltf g;
    int p = g.Floats(kTriangle, 3);
    std::string members =
        OneMesh(p, -1, -1, -1, -1, ",\"extensions\":{\"KHR_lights_punctual\":{\"light\":0}}") +
        ",\"extensions\":{\"KHR_lights_punctual\":{\"lights\":"
        "[{\"type\":\"directional\"}]}}";
    EXPECT_THAT(LoadError(g.Write(TestDir(), "t", members)),
                HasSubstr("directional lights are not supported"));
}

// Cameras
TEST(SceneLoader, CameraFromFile) {
    TestGltf g;
    int p = g.Floats(kTriangle, 3);
    double h = std::sqrt(0.5);
    std::string hs = std::to_string(h);
    // Rotated 90 deg about +Y: forward -Z becomes -X.
    std::string members =
        "\"meshes\":[{\"primitives\":[{\"attributes\":{\"POSITION\":" + std::to_string(p) +
        "}}]}],\"nodes\":[{\"mesh\":0},{\"camera\":0,\"translation\":[4,0.5,0],"
        "\"rotation\":[0," +
        hs + ",0," + hs +
        "]}],\"scenes\":[{\"nodes\":[0,1]}],"
        "\"cameras\":[{\"type\":\"perspective\",\"perspective\":{\"yfov\":0.7,"
        "\"aspectRatio\":1.5,\"znear\":0.01}}]";
    Scene s = LoadScene(g.Write(TestDir(), "t", members), Quiet());
    const Camera &c = s.camera;
    EXPECT_TRUE(c.fromFile);
    ExpectNear(Vec3d(c.position) + s.origin, {4, 0.5, 0});
    ExpectNear(Vec3d(c.forward), {-1, 0, 0}, 1e-6);
    ExpectNear(Vec3d(c.up), {0, 1, 0}, 1e-6);
    ExpectNear(Vec3d(c.right), {0, 0, -1}, 1e-6);
    EXPECT_FLOAT_EQ(c.yfov, 0.7f);
    EXPECT_FLOAT_EQ(c.aspect, 1.5f);
}

TEST(SceneLoader, DefaultCameraSeesSceneCentre) {
    TestGltf g;
    // A unit quad at z = 0 around (10, 20, 0).
    int p = g.Floats({9.5f, 19.5f, 0, 10.5f, 19.5f, 0, 10.5f, 20.5f, 0, 9.5f, 19.5f, 0, 10.5f,
                      20.5f, 0, 9.5f, 20.5f, 0},
                     3);
    Scene s = LoadScene(g.Write(TestDir(), "t", OneMesh(p)), Quiet());
    const Camera &c = s.camera;
    EXPECT_FALSE(c.fromFile);
    Vec3 toCentre = Normalize(s.bounds.Center() - c.position);
    EXPECT_GT(Dot(toCentre, c.forward), 0.9999f);
    EXPECT_NEAR(Length(c.forward), 1, 1e-6);
    EXPECT_NEAR(Dot(c.forward, c.up), 0, 1e-6);
    EXPECT_GT(c.position.z, s.bounds.upper.z);  // outside, on the +Z side
    RayTracer rt(s);
    RayHit hit;
    EXPECT_TRUE(rt.Intersect(c.position, c.forward, 0, 1e30f, &hit));
}

// Recentring
TEST(SceneLoader, FarSceneIsRecentred) {
    TestGltf g;
    int p = g.Floats(kTriangle, 3);
    std::string members = OneMesh(p, -1, -1, -1, -1, ",\"translation\":[100000,-100000,100000]");
    Scene s = LoadScene(g.Write(TestDir(), "t", members), Quiet());
    EXPECT_NEAR(s.origin.x, 100000.5, 1e-9);
    EXPECT_NEAR(s.origin.y, -99999.5, 1e-9);
    EXPECT_NEAR(s.origin.z, 100000, 1e-9);
    // Exact in float once recentred, which world-space floats near 1e5 could not be.
    EXPECT_EQ(s.positions[0], Vec3(-0.5f, -0.5f, 0));
    EXPECT_EQ(s.positions[2], Vec3(-0.5f, 0.5f, 0));
    EXPECT_LT(Length(s.bounds.Center()), 1e-6f);
}

// Ignored features
TEST(SceneLoader, IgnoredFeaturesListedOnce) {
    TestGltf g;
    int p = g.Floats(kTriangle, 3);
    std::string members =
        "\"meshes\":[{\"primitives\":[{\"attributes\":{\"POSITION\":" + std::to_string(p) +
        "}},{\"attributes\":{\"POSITION\":" + std::to_string(p) +
        "},\"mode\":1},{\"attributes\":{\"POSITION\":" + std::to_string(p) +
        "},\"mode\":1}]}],\"nodes\":[{\"mesh\":0}],"
        "\"extensionsUsed\":[\"KHR_materials_clearcoat\",\"EXT_foo\"]";
    Scene s = LoadScene(g.Write(TestDir(), "t", members), Quiet());
    EXPECT_EQ(s.TriangleCount(), 1u);
    // One line per subject (the mesh, the scene), each item once.
    EXPECT_THAT(s.ignored, ::testing::ElementsAre(
                               "meshes[0]: primitive mode 1 (lines): skipped, triangles only",
                               "scene: extensionsUsed KHR_materials_clearcoat (ignored); "
                               "extensionsUsed EXT_foo (ignored)"));
    // Not quiet: the same lines on stderr, as notes naming the file.
    ::testing::internal::CaptureStderr();
    LoadScene(s.path);
    std::string err = ::testing::internal::GetCapturedStderr();
    EXPECT_EQ(std::count(err.begin(), err.end(), '\n'), 2);
    EXPECT_THAT(err, ::testing::StartsWith("mg: note: " + s.path + ": meshes[0]: "));
    EXPECT_THAT(err, HasSubstr("EXT_foo"));
}

TEST(SceneLoader, ContentHashCoversExternalBuffers) {
    std::string dir = TestDir();
    TestGltf g;
    int p = g.Floats(kTriangle, 3);
    std::string path = g.Write(dir, "t", OneMesh(p), true);
    uint64_t h1 = LoadScene(path, Quiet()).contentHash;
    EXPECT_EQ(LoadScene(path, Quiet()).contentHash, h1);
    std::string bin = g.bin();
    const float y = 0.25f;  // vertex 0's y, was 0; same size
    std::memcpy(&bin[4], &y, 4);
    test::WriteText(dir + "/t.bin", bin);
    EXPECT_NE(LoadScene(path, Quiet()).contentHash, h1);
}

// The scene hash covers what photons and layers depend on, not the camera or the JSON text.
TEST(SceneLoader, ContentHashIgnoresCamerasAndFormatting) {
    TestGltf g;
    int p = g.Floats(kTriangle, 3);
    const std::string dir = TestDir();
    const std::string mesh =
        "\"meshes\":[{\"primitives\":[{\"attributes\":{\"POSITION\":" + std::to_string(p) +
        "},\"material\":0}]}],\"materials\":[{\"pbrMetallicRoughness\":{\"baseColorFactor\":"
        "[0.5,0.5,0.5,1]}}],\"extensions\":{\"KHR_lights_punctual\":{\"lights\":[{\"type\":"
        "\"point\",\"intensity\":INTENSITY}]}}";
    const std::string camera =
        ",\"cameras\":[{\"type\":\"perspective\",\"perspective\":{\"yfov\":0.7,\"znear\":0.01}},"
        "{\"type\":\"perspective\",\"perspective\":{\"yfov\":0.4,\"znear\":0.01}}]";
    auto scene = [&](const std::string &name, const std::string &nodes, double intensity,
                     const std::string &extra) {
        std::string m = mesh;
        m.replace(m.find("INTENSITY"), 9, std::to_string(intensity));
        m += ",\"nodes\":[" + nodes + "],\"scenes\":[{\"nodes\":[0,1,2,3]}],\"scene\":0" + extra;
        return LoadScene(g.Write(dir, name, m), Quiet());
    };
    const std::string light =
        "{\"extensions\":{\"KHR_lights_punctual\":{\"light\":0}},\"translation\":[0,0,1]}";
    const std::string cam0 = "{\"camera\":0,\"name\":\"front\",\"translation\":[0,0,3]}";
    const std::string cam1 = "{\"camera\":1,\"name\":\"side\",\"translation\":[3,0,1]}";
    Scene a = scene("a", "{\"mesh\":0}," + light + "," + cam0 + "," + cam1, 2, camera);
    Scene b = scene("b", "{\"mesh\":0}," + light + "," + cam1 + "," + cam0, 2, camera);
    EXPECT_NE(a.fileHash, b.fileHash);
    EXPECT_EQ(a.contentHash, b.contentHash);  // another first camera: the same maps
    EXPECT_NE(scene("c", "{\"mesh\":0}," + light + "," + cam0 + "," + cam1, 3, camera).contentHash,
              a.contentHash);  // light intensity
    // The same JSON with spaces and newlines.
    std::string spaced = g.Write(dir, "d", "\"x\":0");
    {
        std::ifstream in(dir + "/a.gltf");
        std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
        std::string out;
        bool inString = false;  // the data URI holds a comma too
        for (char c : text) {
            if (c == '"') inString = !inString;
            out += c == ',' && !inString ? std::string(",\n    ") : std::string(1, c);
        }
        test::WriteText(spaced, out);
    }
    EXPECT_EQ(LoadScene(spaced, Quiet()).contentHash, a.contentHash);
    EXPECT_NE(LoadScene(spaced, Quiet()).fileHash, a.fileHash);

    // Cameras: listed in order, chosen by index or name, the first by default.
    ASSERT_EQ(a.cameras.size(), 2u);
    EXPECT_EQ(a.cameraIndex, 0);
    EXPECT_FLOAT_EQ(a.camera.yfov, 0.7f);
    EXPECT_EQ(SelectCamera(&a, "1"), "");
    EXPECT_FLOAT_EQ(a.camera.yfov, 0.4f);
    EXPECT_THAT(a.camera.name, HasSubstr("'side'"));
    EXPECT_EQ(SelectCamera(&a, "front"), "");
    EXPECT_EQ(a.cameraIndex, 0);
    EXPECT_THAT(SelectCamera(&a, "2"), HasSubstr("out of range"));
    EXPECT_THAT(SelectCamera(&a, "top"), HasSubstr("no camera of that name"));
}

TEST(SceneLoader, ContentHashFollowsAlbedo) {
    TestGltf g;
    int p = g.Floats(kTriangle, 3);
    const std::string dir = TestDir();
    auto hash = [&](const char *name, const char *albedo) {
        std::string m = OneMesh(p, -1, -1, -1, 0) +
                        ",\"materials\":[{\"pbrMetallicRoughness\":{\"baseColorFactor\":[" +
                        albedo + ",1]}}]";
        return LoadScene(g.Write(dir, name, m), Quiet()).contentHash;
    };
    EXPECT_EQ(hash("a", "0.5,0.5,0.5"), hash("b", "0.50,0.5,0.5"));
    EXPECT_NE(hash("a", "0.5,0.5,0.5"), hash("c", "0.5,0.6,0.5"));
}

TEST(SceneLoader, OrthographicCameraIsListedAndRefusedByName) {
    TestGltf g;
    int p = g.Floats(kTriangle, 3);
    std::string m =
        "\"meshes\":[{\"primitives\":[{\"attributes\":{\"POSITION\":" + std::to_string(p) +
        "}}]}],\"nodes\":[{\"mesh\":0},{\"camera\":0,\"name\":\"top\",\"translation\":[0,0,3]},"
        "{\"camera\":1,\"translation\":[0,0,4]}],\"scenes\":[{\"nodes\":[0,1,2]}],"
        "\"cameras\":[{\"type\":\"orthographic\",\"orthographic\":{\"xmag\":1,\"ymag\":1,"
        "\"znear\":0.01,\"zfar\":10}},{\"type\":\"perspective\",\"perspective\":{\"yfov\":0.5,"
        "\"znear\":0.01}}]";
    Scene s = LoadScene(g.Write(TestDir(), "t", m), Quiet());
    ASSERT_EQ(s.cameras.size(), 2u);
    EXPECT_TRUE(s.cameras[0].orthographic);
    EXPECT_EQ(s.cameraIndex, 1);  // the first perspective one
    EXPECT_THAT(SelectCamera(&s, "top"), HasSubstr("'top' (cameras[0], nodes[1]) is orthographic"));
    EXPECT_EQ(s.cameraIndex, 1);
}

TEST(SceneLoader, BinaryGlb) {
    // GLB: 12-byte header, a JSON chunk (space-padded) and a BIN chunk holding buffer 0.
    TestGltf g;
    int p = g.Floats(kTriangle, 3);
    std::string bin = g.bin();
    std::string json = "{\"asset\":{\"version\":\"2.0\"},\"buffers\":[{\"byteLength\":" +
                       std::to_string(bin.size()) +
                       "}],\"bufferViews\":[{\"buffer\":0,\"byteLength\":36}],\"accessors\":[" +
                       "{\"bufferView\":0,\"componentType\":5126,\"count\":3,\"type\":\"VEC3\"}]," +
                       OneMesh(p, -1, -1, -1, -1, ",\"translation\":[0,0,7]") + "}";
    while (json.size() % 4) json += ' ';
    while (bin.size() % 4) bin += '\0';
    auto u32 = [](uint32_t v) { return std::string(reinterpret_cast<const char *>(&v), 4); };
    std::string glbBytes = "glTF" + u32(2) + u32(uint32_t(12 + 8 + json.size() + 8 + bin.size())) +
                           u32(uint32_t(json.size())) + u32(0x4E4F534A) + json +
                           u32(uint32_t(bin.size())) + u32(0x004E4942) + bin;
    std::string path = TestDir() + "/t.glb";
    test::WriteText(path, glbBytes);
    Scene s = LoadScene(path, Quiet());
    ASSERT_EQ(s.TriangleCount(), 1u);
    ExpectNear(World(s, 0, 1), {1, 0, 7});
}

// Malformed input
TEST(SceneLoaderErrors, MissingFile) {
    std::string path = TestDir() + "/nothing.gltf";
    EXPECT_THAT(LoadError(path), HasSubstr("cannot open"));
}

TEST(SceneLoaderErrors, BadJson) {
    std::string path = TestDir() + "/bad.gltf";
    test::WriteText(path, "{\"asset\":{\"version\":\"2.0\"}, \"nodes\": [ {");
    EXPECT_THAT(LoadError(path), HasSubstr("invalid JSON"));
}

TEST(SceneLoaderErrors, MissingBufferFile) {
    std::string dir = TestDir();
    TestGltf g;
    int p = g.Floats(kTriangle, 3);
    std::string path = g.Write(dir, "t", OneMesh(p), true);
    std::filesystem::remove(dir + "/t.bin");
    EXPECT_THAT(LoadError(path), HasSubstr("t.bin"));
}

TEST(SceneLoaderErrors, AccessorBeyondBufferView) {
    TestGltf g;
    int view = g.View(kTriangle.data(), kTriangle.size() * 4);
    int p = g.Accessor(view, 5126, 4, "VEC3");  // 48 bytes from a 36-byte view
    std::string msg = LoadError(g.Write(TestDir(), "t", OneMesh(p)));
    EXPECT_THAT(msg, HasSubstr("meshes[0].primitives[0].attributes.POSITION"));
    EXPECT_THAT(msg, HasSubstr("exceed bufferViews[0]"));
}

TEST(SceneLoaderErrors, BufferViewBeyondBuffer) {
    TestGltf g;
    g.Floats(kTriangle, 3);
    std::string members = OneMesh(1);
    std::string path = g.Write(TestDir(), "t", members);
    // Add a view past the end by hand.
    std::string json;
    {
        std::ifstream in(path);
        json.assign(std::istreambuf_iterator<char>(in), {});
    }
    size_t at = json.find("\"bufferViews\":[") + 15;
    json.insert(at, "{\"buffer\":0,\"byteOffset\":30,\"byteLength\":36},");
    at = json.find("\"accessors\":[") + 13;
    json.insert(at, "{\"bufferView\":0,\"componentType\":5126,\"count\":3,\"type\":\"VEC3\"},");
    test::WriteText(path, json);
    EXPECT_THAT(LoadError(path),
                HasSubstr("bufferViews[0]: bytes [30, 66) lie outside buffers[0]"));
}

TEST(SceneLoaderErrors, IndexOutOfRange) {
    TestGltf g;
    std::vector<float> pos(24, 0.0f);  // 8 vertices
    int p = g.Floats(pos, 3);
    int i = g.Indices(std::vector<uint32_t>{0, 1, 9});
    std::string path = g.Write(TestDir(), "t", OneMesh(p, i));
    try {
        LoadScene(path, Quiet());
        FAIL();
    } catch (const FormatError &e) {
        EXPECT_THAT(e.what(),
                    HasSubstr("meshes[0].primitives[0].indices: index 9 >= vertex count 8"));
        EXPECT_EQ(e.offset(), 96u + 8u);  // the third index, after 96 bytes of positions
    }
}

TEST(SceneLoaderErrors, NanPosition) {
    TestGltf g;
    std::vector<float> pos = kTriangle;
    pos[4] = std::numeric_limits<float>::quiet_NaN();
    int p = g.Floats(pos, 3);
    EXPECT_THAT(LoadError(g.Write(TestDir(), "t", OneMesh(p))),
                HasSubstr("attributes.POSITION: element 1 is NaN"));
}

TEST(SceneLoaderErrors, InfPosition) {
    TestGltf g;
    std::vector<float> pos = kTriangle;
    pos[8] = -std::numeric_limits<float>::infinity();
    int p = g.Floats(pos, 3);
    EXPECT_THAT(LoadError(g.Write(TestDir(), "t", OneMesh(p))),
                HasSubstr("attributes.POSITION: element 2 is Inf"));
}

// Embree cannot trace rays past ~1.8e18 (ray_tracer.cpp): the loader refuses such scenes with
// the reach, rather than rendering them empty. kMaxSceneCoordinate itself still loads.
TEST(SceneLoaderErrors, GeometryLightsAndCamerasBeyondTheTraceableRange) {
    TestGltf g;
    const float far = 4 * kMaxSceneCoordinate;
    int p = g.Floats({0, 0, 0, far, 0, 0, 0, 1, 0}, 3);
    int q = g.Floats({0, 0, 0, 2 * kMaxSceneCoordinate * 0.99f, 0, 0, 0, 1, 0}, 3);
    EXPECT_THAT(LoadError(g.Write(TestDir(), "geometry", OneMesh(p))),
                HasSubstr("POSITION: the geometry reaches 2e+17 from the scene centre, beyond the "
                          "1e+17 that can be ray traced"));
    // Recentred, the triangle spanning 1.98e17 reaches 0.99e17 from its centre.
    EXPECT_NO_THROW(LoadScene(g.Write(TestDir(), "edge", OneMesh(q)), Quiet()));
    const std::string tri = OneMesh(q);
    const std::string farNode = "{\"translation\":[0,0,2e17]";
    const std::string light =
        tri.substr(0, tri.find("\"nodes\"")) +
        "\"extensions\":{\"KHR_lights_punctual\":{\"lights\":[{\"type\":\"point\","
        "\"intensity\":1}]}},\"nodes\":[{\"mesh\":0}," + farNode +
        ",\"extensions\":{\"KHR_lights_punctual\":{\"light\":0}}}],"
        "\"scenes\":[{\"nodes\":[0,1]}],\"scene\":0,\"extensionsUsed\":[\"KHR_lights_punctual\"]";
    EXPECT_THAT(LoadError(g.Write(TestDir(), "light", light)),
                HasSubstr("KHR_lights_punctual: a light lies beyond 1e+17 of the scene centre"));
    const std::string camera =
        tri.substr(0, tri.find("\"nodes\"")) +
        "\"cameras\":[{\"type\":\"perspective\",\"perspective\":{\"yfov\":0.8,\"znear\":0.1}}],"
        "\"nodes\":[{\"mesh\":0}," + farNode + ",\"camera\":0}],"
        "\"scenes\":[{\"nodes\":[0,1]}],\"scene\":0";
    EXPECT_THAT(LoadError(g.Write(TestDir(), "camera", camera)),
                HasSubstr(": lies beyond 1e+17 of the scene centre"));
}

TEST(SceneLoaderErrors, NodeCycle) {
    TestGltf g;
    int p = g.Floats(kTriangle, 3);
    std::string members =
        "\"meshes\":[{\"primitives\":[{\"attributes\":{\"POSITION\":" + std::to_string(p) +
        "}}]}],\"nodes\":[{\"mesh\":0,\"children\":[1]},{\"children\":[0]}],"
        "\"scenes\":[{\"nodes\":[0]}]";
    EXPECT_THAT(LoadError(g.Write(TestDir(), "t", members)), HasSubstr("node cycle"));
}

TEST(SceneLoaderErrors, DanglingReferences) {
    TestGltf g;
    int p = g.Floats(kTriangle, 3);
    EXPECT_THAT(LoadError(g.Write(TestDir(), "a", OneMesh(p + 5))),
                HasSubstr("accessor 5 does not exist"));
    EXPECT_THAT(LoadError(g.Write(TestDir(), "b", OneMesh(p, -1, -1, -1, 3))),
                HasSubstr("meshes[0].primitives[0].material: index 3 out of range"));
}

}  // namespace
}  // namespace mg
