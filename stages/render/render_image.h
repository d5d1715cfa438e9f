#pragma once
// The image mg-render writes, as channels: the colour (R, G, B), its two halves (direct.*,
// indirect.*), the lookup diagnostics (layer, estimates, fallbacks: RenderResult) and, after
// adaptive sampling, each pixel's passes. The attributes (mipgather.*, the options and inputs)
// are the caller's to add.
#include <vector>

#include "formats/image/image.h"
#include "stages/render/integrator.h"

namespace mg {

// pixelPasses: PassesResult::pixelPasses, or null for no "passes" channel.
Image RenderImage(const RenderResult &result, const std::vector<float> *pixelPasses);

}  // namespace mg
