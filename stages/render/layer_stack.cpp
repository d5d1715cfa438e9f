#include "stages/render/layer_stack.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include "formats/common/content_hash.h"
#include "formats/common/format_error.h"
#include "stages/core/stats.h"

namespace mg {

LayerStack::LayerStack(const std::vector<std::string> &paths, const Scene &scene, bool verify) {
    for (size_t k = 0; k < paths.size(); ++k) {
        auto layer = std::make_unique<IrradianceLayer>(paths[k]);
        const LayerHeader &h = layer->header();
        const std::string &path = paths[k];
        if (h.sceneHash != scene.contentHash)
            throw FormatError(path, FormatError::kNoOffset,
                              "built for another scene (scene hash " + HashToHex(h.sceneHash) +
                                  ", " + scene.path + " has " + HashToHex(scene.contentHash) + ")");
        if (h.level != k)
            throw FormatError(path, FormatError::kNoOffset,
                              "is level " + std::to_string(h.level) + " but is given as layer " +
                                  std::to_string(k) + " of the chain (a gap or a wrong order)");
        if (k > 0 && h.parentHash != layers_[k - 1]->header().contentHash)
            throw FormatError(path, FormatError::kNoOffset,
                              "was not built from " + paths[k - 1] + " (parent hash " +
                                  HashToHex(h.parentHash) + ", that file is " +
                                  HashToHex(layers_[k - 1]->header().contentHash) + ")");
        if (k > 0 && h.estimate != layers_[0]->header().estimate)
            throw FormatError(path, FormatError::kNoOffset,
                              std::string("holds the ") + LayerEstimateKindName(h.estimate) +
                                  " estimate but " + paths[0] + " the " +
                                  LayerEstimateKindName(layers_[0]->header().estimate) +
                                  " one (one chain, one estimate)");
        if (k > 0 && !(h.radius > radii_.back()))
            throw FormatError(path, FormatError::kNoOffset, "radius does not grow along the chain");
        // Every estimate's checksum: a damaged layer must not render silently. One sequential
        // pass (about 10 ms per MB); the pages stay clean and the OS may drop them again.
        if (verify) {
            layer->Verify();
            layer->ReleasePages();
        }
        struct stat st {};
        if (stat(path.c_str(), &st) == 0) totalBytes_ += uint64_t(st.st_size);
        radii_.push_back(h.radius);
        layers_.push_back(std::move(layer));
    }
}

void LayerStack::DropCachedPages() const {
    ReleasePages();
    for (const auto &l : layers_) {
        const int fd = open(l->path().c_str(), O_RDONLY | O_CLOEXEC);
        if (fd < 0) continue;  // only a hint
        posix_fadvise(fd, 0, 0, POSIX_FADV_DONTNEED);
        close(fd);
    }
}

uint64_t LayerStack::TotalEstimates() const {
    uint64_t n = 0;
    for (const auto &l : layers_) n += l->size();
    return n;
}

LayerPageGuard::LayerPageGuard(const LayerStack &layers, uint64_t rssNow, uint64_t rssLimit)
    : layers_(layers), limit_(rssLimit), active_(rssNow + layers.TotalBytes() > rssLimit) {
    if (active_) layers_.DropCachedPages();
}

void LayerPageGuard::AfterLookup() {
    thread_local unsigned lookups = 0;
    if (++lookups % 16 != 0 || CurrentRssBytes() <= limit_) return;
    std::lock_guard<std::mutex> lock(mutex_);
    if (CurrentRssBytes() <= limit_) return;  // another thread just did
    layers_.ReleasePages();
    ++releases_;
}

}  // namespace mg
