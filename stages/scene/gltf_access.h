#pragma once
// Checked access to glTF accessors: tinygltf parses the JSON but does not check that
// accessors, buffer views and buffers agree, so every read goes through here first.
#include <tiny_gltf.h>

#include <cstdint>
#include <string>
#include <vector>

namespace mg {

// A validated accessor: every element lies inside its buffer.
struct AccessorView {
    const uint8_t *data = nullptr;  // the buffer's first byte
    size_t offset = 0;              // byte offset of element 0 in the buffer
    size_t stride = 0;
    size_t count = 0;
    int componentType = 0;
    int components = 0;
    bool normalized = false;
    size_t ElementOffset(size_t i) const { return offset + i * stride; }
};

class GltfReader {
   public:
    GltfReader(const tinygltf::Model &model, const std::string &path)
        : model_(model), path_(path) {}

    // Throws FormatError naming `what` (a JSON path) unless accessor `index` is in range and
    // lies inside its buffer view and buffer.
    AccessorView View(int index, const std::string &what) const;

    // Float attributes (VEC2/VEC3): float, or normalised unsigned byte/short when allowed.
    // Rejects NaN and Inf with the element's byte offset.
    std::vector<float> ReadFloats(int index, int components, bool allowNormalized,
                                  const std::string &what) const;
    // The bytes of buffer view `index` (an image's), after checking it lies inside its buffer.
    void ViewBytes(int index, const std::string &what, const uint8_t **data, size_t *size) const;
    // Scalar unsigned byte/short/int indices.
    std::vector<uint32_t> ReadIndices(int index, const std::string &what) const;

    [[noreturn]] void Fail(const std::string &what, uint64_t offset = ~uint64_t(0)) const;
    const std::string &path() const { return path_; }

   private:
    const tinygltf::Model &model_;
    const std::string &path_;
};

inline std::string Indexed(const char *array, size_t i) {
    return std::string(array) + "[" + std::to_string(i) + "]";
}

}  // namespace mg
