#pragma once
// Guided final gathering (ALGORITHM.md §3, "Guided gather directions"): the mipmap itself says
// where the light that a gather ray can bring back comes from, and the gather directions follow
// it, mixed with cosine sampling so that no direction loses support.
//
// Anchors are the estimates of one coarse layer. From each anchor, probe rays are cast into the
// scene and answered by the nearest estimate of a finer layer (ρ/π · E at the hit, as a gather
// lookup would answer; visibility is in the records because the probes are real rays): a probe
// that finds light leaves a record, its hit point and the radiance it saw times the area it
// stands for. Probes go two per table bin first, then the rest of the budget in proportion to
// what each bin found, so bright regions are resolved with more of them.
// A shading point takes the records of the nearest anchor whose normal is related to its own
// and bins them as seen from itself (directions, solid angles and cosines recomputed from the
// shading point: parallax between anchor and shading point is corrected), into a
// GuideDistribution table around its own normal. With no anchor, or no record above its
// horizon, it samples the cosine distribution alone.
//
// Records are built on first use, each anchor from its own random stream (seed, anchor index),
// so the result does not depend on which thread builds it or when: the images are the same
// bytes for any thread count.
#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <vector>

#include "stages/core/math.h"
#include "stages/render/guide_binning.h"
#include "stages/render/guide_distribution.h"
#include "stages/lights/light_distribution.h"
#include "stages/render/layer_stack.h"
#include "stages/scene/ray_tracer.h"

namespace mg {

// GatherGuide Definitions
// A probe's cos θ at the anchor is floored here before its solid angle π/(B k cos θ) is taken.
constexpr float kMinProbeCos = 1e-2f;

// The least cut in gather variance that a guide must promise a render (GuideOptions::
// minPredictedCut): below it the guide costs more than it saves. Predicted from the 32 most
// used anchors (two seeds each at 96² × 4 spp × 64 and at mg-run's sizes × 16 × 16; ALGORITHM.md
// §3): the modern hall 0–0.024 and room-area 0, whose guides saved nothing, against the
// Cornell box 0.26–0.27 (at 256² × 16 × 16 guided relMSE 1.07e-4 against cosine's 1.37e-4 for
// 12.9 against 10.4 render CPU-s) and 0.37–0.71 elsewhere.
constexpr float kMinPredictedCut = 0.1f;
// Anchors Plan builds first to judge the guide by, the most used (all when there are fewer).
constexpr size_t kJudgedAnchors = 32;

struct GuideOptions {
    float mix = 0.5f;        // α: the share of gather rays drawn from the guide; with
                             // autoMix the most an anchor may take
    // Each anchor's α fitted where its records are used (FitMix in gather_guide.cpp: a few
    // nearby surface points judge the tables they would build), within [0, mix].
    bool autoMix = false;
    // Probes that hit an emitter count its radiance: set when the gather rays carry a share
    // of the direct light (direct MIS with emissive triangles), so that the guide aims them
    // there too instead of taking rays from the light.
    bool emission = false;
    // With `lights` set, an emitter a probe finds counts only where the gather rays carry
    // most of its light under MIS (direct_mis.h) with cosine sampling: M p_c ≥ n p_l (p_c the
    // cosine density at the probe's origin, p_l the light samples' density, lightSamples n and
    // gatherRays M of the render), and then their share y² / (1 + y²), y = M p_c / (n p_l).
    // Where the light samples dominate (y < 1) a guide aiming at the emitter raises the gather
    // rays' weight with their density, and their variance ((f w)² / p grows as y³ / (1 + y²)²
    // up to y = √3): room-area, pair noise at 96², M 64: 2.5e-5 guided against 1.9e-5 cosine
    // with the share counted everywhere, 1.8e-5 for both with this rule; the modern hall, where
    // gather rays carry the light of its large emitters, 8.6e-4 guided blind to them, 8.2e-4
    // with the rule, 8.0–8.2e-4 cosine (and Plan drops its guide). (With the emitter counted
    // whole, the Cornell box was guided 0.7× cosine's error at equal M.)
    const LightDistribution *lights = nullptr;
    int lightSamples = 0, gatherRays = 0;
    int level = -1;          // anchor layer; −1: the finest layer with at most maxAnchors
    int maxAnchors = 512;    // (auto level)
    // Probe rays per anchor: probeShare × the gather rays its shading points will send (as
    // Plan estimates them), within [kMinProbes, kMaxProbes]; an anchor Plan did not see gets
    // unplannedProbes when first used.
    float probeShare = 0.25f;
    // With autoMix, Plan judges the guide on a sample of its anchors and drops it (dropped())
    // when their fitted tables, weighted by the rays that will use them, promise to cut the
    // gather variance by less than this share (kMinPredictedCut); 0: never dropped.
    float minPredictedCut = kMinPredictedCut;
    int unplannedProbes = 1024;
    uint64_t maxBytes = 64ull << 20;  // the records of every anchor of the chosen layer
    uint64_t seed = 1;
    int threads = 0;  // Plan's build (0: all cores)
};
// The probes of an anchor are placed on a coarser grid of the same polar cosine map than the
// shading points' tables (GuideDistribution): two per cell first, the rest by what each cell
// found. Its cells are 2 × 2 of the table's bins; the records are positions, binned again at
// each shading point, so the table's resolution does not depend on it.
constexpr int kProbeRows = 8, kProbeCols = 16, kProbeBins = kProbeRows * kProbeCols;
// The largest α `--guide-mix auto` gives an anchor: at least a quarter of the rays stay
// cosine. Chosen with an earlier fit (at the anchor, from its own probes; ALGORITHM.md §3),
// measured (96², 4 spp, M = 64, footprint, gather noise): cornell-box-spot 2.86e-4 with a cap
// of 0.75, 3.07e-4 with 0.85; room-spot 2.80e-5 / 3.03e-5. Not re-tuned for the fit at the
// points, which gives lower α (mean 0.27–0.66 over the scenes of tools/bench/guided.sh).
constexpr float kAutoMixMax = 0.75f;
constexpr int kMinProbes = 2 * kProbeBins;  // pass 1 alone
constexpr int kMaxProbes = 32 * kProbeBins;

// A shading point's guide: its table (CDF) and the distribution over it.
struct LocalGuide {
    float cdf[kGuideCdfFloats];
    GuideDistribution dist;
    float mix = 0;  // α at this point: the anchor's (autoMix) or GuideOptions::mix
};

class GatherGuide {
   public:
    // Throws UsageError when the layers are missing, an explicit level is absent, or the chosen
    // layer's records cannot fit maxBytes even at kMinProbes each. The level does not depend
    // on maxBytes: a budget lowers probe counts, and only when what is asked does not fit.
    GatherGuide(const Scene &scene, const RayTracer &tracer, const LayerStack &layers,
                const GuideOptions &options);
    ~GatherGuide();

    // The guide at shading point p (internal frame) with unit normal n, from the nearest anchor
    // within reach whose normal is related to n (n·n_a ≥ the layer's threshold); false (cosine
    // sampling only) when there is none, its α is 0 (cosine sampling bit for bit, without
    // building a table) or its records give nothing above n's horizon. Builds
    // that anchor's records on first use; thread-safe.
    bool Find(const Vec3 &p, const Vec3 &n, LocalGuide *out) const;
    // Find in two steps: the anchor (−1 for none), and the table of p from its records.
    int64_t Anchor(const Vec3 &p, const Vec3 &n) const;
    bool Table(int64_t anchor, const Vec3 &p, const Vec3 &n, LocalGuide *out) const;

    // Plans and builds the records of the anchors a render will use, in parallel: usage[a] is
    // the number of gather rays expected from anchor a's shading points (from a camera
    // pre-pass, PlanGuide in integrator.h); anchor a gets probeShare × usage[a] probes, within
    // [kMinProbes, kMaxProbes], all of them moved toward kMinProbes alike when the plan and the
    // other anchors' lazy reservations exceed maxBytes. Anchors with zero usage are left to be
    // built on first use.
    // Deterministic: each anchor's records depend on its probe count and its own stream only.
    void Plan(const std::vector<double> &usage);
    // After Plan: the sample's predicted cut in gather variance (0 before Plan or without
    // judging), and whether it fell below minPredictedCut: the render should then sample
    // cosine and not use this guide (its other anchors were not built).
    double predictedCut() const { return predictedCut_; }
    bool dropped() const { return dropped_; }

    float mix() const { return options_.mix; }
    // The mean α of the anchors built so far (options().mix when none is, or without autoMix
    // options().mix itself). Not thread-safe against builds: call it after the render.
    double MeanMix() const;
    int anchorLevel() const { return level_; }
    int probeLevel() const { return probeLevel_; }
    // Probes of an anchor Plan did not see: options().unplannedProbes, or less to fit maxBytes.
    int unplannedProbes() const { return unplannedProbes_; }
    uint64_t anchors() const { return count_; }
    const GuideOptions &options() const { return options_; }
    // Records and tables so far: anchors built, their records, bytes held (records plus the
    // per-anchor index), probe rays cast, thread CPU seconds spent building (Plan and lazy).
    uint64_t built() const { return built_.load(); }
    uint64_t records() const { return records_.load(); }
    uint64_t bytes() const;
    uint64_t probeRays() const { return probeRays_.load(); }
    double buildSeconds() const { return buildNanos_.load() * 1e-9; }
    // The most the records can take, every anchor built: the lazy reservations, and Plan's
    // probes once planned (at most options().maxBytes).
    uint64_t maxBytes() const;

    // The records of one anchor (built on demand): for tests.
    const std::vector<GuideRecord> &AnchorRecords(uint64_t anchor) const;

   private:
    void Build(uint64_t anchor, int probes) const;

    const Scene &scene_;
    const RayTracer &tracer_;
    const LayerStack &layers_;
    GuideOptions options_;
    int level_ = 0, probeLevel_ = 0, unplannedProbes_ = 0;
    uint64_t reservedRecords_ = 0;  // the most records the anchors can take (maxBytes())
    uint64_t count_ = 0;
    mutable std::unique_ptr<std::vector<GuideRecord>[]> anchorRecords_;
    mutable std::unique_ptr<std::once_flag[]> once_;
    mutable std::unique_ptr<float[]> anchorMix_;  // α per anchor, set by Build
    mutable std::unique_ptr<float[]> anchorCut_;  // its fit's predicted cut (autoMix)
    double predictedCut_ = 0;
    bool dropped_ = false;
    mutable std::atomic<uint64_t> built_{0}, records_{0}, probeRays_{0}, buildNanos_{0};
};

}  // namespace mg
