#include "tests/support/test_chain.h"

#include "formats/layer/layer_file.h"
#include "stages/layer/layer_builder.h"
#include "tests/support/test_scenes.h"

namespace mg::testing {

Chain BuildChain(const Scene &scene, uint64_t photons, uint64_t seed, const std::string &tag,
                 int threads, uint32_t maxBounces, LayerEstimateKind estimate) {
    Chain c;
    EmitOptions eo;
    eo.photons = photons;
    eo.seed = seed;
    eo.threads = threads;
    eo.maxBounces = maxBounces;
    const std::string photonPath = TempPath(tag + ".mgph");
    {
        PhotonWriter writer(photonPath, MakePhotonHeader(scene, eo));
        EmitPhotons(scene, eo, &writer);
        writer.Close();
    }
    PhotonHeader ph;
    PhotonTrailer pt;
    c.photons = ReadAllPhotons(photonPath, &ph, &pt, &c.samples);
    c.stored = c.photons.size();
    LayerOptions lo;
    lo.threads = threads;
    lo.estimate = estimate;
    LayerHeader h = Layer0Header(ph, pt, 0, lo);
    std::string path = TempPath(tag + "_0.mglayer");
    SampleSet samples;
    samples.samples = c.samples;
    samples.area = ph.sampleArea;
    WriteLayerFile(path, h, BuildLayer0(c.photons, samples, h.radius, lo, nullptr));
    c.layerPaths.push_back(path);
    while (h.radius < h.sceneDiagonal) {
        IrradianceLayer parent(c.layerPaths.back());
        h = NextLayerHeader(parent.header(), lo);
        path = TempPath(tag + "_" + std::to_string(h.level) + ".mglayer");
        WriteLayerFile(path, h, BuildNextLayer(parent, h.radius, lo, nullptr));
        c.layerPaths.push_back(path);
    }
    return c;
}

}  // namespace mg::testing
