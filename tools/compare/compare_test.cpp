#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "tools/compare/image_metrics.h"

namespace mg {
namespace {

constexpr float kNan = std::numeric_limits<float>::quiet_NaN();
constexpr float kInf = std::numeric_limits<float>::infinity();

Image Constant(int w, int h, float v) {
    Image image(w, h);
    for (const char *name : {"R", "G", "B"}) image.AddChannel(name, v);
    return image;
}

void SetRgb(Image &image, int x, int y, float v) {
    for (const char *name : {"R", "G", "B"})
        (*image.FindChannel(name))[size_t(y) * size_t(image.width) + size_t(x)] = v;
}

TEST(Compare, BoxDownsampleAveragesBlocks) {
    Image big(4, 2);
    for (const char *name : {"R", "G", "B"}) {
        auto &c = big.AddChannel(name);
        for (int i = 0; i < 8; ++i) c[i] = float(i);  // rows 0..3 and 4..7
    }
    Image small = BoxDownsample(big, 2);
    ASSERT_EQ(small.width, 2);
    ASSERT_EQ(small.height, 1);
    EXPECT_FLOAT_EQ((*small.FindChannel("G"))[0], (0 + 1 + 4 + 5) / 4.0f);
    EXPECT_FLOAT_EQ((*small.FindChannel("G"))[1], (2 + 3 + 6 + 7) / 4.0f);
    EXPECT_THROW(BoxDownsample(big, 3), std::invalid_argument);
}

TEST(Compare, ConstantOffset) {
    // 0.5 and 0.75 are exact in float, so every metric has an exact expected value.
    CompareResult r = CompareImages(Constant(8, 4, 0.75f), Constant(8, 4, 0.5f));
    EXPECT_EQ(r.pixels, 32u);
    EXPECT_EQ(r.validPixels, 32u);
    EXPECT_EQ(r.excludedPixels, 0u);
    EXPECT_EQ(r.peak, 0.5);
    for (const ChannelMetrics &m : {r.channel[0], r.channel[1], r.channel[2], r.combined}) {
        EXPECT_EQ(m.rmse, 0.25);
        EXPECT_NEAR(m.relMse, 0.0625 / (0.25 + 0.01), 1e-14);  // summation rounding only
        EXPECT_EQ(m.biasRatio, 1.5);
        EXPECT_EQ(m.meanTest, 0.75);
        EXPECT_EQ(m.meanReference, 0.5);
        EXPECT_EQ(m.maxAbsError, 0.25);
        EXPECT_EQ(m.maxX, 0);  // ties keep the first pixel
        EXPECT_EQ(m.maxY, 0);
        EXPECT_DOUBLE_EQ(m.psnr, 10.0 * std::log10(0.25 / 0.0625));
    }
    EXPECT_EQ(r.combined.maxChannel, 0);
}

TEST(Compare, ScaleByOnePointOne) {
    Image ref(16, 8), test(16, 8);
    for (const char *name : {"R", "G", "B"}) {
        ref.AddChannel(name);
        test.AddChannel(name);
    }
    const double eps = 0.05;
    double expectedRel = 0, sumR = 0, sumX = 0;
    for (size_t c = 0; c < 3; ++c)
        for (size_t i = 0; i < ref.PixelCount(); ++i) {
            float rv = 0.1f + 0.01f * float(i) + float(c);
            float xv = 1.1f * rv;
            ref.channels[c][i] = rv;
            test.channels[c][i] = xv;
            // Closed form (x - r)^2 = 0.01 r^2, evaluated on the float values actually stored.
            double d = double(xv) - double(rv);
            expectedRel += d * d / (double(rv) * rv + eps);
            sumR += rv;
            sumX += xv;
            EXPECT_NEAR(d * d, 0.01 * double(rv) * rv, 1e-6 * rv * rv);
        }
    CompareOptions options;
    options.epsilon = eps;
    CompareResult r = CompareImages(test, ref, options);
    EXPECT_NEAR(r.combined.biasRatio, 1.1, 1e-6);
    EXPECT_DOUBLE_EQ(r.combined.biasRatio, sumX / sumR);
    EXPECT_NEAR(r.combined.relMse, expectedRel / double(3 * ref.PixelCount()), 1e-15);
    // The largest reference value has the largest absolute error: last pixel of B.
    EXPECT_EQ(r.combined.maxChannel, 2);
    EXPECT_EQ(r.combined.maxX, 15);
    EXPECT_EQ(r.combined.maxY, 7);
    EXPECT_NEAR(r.combined.maxAbsError, 0.1 * (0.1 + 0.01 * 127 + 2), 1e-5);
    EXPECT_NEAR(r.channel[0].biasRatio, 1.1, 1e-6);
}

TEST(Compare, HotPixel) {
    Image test = Constant(8, 8, 0.0f);
    SetRgb(test, 3, 2, 8.0f);
    CompareResult r = CompareImages(test, Constant(8, 8, 0.0f));
    // One value of 8 among 64: RMSE = 8 / sqrt(64) = 1 exactly.
    EXPECT_EQ(r.combined.rmse, 1.0);
    EXPECT_EQ(r.channel[1].rmse, 1.0);
    EXPECT_EQ(r.combined.maxAbsError, 8.0);
    EXPECT_EQ(r.combined.maxX, 3);
    EXPECT_EQ(r.combined.maxY, 2);
    EXPECT_EQ(r.channel[2].maxX, 3);
    EXPECT_DOUBLE_EQ(r.combined.relMse, 64.0 / 0.01 / 64.0);
    EXPECT_TRUE(std::isinf(r.combined.biasRatio));  // reference mean is 0
}

TEST(Compare, NonFinitePixelsAreCountedAndExcluded) {
    Image test = Constant(4, 4, 0.75f), ref = Constant(4, 4, 0.5f);
    SetRgb(test, 1, 1, 1000.0f);  // would dominate every metric if it were not excluded
    (*test.FindChannel("R"))[1 * 4 + 1] = kNan;
    (*test.FindChannel("B"))[2 * 4 + 3] = kNan;
    (*test.FindChannel("G"))[2 * 4 + 3] = kInf;  // NaN wins: counted once, as NaN
    (*ref.FindChannel("G"))[0] = -kInf;
    CompareResult r = CompareImages(test, ref);
    EXPECT_EQ(r.testNanPixels, 2u);
    EXPECT_EQ(r.testInfPixels, 0u);
    EXPECT_EQ(r.refNanPixels, 0u);
    EXPECT_EQ(r.refInfPixels, 1u);
    EXPECT_EQ(r.excludedPixels, 3u);
    EXPECT_EQ(r.validPixels, 13u);
    EXPECT_EQ(r.combined.rmse, 0.25);
    EXPECT_EQ(r.combined.maxAbsError, 0.25);
    EXPECT_EQ(r.combined.biasRatio, 1.5);
    EXPECT_EQ(r.peak, 0.5);
}

TEST(Compare, AllPixelsExcludedGivesNanMetrics) {
    Image test = Constant(2, 1, kNan);
    CompareResult r = CompareImages(test, Constant(2, 1, 1.0f));
    EXPECT_EQ(r.validPixels, 0u);
    EXPECT_TRUE(std::isnan(r.combined.rmse));
    EXPECT_EQ(r.combined.maxX, -1);
}

TEST(Compare, RegionRestriction) {
    Image test = Constant(10, 6, 0.75f), ref = Constant(10, 6, 0.5f);
    SetRgb(test, 0, 0, 50.0f);  // outside the region
    SetRgb(test, 7, 4, 1.5f);   // inside: max error 1 at image coordinates (7,4)
    CompareOptions options;
    options.hasRegion = true;
    options.region = {2, 1, 9, 5};  // [2,9) x [1,5): 7 x 4 = 28 pixels
    CompareResult r = CompareImages(test, ref, options);
    EXPECT_EQ(r.pixels, 28u);
    EXPECT_EQ(r.combined.maxAbsError, 1.0);
    EXPECT_EQ(r.combined.maxX, 7);
    EXPECT_EQ(r.combined.maxY, 4);
    EXPECT_DOUBLE_EQ(r.combined.rmse, std::sqrt((27 * 0.0625 + 1.0) / 28));
    EXPECT_EQ(RelativeErrorMap(test, ref, options).size(), 28u);

    options.region = {0, 0, 10, 6};
    EXPECT_EQ(CompareImages(test, ref, options).combined.maxAbsError, 49.5);
}

TEST(Compare, BadInputsThrow) {
    Image a = Constant(4, 4, 0.5f);
    try {
        CompareImages(Constant(4, 5, 0.5f), a);
        ADD_FAILURE() << "different sizes accepted";
    } catch (const CompareError &e) {
        EXPECT_EQ(e.side(), CompareSide::kTest);
        EXPECT_NE(std::string(e.what()).find("4x5"), std::string::npos) << e.what();
    }
    Image noBlue(4, 4);
    noBlue.AddChannel("R");
    noBlue.AddChannel("G");
    noBlue.AddChannel("Y");
    try {
        CompareImages(a, noBlue);
        ADD_FAILURE() << "missing B accepted";
    } catch (const CompareError &e) {
        EXPECT_EQ(e.side(), CompareSide::kReference);
    }
    CompareOptions options;
    options.hasRegion = true;
    for (Region g :
         {Region{0, 0, 5, 4}, Region{-1, 0, 2, 2}, Region{2, 2, 2, 3}, Region{3, 0, 1, 4}}) {
        options.region = g;
        EXPECT_THROW(CompareImages(a, a, options), CompareError) << g.x0 << "," << g.x1;
    }
    options = {};
    options.epsilon = 0;
    EXPECT_THROW(CompareImages(a, a, options), CompareError);
}

TEST(Compare, IdenticalImages) {
    Image a = Constant(3, 3, 0.5f);
    CompareResult r = CompareImages(a, a);
    EXPECT_EQ(r.combined.rmse, 0.0);
    EXPECT_EQ(r.combined.biasRatio, 1.0);
    EXPECT_TRUE(std::isinf(r.combined.psnr));
    std::string json = CompareResultToJson(r).ToString();
    EXPECT_NE(json.find("\"identical\": true"), std::string::npos) << json;
    EXPECT_NE(json.find("\"psnr\": null"), std::string::npos) << json;
}

TEST(Compare, JsonAndTableCarryTheNumbers) {
    CompareResult r = CompareImages(Constant(8, 4, 0.75f), Constant(8, 4, 0.5f));
    std::string json = CompareResultToJson(r, "t.exr", "r.exr").ToString();
    EXPECT_NE(json.find("\"test\": \"t.exr\""), std::string::npos) << json;
    EXPECT_NE(json.find("\"rmse\": 0.25,"), std::string::npos) << json;
    EXPECT_NE(json.find("\"bias_ratio\": 1.5,"), std::string::npos) << json;
    EXPECT_NE(json.find("\"epsilon\": 0.01,"), std::string::npos) << json;
    EXPECT_NE(json.find("\"combined\": {"), std::string::npos) << json;
    std::string table = FormatCompareTable(r);
    EXPECT_NE(table.find("eps = 0.01"), std::string::npos) << table;
    EXPECT_NE(table.find("combined"), std::string::npos) << table;
    EXPECT_NE(table.find("0.25"), std::string::npos) << table;
}

// Heatmap ---------------------------------------------------------------------------------------

TEST(Heatmap, RelativeErrorOfLuminance) {
    std::vector<float> map = RelativeErrorMap(Constant(2, 2, 0.75f), Constant(2, 2, 0.5f));
    ASSERT_EQ(map.size(), 4u);
    EXPECT_NEAR(map[3], 0.25 / 0.51, 1e-6);
}

TEST(Heatmap, ColoursLegendAndSize) {
    // Errors at the two ends of the scale, beyond them, and NaN.
    std::vector<float> map = {1e-3f, 1e1f, 1e-9f, 1e5f, kNan, 0.1f};
    RgbImage heat = RenderHeatmap(map, 3, 2);
    EXPECT_GT(heat.width, 3 + 40);  // room for the legend's labels
    EXPECT_EQ(heat.height, 140);    // tall enough for the legend
    ASSERT_EQ(heat.rgb.size(), size_t(heat.width) * heat.height * 3);
    auto pixel = [&](int x, int y) {
        const uint8_t *p = &heat.rgb[(size_t(y) * heat.width + x) * 3];
        return std::array<uint8_t, 3>{p[0], p[1], p[2]};
    };
    EXPECT_EQ(pixel(0, 0), Viridis(0.0));
    EXPECT_EQ(pixel(1, 0), Viridis(1.0));
    EXPECT_EQ(pixel(2, 0), Viridis(0.0));  // clamped below
    EXPECT_EQ(pixel(0, 1), Viridis(1.0));  // clamped above
    EXPECT_EQ(pixel(1, 1), (std::array<uint8_t, 3>{255, 0, 255}));
    EXPECT_EQ(pixel(2, 1), Viridis(0.5));  // 1e-1 is the middle of 1e-3..1e1
    EXPECT_EQ(Viridis(0.0), (std::array<uint8_t, 3>{68, 1, 84}));
    EXPECT_EQ(Viridis(1.0), (std::array<uint8_t, 3>{253, 231, 37}));
    // The legend has its bar (the top is the high end) and label ink right of the image.
    int ink = 0, barTopMatches = 0;
    for (int y = 0; y < heat.height; ++y)
        for (int x = 3; x < heat.width; ++x) {
            if (pixel(x, y) == (std::array<uint8_t, 3>{235, 235, 235})) ++ink;
            if (pixel(x, y) == Viridis(1.0)) ++barTopMatches;
        }
    EXPECT_GT(ink, 100);
    EXPECT_GT(barTopMatches, 0);
}

}  // namespace
}  // namespace mg
