#pragma once
// Everything a test render needs besides the options, for one scene and one chain: the tracer,
// the lights, the mapped layers and the photon map, with lookup options as mg-render sets them
// by default. Header-only: the tests that use it link the render stage already.
#include <algorithm>
#include <memory>
#include <utility>

#include "stages/layer/layer_builder.h"
#include "stages/lights/light_distribution.h"
#include "stages/render/integrator.h"
#include "stages/render/irradiance_lookup.h"
#include "stages/render/layer_stack.h"
#include "stages/render/photon_knn.h"
#include "stages/scene/ray_tracer.h"
#include "tests/support/test_chain.h"

namespace mg::testing {

struct RenderRig {
    explicit RenderRig(Scene s) : scene(std::move(s)), tracer(scene), lights(scene) {}
    void Attach(const Chain &chain) {
        layers = std::make_unique<LayerStack>(chain.layerPaths, scene);
        knn = std::make_unique<PhotonKnn>(chain.photons, kDefaultNormalThreshold);
    }
    RenderResult Run(GatherMode mode, const RenderOptions &base) const {
        RenderOptions o = base;
        o.mode = mode;
        LookupOptions lo;
        lo.gatherSamples = FootprintRayCount(o);
        lo.maxFootprint = std::max(scene.Diagonal(), 1e-30f);
        lo.knnRadius = kDefaultRadiusFraction * scene.Diagonal();
        auto lookup = MakeLookup(mode, lo, layers.get(), knn.get());
        return Render(scene, tracer, lights, lookup.get(), o);
    }
    Scene scene;
    RayTracer tracer;
    LightDistribution lights;
    std::unique_ptr<LayerStack> layers;
    std::unique_ptr<PhotonKnn> knn;
};

}  // namespace mg::testing
