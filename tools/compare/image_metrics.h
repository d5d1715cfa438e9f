#pragma once
// Error metrics between a test image and a reference over R, G, B (mg-compare's logic, kept in a
// library so compare_test reaches it without spawning the process), and the false-colour
// relative-error heatmap with its legend.
#include <array>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "formats/image/image.h"
#include "stages/core/stats.h"

namespace mg {

// Which input a CompareError is about, so main() can name the right file.
enum class CompareSide { kTest, kReference };

class CompareError : public std::runtime_error {
   public:
    CompareError(CompareSide side, const std::string &what)
        : std::runtime_error(what), side_(side) {}
    CompareSide side() const { return side_; }

   private:
    CompareSide side_;
};

// [x0, x1) x [y0, y1) in pixels, row 0 at the top.
struct Region {
    int x0 = 0, y0 = 0, x1 = 0, y1 = 0;
    int Width() const { return x1 - x0; }
    int Height() const { return y1 - y0; }
};

constexpr double kDefaultEpsilon = 1e-2;

struct CompareOptions {
    bool hasRegion = false;  // otherwise the whole image
    Region region;
    double epsilon = kDefaultEpsilon;  // in relative MSE and the heatmap's relative error
};

struct ChannelMetrics {
    double rmse = 0;
    double relMse = 0;  // mean((x - r)^2 / (r^2 + epsilon))
    double meanTest = 0;
    double meanReference = 0;
    double biasRatio = 0;  // meanTest / meanReference (inf or NaN when the reference mean is 0)
    double maxAbsError = 0;
    int maxX = -1, maxY = -1;  // image coordinates of the max error; -1 with no valid pixel
    int maxChannel = -1;       // 0, 1, 2 for R, G, B (for the combined metrics)
    double psnr = 0;           // 10 log10(peak^2 / MSE); +inf when the images are equal
};

struct CompareResult {
    Region region;
    double epsilon = kDefaultEpsilon;
    double peak = 0;           // max of the reference's R, G, B over the region's valid pixels
    uint64_t pixels = 0;       // in the region
    uint64_t validPixels = 0;  // finite in both images: the metrics' population
    uint64_t testNanPixels = 0, testInfPixels = 0;  // a pixel with any NaN counts as NaN
    uint64_t refNanPixels = 0, refInfPixels = 0;
    uint64_t excludedPixels = 0;            // non-finite in either image
    std::array<ChannelMetrics, 3> channel;  // R, G, B
    ChannelMetrics combined;                // over all three channels' values together
};

// Throws CompareError on different sizes, a missing R/G/B channel or a region outside the image
// (or empty). Compares only R, G and B; other channels are ignored.
CompareResult CompareImages(const Image &test, const Image &reference,
                            const CompareOptions &options = {});

// One JSON object: region, epsilon, peak, pixel counts, then "R", "G", "B", "combined".
// The paths, when given, are recorded first ("test", "reference").
JsonObject CompareResultToJson(const CompareResult &result, const std::string &testPath = "",
                               const std::string &referencePath = "");
// The human-readable table mg-compare prints by default.
std::string FormatCompareTable(const CompareResult &result, const std::string &testPath = "",
                               const std::string &referencePath = "");

// Heatmap ---------------------------------------------------------------------------------------

// Range of the heatmap's log colour scale.
constexpr double kHeatmapMinError = 1e-3;
constexpr double kHeatmapMaxError = 1e1;

// Per-pixel relative error of luminance, |Y(x) - Y(r)| / (|Y(r)| + epsilon), Rec. 709 weights,
// over the region, row-major; NaN where either pixel is not finite.
std::vector<float> RelativeErrorMap(const Image &test, const Image &reference,
                                    const CompareOptions &options = {});

struct RgbImage {
    int width = 0, height = 0;
    std::vector<uint8_t> rgb;  // width*height*3
};

// A perceptual (viridis) colour for t in [0,1].
std::array<uint8_t, 3> Viridis(double t);

// The R, G, B channels box-filtered over n x n blocks (width and height must be multiples of
// n; throws std::invalid_argument otherwise): compares a render with a reference made at n
// times its resolution, e.g. a 1024^2 reference with a 256^2 render.
Image BoxDownsample(const Image &image, int n);

// The region's error map, colour-mapped on a log scale from kHeatmapMinError to
// kHeatmapMaxError (values outside are clamped), NaN pixels magenta, with a legend bar and
// decade tick labels to the right. The canvas is at least tall enough for the legend.
RgbImage RenderHeatmap(const std::vector<float> &errorMap, int width, int height);

}  // namespace mg
