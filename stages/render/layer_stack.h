#pragma once
// The mipmap as the renderer sees it: layer files mapped in place, checked to form one
// chain built for this scene (levels 0..L-1, each layer's parent hash = the previous
// layer's content hash, the scene hash = the scene's, one estimate kind throughout).
#include <memory>
#include <string>
#include <vector>

#include "formats/layer/layer_file.h"
#include "stages/scene/scene.h"

namespace mg {

class LayerStack {
   public:
    // Throws FormatError naming the offending file when the chain does not belong together,
    // or (with `verify`) when a layer's estimates fail their checksum.
    LayerStack(const std::vector<std::string> &paths, const Scene &scene, bool verify = true);

    size_t size() const { return layers_.size(); }
    const IrradianceLayer &operator[](size_t k) const { return *layers_[k]; }
    // radii()[k] = layer k's header().radius, r_k (NextLayerRadius made it): a copy in one
    // array for the layer choice (ChooseLayer, ClosestLayer).
    const std::vector<float> &radii() const { return radii_; }
    // The normal threshold layer k was built with (its header): lookups relate normals as the
    // layer's own sites and sums did.
    float normalThreshold(size_t k) const { return layers_[k]->header().normalThreshold; }
    // The chain's estimate kind (every layer's); kArea for an empty stack.
    LayerEstimateKind estimate() const {
        return layers_.empty() ? LayerEstimateKind::kArea : layers_[0]->header().estimate;
    }
    uint64_t TotalEstimates() const;
    uint64_t TotalBytes() const { return totalBytes_; }
    // Drops every layer's resident pages (IrradianceLayer::ReleasePages); safe while other
    // threads read them: their next touch maps the pages again.
    void ReleasePages() const {
        for (const auto &l : layers_) l->ReleasePages();
    }
    // Drops the layer files from the page cache (posix_fadvise DONTNEED) after releasing them:
    // the sequential checksum pass leaves large folios there, and a fault maps a whole folio,
    // so one random lookup could make megabytes resident. Read again at random (MADV_RANDOM:
    // no readahead), they come back a page at a time.
    void DropCachedPages() const;

   private:
    std::vector<std::unique_ptr<IrradianceLayer>> layers_;
    std::vector<float> radii_;
    uint64_t totalBytes_ = 0;
};

}  // namespace mg
