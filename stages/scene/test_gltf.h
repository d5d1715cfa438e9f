#pragma once
// Test helper: builds small glTF files (JSON + one buffer, embedded as a data URI or written
// beside the .gltf) in a per-test temporary folder.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "tests/support/scratch_dir.h"

namespace mg::test {

inline std::string Base64(const std::string &in) {
    static const char *kChars = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    std::string out;
    size_t i = 0;
    for (; i + 2 < in.size(); i += 3) {
        uint32_t v = uint8_t(in[i]) << 16 | uint8_t(in[i + 1]) << 8 | uint8_t(in[i + 2]);
        for (int k = 3; k >= 0; --k) out += kChars[(v >> (6 * k)) & 63];
    }
    if (i + 1 == in.size()) {
        uint32_t v = uint8_t(in[i]) << 16;
        out += kChars[v >> 18];
        out += kChars[(v >> 12) & 63];
        out += "==";
    } else if (i + 2 == in.size()) {
        uint32_t v = uint8_t(in[i]) << 16 | uint8_t(in[i + 1]) << 8;
        out += kChars[v >> 18];
        out += kChars[(v >> 12) & 63];
        out += kChars[(v >> 6) & 63];
        out += '=';
    }
    return out;
}

// A fresh folder per test case.
inline std::string TestDir() {
    const auto *info = ::testing::UnitTest::GetInstance()->current_test_info();
    std::filesystem::path dir = std::filesystem::path(mg::test::ScratchDir()) /
                                (std::string(info->test_suite_name()) + "." + info->name());
    std::filesystem::remove_all(dir);
    std::filesystem::create_directories(dir);
    return dir.string();
}

inline void WriteText(const std::string &path, const std::string &text) {
    std::ofstream(path, std::ios::binary) << text;
}

class TestGltf {
   public:
    int View(const void *data, size_t size) {
        while (bin_.size() % 4) bin_ += '\0';
        views_.push_back("{\"buffer\":0,\"byteOffset\":" + std::to_string(bin_.size()) +
                         ",\"byteLength\":" + std::to_string(size) + "}");
        bin_.append(static_cast<const char *>(data), size);
        return int(views_.size() - 1);
    }
    int Accessor(int view, int componentType, size_t count, const std::string &type,
                 const std::string &extra = "") {
        accessors_.push_back("{\"bufferView\":" + std::to_string(view) + ",\"componentType\":" +
                             std::to_string(componentType) + ",\"count\":" + std::to_string(count) +
                             ",\"type\":\"" + type + "\"" + extra + "}");
        return int(accessors_.size() - 1);
    }
    int Floats(const std::vector<float> &v, int components) {
        static const char *kTypes[] = {"", "SCALAR", "VEC2", "VEC3", "VEC4"};
        int view = View(v.data(), v.size() * sizeof(float));
        return Accessor(view, 5126, v.size() / components, kTypes[components]);
    }
    template <typename T>
    int Indices(const std::vector<T> &v) {
        int type = sizeof(T) == 1 ? 5121 : sizeof(T) == 2 ? 5123 : 5125;
        int view = View(v.data(), v.size() * sizeof(T));
        return Accessor(view, type, v.size(), "SCALAR");
    }
    std::string &bin() { return bin_; }

    // Writes dir/name.gltf with `members` (JSON object members besides asset, buffers,
    // bufferViews, accessors); the buffer goes to dir/name.bin when `external`.
    std::string Write(const std::string &dir, const std::string &name, const std::string &members,
                      bool external = false) const {
        std::string uri =
            external ? name + ".bin" : "data:application/octet-stream;base64," + Base64(bin_);
        if (external) WriteText(dir + "/" + name + ".bin", bin_);
        std::string json = "{\"asset\":{\"version\":\"2.0\"},\"buffers\":[{\"uri\":\"" + uri +
                           "\",\"byteLength\":" + std::to_string(bin_.size()) + "}]";
        json += ",\"bufferViews\":[" + Join(views_) + "],\"accessors\":[" + Join(accessors_) + "]";
        if (!members.empty()) json += "," + members;
        json += "}";
        std::string path = dir + "/" + name + ".gltf";
        WriteText(path, json);
        return path;
    }

   private:
    static std::string Join(const std::vector<std::string> &v) {
        std::string s;
        for (size_t i = 0; i < v.size(); ++i) s += (i ? "," : "") + v[i];
        return s;
    }
    std::string bin_;
    std::vector<std::string> views_, accessors_;
};

// One mesh with one primitive, instanced by node 0 (with `nodeExtra` members), in scene 0.
inline std::string OneMesh(int position, int indices = -1, int normal = -1, int texcoord = -1,
                           int material = -1, const std::string &nodeExtra = "") {
    std::string attrs = "\"POSITION\":" + std::to_string(position);
    if (normal >= 0) attrs += ",\"NORMAL\":" + std::to_string(normal);
    if (texcoord >= 0) attrs += ",\"TEXCOORD_0\":" + std::to_string(texcoord);
    std::string prim = "{\"attributes\":{" + attrs + "}";
    if (indices >= 0) prim += ",\"indices\":" + std::to_string(indices);
    if (material >= 0) prim += ",\"material\":" + std::to_string(material);
    prim += "}";
    return "\"meshes\":[{\"primitives\":[" + prim + "]}],\"nodes\":[{\"mesh\":0" + nodeExtra +
           "}],\"scenes\":[{\"nodes\":[0]}],\"scene\":0";
}

}  // namespace mg::test
