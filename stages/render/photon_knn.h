#pragma once
// "Normal" final gathering's density estimate (Jensen 1996): the k nearest photons with a
// related normal arriving on the front side, E = sum(power) / (pi r_k^2), r_k capped. The
// photons live in memory in a balanced kd-tree (median splits, stored implicitly as a
// permuted array): this is the baseline the paper compares against, and the only mode that
// reads the photon file.
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "formats/photons/photon_file.h"
#include "stages/scene/scene.h"

namespace mg {

class PhotonKnn {
   public:
    PhotonKnn(std::vector<Photon> photons, float normalThreshold);

    struct Result {
        Rgb irradiance;
        int found = 0;     // photons used (<= k)
        float radius = 0;  // the radius of the disc
    };
    // n: the surface normal facing the querying ray. maxRadius <= 0 means no cap.
    Result Estimate(const Vec3 &p, const Vec3 &n, int k, float maxRadius) const;
    size_t size() const { return photons_.size(); }

   private:
    void Build(size_t begin, size_t end);
    std::vector<Photon> photons_;  // in kd-tree order: node i's photon is photons_[i]
    std::vector<uint8_t> axis_;
    float normalThreshold_;
};

// The photon file at `path` as a PhotonKnn, and its content hash. The map lives in memory:
// throws FormatError when the process would need more than `memoryBudget` bytes for it (its
// RSS now plus twice the photons), or when the file was emitted for another scene.
std::unique_ptr<PhotonKnn> LoadPhotonKnn(const std::string &path, const Scene &scene,
                                         uint64_t memoryBudget, float normalThreshold,
                                         uint64_t *contentHash);

}  // namespace mg
