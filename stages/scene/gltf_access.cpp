#include "stages/scene/gltf_access.h"

#include <cmath>
#include <cstring>

#include "formats/common/format_error.h"

namespace mg {

namespace {

int ComponentSize(int componentType) {
    switch (componentType) {
        case TINYGLTF_COMPONENT_TYPE_BYTE:
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE:
            return 1;
        case TINYGLTF_COMPONENT_TYPE_SHORT:
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT:
            return 2;
        case TINYGLTF_COMPONENT_TYPE_INT:
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT:
        case TINYGLTF_COMPONENT_TYPE_FLOAT:
            return 4;
        default:
            return 0;
    }
}

int ComponentCount(int type) {
    switch (type) {
        case TINYGLTF_TYPE_SCALAR:
            return 1;
        case TINYGLTF_TYPE_VEC2:
            return 2;
        case TINYGLTF_TYPE_VEC3:
            return 3;
        case TINYGLTF_TYPE_VEC4:
            return 4;
        case TINYGLTF_TYPE_MAT2:
            return 4;
        case TINYGLTF_TYPE_MAT3:
            return 9;
        case TINYGLTF_TYPE_MAT4:
            return 16;
        default:
            return 0;
    }
}

template <typename T>
T Load(const uint8_t *p) {
    T v;
    std::memcpy(&v, p, sizeof v);  // buffers need not be aligned
    return v;
}

}  // namespace

void GltfReader::Fail(const std::string &what, uint64_t offset) const {
    throw FormatError(path_, offset, what);
}

void GltfReader::ViewBytes(int index, const std::string &what, const uint8_t **data,
                           size_t *size) const {
    if (index < 0 || size_t(index) >= model_.bufferViews.size())
        Fail(what + ": bufferView " + std::to_string(index) + " does not exist");
    const tinygltf::BufferView &bv = model_.bufferViews[index];
    const std::string viewName = Indexed("bufferViews", index);
    if (bv.buffer < 0 || size_t(bv.buffer) >= model_.buffers.size())
        Fail(viewName + ": buffer " + std::to_string(bv.buffer) + " does not exist");
    const tinygltf::Buffer &buf = model_.buffers[bv.buffer];
    if (bv.byteOffset > buf.data.size() || bv.byteLength > buf.data.size() - bv.byteOffset)
        Fail(viewName + ": bytes [" + std::to_string(bv.byteOffset) + ", " +
                 std::to_string(uint64_t(bv.byteOffset) + bv.byteLength) + ") lie outside " +
                 Indexed("buffers", bv.buffer) + " (" + std::to_string(buf.data.size()) +
                 " bytes)",
             bv.byteOffset);
    *data = buf.data.data() + bv.byteOffset;
    *size = bv.byteLength;
}

AccessorView GltfReader::View(int index, const std::string &what) const {
    if (index < 0 || size_t(index) >= model_.accessors.size())
        Fail(what + ": accessor " + std::to_string(index) + " does not exist (" +
             std::to_string(model_.accessors.size()) + " accessors)");
    const tinygltf::Accessor &a = model_.accessors[index];
    std::string name = what + " (" + Indexed("accessors", index) + ")";
    if (a.sparse.isSparse) Fail(name + ": sparse accessors are not supported");
    if (a.bufferView < 0 || size_t(a.bufferView) >= model_.bufferViews.size())
        Fail(name + ": bufferView " + std::to_string(a.bufferView) + " does not exist");
    const tinygltf::BufferView &bv = model_.bufferViews[a.bufferView];
    std::string viewName = Indexed("bufferViews", a.bufferView);
    if (bv.buffer < 0 || size_t(bv.buffer) >= model_.buffers.size())
        Fail(viewName + ": buffer " + std::to_string(bv.buffer) + " does not exist");
    const tinygltf::Buffer &buf = model_.buffers[bv.buffer];
    size_t bufSize = buf.data.size();
    if (bv.byteOffset > bufSize || bv.byteLength > bufSize - bv.byteOffset)
        Fail(viewName + ": bytes [" + std::to_string(bv.byteOffset) + ", " +
                 std::to_string(uint64_t(bv.byteOffset) + bv.byteLength) + ") lie outside " +
                 Indexed("buffers", bv.buffer) + " (" + std::to_string(bufSize) + " bytes)",
             bv.byteOffset);

    AccessorView v;
    int csize = ComponentSize(a.componentType);
    v.components = ComponentCount(a.type);
    if (csize == 0) Fail(name + ": bad componentType " + std::to_string(a.componentType));
    if (v.components == 0) Fail(name + ": bad type " + std::to_string(a.type));
    size_t elem = size_t(csize) * v.components;
    v.stride = bv.byteStride ? bv.byteStride : elem;
    if (v.stride < elem)
        Fail(viewName + ": byteStride " + std::to_string(bv.byteStride) + " < element size " +
             std::to_string(elem));
    v.count = a.count;
    v.componentType = a.componentType;
    v.normalized = a.normalized;
    v.data = buf.data.data();
    v.offset = bv.byteOffset + a.byteOffset;
    // The last element must end inside the view; written to avoid overflow for huge counts.
    bool fits = a.byteOffset <= bv.byteLength;
    if (fits && a.count > 0) {
        size_t room = bv.byteLength - a.byteOffset;
        fits = room >= elem && (a.count - 1) <= (room - elem) / v.stride;
    }
    if (!fits)
        Fail(name + ": " + std::to_string(a.count) + " elements of " + std::to_string(elem) +
                 " bytes (stride " + std::to_string(v.stride) + ", byteOffset " +
                 std::to_string(a.byteOffset) + ") exceed " + viewName + " (" +
                 std::to_string(bv.byteLength) + " bytes)",
             v.offset);
    return v;
}

std::vector<float> GltfReader::ReadFloats(int index, int components, bool allowNormalized,
                                          const std::string &what) const {
    AccessorView v = View(index, what);
    if (v.components != components)
        Fail(what + ": expected " + std::to_string(components) + " components, found " +
             std::to_string(v.components));
    bool isFloat = v.componentType == TINYGLTF_COMPONENT_TYPE_FLOAT;
    bool isNorm = allowNormalized && v.normalized &&
                  (v.componentType == TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE ||
                   v.componentType == TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT);
    if (!isFloat && !isNorm)
        Fail(what + ": unsupported componentType " + std::to_string(v.componentType));
    std::vector<float> out(v.count * components);
    for (size_t i = 0; i < v.count; ++i) {
        const uint8_t *p = v.data + v.ElementOffset(i);
        for (int c = 0; c < components; ++c) {
            float x;
            if (isFloat) {
                x = Load<float>(p + 4 * c);
            } else if (v.componentType == TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE) {
                x = p[c] / 255.0f;
            } else {
                x = Load<uint16_t>(p + 2 * c) / 65535.0f;
            }
            if (!std::isfinite(x))
                Fail(what + ": element " + std::to_string(i) + " is " +
                         (std::isnan(x) ? "NaN" : "Inf"),
                     v.ElementOffset(i) + 4 * c);
            out[i * components + c] = x;
        }
    }
    return out;
}

std::vector<uint32_t> GltfReader::ReadIndices(int index, const std::string &what) const {
    AccessorView v = View(index, what);
    if (v.components != 1) Fail(what + ": indices must be SCALAR");
    std::vector<uint32_t> out(v.count);
    for (size_t i = 0; i < v.count; ++i) {
        const uint8_t *p = v.data + v.ElementOffset(i);
        switch (v.componentType) {
            case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE:
                out[i] = p[0];
                break;
            case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT:
                out[i] = Load<uint16_t>(p);
                break;
            case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT:
                out[i] = Load<uint32_t>(p);
                break;
            default:
                Fail(what + ": indices must be unsigned byte, short or int (componentType " +
                     std::to_string(v.componentType) + ")");
        }
    }
    return out;
}

}  // namespace mg
