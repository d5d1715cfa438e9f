#pragma once
// The whole pipeline in process, as mg-run runs it with default parameters: photons (and the
// default surface samples) through a real photon file, layer 0 at r_0 = kDefaultRadiusFraction
// x diagonal with the given estimate, then every coarser layer until r_k >= the scene diagonal.
#include <cstdint>
#include <string>
#include <vector>

#include "formats/layer/layer_file.h"
#include "formats/photons/photon_file.h"
#include "stages/emit/photon_emitter.h"
#include "stages/scene/scene.h"

namespace mg::testing {

struct Chain {
    std::vector<std::string> layerPaths;  // level 0, 1, ... under the test temp dir
    std::vector<Photon> photons;          // as read back from the photon file
    std::vector<SurfaceSample> samples;
    uint64_t stored = 0;
};

Chain BuildChain(const Scene &scene, uint64_t photons, uint64_t seed, const std::string &tag,
                 int threads = 0, uint32_t maxBounces = EmitOptions().maxBounces,
                 LayerEstimateKind estimate = LayerEstimateKind::kArea);

}  // namespace mg::testing
