#pragma once
// Morton (Z-order) codes of 3-D cell coordinates, 21 bits each: the spatial order of layer
// files and of the layer builder's photon grids.
#include <cstdint>

namespace mg {

inline uint64_t SpreadBits3(uint32_t v) {
    uint64_t x = v & 0x1FFFFF;
    x = (x | x << 32) & 0x1F00000000FFFFull;
    x = (x | x << 16) & 0x1F0000FF0000FFull;
    x = (x | x << 8) & 0x100F00F00F00F00Full;
    x = (x | x << 4) & 0x10C30C30C30C30C3ull;
    x = (x | x << 2) & 0x1249249249249249ull;
    return x;
}

inline uint32_t CompactBits3(uint64_t x) {
    x &= 0x1249249249249249ull;
    x = (x | x >> 2) & 0x10C30C30C30C30C3ull;
    x = (x | x >> 4) & 0x100F00F00F00F00Full;
    x = (x | x >> 8) & 0x1F0000FF0000FFull;
    x = (x | x >> 16) & 0x1F00000000FFFFull;
    x = (x | x >> 32) & 0x1FFFFF;
    return uint32_t(x);
}

inline uint64_t MortonCode3(uint32_t x, uint32_t y, uint32_t z) {
    return SpreadBits3(x) | SpreadBits3(y) << 1 | SpreadBits3(z) << 2;
}

}  // namespace mg
