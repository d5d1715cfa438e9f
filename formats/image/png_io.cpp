// PNG output and the preview tone operator. libpng's simplified API encodes into memory, so no
// C callback has to throw through libpng; AtomicOutputFile then puts the bytes in place.
#include <png.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "formats/common/atomic_file.h"
#include "formats/common/format_error.h"
#include "formats/image/image.h"

namespace mg {

void WritePng(const std::string &path, int w, int h, const std::vector<uint8_t> &rgb8) {
    if (w <= 0 || h <= 0)
        throw FormatError(
            path, FormatError::kNoOffset,
            "cannot write an empty PNG (" + std::to_string(w) + "x" + std::to_string(h) + ")");
    if (rgb8.size() != size_t(w) * size_t(h) * 3)
        throw FormatError(path, FormatError::kNoOffset,
                          "PNG pixels: " + std::to_string(rgb8.size()) + " bytes for " +
                              std::to_string(w) + "x" + std::to_string(h) + " RGB");
    png_image image{};
    image.version = PNG_IMAGE_VERSION;
    image.width = png_uint_32(w);
    image.height = png_uint_32(h);
    image.format = PNG_FORMAT_RGB;
    // The first call sizes the buffer, the second fills it.
    png_alloc_size_t size = 0;
    if (!png_image_write_to_memory(&image, nullptr, &size, 0, rgb8.data(), 0, nullptr))
        throw FormatError(path, FormatError::kNoOffset,
                          std::string("PNG encoding failed: ") + image.message);
    std::vector<uint8_t> bytes(size);
    if (!png_image_write_to_memory(&image, bytes.data(), &size, 0, rgb8.data(), 0, nullptr))
        throw FormatError(path, FormatError::kNoOffset,
                          std::string("PNG encoding failed: ") + image.message);
    AtomicOutputFile out(path);
    out.Write(bytes.data(), size);
    out.Commit();
}

float SrgbOetf(float linear) {
    if (linear <= 0.0031308f) return 12.92f * linear;
    return 1.055f * std::pow(linear, 1.0f / 2.4f) - 0.055f;
}

uint8_t LinearToSrgb8(float linear) {
    if (!(linear > 0.0f)) return 0;  // also NaN
    if (linear >= 1.0f) return 255;
    return uint8_t(std::lround(SrgbOetf(linear) * 255.0f));
}

namespace {

struct Rgb {
    const std::vector<float> &r, &g, &b;
};

Rgb RequireRgb(const Image &image) {
    const auto *r = image.FindChannel("R");
    const auto *g = image.FindChannel("G");
    const auto *b = image.FindChannel("B");
    if (!r || !g || !b) throw std::invalid_argument("tone mapping needs channels R, G and B");
    return {*r, *g, *b};
}

}  // namespace

std::vector<uint8_t> ToneMapSrgb(const Image &image, float exposure) {
    Rgb rgb = RequireRgb(image);
    const size_t n = image.PixelCount();
    std::vector<uint8_t> out(n * 3);
    for (size_t i = 0; i < n; ++i) {
        out[3 * i + 0] = LinearToSrgb8(rgb.r[i] * exposure);
        out[3 * i + 1] = LinearToSrgb8(rgb.g[i] * exposure);
        out[3 * i + 2] = LinearToSrgb8(rgb.b[i] * exposure);
    }
    return out;
}

float AutoExposure(const Image &image) {
    Rgb rgb = RequireRgb(image);
    std::vector<float> luminance;
    luminance.reserve(image.PixelCount());
    for (size_t i = 0; i < image.PixelCount(); ++i) {
        float y = 0.2126f * rgb.r[i] + 0.7152f * rgb.g[i] + 0.0722f * rgb.b[i];
        if (std::isfinite(y)) luminance.push_back(y);
    }
    if (luminance.empty()) return 1.0f;
    size_t k = std::min(luminance.size() - 1, size_t(0.99 * double(luminance.size())));
    std::nth_element(luminance.begin(), luminance.begin() + k, luminance.end());
    float p99 = luminance[k];
    return p99 > 0.0f ? 1.0f / p99 : 1.0f;
}

}  // namespace mg
