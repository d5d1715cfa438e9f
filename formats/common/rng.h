#pragma once
// Counter-based random streams: stream (seed, index) is the same whatever thread or chunk
// draws it, so outputs do not depend on the thread count (ALGORITHM.md §1).
#include <cstdint>

namespace mg {

inline uint64_t MixBits(uint64_t z) {
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
}

// PCG32 (O'Neill), one independent stream per (seed, index).
class Rng {
  public:
    Rng(uint64_t seed, uint64_t index) {
        inc_ = (MixBits(index * 0x9e3779b97f4a7c15ull + 0x632be59bd9b4e019ull) << 1) | 1u;
        state_ = 0;
        NextU32();
        state_ += MixBits(seed ^ MixBits(index + 0x1234567ull));
        NextU32();
    }
    uint32_t NextU32() {
        uint64_t old = state_;
        state_ = old * 6364136223846793005ull + inc_;
        uint32_t xorshifted = uint32_t(((old >> 18u) ^ old) >> 27u);
        uint32_t rot = uint32_t(old >> 59u);
        return (xorshifted >> rot) | (xorshifted << ((32 - rot) & 31));
    }
    // Uniform in [0, 1).
    float Uniform() { return (NextU32() >> 8) * 0x1p-24f; }
    double UniformD() { return ((uint64_t(NextU32()) << 21) ^ NextU32()) * 0x1p-53; }

  private:
    uint64_t state_, inc_;
};

}  // namespace mg
