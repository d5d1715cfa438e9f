#pragma once
// 64-bit content hashes (FNV-1a-style xor-multiply over 8-byte words, then a splitmix64 mix) that tie files together:
// a layer records the hash of its parent file and of the scene, so a mismatched chain is refused.
#include <cstddef>
#include <cstdint>
#include <string>

namespace mg {

class ContentHasher {
  public:
    void Update(const void *data, size_t size);
    void UpdateU64(uint64_t v) { Update(&v, sizeof v); }
    uint64_t Digest() const;

  private:
    void Mix(uint64_t w) {
        state_ = (state_ ^ w) * 0x100000001b3ull;
        state_ = (state_ << 23) | (state_ >> 41);
    }
    uint64_t state_ = 0xcbf29ce484222325ull;
    uint64_t length_ = 0;
    uint64_t word_ = 0;  // bytes not yet forming a whole word
    int pending_ = 0;
};

uint64_t HashBytes(const void *data, size_t size);
// Hash of a whole file's bytes; throws FormatError when it cannot be read.
uint64_t HashFile(const std::string &path);
// "0123456789abcdef"
std::string HashToHex(uint64_t hash);

}  // namespace mg
