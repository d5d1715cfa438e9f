#pragma once
// "Normal" final gathering's density estimate (Jensen 1996): the k nearest photons with a
// related normal arriving on the front side, E = sum(power of the k - 1 inside) / (pi r_k^2),
// r_k the k-th photon's distance (the k-th sits on the rim: counting it overstates an even
// density by k / (k - 1), +2 % at k = 50); with fewer than k within the cap, all of them over
// the cap's disc. The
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
