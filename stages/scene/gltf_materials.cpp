// glTF materials to Lambertian materials: base colour (factor x sRGB texture), emission
// (factor x KHR_materials_emissive_strength), alpha mode, double-sidedness. Only the materials
// the scene's triangles use have their base-colour images decoded and their unmodelled
// features noted.
#include <cmath>
#include <cstdio>
#include <map>

#include "stages/scene/gltf_convert.h"
#include "stages/scene/image_decoder.h"

namespace mg {

namespace {

constexpr const char *kEmissiveStrength = "KHR_materials_emissive_strength";
// A decoded texture is kept as float RGBA.
constexpr uint64_t kTextureBytesPerTexel = 4 * sizeof(float);

float Finite(double x, const GltfReader &reader, const std::string &what) {
    if (!std::isfinite(x)) reader.Fail(what + ": not a finite number");
    return float(x);
}

std::string Number(double x) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%g", x);
    return buf;
}

std::string Megabytes(uint64_t bytes) { return Number(double(bytes) / (1 << 20)) + " MiB"; }

// 8-bit sRGB channels (1 to 4) to linear RGB + alpha.
Texture ToTexture(const DecodedImage &image) {
    const int n = image.info.channels;
    const size_t texels = size_t(image.info.width) * image.info.height;
    float lut[256];
    for (int i = 0; i < 256; ++i) lut[i] = SrgbToLinear(i / 255.0f);
    Texture out;
    out.width = int(image.info.width);
    out.height = int(image.info.height);
    out.rgba.assign(texels * 4, 1.0f);
    for (size_t t = 0; t < texels; ++t) {
        const uint8_t *src = &image.pixels[t * n];
        float *dst = &out.rgba[t * 4];
        const bool grey = n <= 2;
        for (int k = 0; k < 3; ++k) dst[k] = lut[src[grey ? 0 : k]];
        if (n == 2 || n == 4) dst[3] = src[n - 1] / 255.0f;
    }
    return out;
}

const char *FilterName(int f) {
    switch (f) {
        case TINYGLTF_TEXTURE_FILTER_NEAREST:
            return "NEAREST";
        case TINYGLTF_TEXTURE_FILTER_NEAREST_MIPMAP_NEAREST:
            return "NEAREST_MIPMAP_NEAREST";
        case TINYGLTF_TEXTURE_FILTER_NEAREST_MIPMAP_LINEAR:
            return "NEAREST_MIPMAP_LINEAR";
        default:
            return nullptr;  // LINEAR and the LINEAR_MIPMAP_* modes: what we do (bilinear)
    }
}

// What the sampler asks for that SampleRgb does not do (bilinear, repeat).
void NoteSampler(const tinygltf::Model &model, const GltfReader &reader, int textureIndex,
                 const std::string &subject, SceneNotes *notes) {
    const int s = model.textures[textureIndex].sampler;
    if (s < 0) return;
    if (size_t(s) >= model.samplers.size())
        reader.Fail(Indexed("textures", textureIndex) + ".sampler: sampler " + std::to_string(s) +
                    " does not exist");
    const tinygltf::Sampler &sm = model.samplers[s];
    if (const char *f = FilterName(sm.magFilter))
        notes->Add(subject, std::string("sampler magFilter ") + f + " (bilinear used)");
    if (const char *f = FilterName(sm.minFilter))
        notes->Add(subject, std::string("sampler minFilter ") + f + " (bilinear used)");
    auto wrap = [&](int mode, const char *axis) {
        if (mode == TINYGLTF_TEXTURE_WRAP_REPEAT) return;
        const std::string name = mode == TINYGLTF_TEXTURE_WRAP_CLAMP_TO_EDGE ? "CLAMP_TO_EDGE"
                                 : mode == TINYGLTF_TEXTURE_WRAP_MIRRORED_REPEAT
                                     ? "MIRRORED_REPEAT"
                                     : std::to_string(mode);
        notes->Add(subject, std::string("sampler ") + axis + " " + name + " (REPEAT used)");
    };
    wrap(sm.wrapS, "wrapS");
    wrap(sm.wrapT, "wrapT");
}

}  // namespace

float SrgbToLinear(float c) {
    return c <= 0.04045f ? c / 12.92f : std::pow((c + 0.055f) / 1.055f, 2.4f);
}

void ConvertMaterials(const tinygltf::Model &model, const GltfReader &reader,
                      const EncodedImages &images, const std::vector<char> &used,
                      const MaterialOptions &options, Scene *scene, SceneNotes *notes) {
    std::map<int, int> textureOfImage;  // glTF image -> Scene::textures index (-1: missing)
    uint64_t textureBytes = 0;          // decoded so far, against options.memoryBudget

    // Decodes image `source` (once), or returns -1 for a missing file when that is allowed.
    auto decode = [&](int source) -> int {
        auto it = textureOfImage.find(source);
        if (it != textureOfImage.end()) return it->second;
        const tinygltf::Image &img = model.images[source];
        const std::string name =
            Indexed("images", source) + (img.uri.empty() ? "" : " '" + Printable(img.uri) + "'");
        const uint8_t *data = nullptr;
        size_t size = 0;
        if (img.bufferView >= 0) {
            reader.ViewBytes(img.bufferView, name + ".bufferView", &data, &size);
        } else if (size_t(source) < images.delivered.size() && images.delivered[source]) {
            data = images.bytes[source].data();
            size = images.bytes[source].size();
        } else if (options.allowMissingTextures) {
            return textureOfImage[source] = -1;
        } else {
            reader.Fail(name + ": cannot read the file (a missing texture is an error; " +
                        "--allow-missing-textures renders without it)");
        }
        // Admitted before any pixel memory exists: the 8-bit image and its float copy must
        // fit what is left of the budget.
        auto admit = [&](const ImageInfo &info) {
            const uint64_t texels = uint64_t(info.width) * info.height;
            const uint64_t need = info.DecodedBytes() + texels * kTextureBytesPerTexel;
            if (options.memoryBudget > 0 && need > options.memoryBudget - textureBytes)
                throw ImageError(info.Describe() + " needs " + Megabytes(need) +
                                 " decoded (8-bit and float copies), more than the " +
                                 Megabytes(options.memoryBudget - textureBytes) +
                                 " left of --memory for textures");
        };
        Texture tex;
        try {
            tex = ToTexture(DecodeImage(data, size, admit));
        } catch (const ImageError &e) {
            reader.Fail(name + ": " + e.what());
        }
        textureBytes += uint64_t(tex.rgba.size()) * sizeof(float);
        scene->textures.push_back(std::move(tex));
        return textureOfImage[source] = int(scene->textures.size() - 1);
    };

    auto baseColorTexture = [&](const tinygltf::TextureInfo &ti, const std::string &what,
                                const std::string &subject) -> int {
        const int textureIndex = ti.index;
        if (textureIndex < 0 || size_t(textureIndex) >= model.textures.size())
            reader.Fail(what + ": texture " + std::to_string(textureIndex) + " does not exist");
        const tinygltf::Texture &t = model.textures[textureIndex];
        if (t.source < 0 || size_t(t.source) >= model.images.size())
            reader.Fail(Indexed("textures", textureIndex) + ".source: image " +
                        std::to_string(t.source) + " does not exist");
        NoteSampler(model, reader, textureIndex, subject, notes);
        if (ti.texCoord != 0)
            notes->Add(subject, "baseColorTexture.texCoord " + std::to_string(ti.texCoord) +
                                    " (TEXCOORD_0 used)");
        for (const auto &ext : ti.extensions)
            notes->Add(subject, "baseColorTexture " + Printable(ext.first) +
                                    (ext.first == "KHR_texture_transform"
                                         ? " (untransformed texture coordinates used)"
                                         : " (ignored)"));
        for (const auto &ext : t.extensions)
            notes->Add(subject, Indexed("textures", textureIndex) + " " + Printable(ext.first) +
                                    " (its source image used)");
        const int index = decode(t.source);
        if (index < 0)
            notes->Add(subject, "baseColorTexture " + Indexed("images", t.source) +
                                    " missing (baseColorFactor alone used)");
        return index;
    };

    for (size_t i = 0; i < model.materials.size(); ++i) {
        const tinygltf::Material &gm = model.materials[i];
        const std::string jp = Indexed("materials", i);
        const std::string subject = Subject("material", "materials", i, Printable(gm.name));
        const bool isUsed = i < used.size() && used[i];
        Material m;
        m.name = gm.name;
        const tinygltf::PbrMetallicRoughness &pbr = gm.pbrMetallicRoughness;
        if (pbr.baseColorFactor.size() == 4) {
            Rgb c;
            for (int k = 0; k < 3; ++k)
                c[k] = std::max(0.0f, Finite(pbr.baseColorFactor[k], reader,
                                             jp + ".pbrMetallicRoughness.baseColorFactor"));
            m.baseColor = c;
            m.baseAlpha = Finite(pbr.baseColorFactor[3], reader,
                                 jp + ".pbrMetallicRoughness.baseColorFactor");
        }
        // A surface reflecting more than it receives makes photon power grow without bound
        // (glTF's range is [0, 1]; textures cannot exceed 1, so the factor decides).
        if (isUsed && MaxComponent(m.baseColor) > 1)
            reader.Fail(subject + ": baseColorFactor (" + Number(m.baseColor.x) + ", " +
                        Number(m.baseColor.y) + ", " + Number(m.baseColor.z) +
                        ") is above 1: an albedo cannot exceed 1");
        if (isUsed && pbr.baseColorTexture.index >= 0)
            m.baseColorTexture = baseColorTexture(
                pbr.baseColorTexture, jp + ".pbrMetallicRoughness.baseColorTexture", subject);

        float strength = 1;
        for (const auto &ext : gm.extensions) {
            if (ext.first != kEmissiveStrength) {
                if (isUsed)
                    notes->Add(subject, Printable(ext.first) +
                                            " (not modelled: opaque diffuse base colour used)");
                continue;
            }
            const tinygltf::Value &s = ext.second.Get("emissiveStrength");
            if (s.IsNumber())
                strength = std::max(0.0f, Finite(s.GetNumberAsDouble(), reader,
                                                 jp + ".extensions." + kEmissiveStrength));
        }
        if (gm.emissiveFactor.size() == 3) {
            for (int k = 0; k < 3; ++k)
                m.emission[k] =
                    std::max(0.0f, Finite(gm.emissiveFactor[k], reader, jp + ".emissiveFactor")) *
                    strength;
        }
        // Finite doubles can still overflow float (strength 1e39, or factor x strength): Inf
        // or 0 x Inf = NaN radiance would emit NaN photons or be dropped silently.
        if (!IsFinite(m.emission))
            reader.Fail(jp + ": emissiveFactor x emissiveStrength overflows float");
        m.doubleSided = gm.doubleSided;
        if (gm.alphaMode == "MASK") {
            m.alphaMode = AlphaMode::kMask;
            m.alphaCutoff = Finite(gm.alphaCutoff, reader, jp + ".alphaCutoff");
        } else if (gm.alphaMode == "BLEND") {
            m.alphaMode = AlphaMode::kBlend;
            if (isUsed) notes->Add(subject, "alphaMode BLEND (opaque used)");
        }
        if (isUsed) {
            // Roughness is not noted: a Lambertian surface is what roughness 1 looks like, and
            // the specular lobe of a dielectric is not modelled at any roughness. Occlusion
            // textures are not either: the renderer traces occlusion.
            const double metallic = std::isfinite(pbr.metallicFactor) ? pbr.metallicFactor : 1;
            if (metallic > 0)
                notes->Add(subject, "metallic " + Number(metallic) +
                                        (pbr.metallicRoughnessTexture.index >= 0
                                             ? " x metallicRoughnessTexture"
                                             : "") +
                                        " (diffuse with the base colour used)");
            if (gm.normalTexture.index >= 0)
                notes->Add(subject, "normalTexture (the mesh normals used)");
            if (gm.emissiveTexture.index >= 0 && m.IsEmissive())
                notes->Add(subject, "emissiveTexture (emissiveFactor alone used)");
        }
        scene->materials.push_back(m);
    }
    Material fallback;
    fallback.name = "default";
    scene->materials.push_back(fallback);
}

}  // namespace mg
