#pragma once
// "Normal" final gathering's density estimate (Jensen 1996): the k nearest photons with a
// related normal arriving on the front side, E = sum(power) / (pi r_k^2), r_k capped. The
// photons live in memory in a balanced kd-tree (median splits, stored implicitly as a
// permuted array): this is the baseline the paper compares against, and the only mode that
// reads the photon file.
#include <cstdint>
#include <vector>

#include "formats/photons/photon_file.h"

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

}  // namespace mg
