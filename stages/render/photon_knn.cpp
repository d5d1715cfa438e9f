#include "stages/render/photon_knn.h"

#include <algorithm>
#include <cmath>

#include "formats/common/content_hash.h"
#include "formats/common/format_error.h"
#include "stages/core/cli.h"
#include "stages/core/stats.h"

namespace mg {

// Layout: the photons of [begin, end) are arranged so that the median is at the middle
// index m; the left subtree is [begin, m), the right (m, end). No child pointers needed.
PhotonKnn::PhotonKnn(std::vector<Photon> photons, float normalThreshold)
    : photons_(std::move(photons)), axis_(photons_.size(), 0), normalThreshold_(normalThreshold) {
    if (!photons_.empty()) Build(0, photons_.size());
}

void PhotonKnn::Build(size_t begin, size_t end) {
    // Iterative with an explicit stack: a degenerate input cannot overflow the call stack.
    std::vector<std::pair<size_t, size_t>> stack{{begin, end}};
    while (!stack.empty()) {
        auto [b, e] = stack.back();
        stack.pop_back();
        if (e - b <= 1) continue;
        Bounds3 box;
        for (size_t i = b; i < e; ++i) box.Extend(photons_[i].position);
        Vec3 d = box.Diagonal();
        int axis = d.x >= d.y && d.x >= d.z ? 0 : (d.y >= d.z ? 1 : 2);
        size_t m = b + (e - b) / 2;
        std::nth_element(photons_.begin() + b, photons_.begin() + m, photons_.begin() + e,
                         [axis](const Photon &x, const Photon &y) {
                             return x.position[axis] < y.position[axis];
                         });
        axis_[m] = uint8_t(axis);
        stack.push_back({b, m});
        stack.push_back({m + 1, e});
    }
}

PhotonKnn::Result PhotonKnn::Estimate(const Vec3 &p, const Vec3 &n, int k, float maxRadius) const {
    Result result;
    if (photons_.empty() || k <= 0) return result;
    // A bounded max-heap of (distance^2, index) holds the k best so far.
    struct Entry {
        float d2;
        uint32_t index;
        bool operator<(const Entry &o) const { return d2 < o.d2; }
    };
    Entry heapStorage[256];
    const int kk = std::min(k, 256);
    int heapSize = 0;
    // maxRadius <= 0 (or NaN) means no cap.
    if (!(maxRadius > 0)) maxRadius = INFINITY;
    float limit2 = maxRadius * maxRadius;
    struct Range {
        uint32_t b, e;
        float planeD2;  // squared distance from p to the splitting plane that bounds it
    };
    Range stack[64];
    int top = 0;
    stack[top++] = {0, uint32_t(photons_.size()), 0.0f};
    while (top > 0) {
        Range r = stack[--top];
        if (r.e <= r.b || r.planeD2 >= limit2) continue;
        uint32_t m = r.b + (r.e - r.b) / 2;
        const Photon &ph = photons_[m];
        Vec3 d = ph.position - p;
        float d2 = Dot(d, d);
        if (d2 < limit2 && Dot(ph.normal, n) >= normalThreshold_ && Dot(ph.direction, n) < 0) {
            if (heapSize < kk) {
                heapStorage[heapSize++] = {d2, m};
                std::push_heap(heapStorage, heapStorage + heapSize);
            } else if (d2 < heapStorage[0].d2) {
                std::pop_heap(heapStorage, heapStorage + heapSize);
                heapStorage[heapSize - 1] = {d2, m};
                std::push_heap(heapStorage, heapStorage + heapSize);
            }
            if (heapSize == kk) limit2 = std::min(limit2, heapStorage[0].d2);
        }
        if (r.e - r.b == 1) continue;
        int axis = axis_[m];
        float delta = p[axis] - ph.position[axis];
        Range nearSide = delta < 0 ? Range{r.b, m, 0.0f} : Range{m + 1, r.e, 0.0f};
        Range farSide = delta < 0 ? Range{m + 1, r.e, delta * delta} : Range{r.b, m, delta * delta};
        // Far first so that near is searched first; far is skipped at pop time when the
        // k-th distance has shrunk below its plane distance.
        if (top < 63) stack[top++] = farSide;
        stack[top++] = nearSide;
    }
    if (heapSize == 0) return result;
    // With k photons found the disc is the k-th distance, and the k-th photon (the heap's top)
    // lies on its rim: the k - 1 inside it over its area are unbiased for an even density
    // (E[(k - 1) / (pi r_k^2)] = the density of a Poisson process), where all k overstate it
    // by k / (k - 1). With fewer, the cap's disc and every photon in it.
    const bool rim = heapSize == kk || !std::isfinite(maxRadius);
    const int first = rim && heapSize > 1 ? 1 : 0;  // the heap's top left out
    Vec3d sum;
    for (int i = first; i < heapSize; ++i) sum += Vec3d(photons_[heapStorage[i].index].power);
    float r2 = rim ? heapStorage[0].d2 : maxRadius * maxRadius;
    result.found = heapSize - first;
    result.radius = std::sqrt(r2);
    if (r2 > 0) result.irradiance = Rgb(sum / (kPiD * double(r2)));
    return result;
}

std::unique_ptr<PhotonKnn> LoadPhotonKnn(const std::string &path, const Scene &scene,
                                         uint64_t memoryBudget, float normalThreshold,
                                         uint64_t *contentHash) {
    PhotonHeader ph;
    PhotonTrailer pt = PeekPhotonTrailer(path, &ph);
    const uint64_t need = CurrentRssBytes() + pt.storedCount * sizeof(Photon) * 2;
    if (need > memoryBudget)
        throw FormatError(path, FormatError::kNoOffset,
                          "photons mode needs about " + SizeText(need) +
                              " for the photon map, over --memory " + SizeText(memoryBudget));
    std::vector<Photon> all = ReadAllPhotons(path, &ph, &pt);
    if (ph.sceneHash != scene.contentHash)
        throw FormatError(path, FormatError::kNoOffset,
                          "photon file was emitted for another scene (scene hash " +
                              HashToHex(ph.sceneHash) + ", " + scene.path + " has " +
                              HashToHex(scene.contentHash) + ")");
    *contentHash = pt.contentHash;
    return std::make_unique<PhotonKnn>(std::move(all), normalThreshold);
}

}  // namespace mg
