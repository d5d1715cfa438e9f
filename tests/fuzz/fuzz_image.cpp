// Fuzz target: the texture decoder alone (DecodeImage: libpng, libjpeg-turbo, the size checks
// before allocation). Input: one mode byte, then the image bytes. Mode bit 0 recomputes the
// CRC of every PNG chunk, so that mutations reach libpng's decoding instead of its CRC check
// (JPEG has no checksums). admit() refuses images above kFuzzMaxBytes decoded, as a tight
// --memory would, to keep each run fast.
// Invariants beyond "no crash": admit() runs exactly once before any decoded image is
// returned, with the size the image then has; the image has 1-4 channels, non-zero sides and
// width x height x channels bytes; decoding the same bytes again gives the same pixels (no
// state carried between calls).
#include <cstdint>
#include <cstring>
#include <vector>

#include "stages/scene/image_decoder.h"
#include "tests/fuzz/fuzz_util.h"

namespace {

using namespace mg;
using namespace mg::fuzz;

constexpr uint64_t kFuzzMaxBytes = 4u << 20;

uint32_t Be32(const uint8_t *p) {
    return uint32_t(p[0]) << 24 | uint32_t(p[1]) << 16 | uint32_t(p[2]) << 8 | p[3];
}

uint32_t Crc32(const uint8_t *p, size_t n) {
    static const auto table = [] {
        std::vector<uint32_t> t(256);
        for (uint32_t i = 0; i < 256; ++i) {
            uint32_t c = i;
            for (int k = 0; k < 8; ++k) c = c & 1 ? 0xEDB88320u ^ (c >> 1) : c >> 1;
            t[i] = c;
        }
        return t;
    }();
    uint32_t c = 0xFFFFFFFFu;
    for (size_t i = 0; i < n; ++i) c = table[(c ^ p[i]) & 0xFF] ^ (c >> 8);
    return ~c;
}

// Walks the chunks after the 8-byte signature and rewrites each CRC.
void RepairPngCrcs(Bytes *b) {
    size_t at = 8;
    while (at + 12 <= b->size()) {
        const uint32_t length = Be32(b->data() + at);
        if (length > b->size() - at - 12) break;
        const uint32_t crc = Crc32(b->data() + at + 4, 4 + size_t(length));
        uint8_t *out = b->data() + at + 8 + length;
        for (int k = 0; k < 4; ++k) out[k] = uint8_t(crc >> (24 - 8 * k));
        at += 12 + size_t(length);
    }
}

bool Decode(const Bytes &b, DecodedImage *out) {
    int admitted = 0;
    ImageInfo seen;
    auto admit = [&](const ImageInfo &info) {
        ++admitted;
        seen = info;
        if (info.DecodedBytes() > kFuzzMaxBytes) throw ImageError("over the fuzz budget");
    };
    try {
        *out = DecodeImage(b.data(), b.size(), admit);
    } catch (const ImageError &) {
        FUZZ_CHECK(admitted <= 1);
        return false;
    }
    FUZZ_CHECK(admitted == 1);
    const ImageInfo &i = out->info;
    FUZZ_CHECK(i.type == seen.type && i.width == seen.width && i.height == seen.height &&
               i.channels == seen.channels);
    FUZZ_CHECK(i.type == ImageType(b.data(), b.size()));
    FUZZ_CHECK(i.width > 0 && i.height > 0 && i.channels >= 1 && i.channels <= 4);
    FUZZ_CHECK(out->pixels.size() == i.DecodedBytes() && i.DecodedBytes() <= kFuzzMaxBytes);
    return true;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
    if (size == 0) return 0;
    Bytes image(data + 1, data + size);
    if ((data[0] & 1) && ImageType(image.data(), image.size()) == "PNG") RepairPngCrcs(&image);
    DecodedImage first, second;
    if (!Decode(image, &first)) return 0;
    FUZZ_CHECK(Decode(image, &second));
    FUZZ_CHECK(first.pixels == second.pixels);
    return 0;
}
