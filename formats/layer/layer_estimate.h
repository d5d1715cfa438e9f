#pragma once
// One estimate of a layer file (layer_file.h; bytes: README.md here), as the file stores it.
#include <cstdint>

#include "formats/common/math.h"

namespace mg {

// 32 bytes on disk, used in place.
struct LayerEstimate {
    float position[3];    // internal frame
    int16_t normal[2];    // octahedral (EncodeOct16)
    float irradiance[3];  // W/m^2 (scene units^-2), RGB
    // Surface area the estimate stands for (scene units^2): its Voronoi cell among the layer's
    // estimates for the area estimate, pi r_k^2 for the paper's. Averages weight by it.
    float area;
    Vec3 Position() const { return {position[0], position[1], position[2]}; }
    Vec3 Normal() const { return DecodeOct16(normal); }
    Rgb Irradiance() const { return {irradiance[0], irradiance[1], irradiance[2]}; }
};
static_assert(sizeof(LayerEstimate) == 32, "LayerEstimate is 32 bytes on disk");

}  // namespace mg
