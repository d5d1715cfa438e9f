// mg-make-test-exr: writes the small EXR inputs of mg-compare's CLI tests (not installed).
//
// Writes  OUT.exr with channels R, G, B (all --value) and an extra channel "layer" (7).
static const char kHelp[] =
    "usage: mg-make-test-exr OUT.exr [options]\n"
    "\n"
    "  --size W,H         image size                                  (8,8)\n"
    "  --value V          R, G and B of every pixel                   (0.5)\n"
    "  --hot X,Y          set pixel (X,Y) of R, G, B to --hot-value    (none)\n"
    "  --hot-value V      value of the hot pixel                      (100)\n"
    "  --nan X,Y          set pixel (X,Y) of R to NaN                  (none)\n"
    "  --help, --version\n";

#include <cmath>

#include "formats/image/image.h"
#include "stages/core/cli.h"

int main(int argc, char **argv) {
    return mg::RunMain("mg-make-test-exr", [&] {
        std::vector<std::string> out;
        std::string size = "8,8", hot, nan;
        double value = 0.5, hotValue = 100;
        mg::ArgParser args("mg-make-test-exr", kHelp);
        args.AddPositional(&out, 1, 1);
        args.AddOption("--size", &size);
        args.AddOption("--value", &value);
        args.AddOption("--hot", &hot);
        args.AddOption("--hot-value", &hotValue);
        args.AddOption("--nan", &nan);
        if (!args.Parse(argc, argv)) return 0;

        std::vector<int> wh = mg::ParseIntList(size, 2);
        if (wh[0] <= 0 || wh[1] <= 0) throw mg::UsageError("--size must be positive");
        mg::Image image(wh[0], wh[1]);
        for (const char *name : {"R", "G", "B"}) image.AddChannel(name, float(value));
        image.AddChannel("layer", 7.0f);
        auto setPixel = [&](const std::string &xy, const char *channel, float v) {
            std::vector<int> p = mg::ParseIntList(xy, 2);
            if (p[0] < 0 || p[1] < 0 || p[0] >= image.width || p[1] >= image.height)
                throw mg::UsageError("pixel " + xy + " outside the image");
            (*image.FindChannel(channel))[size_t(p[1]) * size_t(image.width) + size_t(p[0])] = v;
        };
        if (!hot.empty())
            for (const char *name : {"R", "G", "B"}) setPixel(hot, name, float(hotValue));
        if (!nan.empty()) setPixel(nan, "R", NAN);
        image.SetAttribute("mg.generator", "mg-make-test-exr");
        mg::WriteExr(out[0], image);
        return 0;
    });
}
