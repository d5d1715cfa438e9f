#pragma once
// Test helper: PNG and JPEG bytes made by the encoders (libpng's simplified writer, libjpeg),
// hand-built PNG chunks (for headers no encoder would write), and the peak-RSS probe the
// "refused before any allocation" tests read.
#include <png.h>
// jpeglib.h needs FILE and size_t declared first.
#include <jpeglib.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <string>
#include <vector>

namespace mg::test {

using Bytes = std::vector<uint8_t>;

// format: PNG_FORMAT_GRAY, _GA, _RGB, _RGBA (8 bit), or with PNG_FORMAT_FLAG_LINEAR (16 bit).
inline Bytes EncodePng(uint32_t width, uint32_t height, uint32_t format, const void *pixels) {
    png_image image;
    std::memset(&image, 0, sizeof image);
    image.version = PNG_IMAGE_VERSION;
    image.width = width;
    image.height = height;
    image.format = format;
    png_alloc_size_t size = 0;
    if (!png_image_write_get_memory_size(image, size, 0, pixels, 0, nullptr)) return {};
    Bytes out(size);
    if (!png_image_write_to_memory(&image, out.data(), &size, 0, pixels, 0, nullptr)) return {};
    out.resize(size);
    return out;
}

// components 1 (grey) or 3 (RGB); or 4 with cmyk.
inline Bytes EncodeJpeg(int width, int height, int components, const uint8_t *pixels,
                        int quality = 100, bool progressive = false, bool cmyk = false) {
    jpeg_compress_struct c;
    jpeg_error_mgr err;
    c.err = jpeg_std_error(&err);
    jpeg_create_compress(&c);
    unsigned char *buf = nullptr;
    unsigned long size = 0;
    jpeg_mem_dest(&c, &buf, &size);
    c.image_width = width;
    c.image_height = height;
    c.input_components = components;
    c.in_color_space = cmyk ? JCS_CMYK : components == 1 ? JCS_GRAYSCALE : JCS_RGB;
    jpeg_set_defaults(&c);
    jpeg_set_quality(&c, quality, TRUE);
    if (progressive) jpeg_simple_progression(&c);
    jpeg_start_compress(&c, TRUE);
    while (c.next_scanline < c.image_height) {
        JSAMPROW row = const_cast<uint8_t *>(pixels) + size_t(c.next_scanline) * width * components;
        jpeg_write_scanlines(&c, &row, 1);
    }
    jpeg_finish_compress(&c);
    jpeg_destroy_compress(&c);
    Bytes out(buf, buf + size);
    std::free(buf);
    return out;
}

inline uint32_t Crc32(const uint8_t *p, size_t n) {
    uint32_t c = 0xFFFFFFFFu;
    for (size_t i = 0; i < n; ++i) {
        c ^= p[i];
        for (int k = 0; k < 8; ++k) c = c & 1 ? 0xEDB88320u ^ (c >> 1) : c >> 1;
    }
    return ~c;
}

inline void PutBe32(Bytes *b, uint32_t v) {
    for (int s = 24; s >= 0; s -= 8) b->push_back(uint8_t(v >> s));
}

// Appends one PNG chunk (length, type, data, CRC over type and data).
inline void PngChunk(Bytes *b, const char type[4], const Bytes &data) {
    PutBe32(b, uint32_t(data.size()));
    const size_t at = b->size();
    b->insert(b->end(), type, type + 4);
    b->insert(b->end(), data.begin(), data.end());
    PutBe32(b, Crc32(b->data() + at, b->size() - at));
}

// A PNG whose header claims width x height (8-bit RGBA) followed by a tiny IDAT: what a
// malicious file looks like. Well formed up to the image data.
inline Bytes PngClaiming(uint32_t width, uint32_t height) {
    Bytes b = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1A, '\n'};
    Bytes ihdr;
    PutBe32(&ihdr, width);
    PutBe32(&ihdr, height);
    ihdr.insert(ihdr.end(), {8, 6, 0, 0, 0});  // 8 bits, RGBA, deflate, filter 0, no interlace
    PngChunk(&b, "IHDR", ihdr);
    PngChunk(&b, "IDAT", {0x78, 0x9C, 0x63, 0x00, 0x00, 0x00, 0x01, 0x00, 0x01});
    PngChunk(&b, "IEND", {});
    return b;
}

// The JPEG with its frame header (SOF0/SOF2) patched to claim width x height.
inline Bytes JpegClaiming(Bytes jpeg, uint16_t width, uint16_t height) {
    for (size_t i = 2; i + 9 < jpeg.size(); ++i)
        if (jpeg[i] == 0xFF && (jpeg[i + 1] == 0xC0 || jpeg[i + 1] == 0xC2)) {
            jpeg[i + 5] = uint8_t(height >> 8), jpeg[i + 6] = uint8_t(height);
            jpeg[i + 7] = uint8_t(width >> 8), jpeg[i + 8] = uint8_t(width);
            break;
        }
    return jpeg;
}

inline void WriteBytes(const std::string &path, const Bytes &b) {
    std::ofstream(path, std::ios::binary).write(reinterpret_cast<const char *>(b.data()), b.size());
}

// /proc/self/status field in bytes ("VmHWM:", "VmRSS:").
inline uint64_t StatusBytes(const char *field) {
    std::ifstream in("/proc/self/status");
    std::string line;
    while (std::getline(in, line))
        if (line.rfind(field, 0) == 0)
            return std::strtoull(line.c_str() + std::strlen(field), nullptr, 10) * 1024;
    return 0;
}

// Resets the peak RSS (VmHWM) to the current RSS (Linux 4.0+: "5" > clear_refs); false when
// the kernel refuses.
inline bool ResetPeakRss() {
    std::ofstream f("/proc/self/clear_refs");
    f << "5";
    f.flush();
    return bool(f);
}

}  // namespace mg::test
