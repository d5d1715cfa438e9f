// mg-compare: error metrics of a rendered EXR against a reference EXR.
//
// Reads   TEST.exr REF.exr (same size; both need channels R, G, B; other channels are ignored);
//         one of them may be "-" (stdin)
// Writes  a table (default) or one JSON object (--json) to stdout; optionally a heatmap PNG.
// Metrics per channel R, G, B and combined over all three, on pixels finite in both images
// (pixels with a NaN/Inf in R, G or B are counted per image and excluded):
//   RMSE; relMSE = mean((x-r)^2/(r^2+eps)); bias = mean(x)/mean(r); max |x-r| and its pixel;
//   PSNR = 10 log10(peak^2/MSE) with peak = max of the reference's R,G,B over the region.
// Exit status 0 whenever the comparison ran, whatever the error; 1 on bad input, 2 on usage.
static const char kHelp[] =
    "usage: mg-compare TEST.exr REF.exr [options]\n"
    "\n"
    "  --region X0,Y0,X1,Y1  compare only [X0,X1)x[Y0,Y1), row 0 at the top   (whole image)\n"
    "  --json                print one JSON object instead of the table\n"
    "  --heatmap OUT.png     write per-pixel relative luminance error |x-r|/(r+eps) of the\n"
    "                        region, viridis on a log scale 1e-3..1e1 with a legend; NaN/Inf\n"
    "                        pixels magenta                                         (none)\n"
    "  --epsilon E           eps of relMSE and of the heatmap, > 0                  (0.01)\n"
    "  --downsample-reference N  box-filter REF over NxN blocks first (a reference\n"
    "                        rendered at N times the test's resolution)             (1)\n"
    "  --help, --version\n";

#include <cstdio>

#include "formats/common/format_error.h"
#include "stages/core/cli.h"
#include "tools/compare/image_metrics.h"

int main(int argc, char **argv) {
    return mg::RunMain("mg-compare", [&] {
        std::vector<std::string> files;
        std::string regionText, heatmapPath;
        bool json = false;
        double epsilon = mg::kDefaultEpsilon;
        mg::ArgParser args("mg-compare", kHelp);
        args.AddPositional(&files, 2, 2, "TEST.exr and REF.exr");
        args.AddOption("--region", &regionText);
        args.AddFlag("--json", &json);
        args.AddOption("--heatmap", &heatmapPath);
        args.AddOption("--epsilon", &epsilon);
        int downsample = 1;
        args.AddOption("--downsample-reference", &downsample);
        if (!args.Parse(argc, argv)) return 0;
        if (!(epsilon > 0)) throw mg::UsageError("--epsilon must be positive");
        if (files[0] == "-" && files[1] == "-")
            throw mg::UsageError("- -: only one image can come from stdin");
        if (heatmapPath == "-")
            throw mg::UsageError("--heatmap -: stdout holds the comparison; give a file");

        mg::CompareOptions options;
        options.epsilon = epsilon;
        if (args.Given("--region")) {
            std::vector<int> r = mg::ParseIntList(regionText, 4);
            options.hasRegion = true;
            options.region = {r[0], r[1], r[2], r[3]};
        }
        const mg::Image test = mg::ReadExr(files[0]);
        mg::Image reference = mg::ReadExr(files[1]);
        if (downsample < 1) throw mg::UsageError("--downsample-reference must be >= 1");
        if (downsample > 1) {
            try {
                reference = mg::BoxDownsample(reference, downsample);
            } catch (const std::invalid_argument &e) {
                throw mg::FormatError(files[1], mg::FormatError::kNoOffset, e.what());
            }
        }
        mg::CompareResult result;
        std::vector<float> errorMap;
        try {
            result = mg::CompareImages(test, reference, options);
            if (!heatmapPath.empty()) errorMap = mg::RelativeErrorMap(test, reference, options);
        } catch (const mg::CompareError &e) {
            const std::string &file = e.side() == mg::CompareSide::kTest ? files[0] : files[1];
            throw mg::FormatError(file, mg::FormatError::kNoOffset, e.what());
        }
        if (!heatmapPath.empty()) {
            mg::RgbImage heat =
                mg::RenderHeatmap(errorMap, result.region.Width(), result.region.Height());
            mg::WritePng(heatmapPath, heat.width, heat.height, heat.rgb);
        }
        if (json) {
            mg::JsonObject o = mg::CompareResultToJson(result, files[0], files[1]);
            if (!heatmapPath.empty()) o.Set("heatmap", heatmapPath);
            std::printf("%s\n", o.ToString().c_str());
        } else {
            std::fputs(mg::FormatCompareTable(result, files[0], files[1]).c_str(), stdout);
            if (!heatmapPath.empty()) std::printf("heatmap: %s\n", heatmapPath.c_str());
        }
        return 0;
    });
}
