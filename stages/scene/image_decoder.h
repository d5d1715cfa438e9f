#pragma once
// Texture images from untrusted bytes: PNG through libpng, JPEG through libjpeg-turbo (both
// maintained and fuzzed upstream), recognised by their magic bytes; every other type is
// refused. The header is read first, and the decoded size (width x height x channels) is
// checked against kMaxDecodedImageBytes and the caller's admit() before any pixel memory is
// allocated: a 60-byte PNG claiming 100000 x 100000 costs nothing.
#include <cstddef>
#include <cstdint>
#include <functional>
#include <stdexcept>
#include <string>
#include <vector>

namespace mg {

// Decoded images above this are refused whatever the memory budget (16384 x 16384 RGBA).
constexpr uint64_t kMaxDecodedImageBytes = uint64_t(1) << 30;
// A progressive JPEG with more scans is refused (each scan re-reads the whole image).
constexpr int kMaxJpegScans = 500;

struct ImageInfo {
    std::string type;  // "PNG" or "JPEG"
    uint32_t width = 0, height = 0;
    int channels = 0;  // decoded: 1 grey, 2 grey + alpha, 3 RGB, 4 RGBA
    uint64_t DecodedBytes() const { return uint64_t(width) * height * uint64_t(channels); }
    std::string Describe() const;  // "PNG 64 x 32 x 4"
};

struct DecodedImage {
    ImageInfo info;
    std::vector<uint8_t> pixels;  // 8 bits per channel, sRGB-encoded, rows top first
};

// One line, no path: the caller says which image it was.
class ImageError : public std::runtime_error {
   public:
    using std::runtime_error::runtime_error;
};

// "PNG", "JPEG", or "" for anything else (by the first bytes).
std::string ImageType(const uint8_t *data, size_t size);

// Decodes a PNG or JPEG. admit(info), if given, runs after the header is read and the fixed
// limit passed, before any pixel memory is allocated; it throws to refuse the image. Throws
// ImageError for other types, damaged data (JPEG warnings included), CMYK JPEGs, and sizes
// above the limit.
DecodedImage DecodeImage(const uint8_t *data, size_t size,
                         const std::function<void(const ImageInfo &)> &admit = {});

}  // namespace mg
