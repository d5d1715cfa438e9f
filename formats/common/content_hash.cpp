#include "formats/common/content_hash.h"

#include <cstdio>
#include <cstring>
#include <vector>

#include "formats/common/format_error.h"

namespace mg {

void ContentHasher::Update(const void *data, size_t size) {
    // Bytes are gathered into 8-byte little-endian words (a stream split anywhere hashes the
    // same); each word goes through FNV-1a's xor-multiply with a rotation, about 1 ns/word.
    const auto *p = static_cast<const unsigned char *>(data);
    length_ += size;
    while (size > 0) {
        if (pending_ == 0 && size >= 8) {
            uint64_t w;
            std::memcpy(&w, p, 8);
            Mix(w);
            p += 8;
            size -= 8;
            continue;
        }
        word_ |= uint64_t(*p++) << (8 * pending_);
        --size;
        if (++pending_ == 8) {
            Mix(word_);
            word_ = 0;
            pending_ = 0;
        }
    }
}

uint64_t ContentHasher::Digest() const {
    // splitmix64 finaliser over state and length, so prefixes do not collide trivially.
    uint64_t state = state_;
    if (pending_ > 0) state = ((state ^ word_) * 0x100000001b3ull);
    uint64_t z = state ^ (length_ * 0x9e3779b97f4a7c15ull);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
}

uint64_t HashBytes(const void *data, size_t size) {
    ContentHasher h;
    h.Update(data, size);
    return h.Digest();
}

uint64_t HashFile(const std::string &path) {
    FILE *f = std::fopen(path.c_str(), "rb");
    if (!f) throw FormatError(path, FormatError::kNoOffset, "cannot open: " + std::string(std::strerror(errno)));
    ContentHasher h;
    std::vector<unsigned char> buf(1 << 16);
    size_t n;
    while ((n = std::fread(buf.data(), 1, buf.size(), f)) > 0) h.Update(buf.data(), n);
    bool bad = std::ferror(f);
    std::fclose(f);
    if (bad) throw FormatError(path, FormatError::kNoOffset, "read error");
    return h.Digest();
}

std::string HashToHex(uint64_t hash) {
    char s[17];
    std::snprintf(s, sizeof s, "%016llx", static_cast<unsigned long long>(hash));
    return s;
}

}  // namespace mg
