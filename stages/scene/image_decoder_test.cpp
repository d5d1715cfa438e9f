// The texture decoder on images made by the reference encoders (libpng, libjpeg), on headers
// that claim huge sizes (refused before any allocation, measured by the peak RSS), and on
// types and damage it must refuse with one line.
#include "stages/scene/image_decoder.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numeric>
#include <random>

#include "stages/scene/test_images.h"

namespace mg {
namespace {

using test::Bytes;
using ::testing::HasSubstr;

std::string DecodeError(const Bytes &b, const std::function<void(const ImageInfo &)> &admit = {}) {
    try {
        DecodeImage(b.data(), b.size(), admit);
    } catch (const ImageError &e) {
        EXPECT_EQ(std::string(e.what()).find('\n'), std::string::npos) << "one line";
        return e.what();
    }
    ADD_FAILURE() << "decoded";
    return "";
}

Bytes Noise(size_t n, uint64_t seed) {
    std::mt19937_64 rng(seed);
    Bytes b(n);
    for (auto &x : b) x = uint8_t(rng());
    return b;
}

// ---- PNG ----

TEST(ImageDecoder, PngKeepsEveryChannelLayoutExactly) {
    const uint32_t w = 7, h = 5;  // odd sizes: no row padding may creep in
    const struct {
        uint32_t format;
        int channels;
    } layouts[] = {
        {PNG_FORMAT_GRAY, 1}, {PNG_FORMAT_GA, 2}, {PNG_FORMAT_RGB, 3}, {PNG_FORMAT_RGBA, 4}};
    for (const auto &l : layouts) {
        const Bytes pixels = Noise(w * h * l.channels, l.channels);
        const Bytes png = test::EncodePng(w, h, l.format, pixels.data());
        ASSERT_FALSE(png.empty());
        DecodedImage d = DecodeImage(png.data(), png.size());
        EXPECT_EQ(d.info.type, "PNG");
        EXPECT_EQ(d.info.width, w);
        EXPECT_EQ(d.info.height, h);
        EXPECT_EQ(d.info.channels, l.channels);
        EXPECT_EQ(d.pixels, pixels) << l.channels << " channels";
    }
}

TEST(ImageDecoder, Png16BitBecomes8BitSrgb) {
    // Linear 16-bit in, 8-bit sRGB out: 0 -> 0, 65535 -> 255, linear 0.5 -> sRGB 187.5
    // (libpng's tables round within 2 levels).
    const uint16_t pixels[] = {0, 65535, 32768};
    const Bytes png = test::EncodePng(3, 1, PNG_FORMAT_LINEAR_Y, pixels);
    DecodedImage d = DecodeImage(png.data(), png.size());
    ASSERT_EQ(d.pixels.size(), 3u);
    EXPECT_EQ(d.pixels[0], 0);
    EXPECT_EQ(d.pixels[1], 255);
    const double srgb = 1.055 * std::pow(32768 / 65535.0, 1 / 2.4) - 0.055;
    EXPECT_NEAR(d.pixels[2], srgb * 255, 2.0);
}

// ---- JPEG ----

TEST(ImageDecoder, JpegMatchesItsSourceWithinTheCodecError) {
    // A smooth image at quality 100: the decoded samples stay within a few levels of the
    // source, grey and RGB, baseline and progressive.
    const int w = 33, h = 17;
    for (int components : {1, 3})
        for (bool progressive : {false, true}) {
            Bytes src(size_t(w) * h * components);
            for (int y = 0; y < h; ++y)
                for (int x = 0; x < w; ++x)
                    for (int c = 0; c < components; ++c)
                        src[(size_t(y) * w + x) * components + c] = uint8_t(2 * x + 3 * y + 20 * c);
            const Bytes jpeg = test::EncodeJpeg(w, h, components, src.data(), 100, progressive);
            DecodedImage d = DecodeImage(jpeg.data(), jpeg.size());
            EXPECT_EQ(d.info.type, "JPEG");
            ASSERT_EQ(d.info.channels, components);
            ASSERT_EQ(d.pixels.size(), src.size());
            int worst = 0;
            for (size_t i = 0; i < src.size(); ++i)
                worst = std::max(worst, std::abs(int(d.pixels[i]) - int(src[i])));
            EXPECT_LE(worst, 6) << components << " components, progressive " << progressive;
        }
}

TEST(ImageDecoder, CmykJpegIsRefused) {
    const Bytes src(8 * 8 * 4, 100);
    const Bytes jpeg = test::EncodeJpeg(8, 8, 4, src.data(), 90, false, true);
    EXPECT_THAT(DecodeError(jpeg), HasSubstr("is not read"));
}

// ---- sizes checked before the work ----

// Peak RSS growth while `f` runs, or -1 when the kernel cannot reset the peak.
template <typename F>
int64_t PeakRssGrowth(F &&f) {
    const uint64_t before = test::StatusBytes("VmRSS:");
    if (!test::ResetPeakRss()) return -1;
    f();
    return int64_t(test::StatusBytes("VmHWM:")) - int64_t(before);
}

TEST(ImageDecoder, PngClaiming100000x100000IsRefusedBeforeAnyAllocation) {
    const Bytes png = test::PngClaiming(100000, 100000);  // 40 GB decoded
    std::string err;
    const int64_t growth = PeakRssGrowth([&] { err = DecodeError(png); });
    EXPECT_THAT(err, HasSubstr("PNG 100000 x 100000 x 4"));
    EXPECT_THAT(err, HasSubstr("above the limit"));
    std::printf("peak RSS growth refusing a %zu-byte PNG claiming 100000 x 100000: %lld bytes\n",
                png.size(), (long long)growth);
    ::testing::Test::RecordProperty("peak_rss_growth_bytes", std::to_string(growth));
    if (growth < 0) GTEST_SKIP() << "cannot reset the peak RSS here";
    EXPECT_LT(growth, 4 << 20);
}

TEST(ImageDecoder, AdmitRunsAfterTheHeaderAndBeforeThePixels) {
    // 8000 x 8000 RGBA is under the fixed limit (256 MB): the caller's admit() refuses it, and
    // the pixels were never allocated (decoding would touch all 256 MB).
    const Bytes png = test::PngClaiming(8000, 8000);
    ImageInfo seen;
    auto refuse = [&](const ImageInfo &info) {
        seen = info;
        throw ImageError("over budget");
    };
    std::string err;
    const int64_t growth = PeakRssGrowth([&] { err = DecodeError(png, refuse); });
    EXPECT_EQ(err, "over budget");
    EXPECT_EQ(seen.width, 8000u);
    EXPECT_EQ(seen.height, 8000u);
    EXPECT_EQ(seen.channels, 4);
    EXPECT_EQ(seen.DecodedBytes(), 256000000u);
    if (growth < 0) GTEST_SKIP() << "cannot reset the peak RSS here";
    EXPECT_LT(growth, 4 << 20);

    // The same for a JPEG whose frame header claims 60000 x 60000.
    const Bytes src(16 * 16 * 3, 128);
    const Bytes jpeg = test::JpegClaiming(test::EncodeJpeg(16, 16, 3, src.data()), 60000, 60000);
    const int64_t jpegGrowth = PeakRssGrowth([&] { err = DecodeError(jpeg); });
    EXPECT_THAT(err, HasSubstr("JPEG 60000 x 60000 x 3"));
    EXPECT_LT(jpegGrowth, 4 << 20);
}

// ---- other types and damage ----

TEST(ImageDecoder, OtherTypesAreRefusedWithOneLine) {
    const Bytes gif = {'G', 'I', 'F', '8', '9', 'a', 1, 0, 1, 0, 0, 0, 0};
    const Bytes bmp = {'B', 'M', 0x3A, 0, 0, 0, 0, 0, 0, 0, 0x36, 0, 0, 0};
    const Bytes webp = {'R', 'I', 'F', 'F', 0, 0, 0, 0, 'W', 'E', 'B', 'P'};
    const Bytes ktx2 = {0xAB, 'K', 'T', 'X', ' ', '2', '0', 0xBB, '\r', '\n', 0x1A, '\n'};
    for (const Bytes &b : {gif, bmp, webp, ktx2, Bytes{}, Bytes{0x89, 'P', 'N'}, Noise(64, 3)})
        EXPECT_THAT(DecodeError(b), HasSubstr("not a PNG or JPEG"));
}

TEST(ImageDecoder, DamagedPngAndJpegAreRefused) {
    const Bytes pixels = Noise(16 * 16 * 3, 9);
    const Bytes png = test::EncodePng(16, 16, PNG_FORMAT_RGB, pixels.data());
    // Truncated inside the image data, and a flipped byte in IDAT (its CRC no longer matches:
    // libpng refuses; stb_image, which ignores CRCs, would decode garbage).
    EXPECT_THAT(DecodeError(Bytes(png.begin(), png.begin() + png.size() / 2)), HasSubstr("PNG"));
    Bytes flipped = png;
    flipped[flipped.size() - 20] ^= 0x40;
    EXPECT_THAT(DecodeError(flipped), HasSubstr("PNG"));

    const Bytes jpeg = test::EncodeJpeg(16, 16, 3, pixels.data(), 90);
    // Truncated inside the scan: libjpeg only warns (premature end) and pads; we refuse.
    EXPECT_THAT(DecodeError(Bytes(jpeg.begin(), jpeg.end() - 10)),
                HasSubstr("JPEG: Premature end of JPEG file"));
    EXPECT_THAT(DecodeError(Bytes(jpeg.begin(), jpeg.begin() + jpeg.size() * 2 / 3)),
                HasSubstr("JPEG"));
    EXPECT_THAT(DecodeError(Bytes(jpeg.begin(), jpeg.begin() + 40)), HasSubstr("JPEG"));
}

}  // namespace
}  // namespace mg
