#include "stages/render/render_image.h"

#include <string>
#include <utility>

namespace mg {

Image RenderImage(const RenderResult &result, const std::vector<float> *pixelPasses) {
    Image image(result.width, result.height);
    const char *rgbNames[3] = {"R", "G", "B"};
    const std::pair<const char *, const std::vector<float> *> groups[3] = {
        {"", &result.rgb}, {"direct.", &result.direct}, {"indirect.", &result.indirect}};
    for (const auto &g : groups)
        for (int c = 0; c < 3; ++c) {
            auto &ch = image.AddChannel(std::string(g.first) + rgbNames[c]);
            for (size_t i = 0; i < image.PixelCount(); ++i) ch[i] = (*g.second)[3 * i + c];
        }
    image.AddChannel("layer") = result.layer;
    image.AddChannel("estimates") = result.estimates;
    image.AddChannel("fallbacks") = result.fallbacks;
    if (pixelPasses) image.AddChannel("passes") = *pixelPasses;
    return image;
}

}  // namespace mg
