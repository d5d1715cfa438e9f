// glTF materials to Lambertian materials: base colour (factor x sRGB texture), emission
// (factor x KHR_materials_emissive_strength), alpha mode, double-sidedness.
#include <cmath>
#include <map>

#include "stages/scene/gltf_convert.h"

namespace mg {

namespace {

constexpr const char *kEmissiveStrength = "KHR_materials_emissive_strength";

float Finite(double x, const GltfReader &reader, const std::string &what) {
    if (!std::isfinite(x)) reader.Fail(what + ": not a finite number");
    return float(x);
}

// Decodes a tinygltf image (8- or 16-bit, 1 to 4 channels) to linear RGB + alpha.
bool DecodeImage(const tinygltf::Image &image, Texture *out) {
    int n = image.component, bytes = image.bits / 8;
    if (image.width <= 0 || image.height <= 0 || n < 1 || n > 4 || (bytes != 1 && bytes != 2))
        return false;
    size_t texels = size_t(image.width) * image.height;
    if (image.image.size() < texels * n * bytes) return false;
    float lut[256];
    for (int i = 0; i < 256; ++i) lut[i] = SrgbToLinear(i / 255.0f);
    out->width = image.width;
    out->height = image.height;
    out->rgba.assign(texels * 4, 1.0f);
    const unsigned char *src = image.image.data();
    for (size_t t = 0; t < texels; ++t) {
        float c[4] = {0, 0, 0, 1};
        for (int k = 0; k < n; ++k) {
            size_t at = (t * n + k) * bytes;
            c[k] = bytes == 1 ? src[at] / 255.0f : (src[at] | (src[at + 1] << 8)) / 65535.0f;
        }
        if (n <= 2) {  // grey (+ alpha)
            c[3] = n == 2 ? c[1] : 1.0f;
            c[1] = c[2] = c[0];
        }
        float *dst = &out->rgba[t * 4];
        for (int k = 0; k < 3; ++k)
            dst[k] = bytes == 1 ? lut[int(std::lround(c[k] * 255))] : SrgbToLinear(c[k]);
        dst[3] = c[3];
    }
    return true;
}

}  // namespace

float SrgbToLinear(float c) {
    return c <= 0.04045f ? c / 12.92f : std::pow((c + 0.055f) / 1.055f, 2.4f);
}

void ConvertMaterials(const tinygltf::Model &model, const GltfReader &reader, Scene *scene,
                      IgnoredList *ignored) {
    std::map<int, int> textureOfImage;  // glTF image -> Scene::textures index (-1: unusable)
    auto baseColorTexture = [&](int textureIndex, const std::string &what) -> int {
        if (textureIndex < 0 || size_t(textureIndex) >= model.textures.size())
            reader.Fail(what + ": texture " + std::to_string(textureIndex) + " does not exist");
        int source = model.textures[textureIndex].source;
        if (source < 0 || size_t(source) >= model.images.size())
            reader.Fail(Indexed("textures", textureIndex) + ".source: image " +
                        std::to_string(source) + " does not exist");
        auto it = textureOfImage.find(source);
        if (it != textureOfImage.end()) return it->second;
        Texture tex;
        int index = -1;
        if (DecodeImage(model.images[source], &tex)) {
            index = int(scene->textures.size());
            scene->textures.push_back(std::move(tex));
        } else {
            // tinygltf only warns about missing or undecodable images; we go on with the
            // factor alone but say so.
            ignored->Add(Indexed("images", source) + " '" + model.images[source].uri +
                         "' (cannot be read or decoded)");
        }
        textureOfImage[source] = index;
        return index;
    };

    for (size_t i = 0; i < model.materials.size(); ++i) {
        const tinygltf::Material &gm = model.materials[i];
        std::string jp = Indexed("materials", i);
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
        if (pbr.baseColorTexture.index >= 0) {
            m.baseColorTexture = baseColorTexture(pbr.baseColorTexture.index,
                                                  jp + ".pbrMetallicRoughness.baseColorTexture");
            if (pbr.baseColorTexture.texCoord != 0) ignored->Add("baseColorTexture.texCoord > 0");
        }
        if (pbr.metallicFactor != 0 || pbr.roughnessFactor != 1)
            ignored->Add("metallicFactor/roughnessFactor (Lambertian only)");
        if (pbr.metallicRoughnessTexture.index >= 0) ignored->Add("metallicRoughnessTexture");
        if (gm.normalTexture.index >= 0) ignored->Add("normalTexture");
        if (gm.occlusionTexture.index >= 0) ignored->Add("occlusionTexture");
        if (gm.emissiveTexture.index >= 0) ignored->Add("emissiveTexture");

        float strength = 1;
        for (const auto &ext : gm.extensions) {
            if (ext.first != kEmissiveStrength) {
                ignored->Add(ext.first);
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
            ignored->Add("alphaMode BLEND (treated as opaque)");
        }
        scene->materials.push_back(m);
    }
    Material fallback;
    fallback.name = "default";
    scene->materials.push_back(fallback);
}

}  // namespace mg
