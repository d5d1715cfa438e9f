// The relative-error heatmap: viridis on a log scale, a legend bar, and decade labels drawn with
// a built-in 3x5 bitmap font (so the tool needs no font library).
#include <algorithm>
#include <cmath>
#include <cstring>

#include "tools/compare/image_metrics.h"

namespace mg {

namespace {

// Legend layout, in canvas pixels.
constexpr int kMargin = 6;
constexpr int kBarWidth = 12;
constexpr int kTickLength = 4;
constexpr int kLabelGap = 3;
constexpr int kFontScale = 2;  // each font pixel is a 2x2 block
constexpr int kGlyphWidth = 3, kGlyphHeight = 5, kGlyphAdvance = 4;
constexpr int kMaxLabelChars = 4;  // "1e-3"
constexpr int kLegendWidth = kMargin + kBarWidth + kTickLength + kLabelGap +
                             kMaxLabelChars * kGlyphAdvance * kFontScale + kMargin;
constexpr int kMinCanvasHeight = 140;
constexpr std::array<uint8_t, 3> kBackground = {32, 32, 32};
constexpr std::array<uint8_t, 3> kInk = {235, 235, 235};
constexpr std::array<uint8_t, 3> kNanColour = {255, 0, 255};

// Rows top to bottom, bit 2 = left column.
struct Glyph {
    char c;
    uint8_t rows[kGlyphHeight];
};
constexpr Glyph kFont[] = {
    {'0', {7, 5, 5, 5, 7}}, {'1', {2, 6, 2, 2, 7}}, {'2', {7, 1, 7, 4, 7}}, {'3', {7, 1, 7, 1, 7}},
    {'4', {5, 5, 7, 1, 1}}, {'5', {7, 4, 7, 1, 7}}, {'6', {7, 4, 7, 5, 7}}, {'7', {7, 1, 1, 1, 1}},
    {'8', {7, 5, 7, 5, 7}}, {'9', {7, 5, 7, 1, 7}}, {'.', {0, 0, 0, 0, 2}}, {'e', {2, 5, 7, 4, 3}},
    {'-', {0, 0, 7, 0, 0}},
};

// matplotlib's viridis sampled at t = 0, 1/8, ..., 1.
constexpr uint8_t kViridis[9][3] = {
    {68, 1, 84},    {71, 44, 122}, {59, 81, 139},  {44, 113, 142}, {33, 144, 141},
    {39, 173, 129}, {92, 200, 99}, {170, 220, 50}, {253, 231, 37},
};

class Canvas {
   public:
    Canvas(int w, int h) : image_{w, h, {}} {
        image_.rgb.resize(size_t(w) * size_t(h) * 3);
        for (size_t i = 0; i < image_.rgb.size(); i += 3)
            std::memcpy(&image_.rgb[i], kBackground.data(), 3);
    }
    void Set(int x, int y, const std::array<uint8_t, 3> &c) {
        if (x < 0 || y < 0 || x >= image_.width || y >= image_.height) return;
        std::memcpy(&image_.rgb[(size_t(y) * size_t(image_.width) + size_t(x)) * 3], c.data(), 3);
    }
    void Text(int x, int y, const std::string &text) {
        for (char ch : text) {
            for (const Glyph &g : kFont)
                if (g.c == ch)
                    for (int row = 0; row < kGlyphHeight; ++row)
                        for (int col = 0; col < kGlyphWidth; ++col)
                            if (g.rows[row] & (4 >> col))
                                for (int s = 0; s < kFontScale * kFontScale; ++s)
                                    Set(x + col * kFontScale + s % kFontScale,
                                        y + row * kFontScale + s / kFontScale, kInk);
            x += kGlyphAdvance * kFontScale;
        }
    }
    RgbImage Take() { return std::move(image_); }

   private:
    RgbImage image_;
};

// Position on the colour scale of a relative error: 0 at kHeatmapMinError, 1 at kHeatmapMaxError.
double ScalePosition(double error) {
    const double lo = std::log10(kHeatmapMinError), hi = std::log10(kHeatmapMaxError);
    double t = (std::log10(std::max(error, 1e-30)) - lo) / (hi - lo);
    return std::clamp(t, 0.0, 1.0);
}

}  // namespace

std::array<uint8_t, 3> Viridis(double t) {
    t = std::clamp(std::isnan(t) ? 0.0 : t, 0.0, 1.0) * 8.0;
    int i = std::min(int(t), 7);
    double f = t - i;
    std::array<uint8_t, 3> c;
    for (int k = 0; k < 3; ++k)
        c[k] = uint8_t(std::lround(kViridis[i][k] + f * (kViridis[i + 1][k] - kViridis[i][k])));
    return c;
}

RgbImage RenderHeatmap(const std::vector<float> &errorMap, int width, int height) {
    const int canvasHeight = std::max(height, kMinCanvasHeight);
    Canvas canvas(width + kLegendWidth, canvasHeight);
    for (int y = 0; y < height; ++y)
        for (int x = 0; x < width; ++x) {
            float e = errorMap[size_t(y) * size_t(width) + size_t(x)];
            canvas.Set(x, y, std::isnan(e) ? kNanColour : Viridis(ScalePosition(e)));
        }

    // Legend: the bar runs from kHeatmapMaxError (top) down to kHeatmapMinError.
    const int barX = width + kMargin;
    const int barTop = kMargin + kGlyphHeight * kFontScale / 2;
    const int barBottom = canvasHeight - 1 - barTop;  // inclusive
    const int barSpan = barBottom - barTop;
    for (int y = barTop; y <= barBottom; ++y) {
        auto c = Viridis(1.0 - double(y - barTop) / barSpan);
        for (int x = 0; x < kBarWidth; ++x) canvas.Set(barX + x, y, c);
    }
    const int lo = int(std::lround(std::log10(kHeatmapMinError)));
    const int hi = int(std::lround(std::log10(kHeatmapMaxError)));
    for (int decade = lo; decade <= hi; ++decade) {
        int y = barTop + int(std::lround((1.0 - double(decade - lo) / (hi - lo)) * barSpan));
        for (int x = 0; x < kTickLength; ++x) canvas.Set(barX + kBarWidth + x, y, kInk);
        canvas.Text(barX + kBarWidth + kTickLength + kLabelGap, y - kGlyphHeight * kFontScale / 2,
                    "1e" + std::to_string(decade));
    }
    return canvas.Take();
}

}  // namespace mg
