#pragma once
// Guided final gathering (ALGORITHM.md §3, "Guided gather directions"): the mipmap itself says
// where the light that a gather ray can bring back comes from, and the gather directions follow
// it, mixed with cosine sampling so that no direction loses support.
//
// The guide is a set of anchors, the estimates of one coarse layer. Each anchor holds a table of
// the incident radiance over its hemisphere, measured by probe rays cast from it into the scene
// and answered by the nearest estimate of a finer layer (ρ/π · E at the hit, as a gather lookup
// would answer; visibility is in the table because the probes are real rays). The table is a
// piecewise-constant density on the unit square of the polar cosine map, rows along s = sin²θ
// and columns along φ/2π: every bin covers the same projected solid angle, so a table of equal
// values is exactly cosine sampling. A shading point uses the nearest anchor whose normal is
// related to its own; with none, it samples the cosine distribution alone.
//
// Tables are built on first use, each from its own random stream (seed, anchor index), so the
// result does not depend on which thread builds it or when: the images are the same bytes for
// any thread count.
#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <vector>

#include "stages/core/math.h"
#include "stages/render/guide_distribution.h"
#include "stages/render/layer_stack.h"
#include "stages/scene/ray_tracer.h"

namespace mg {

// GatherGuide Definitions
struct GuideOptions {
    float mix = 0.5f;        // α: the share of gather rays drawn from the guide
    int level = -1;          // anchor layer; −1: the finest layer with at most maxAnchors
    int maxAnchors = 4096;   // (auto level)
    int probesPerBin = 4;    // probe rays per table bin (a 2×2 jittered grid for 4)
    uint64_t maxBytes = 64ull << 20;  // tables of the chosen layer must fit this
    uint64_t seed = 1;
};

class GatherGuide {
   public:
    // Throws UsageError when no layer's tables fit maxBytes or an explicit level is absent.
    GatherGuide(const Scene &scene, const RayTracer &tracer, const LayerStack &layers,
                const GuideOptions &options);
    ~GatherGuide();

    // The guide at shading point p (internal frame) with unit normal n: the distribution of
    // the nearest anchor within reach whose normal is related to n (n·n_a ≥ 0.9) and whose
    // table is not empty; false (cosine sampling only) otherwise. Builds that anchor's table
    // on first use; thread-safe.
    bool Find(const Vec3 &p, const Vec3 &n, GuideDistribution *out) const;

    float mix() const { return options_.mix; }
    int anchorLevel() const { return level_; }
    int probeLevel() const { return probeLevel_; }
    uint64_t anchors() const { return count_; }
    uint64_t bytes() const { return uint64_t(cdf_.size()) * sizeof(float) + count_; }
    int probesPerAnchor() const { return kGuideBins * options_.probesPerBin; }
    // Tables built so far, the empty ones among them, and the thread-seconds spent building.
    uint64_t built() const { return built_.load(); }
    uint64_t empty() const { return emptyTables_.load(); }
    uint64_t probeRays() const { return probeRays_.load(); }
    double buildSeconds() const { return buildNanos_.load() * 1e-9; }

    // The table of one anchor (built on demand): for tests. nullptr when it is empty.
    const float *AnchorCdf(uint64_t anchor) const;

   private:
    void Build(uint64_t anchor) const;

    const Scene &scene_;
    const RayTracer &tracer_;
    const LayerStack &layers_;
    GuideOptions options_;
    int level_ = 0, probeLevel_ = 0;
    uint64_t count_ = 0;
    mutable std::vector<float> cdf_;               // count_ × kGuideCdfFloats
    mutable std::unique_ptr<uint8_t[]> state_;     // 0 unbuilt, 1 has a table, 2 empty
    mutable std::unique_ptr<std::once_flag[]> once_;
    mutable std::atomic<uint64_t> built_{0}, emptyTables_{0}, probeRays_{0}, buildNanos_{0};
};

}  // namespace mg
