#pragma once
// The mipmap as the renderer sees it: layer files mapped in place, checked to form one
// chain built for this scene (levels 0..L-1, each layer's parent hash = the previous
// layer's content hash, the scene hash = the scene's, one estimate kind throughout).
#include <atomic>
#include <memory>
#include <mutex>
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

// Keeps the mapped layers from pushing the RSS over a limit while rendering (mg-render's
// --memory). Their pages count in the RSS while touched (each fault maps up to 64 KiB around
// the page it needs: the kernel's fault-around). When all of them could pass the limit, the
// layer files are first dropped from the page cache (LayerStack::DropCachedPages: a fault maps
// a whole page-cache folio, and the checksum pass left large ones); then every 16th lookup of a
// thread reads the RSS (a few microseconds: /proc/self/statm) and, past the limit, drops the
// layers' pages (clean: the next touch maps them again from the page cache).
class LayerPageGuard {
   public:
    // Active when rssNow plus every layer's bytes is over the limit (then the files are dropped
    // from the page cache here).
    LayerPageGuard(const LayerStack &layers, uint64_t rssNow, uint64_t rssLimit);
    bool active() const { return active_; }
    // After each lookup (RenderOptions::afterLookup), from any thread, when active.
    void AfterLookup();
    uint64_t releases() const { return releases_.load(); }  // times the pages were dropped

   private:
    const LayerStack &layers_;
    uint64_t limit_;
    bool active_;
    std::atomic<uint64_t> releases_{0};
    std::mutex mutex_;
};

}  // namespace mg
