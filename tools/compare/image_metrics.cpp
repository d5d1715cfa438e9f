#include "tools/compare/image_metrics.h"

#include <stdexcept>

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace mg {

namespace {

const char *const kChannelNames[3] = {"R", "G", "B"};

std::array<const std::vector<float> *, 3> RequireRgb(const Image &image, CompareSide side) {
    std::array<const std::vector<float> *, 3> rgb{};
    for (int c = 0; c < 3; ++c) {
        rgb[c] = image.FindChannel(kChannelNames[c]);
        if (!rgb[c] || rgb[c]->size() != image.PixelCount())
            throw CompareError(side, std::string("no channel ") + kChannelNames[c] +
                                         " (mg-compare compares R, G and B)");
    }
    return rgb;
}

std::string SizeText(const Image &image) {
    return std::to_string(image.width) + "x" + std::to_string(image.height);
}

std::string RegionText(const Region &r) {
    return "[" + std::to_string(r.x0) + "," + std::to_string(r.x1) + ")x[" + std::to_string(r.y0) +
           "," + std::to_string(r.y1) + ")";
}

// Shared checks of CompareImages and RelativeErrorMap; returns the region to use.
Region CheckInputs(const Image &test, const Image &reference, const CompareOptions &options) {
    if (test.width != reference.width || test.height != reference.height)
        throw CompareError(
            CompareSide::kTest,
            "size " + SizeText(test) + " differs from the reference's " + SizeText(reference));
    RequireRgb(test, CompareSide::kTest);
    RequireRgb(reference, CompareSide::kReference);
    if (!(options.epsilon > 0)) throw CompareError(CompareSide::kTest, "epsilon must be positive");
    Region r = options.hasRegion ? options.region : Region{0, 0, test.width, test.height};
    if (r.x0 < 0 || r.y0 < 0 || r.x1 > test.width || r.y1 > test.height)
        throw CompareError(CompareSide::kTest, "region " + RegionText(r) + " lies outside the " +
                                                   SizeText(test) + " image");
    if (r.x0 >= r.x1 || r.y0 >= r.y1)
        throw CompareError(CompareSide::kTest, "region " + RegionText(r) + " is empty");
    return r;
}

bool IsFinitePixel(const std::array<const std::vector<float> *, 3> &rgb, size_t i, bool *nan) {
    bool finite = true;
    for (const auto *c : rgb) {
        float v = (*c)[i];
        if (std::isnan(v)) *nan = true;
        if (!std::isfinite(v)) finite = false;
    }
    return finite;
}

// Running sums of one channel (or of all three, for the combined metrics).
struct Sums {
    double sqError = 0, relSqError = 0, test = 0, reference = 0;
    uint64_t count = 0;
    ChannelMetrics metrics;  // max error and its pixel are tracked here directly

    void Add(double x, double r, double epsilon, int px, int py, int channel) {
        double d = x - r;
        sqError += d * d;
        relSqError += d * d / (r * r + epsilon);
        test += x;
        reference += r;
        ++count;
        if (std::fabs(d) > metrics.maxAbsError || metrics.maxX < 0) {
            metrics.maxAbsError = std::fabs(d);
            metrics.maxX = px;
            metrics.maxY = py;
            metrics.maxChannel = channel;
        }
    }

    ChannelMetrics Finish(double peak) const {
        ChannelMetrics m = metrics;
        if (count == 0) {
            const double nan = std::nan("");
            m.rmse = m.relMse = m.meanTest = m.meanReference = m.biasRatio = m.psnr = nan;
            m.maxAbsError = nan;
            return m;
        }
        double mse = sqError / double(count);
        m.rmse = std::sqrt(mse);
        m.relMse = relSqError / double(count);
        m.meanTest = test / double(count);
        m.meanReference = reference / double(count);
        m.biasRatio = test / reference;
        m.psnr = mse == 0 ? INFINITY : 10.0 * std::log10(peak * peak / mse);
        return m;
    }
};

}  // namespace

CompareResult CompareImages(const Image &test, const Image &reference,
                            const CompareOptions &options) {
    CompareResult result;
    result.region = CheckInputs(test, reference, options);
    result.epsilon = options.epsilon;
    const auto x = RequireRgb(test, CompareSide::kTest);
    const auto r = RequireRgb(reference, CompareSide::kReference);
    const Region &region = result.region;

    std::array<Sums, 3> sums;
    Sums all;
    bool anyPeak = false;
    for (int py = region.y0; py < region.y1; ++py)
        for (int px = region.x0; px < region.x1; ++px) {
            size_t i = size_t(py) * size_t(test.width) + size_t(px);
            ++result.pixels;
            bool testNan = false, refNan = false;
            bool testFinite = IsFinitePixel(x, i, &testNan);
            bool refFinite = IsFinitePixel(r, i, &refNan);
            if (!testFinite) ++(testNan ? result.testNanPixels : result.testInfPixels);
            if (!refFinite) ++(refNan ? result.refNanPixels : result.refInfPixels);
            if (!testFinite || !refFinite) {
                ++result.excludedPixels;
                continue;
            }
            ++result.validPixels;
            for (int c = 0; c < 3; ++c) {
                double xv = (*x[c])[i], rv = (*r[c])[i];
                sums[c].Add(xv, rv, options.epsilon, px, py, c);
                all.Add(xv, rv, options.epsilon, px, py, c);
                if (!anyPeak || rv > result.peak) result.peak = rv;
                anyPeak = true;
            }
        }
    for (int c = 0; c < 3; ++c) result.channel[c] = sums[c].Finish(result.peak);
    result.combined = all.Finish(result.peak);
    return result;
}

// Output ----------------------------------------------------------------------------------------

namespace {

JsonObject MetricsToJson(const ChannelMetrics &m, bool withChannel) {
    JsonObject o;
    o.Set("rmse", m.rmse)
        .Set("relmse", m.relMse)
        .Set("mean_test", m.meanTest)
        .Set("mean_reference", m.meanReference)
        .Set("bias_ratio", m.biasRatio)
        .Set("max_abs_error", m.maxAbsError)
        .Set("max_x", m.maxX)
        .Set("max_y", m.maxY);
    if (withChannel) o.Set("max_channel", m.maxChannel >= 0 ? kChannelNames[m.maxChannel] : "");
    // JSON has no infinity: identical images give "psnr": null and "identical": true.
    o.Set("psnr", m.psnr);
    return o;
}

}  // namespace

JsonObject CompareResultToJson(const CompareResult &res, const std::string &testPath,
                               const std::string &referencePath) {
    JsonObject o;
    if (!testPath.empty()) o.Set("test", testPath);
    if (!referencePath.empty()) o.Set("reference", referencePath);
    const Region &g = res.region;
    o.Set("region", std::vector<double>{double(g.x0), double(g.y0), double(g.x1), double(g.y1)})
        .Set("epsilon", res.epsilon)
        .Set("relmse_definition", "mean((x-r)^2/(r^2+epsilon))")
        .Set("bias_definition", "mean(x)/mean(r)")
        .Set("psnr_peak", res.peak)
        .Set("psnr_peak_definition", "max of reference R,G,B over the region")
        .Set("pixels", res.pixels)
        .Set("valid_pixels", res.validPixels)
        .Set("excluded_pixels", res.excludedPixels)
        .Set("test_nan_pixels", res.testNanPixels)
        .Set("test_inf_pixels", res.testInfPixels)
        .Set("reference_nan_pixels", res.refNanPixels)
        .Set("reference_inf_pixels", res.refInfPixels)
        .Set("identical", res.validPixels > 0 && res.combined.rmse == 0);
    for (int c = 0; c < 3; ++c) o.Set(kChannelNames[c], MetricsToJson(res.channel[c], false));
    o.Set("combined", MetricsToJson(res.combined, true));
    return o;
}

std::string FormatCompareTable(const CompareResult &res, const std::string &testPath,
                               const std::string &referencePath) {
    std::string s;
    char line[256];
    if (!testPath.empty()) s += "test:      " + testPath + "\n";
    if (!referencePath.empty()) s += "reference: " + referencePath + "\n";
    std::snprintf(line, sizeof line,
                  "region %s: %llu pixels, %llu compared, %llu excluded as NaN/Inf\n",
                  RegionText(res.region).c_str(), (unsigned long long)res.pixels,
                  (unsigned long long)res.validPixels, (unsigned long long)res.excludedPixels);
    s += line;
    std::snprintf(line, sizeof line, "NaN/Inf pixels: test %llu/%llu, reference %llu/%llu\n",
                  (unsigned long long)res.testNanPixels, (unsigned long long)res.testInfPixels,
                  (unsigned long long)res.refNanPixels, (unsigned long long)res.refInfPixels);
    s += line;
    std::snprintf(line, sizeof line,
                  "relMSE = mean((x-r)^2/(r^2+eps)), eps = %g; bias = mean(x)/mean(r); "
                  "PSNR peak = max reference R,G,B in region = %g\n\n",
                  res.epsilon, res.peak);
    s += line;
    std::snprintf(line, sizeof line, "%-9s %12s %12s %12s %12s %-14s %9s\n", "channel", "RMSE",
                  "relMSE", "bias", "max|x-r|", "  at (x,y)", "PSNR dB");
    s += line;
    auto row = [&](const char *name, const ChannelMetrics &m) {
        std::string at =
            m.maxX < 0 ? "-" : "(" + std::to_string(m.maxX) + "," + std::to_string(m.maxY) + ")";
        if (m.maxChannel >= 0 && std::string(name) == "combined")
            at += std::string(" ") + kChannelNames[m.maxChannel];
        std::snprintf(line, sizeof line, "%-9s %12.6g %12.6g %12.6g %12.6g   %-12s %9.3f\n", name,
                      m.rmse, m.relMse, m.biasRatio, m.maxAbsError, at.c_str(), m.psnr);
        s += line;
    };
    for (int c = 0; c < 3; ++c) row(kChannelNames[c], res.channel[c]);
    row("combined", res.combined);
    return s;
}

std::vector<float> RelativeErrorMap(const Image &test, const Image &reference,
                                    const CompareOptions &options) {
    const Region g = CheckInputs(test, reference, options);
    const auto x = RequireRgb(test, CompareSide::kTest);
    const auto r = RequireRgb(reference, CompareSide::kReference);
    auto luminance = [](const std::array<const std::vector<float> *, 3> &rgb, size_t i) {
        return 0.2126 * (*rgb[0])[i] + 0.7152 * (*rgb[1])[i] + 0.0722 * (*rgb[2])[i];
    };
    std::vector<float> map;
    map.reserve(size_t(g.Width()) * size_t(g.Height()));
    for (int py = g.y0; py < g.y1; ++py)
        for (int px = g.x0; px < g.x1; ++px) {
            size_t i = size_t(py) * size_t(test.width) + size_t(px);
            double lx = luminance(x, i), lr = luminance(r, i);
            bool finite = std::isfinite(lx) && std::isfinite(lr);
            map.push_back(finite ? float(std::fabs(lx - lr) / (std::fabs(lr) + options.epsilon))
                                 : NAN);
        }
    return map;
}

Image BoxDownsample(const Image &image, int n) {
    if (n < 1 || image.width % n != 0 || image.height % n != 0)
        throw std::invalid_argument("size " + std::to_string(image.width) + "x" +
                                    std::to_string(image.height) + " is not a multiple of " +
                                    std::to_string(n));
    Image out(image.width / n, image.height / n);
    out.stringAttributes = image.stringAttributes;
    for (const char *name : {"R", "G", "B"}) {
        const std::vector<float> *src = image.FindChannel(name);
        if (!src) throw std::invalid_argument(std::string("no channel ") + name);
        std::vector<float> &dst = out.AddChannel(name);
        for (int y = 0; y < out.height; ++y)
            for (int x = 0; x < out.width; ++x) {
                double sum = 0;
                for (int j = 0; j < n; ++j)
                    for (int i = 0; i < n; ++i)
                        sum += (*src)[size_t(y * n + j) * image.width + size_t(x * n + i)];
                dst[size_t(y) * out.width + x] = float(sum / (double(n) * n));
            }
    }
    return out;
}

}  // namespace mg
