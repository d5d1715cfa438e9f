#include "stages/render/gather_guide.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <string>

#include "stages/core/cli.h"
#include "stages/core/rng.h"

namespace mg {

// GatherGuide Methods
GatherGuide::GatherGuide(const Scene &scene, const RayTracer &tracer, const LayerStack &layers,
                         const GuideOptions &options)
    : scene_(scene), tracer_(tracer), layers_(layers), options_(options) {
    const int numLayers = int(layers.size());
    if (numLayers == 0) throw UsageError("guided gathering needs the layers (--layers)");
    const uint64_t perAnchor = kGuideCdfFloats * sizeof(float) + 1 + sizeof(std::once_flag);
    auto fits = [&](int k) { return layers[k].size() * perAnchor <= options.maxBytes; };
    if (options.level >= 0) {
        if (options.level >= numLayers)
            throw UsageError("--guide-level " + std::to_string(options.level) + ": the chain has " +
                             std::to_string(numLayers) + " layers");
        level_ = options.level;
    } else {
        level_ = numLayers - 1;
        for (int k = 0; k < numLayers; ++k)
            if (layers[k].size() <= uint64_t(std::max(options.maxAnchors, 1)) && fits(k)) {
                level_ = k;
                break;
            }
    }
    if (!fits(level_))
        throw UsageError("the guide's tables for layer " + std::to_string(level_) + " (" +
                         std::to_string(layers[level_].size() * perAnchor >> 20) +
                         " MiB) exceed its memory share of " +
                         std::to_string(options.maxBytes >> 20) + " MiB");
    // Probes are answered two layers finer than the anchors: the table's bins are coarse, but
    // a bright patch should not be smeared over the anchors' whole reach.
    probeLevel_ = std::max(0, level_ - 2);
    count_ = layers[level_].size();
    cdf_.assign(size_t(count_) * kGuideCdfFloats, 0.0f);
    state_ = std::make_unique<uint8_t[]>(count_);
    once_ = std::make_unique<std::once_flag[]>(count_);
}

GatherGuide::~GatherGuide() = default;

void GatherGuide::Build(uint64_t anchor) const {
    const auto start = std::chrono::steady_clock::now();
    const IrradianceLayer &anchors = layers_[level_];
    const IrradianceLayer &probe = layers_[probeLevel_];
    const float reach = layers_.radii()[probeLevel_];
    const float threshold = probe.header().normalThreshold;
    const Vec3 n = anchors[anchor].Normal();
    const Vec3 org = anchors[anchor].Position() + n * scene_.RayEpsilon();
    Vec3 t1, t2;
    OrthonormalBasis(n, &t1, &t2);
    // Probes jittered on a g × (k / g) grid inside each bin, g the largest divisor ≤ √k.
    const int k = std::max(options_.probesPerBin, 1);
    int gs = int(std::sqrt(double(k)));
    while (k % gs != 0) --gs;
    const int gphi = k / gs;
    Rng rng(MixBits(options_.seed ^ 0x6d67677569646531ull), anchor);
    float values[kGuideBins];
    uint64_t rays = 0;
    for (int r = 0; r < kGuideRows; ++r)
        for (int c = 0; c < kGuideCols; ++c) {
            double sum = 0;
            for (int j = 0; j < k; ++j) {
                const float s = (r + (j / gphi + rng.Uniform()) / gs) / kGuideRows;
                const float phi = 2 * kPi * (c + (j % gphi + rng.Uniform()) / gphi) / kGuideCols;
                const float sinTheta = std::sqrt(std::min(s, 1.0f)),
                            cosTheta = std::sqrt(std::max(0.0f, 1 - s));
                const Vec3 dir = t1 * (sinTheta * std::cos(phi)) + t2 * (sinTheta * std::sin(phi)) +
                                 n * cosTheta;
                RayHit hit;
                ++rays;
                if (!tracer_.Intersect(org, dir, 0.0f, INFINITY, &hit)) continue;
                const SurfacePoint y =
                    MakeSurfacePoint(scene_, hit.triangle, hit.u, hit.v, dir, org + dir * hit.t);
                if (MaxComponent(y.albedo) <= 0) continue;
                // The nearest estimate that faces the probe and lies on the hit's side.
                const int64_t e = probe.Nearest(y.p, reach, [&](const LayerEstimate &est) {
                    return Dot(dir, DecodeOct16Unnormalized(est.normal)) < 0 &&
                           RelatedOct16(est.normal, y.ng, threshold);
                });
                if (e < 0) continue;
                const Rgb l = y.albedo * probe[uint64_t(e)].Irradiance();
                if (IsFinite(l)) sum += (double(l.x) + l.y + l.z) / 3;
            }
            values[r * kGuideCols + c] = float(sum / k);
        }
    const bool ok = BuildGuideCdf(values, &cdf_[size_t(anchor) * kGuideCdfFloats]);
    state_[anchor] = ok ? 1 : 2;
    ++built_;
    if (!ok) ++emptyTables_;
    probeRays_ += rays;
    buildNanos_ += uint64_t(std::chrono::duration_cast<std::chrono::nanoseconds>(
                                std::chrono::steady_clock::now() - start)
                                .count());
}

const float *GatherGuide::AnchorCdf(uint64_t anchor) const {
    std::call_once(once_[anchor], [&] { Build(anchor); });
    return state_[anchor] == 1 ? &cdf_[size_t(anchor) * kGuideCdfFloats] : nullptr;
}

bool GatherGuide::Find(const Vec3 &p, const Vec3 &n, GuideDistribution *out) const {
    const IrradianceLayer &anchors = layers_[level_];
    const float threshold = anchors.header().normalThreshold;
    const int64_t i = anchors.Nearest(p, layers_.radii()[level_], [&](const LayerEstimate &e) {
        return RelatedOct16(e.normal, n, threshold);
    });
    if (i < 0) return false;
    const float *cdf = AnchorCdf(uint64_t(i));
    if (!cdf) return false;
    *out = GuideDistribution(cdf, anchors[uint64_t(i)].Normal());
    return true;
}

}  // namespace mg
