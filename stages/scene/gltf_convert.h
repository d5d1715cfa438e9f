#pragma once
// Internal to the loader: the pieces of the glTF-to-Scene conversion that live in their own
// files (materials and textures here; geometry, lights and camera in scene_loader.cpp).
#include <tiny_gltf.h>

#include <string>
#include <vector>

#include "stages/scene/gltf_access.h"
#include "stages/scene/scene.h"

namespace mg {

// What the scene uses that we do not model, grouped by the material, node or mesh it
// belongs to ("material 'paint' (materials[0])"), each item once, in first-seen order; every
// item says what is used instead.
class SceneNotes {
   public:
    void Add(const std::string &subject, const std::string &what);
    bool Mentions(const std::string &text) const;  // some item contains it
    // One line per subject: "subject: item; item".
    std::vector<std::string> Lines() const;

   private:
    struct Entry {
        std::string subject;
        std::vector<std::string> items;
    };
    std::vector<Entry> entries_;
};

// At most 200 characters, control characters replaced: file contents inside a one-line message.
std::string Printable(const std::string &s);

// "material 'paint' (materials[0])", or "materials[0]" when unnamed.
std::string Subject(const char *kind, const char *array, size_t index, const std::string &name);

// The encoded bytes tinygltf handed to the image-loader hook, by image index: data URIs and
// external files it could read. Nothing is decoded while tinygltf parses; images stored in a
// bufferView are read later from the checked view (tinygltf does not check its range).
struct EncodedImages {
    std::vector<std::vector<unsigned char>> bytes;
    std::vector<char> delivered;
};

struct MaterialOptions {
    bool allowMissingTextures = false;  // a missing file: a note instead of an error
    uint64_t memoryBudget = 0;          // decoded textures must fit (0: the fixed limit only)
};

// Fills scene->materials (glTF order, then a default white material last) and
// scene->textures: the base-colour images of the materials in `used` (by index, the default
// one last), decoded by image_decoder.h. Unused materials get no texture and no notes.
// Throws FormatError on a missing or undecodable texture, a texture beyond the limits, or a
// base colour above 1.
void ConvertMaterials(const tinygltf::Model &model, const GltfReader &reader,
                      const EncodedImages &images, const std::vector<char> &used,
                      const MaterialOptions &options, Scene *scene, SceneNotes *notes);

// sRGB transfer function to linear, for colour textures.
float SrgbToLinear(float c);

}  // namespace mg
