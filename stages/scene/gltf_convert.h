#pragma once
// Internal to the loader: the pieces of the glTF-to-Scene conversion that live in their own
// files (materials and textures here; geometry, lights and camera in scene_loader.cpp).
#include <tiny_gltf.h>

#include <string>
#include <vector>

#include "stages/scene/gltf_access.h"
#include "stages/scene/scene.h"

namespace mg {

// What the loader skipped, each entry once, in first-seen order.
class IgnoredList {
   public:
    void Add(const std::string &what) {
        for (const std::string &s : items_)
            if (s == what) return;
        items_.push_back(what);
    }
    const std::vector<std::string> &items() const { return items_; }

   private:
    std::vector<std::string> items_;
};

// Fills scene->materials (glTF order, then a default white material last) and
// scene->textures (the decoded base-colour images).
void ConvertMaterials(const tinygltf::Model &model, const GltfReader &reader, Scene *scene,
                      IgnoredList *ignored);

// sRGB transfer function to linear, for colour textures.
float SrgbToLinear(float c);

}  // namespace mg
