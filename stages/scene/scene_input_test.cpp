// LoadScene on scenes from untrusted sources: the glTF rules that protect the image
// (extensionsRequired, missing textures, albedo above 1), notes per material and node, images
// decoded only when a used material needs them, and sizes checked before decoding.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <sys/stat.h>

#include <algorithm>
#include <filesystem>

#include "formats/common/format_error.h"
#include "stages/scene/scene.h"
#include "stages/scene/test_gltf.h"
#include "stages/scene/test_images.h"

namespace mg {
namespace {

using test::Bytes;
using test::TestDir;
using test::TestGltf;
using ::testing::HasSubstr;
using ::testing::Not;

LoadOptions Quiet() {
    LoadOptions o;
    o.quiet = true;
    return o;
}

std::string LoadError(const std::string &path, LoadOptions options = Quiet()) {
    try {
        LoadScene(path, options);
    } catch (const FormatError &e) {
        EXPECT_EQ(e.path(), path);
        EXPECT_EQ(std::string(e.what()).find('\n'), std::string::npos) << "one line";
        return e.detail();
    }
    ADD_FAILURE() << "no FormatError for " << path;
    return "";
}

// A 2x2 opaque RGB PNG.
Bytes SmallPng() {
    const uint8_t rgb[] = {255, 0, 0, 0, 255, 0, 0, 0, 255, 255, 255, 255};
    return test::EncodePng(2, 2, PNG_FORMAT_RGB, rgb);
}

// Two quads (two primitives of one mesh) with uv, material 0 on both; `members` is appended
// (materials, images, textures, samplers, cameras, extensions...).
std::string Quads(const std::string &dir, const std::string &members,
                  const std::string &nodeExtra = "") {
    TestGltf g;
    int p = g.Floats({0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0}, 3);
    int uv = g.Floats({0, 0, 1, 0, 1, 1, 0, 1}, 2);
    int i = g.Indices(std::vector<uint16_t>{0, 1, 2, 0, 2, 3});
    std::string prim = "{\"attributes\":{\"POSITION\":" + std::to_string(p) +
                       ",\"TEXCOORD_0\":" + std::to_string(uv) +
                       "},\"indices\":" + std::to_string(i) + ",\"material\":0}";
    std::string json = "\"meshes\":[{\"primitives\":[" + prim + "," + prim +
                       "]}],\"nodes\":[{\"mesh\":0" + nodeExtra +
                       "}],\"scenes\":[{\"nodes\":[0]}],\"scene\":0";
    if (!members.empty()) json += "," + members;
    return g.Write(dir, "t", json);
}

const char *kTexturedMaterial =
    "\"materials\":[{\"name\":\"paint\",\"pbrMetallicRoughness\":{\"metallicFactor\":0,"
    "\"baseColorTexture\":{\"index\":0}}}],\"textures\":[{\"source\":0}],"
    "\"images\":[{\"uri\":\"tex.png\"}]";

// ---- extensionsRequired ----

TEST(SceneInput, RequiredExtensionsWeDoNotImplementRefuseTheScene) {
    for (const char *ext : {"KHR_texture_transform", "KHR_materials_transmission",
                            "KHR_draco_mesh_compression", "EXT_meshopt_compression"}) {
        std::string path =
            Quads(TestDir(), std::string("\"materials\":[{}],\"extensionsUsed\":[\"") + ext +
                                 "\"],\"extensionsRequired\":[\"" + ext + "\"]");
        EXPECT_THAT(LoadError(path),
                    HasSubstr(std::string("extensionsRequired: ") + ext + " is not implemented"));
    }
    // The two we implement may be required.
    std::string ok =
        Quads(TestDir(),
              "\"materials\":[{}],\"extensionsUsed\":[\"KHR_materials_emissive_strength\","
              "\"KHR_lights_punctual\"],\"extensionsRequired\":["
              "\"KHR_materials_emissive_strength\",\"KHR_lights_punctual\"]");
    EXPECT_EQ(LoadScene(ok, Quiet()).TriangleCount(), 4u);
}

// ---- textures: missing, decoded only when used, checked before decoding ----

TEST(SceneInput, MissingTextureIsAnErrorUnlessAllowed) {
    const std::string dir = TestDir();
    const std::string path = Quads(dir, kTexturedMaterial);  // no tex.png written
    EXPECT_THAT(LoadError(path), HasSubstr("images[0] 'tex.png': cannot read the file"));
    LoadOptions allow = Quiet();
    allow.allowMissingTextures = true;
    Scene s = LoadScene(path, allow);
    EXPECT_TRUE(s.textures.empty());
    EXPECT_EQ(s.materials[0].baseColorTexture, -1);
    EXPECT_THAT(s.ignored, ::testing::ElementsAre(
                               "material 'paint' (materials[0]): baseColorTexture images[0] "
                               "missing (baseColorFactor alone used)"));
    // Present: decoded by libpng.
    test::WriteBytes(dir + "/tex.png", SmallPng());
    Scene t = LoadScene(path, Quiet());
    ASSERT_EQ(t.textures.size(), 1u);
    EXPECT_EQ(t.materials[0].baseColorTexture, 0);
    EXPECT_NEAR(t.textures[0].rgba[0], 1.0f, 1e-6);  // texel (0,0) red
    EXPECT_NEAR(t.textures[0].rgba[1], 0.0f, 1e-6);
    EXPECT_TRUE(t.ignored.empty());
}

TEST(SceneInput, OnlyImagesOfUsedMaterialsAreDecoded) {
    // Material 1 is used by no primitive; its image is garbage and its file would not even
    // need to exist. Material 0's image is read.
    const std::string dir = TestDir();
    test::WriteBytes(dir + "/good.png", SmallPng());
    test::WriteBytes(dir + "/garbage.png", Bytes(100, 0x42));
    std::string path =
        Quads(dir,
              "\"materials\":[{\"pbrMetallicRoughness\":{\"metallicFactor\":0,\"baseColorTexture\":"
              "{\"index\":0}}},{\"pbrMetallicRoughness\":{\"metallicFactor\":1,\"baseColorFactor\":"
              "[2,2,2,1],\"baseColorTexture\":{\"index\":1}}},{\"pbrMetallicRoughness\":"
              "{\"baseColorTexture\":{\"index\":2}}}],\"textures\":[{\"source\":0},{\"source\":1},"
              "{\"source\":2}],\"images\":[{\"uri\":\"good.png\"},{\"uri\":\"garbage.png\"},"
              "{\"uri\":\"absent.png\"}]");
    Scene s = LoadScene(path, Quiet());
    EXPECT_EQ(s.textures.size(), 1u);
    EXPECT_EQ(s.materials[1].baseColorTexture, -1);
    EXPECT_TRUE(s.ignored.empty()) << s.ignored[0];  // nothing noted for unused materials
    // Used, the garbage is refused by type.
    std::string used = Quads(dir,
                             "\"materials\":[{\"pbrMetallicRoughness\":{\"metallicFactor\":0,"
                             "\"baseColorTexture\":{\"index\":0}}}],\"textures\":[{\"source\":"
                             "0}],\"images\":[{\"uri\":\"garbage.png\"}]");
    EXPECT_THAT(LoadError(used), HasSubstr("images[0] 'garbage.png': not a PNG or JPEG"));
}

TEST(SceneInput, TextureClaiming100000x100000IsRefusedBeforeDecoding) {
    const std::string dir = TestDir();
    test::WriteBytes(dir + "/tex.png", test::PngClaiming(100000, 100000));
    const std::string path = Quads(dir, kTexturedMaterial);
    const uint64_t before = test::StatusBytes("VmRSS:");
    const bool reset = test::ResetPeakRss();
    const std::string err = LoadError(path);
    const int64_t growth = int64_t(test::StatusBytes("VmHWM:")) - int64_t(before);
    EXPECT_THAT(err, HasSubstr("images[0] 'tex.png': PNG 100000 x 100000 x 4"));
    std::printf("peak RSS growth loading a scene whose PNG claims 100000 x 100000: %lld bytes\n",
                (long long)growth);
    if (reset) {
        EXPECT_LT(growth, 8 << 20);
    }
}

TEST(SceneInput, TexturesMustFitTheMemoryBudget) {
    const std::string dir = TestDir();
    const Bytes rgb(256 * 256 * 3, 200);
    test::WriteBytes(dir + "/tex.png", test::EncodePng(256, 256, PNG_FORMAT_RGB, rgb.data()));
    const std::string path = Quads(dir, kTexturedMaterial);
    // 256 x 256 x (3 + 16 float bytes) = 1.19 MiB.
    LoadOptions tight = Quiet();
    tight.memoryBudget = 1 << 20;
    EXPECT_THAT(LoadError(path, tight), HasSubstr("PNG 256 x 256 x 3 needs 1.1875 MiB"));
    tight.memoryBudget = 2 << 20;
    EXPECT_EQ(LoadScene(path, tight).textures.size(), 1u);
}

TEST(SceneInput, ImageBufferViewOutsideItsBufferIsAnError) {
    // The GLB route of the stb_image heap overflow: an image in a bufferView that runs past
    // the end of its buffer (tinygltf passes such a view to the image loader unchecked).
    TestGltf g;
    int p = g.Floats({0, 0, 0, 1, 0, 0, 0, 1, 0}, 3);
    const Bytes png = SmallPng();
    int view = g.View(png.data(), png.size());
    std::string path = g.Write(
        TestDir(), "t",
        "\"meshes\":[{\"primitives\":[{\"attributes\":{\"POSITION\":" + std::to_string(p) +
            "},\"material\":0}]}],\"nodes\":[{\"mesh\":0}],\"materials\":[{"
            "\"pbrMetallicRoughness\":{\"metallicFactor\":0,\"baseColorTexture\":{\"index\":0}}}],"
            "\"textures\":[{\"source\":0}],\"images\":[{\"bufferView\":" +
            std::to_string(view) + ",\"mimeType\":\"image/png\"}]");
    Scene s = LoadScene(path, Quiet());  // in range: decoded
    ASSERT_EQ(s.textures.size(), 1u);
    EXPECT_EQ(s.textures[0].width, 2);
    // Lengthen the view past the buffer.
    std::ifstream in(path);
    std::string json((std::istreambuf_iterator<char>(in)), {});
    const std::string from = "\"byteLength\":" + std::to_string(png.size()) + "}";
    ASSERT_NE(json.find(from), std::string::npos);
    json.replace(json.find(from), from.size(), "\"byteLength\":100000}");
    test::WriteText(path, json);
    EXPECT_THAT(LoadError(path), HasSubstr("lie outside buffers[0]"));
}

TEST(SceneInput, UrisNamingFifosOrDirectoriesAreRefusedWithoutBlocking) {
    // A FIFO nobody writes to would block a reader forever; a directory is no file.
    const std::string dir = TestDir();
    ASSERT_EQ(mkfifo((dir + "/tex.png").c_str(), 0600), 0);
    EXPECT_THAT(LoadError(Quads(dir, kTexturedMaterial)),
                HasSubstr("images[0] 'tex.png': cannot read the file"));
    TestGltf g;
    g.Floats({0, 0, 0, 1, 0, 0, 0, 1, 0}, 3);
    std::string path = g.Write(dir, "dir", test::OneMesh(0), true);  // writes dir/dir.bin
    std::filesystem::remove(dir + "/dir.bin");
    std::filesystem::create_directory(dir + "/dir.bin");
    EXPECT_THAT(LoadError(path), HasSubstr("File not found : dir.bin"));
}

// ---- albedo ----

TEST(SceneInput, AlbedoAboveOneIsReportedAgainstTheMaterial) {
    std::string path =
        Quads(TestDir(),
              "\"materials\":[{\"name\":\"glow\",\"pbrMetallicRoughness\":{\"metallicFactor\":0,"
              "\"baseColorFactor\":[1.5,0.2,0.2,1]}}]");
    EXPECT_THAT(LoadError(path), HasSubstr("material 'glow' (materials[0]): baseColorFactor "
                                           "(1.5, 0.2, 0.2) is above 1"));
    std::string one = Quads(TestDir(),
                            "\"materials\":[{\"pbrMetallicRoughness\":{\"metallicFactor\":0,"
                            "\"baseColorFactor\":[1,1,1,1]}}]");
    EXPECT_EQ(LoadScene(one, Quiet()).materials[0].baseColor, Rgb(1, 1, 1));
}

// ---- notes: per material and node, by name, with what is used instead ----

TEST(SceneInput, UnmodelledFeaturesAreNotedOncePerMaterialAndNode) {
    const std::string dir = TestDir();
    test::WriteBytes(dir + "/tex.png", SmallPng());
    // Both primitives use material 0: its notes appear once.
    std::string path = Quads(
        dir,
        "\"materials\":[{\"name\":\"steel\",\"pbrMetallicRoughness\":{\"roughnessFactor\":0.2,"
        "\"baseColorTexture\":{\"index\":0}},\"emissiveFactor\":[1,1,1],"
        "\"emissiveTexture\":{\"index\":0},\"extensions\":{\"KHR_materials_transmission\":"
        "{\"transmissionFactor\":1}}}],\"textures\":[{\"source\":0,\"sampler\":0}],"
        "\"samplers\":[{\"magFilter\":9728,\"minFilter\":9987,\"wrapS\":33071}],"
        "\"images\":[{\"uri\":\"tex.png\"}],\"cameras\":[{\"type\":\"orthographic\","
        "\"orthographic\":{\"xmag\":1,\"ymag\":1,\"znear\":0.1,\"zfar\":10}}],"
        "\"extensionsUsed\":[\"KHR_materials_transmission\"]",
        ",\"name\":\"top\",\"camera\":0");
    Scene s = LoadScene(path, Quiet());
    EXPECT_THAT(s.ignored,
                ::testing::ElementsAre(
                    "node 'top' (nodes[0]): orthographic camera cameras[0] (not rendered: "
                    "only perspective cameras are)",
                    "material 'steel' (materials[0]): sampler magFilter NEAREST (bilinear used); "
                    "sampler wrapS CLAMP_TO_EDGE (REPEAT used); KHR_materials_transmission (not "
                    "modelled: opaque diffuse base colour used); metallic 1 (diffuse with the "
                    "base colour used); emissiveTexture (emissiveFactor alone used)"));
    // Not quiet: one line per subject on stderr, prefixed with the program and the file.
    LoadOptions loud;
    loud.program = "mg-test";
    ::testing::internal::CaptureStderr();
    LoadScene(path, loud);
    const std::string err = ::testing::internal::GetCapturedStderr();
    EXPECT_EQ(std::count(err.begin(), err.end(), '\n'), 2);
    EXPECT_THAT(err, HasSubstr("mg-test: note: " + path + ": material 'steel' (materials[0]): "));
}

TEST(SceneInput, PlainDiffuseMaterialsGetNoNotes) {
    // Roughness below 1 alone is not noted (a dielectric's specular lobe is not modelled at
    // any roughness), nor are LINEAR_MIPMAP_LINEAR / REPEAT samplers, nor an emissive texture
    // on a material that does not emit, nor an unnamed material's absence of features.
    const std::string dir = TestDir();
    test::WriteBytes(dir + "/tex.png", SmallPng());
    std::string path = Quads(
        dir,
        "\"materials\":[{\"pbrMetallicRoughness\":{\"metallicFactor\":0,\"roughnessFactor\":0.3,"
        "\"baseColorTexture\":{\"index\":0}},\"emissiveTexture\":{\"index\":0}}],"
        "\"textures\":[{\"source\":0,\"sampler\":0}],\"samplers\":[{\"magFilter\":9729,"
        "\"minFilter\":9987,\"wrapS\":10497,\"wrapT\":10497}],\"images\":[{\"uri\":\"tex.png\"}]");
    Scene s = LoadScene(path, Quiet());
    EXPECT_TRUE(s.ignored.empty()) << s.ignored[0];
    EXPECT_EQ(s.textures.size(), 1u);
}

}  // namespace
}  // namespace mg
