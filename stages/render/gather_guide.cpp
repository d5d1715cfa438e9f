#include "stages/render/gather_guide.h"

#include <algorithm>
#include <ctime>

#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>
#include <cmath>
#include <string>

#include "stages/core/cli.h"
#include "stages/core/rng.h"
#include "stages/core/sampling.h"
#include "stages/render/direct_mis.h"

namespace mg {

// GatherGuide Methods
namespace {

// Bytes one anchor can hold at most, and always holds (its empty vector and once flag).
uint64_t AnchorOverhead() { return sizeof(std::vector<GuideRecord>) + sizeof(std::once_flag); }
uint64_t AnchorBytes(int probes) { return AnchorOverhead() + uint64_t(probes) * sizeof(GuideRecord); }

// CPU time of the calling thread (the build runs on loaded machines: wall time would count
// the other processes).
double ThreadCpuSeconds() {
    timespec t {};
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
    return double(t.tv_sec) + 1e-9 * double(t.tv_nsec);
}

// Each bin keeps 1 − kGuideBlur of its mass and takes kGuideBlur of its 8 neighbours' mean (φ
// wraps; rows beyond the pole and the horizon do not exist): the probes leave gaps and spikes
// that a proposal should not follow. Measured on cornell-box-spot (96², 4 spp, M = 64,
// footprint, 16 × 32 bins, α = 0.7): gather noise 3.35e-4 / 3.14e-4 / 3.86e-4 with 60 / 80 /
// 100 %. (At 8 × 16 bins, 64²: 1.05e-3 unblurred, 9.0e-4 / 8.5e-4 / 1.10e-3 with 30 / 60 /
// 100 %.)
constexpr float kGuideBlur = 0.8f;
void BlurTable(const float *mass, float *blurred) {
    for (int r = 0; r < kGuideRows; ++r)
        for (int c = 0; c < kGuideCols; ++c) {
            float sum = 0;
            int count = 0;
            for (int dr = -1; dr <= 1; ++dr) {
                const int rr = r + dr;
                if (rr < 0 || rr >= kGuideRows) continue;
                const float *row = mass + rr * kGuideCols;
                sum += row[(c + kGuideCols - 1) % kGuideCols] + row[(c + 1) % kGuideCols];
                count += 2;
                if (dr != 0) {
                    sum += row[c];
                    ++count;
                }
            }
            blurred[r * kGuideCols + c] =
                (1 - kGuideBlur) * mass[r * kGuideCols + c] + kGuideBlur * sum / float(count);
        }
}

// The mixture weight α for the shading points that borrow an anchor's records, measured at
// some of them (`points`: position, normal): the table each would build (BinGuideRecords,
// BlurTable, normalised to q of mean 1) is judged by kSide² stratified cosine rays of its own,
// `seen(origin, normal, direction)` answering each as a probe does. For f = L cos θ and
// p = (1 − α + α q) cos θ / π the one-sample MIS estimator's second moment over the mean's
// square is, from cosine rays (f / p_c = π L),
//   V(α) = N Σ_j L_j² / (1 − α + α q(ω_j)) / (Σ_j L_j)²,
// convex in α; their sum over the points is minimised over α ∈ {0, 0.05, …, maxMix} (the lower
// on ties). Judged at the anchor itself from its own probes (cross-validated) the fit was too
// confident: the anchor sees the light its records found, the points that borrow them see it
// past other occluders and from elsewhere (room-slab: α 0.67 and gather noise 8.3e-5 against
// 3.6e-5 measured at the points).
struct MixFit {
    float alpha = 0;
    float cut = 0;  // the predicted cut in the gather variance at alpha, 1 − V(α)/V(0)
};
template <typename Seen>
MixFit FitMix(const std::vector<GuideRecord> &records,
             const std::vector<std::pair<Vec3, Vec3>> &points, float minD2, float eps,
             float maxMix, Rng &rng, Seen &&seen) {
    constexpr int kSide = 16, kSteps = 20;  // α in steps of 0.05
    double cost[kSteps + 1] = {};
    float mass[kGuideBins], blurred[kGuideBins];
    for (const auto &[ps, ns] : points) {
        Vec3 s1, s2;
        OrthonormalBasis(ns, &s1, &s2);
        BinGuideRecords(records, ps, ns, s1, s2, minD2, mass);
        BlurTable(mass, blurred);
        double total = 0;
        for (float m : blurred) total += m;
        if (!(total > 0)) continue;  // nothing above this point's horizon: it samples cosine
        const double toQ = double(kGuideBins) / total;
        const Vec3 o = ps + ns * eps;
        double sumL = 0, sumL2[kSteps + 1] = {};
        for (int i = 0; i < kSide * kSide; ++i) {
            const Vec3 local = CosineHemisphere((float(i % kSide) + rng.Uniform()) / kSide,
                                                (float(i / kSide) + rng.Uniform()) / kSide);
            const double l = seen(o, ns, ToWorld(local, s1, s2, ns));
            if (!(l > 0)) continue;
            const double q = toQ * blurred[GuideBinOf(local.x, local.y, local.z)];
            sumL += l;
            for (int a = 0; a <= kSteps; ++a) {
                const double alpha = double(a) / kSteps;
                sumL2[a] += l * l / (1 - alpha + alpha * q);
            }
        }
        if (!(sumL > 0)) continue;
        for (int a = 0; a <= kSteps; ++a) cost[a] += sumL2[a] * (kSide * kSide) / (sumL * sumL);
    }
    int best = 0;
    for (int a = 1; a <= kSteps && double(a) / kSteps <= double(maxMix) + 1e-9; ++a)
        if (cost[a] < cost[best]) best = a;
    // A table costs its binning and every direction's mixture density (on the modern hall, a
    // sixth of a guided render), and the fit is optimistic (its 4 × 256 rays see only the
    // records' light): a table must promise a cut of 30 % at least; elsewhere the points
    // sample cosine. Measured (tools/bench/guided.sh, relMSE at equal time against cosine):
    // thresholds 0.1 / 0.3 / 0.5: the hall 0.94 / 0.98 / 0.92, the Cornell box 0.89 / 0.91 /
    // 0.99, cornell-box-spot 2.98 / 3.01 / 2.84 (without it the sphere's points were all
    // guided, for no gain).
    constexpr double kMinGuideGain = 0.3;
    if (cost[best] > (1 - kMinGuideGain) * cost[0]) best = 0;
    MixFit fit;
    fit.alpha = float(best) / kSteps;
    if (best > 0) fit.cut = float(1 - cost[best] / cost[0]);
    return fit;
}

}  // namespace

GatherGuide::GatherGuide(const Scene &scene, const RayTracer &tracer, const LayerStack &layers,
                         const GuideOptions &options)
    : scene_(scene), tracer_(tracer), layers_(layers), options_(options) {
    const int numLayers = int(layers.size());
    if (numLayers == 0) throw UsageError("guided gathering needs the layers (--layers)");
    // The anchor layer never depends on the memory budget (the same inputs give the same
    // image whatever --memory says). The budget is checked against what the records will
    // take: every anchor's reservation for a lazy build (unplannedProbes), and what Plan asks
    // for; only a budget too small for those lowers probe counts (and changes the image).
    if (options.level >= 0) {
        if (options.level >= numLayers)
            throw UsageError("--guide-level " + std::to_string(options.level) + ": the chain has " +
                             std::to_string(numLayers) + " layers");
        level_ = options.level;
    } else {
        level_ = numLayers - 1;
        for (int k = 0; k < numLayers; ++k)
            if (layers[k].size() <= uint64_t(std::max(options.maxAnchors, 1))) {
                level_ = k;
                break;
            }
    }
    const uint64_t anchors = std::max<uint64_t>(layers[level_].size(), 1);
    const uint64_t perAnchor = options.maxBytes / anchors;
    if (perAnchor < AnchorBytes(kMinProbes))
        throw UsageError("the guide's records for layer " + std::to_string(level_) + " (at least " +
                         SizeText(anchors * AnchorBytes(kMinProbes)) +
                         ") exceed its memory share of " + SizeText(options.maxBytes));
    unplannedProbes_ = int(std::min<uint64_t>(
        uint64_t(std::clamp(options.unplannedProbes, kMinProbes, kMaxProbes)),
        (perAnchor - AnchorOverhead()) / sizeof(GuideRecord)));
    // Probes are answered two layers finer than the anchors (measured: the probe layer hardly
    // matters; the number of probes does).
    probeLevel_ = std::max(0, level_ - 2);
    count_ = layers[level_].size();
    reservedRecords_ = count_ * uint64_t(unplannedProbes_);
    anchorRecords_ = std::make_unique<std::vector<GuideRecord>[]>(count_);
    anchorMix_ = std::make_unique<float[]>(count_);
    anchorCut_ = std::make_unique<float[]>(count_);
    for (uint64_t a = 0; a < count_; ++a) anchorMix_[a] = -1, anchorCut_[a] = 0;  // not built
    once_ = std::make_unique<std::once_flag[]>(count_);
}

GatherGuide::~GatherGuide() = default;

uint64_t GatherGuide::bytes() const {
    return count_ * AnchorOverhead() + records_.load() * sizeof(GuideRecord);
}
uint64_t GatherGuide::maxBytes() const {
    return count_ * AnchorOverhead() + reservedRecords_ * sizeof(GuideRecord);
}

void GatherGuide::Plan(const std::vector<double> &usage) {
    std::vector<uint64_t> planned;
    for (uint64_t a = 0; a < count_ && a < usage.size(); ++a)
        if (usage[a] > 0) planned.push_back(a);
    // What the plan asks for, and what the budget leaves it beside the other anchors' lazy
    // reservations: scaled down (never below kMinProbes) only when it does not fit.
    std::vector<int> probes(planned.size());
    uint64_t asked = 0;
    for (size_t i = 0; i < planned.size(); ++i) {
        const double want = double(options_.probeShare) * usage[planned[i]];
        probes[i] = int(std::clamp(want, double(kMinProbes), double(kMaxProbes)));
        asked += uint64_t(probes[i]);
    }
    const uint64_t lazy = (count_ - planned.size()) * uint64_t(unplannedProbes_);
    const uint64_t room =
        (options_.maxBytes - count_ * AnchorOverhead()) / sizeof(GuideRecord) - lazy;
    const uint64_t floor = planned.size() * uint64_t(kMinProbes);  // room >= floor (constructor)
    if (asked > room) {
        const double scale = double(room - floor) / double(asked - floor);
        asked = 0;
        for (int &p : probes) {
            p = kMinProbes + int((p - kMinProbes) * scale);
            asked += uint64_t(p);
        }
    }
    reservedRecords_ = asked + lazy;
    tbb::task_arena arena(options_.threads > 0 ? options_.threads : tbb::task_arena::automatic);
    auto build = [&](const std::vector<size_t> &which) {
        arena.execute([&] {
            tbb::parallel_for(size_t(0), which.size(), [&](size_t k) {
                EnableFlushToZero();
                const size_t i = which[k];
                std::call_once(once_[planned[i]], [&] { Build(planned[i], probes[i]); });
            });
        });
    };
    // The guide judged first on the kJudgedAnchors planned anchors that the most rays will use
    // (ties to the lower index): their fits' cuts, weighted by those rays, predict what guiding
    // saves this render. Below minPredictedCut the guide is dropped, before the rest of its
    // cost is paid. (Every k-th anchor instead gave the Cornell box 0.17–0.37 by image size:
    // which anchors a stride picks moves with each anchor added to the plan.)
    const bool judge = options_.autoMix && options_.minPredictedCut > 0;
    std::vector<size_t> byUse(planned.size());
    for (size_t i = 0; i < planned.size(); ++i) byUse[i] = i;
    std::stable_sort(byUse.begin(), byUse.end(), [&](size_t a, size_t b) {
        return usage[planned[a]] > usage[planned[b]];
    });
    const size_t judged = judge ? std::min(kJudgedAnchors, byUse.size()) : 0;
    const std::vector<size_t> sample(byUse.begin(), byUse.begin() + judged),
        rest(byUse.begin() + judged, byUse.end());
    if (judge) {
        build(sample);
        double cut = 0, used = 0;
        for (size_t i : sample) {
            cut += usage[planned[i]] * double(anchorCut_[planned[i]]);
            used += usage[planned[i]];
        }
        predictedCut_ = used > 0 ? cut / used : 0;
        if (predictedCut_ < options_.minPredictedCut) {
            dropped_ = true;
            return;
        }
    }
    build(rest);
}

void GatherGuide::Build(uint64_t anchor, int probes) const {
    const double start = ThreadCpuSeconds();
    probes = std::clamp(probes, kMinProbes, kMaxProbes);
    const IrradianceLayer &anchors = layers_[level_];
    const IrradianceLayer &probe = layers_[probeLevel_];
    const float reach = layers_.radii()[probeLevel_];
    const float threshold = probe.header().normalThreshold;
    const Vec3 n = anchors[anchor].Normal();
    const Vec3 org = anchors[anchor].Position() + n * scene_.RayEpsilon();
    Vec3 t1, t2;
    OrthonormalBasis(n, &t1, &t2);
    Rng rng(MixBits(options_.seed ^ 0x6d67677569646531ull), anchor);
    uint64_t rays = 0;

    // One probe at (s, φ/2π) of the polar cosine map: the radiance it sees (the mean of R, G, B
    // of ρ E / π... up to the constant π, which the table normalises away) and where.
    struct Probe {
        Vec3 y;
        float l, cosTheta;
        int bin;
    };
    std::vector<Probe> found;
    found.reserve(size_t(probes));
    // The radiance a ray from o (normal no) along dir sees (0 for none) and where (*where).
    auto seen = [&](const Vec3 &o, const Vec3 &no, const Vec3 &dir, Vec3 *where) {
        RayHit hit;
        ++rays;
        if (!tracer_.Intersect(o, dir, 0.0f, INFINITY, &hit)) return 0.0f;
        const SurfacePoint y =
            MakeSurfacePoint(scene_, hit.triangle, hit.u, hit.v, dir, o + dir * hit.t);
        *where = y.p;
        // An emitter the gather rays count (direct light by MIS): its radiance, times π as
        // the reflected radiance below is.
        float emitted = 0;
        if (options_.emission && MaxComponent(y.emission) > 0) {
            emitted = kPi * (y.emission.x + y.emission.y + y.emission.z) / 3;
            if (options_.lights && options_.lightSamples > 0) {
                const float pLight =
                                options_.lights->EmitterPdfSolidAngle(hit.triangle, y.ng, dir, hit.t),
                            pGather = float(std::max(options_.gatherRays, 1)) *
                                      std::max(Dot(no, dir), 0.0f) / kPi;
                const float nLight = float(options_.lightSamples) * pLight;
                emitted = pGather >= nLight ? emitted * GatherMisWeight(nLight, pGather) : 0.0f;
            }
        }
        if (MaxComponent(y.albedo) <= 0)
            return emitted > 0 && std::isfinite(emitted) ? emitted : 0.0f;
        // The nearest estimate that faces the probe and lies on the hit's side.
        const int64_t e = probe.Nearest(y.p, reach, [&](const LayerEstimate &est) {
            return Dot(dir, DecodeOct16Unnormalized(est.normal)) < 0 &&
                   RelatedOct16(est.normal, y.ng, threshold);
        });
        const Rgb l = e < 0 ? Rgb(0, 0, 0) : y.albedo * probe[uint64_t(e)].Irradiance();
        const float v = (l.x + l.y + l.z) / 3 + emitted;
        return v > 0 && std::isfinite(v) ? v : 0.0f;
    };
    auto cast = [&](int bin, float s, float u) {
        const float phi = 2 * kPi * u;
        const float sinTheta = std::sqrt(std::min(s, 1.0f)),
                    cosTheta = std::sqrt(std::max(0.0f, 1 - s));
        const Vec3 dir =
            t1 * (sinTheta * std::cos(phi)) + t2 * (sinTheta * std::sin(phi)) + n * cosTheta;
        Vec3 y;
        const float v = seen(org, n, dir, &y);
        if (v > 0) found.push_back({y, v, std::max(cosTheta, kMinProbeCos), bin});
        return v;
    };
    auto binS = [](int bin, float xi) { return ((bin / kProbeCols) + xi) / kProbeRows; };
    auto binU = [](int bin, float xi) { return ((bin % kProbeCols) + xi) / kProbeCols; };

    // Pass 1: two probes per bin, one in each half along φ.
    double first[kProbeBins], total = 0;
    int perBin[kProbeBins];
    for (int b = 0; b < kProbeBins; ++b) {
        first[b] = 0;
        for (int h = 0; h < 2; ++h)
            first[b] += cast(b, binS(b, rng.Uniform()), binU(b, (h + rng.Uniform()) / 2));
        perBin[b] = 2;
        total += first[b];
    }
    // Pass 2: the rest in proportion to what pass 1 found in each bin (largest remainders, ties
    // to the lower bin), uniformly inside the bin.
    const int rest = probes - kMinProbes;
    if (total > 0 && rest > 0) {
        int extra[kProbeBins], given = 0;
        double frac[kProbeBins];
        for (int b = 0; b < kProbeBins; ++b) {
            const double share = rest * first[b] / total;
            extra[b] = int(share);
            frac[b] = share - extra[b];
            given += extra[b];
        }
        std::vector<int> order(kProbeBins);
        for (int b = 0; b < kProbeBins; ++b) order[b] = b;
        std::stable_sort(order.begin(), order.end(),
                         [&](int a, int b) { return frac[a] > frac[b]; });
        for (int i = 0; given < rest; ++i, ++given) ++extra[order[i % kProbeBins]];
        for (int b = 0; b < kProbeBins; ++b) {
            for (int j = 0; j < extra[b]; ++j) cast(b, binS(b, rng.Uniform()), binU(b, rng.Uniform()));
            perBin[b] += extra[b];
        }
    }
    // A probe of a bin with k probes covers 1/(B k) of the square: Ω = π / (B k cos θ), and
    // its record carries w = L Ω d². (Merging the probes of a cell into one record at their
    // centroid was tried: it cost a third more variance, the centroid of two surfaces being
    // neither.)
    std::vector<GuideRecord> &out = anchorRecords_[anchor];
    out.reserve(found.size());
    for (const Probe &p : found) {
        const Vec3 d = p.y - anchors[anchor].Position();
        const float omega = kPi / (float(kProbeBins) * float(perBin[p.bin]) * p.cosTheta);
        out.push_back({{p.y.x, p.y.y, p.y.z}, p.l * omega * Dot(d, d)});
    }
    anchorMix_[anchor] = options_.mix;
    if (options_.autoMix && !out.empty()) {
        // The points that will borrow these records: kMixPoints estimates of the probe layer
        // within the anchor's reach whose normals are related to its own, spread over its
        // disc (the layer's order is spatial), or the anchor itself when there is none.
        constexpr size_t kMixPoints = 4;
        std::vector<uint64_t> near;
        probe.ForEachWithin(anchors[anchor].Position(), layers_.radii()[level_],
                            [&](const LayerEstimate &e, uint64_t i) {
                                if (RelatedOct16(e.normal, n, anchors.header().normalThreshold))
                                    near.push_back(i);
                            });
        std::sort(near.begin(), near.end());
        std::vector<std::pair<Vec3, Vec3>> points;
        const size_t count = std::min(kMixPoints, near.size());
        for (size_t k = 0; k < count; ++k) {
            const LayerEstimate &e = probe[near[(2 * k + 1) * near.size() / (2 * count)]];
            points.push_back({e.Position(), e.Normal()});
        }
        if (points.empty()) points.push_back({anchors[anchor].Position(), n});
        const MixFit fit =
            FitMix(out, points, reach * reach, scene_.RayEpsilon(), options_.mix, rng,
                   [&](const Vec3 &o, const Vec3 &no, const Vec3 &dir) {
                       Vec3 y;
                       return seen(o, no, dir, &y);
                   });
        anchorMix_[anchor] = fit.alpha;
        anchorCut_[anchor] = fit.cut;
    }
    ++built_;
    records_ += out.size();
    probeRays_ += rays;
    buildNanos_ += uint64_t(std::max(0.0, ThreadCpuSeconds() - start) * 1e9);
}

double GatherGuide::MeanMix() const {
    double sum = 0;
    uint64_t n = 0;
    for (uint64_t a = 0; a < count_; ++a)
        if (anchorMix_[a] >= 0) {
            sum += anchorMix_[a];
            ++n;
        }
    return n ? sum / double(n) : double(options_.mix);
}

const std::vector<GuideRecord> &GatherGuide::AnchorRecords(uint64_t anchor) const {
    std::call_once(once_[anchor], [&] { Build(anchor, unplannedProbes_); });
    return anchorRecords_[anchor];
}

int64_t GatherGuide::Anchor(const Vec3 &p, const Vec3 &n) const {
    const IrradianceLayer &anchors = layers_[level_];
    const float threshold = anchors.header().normalThreshold;
    return anchors.Nearest(p, layers_.radii()[level_], [&](const LayerEstimate &e) {
        return RelatedOct16(e.normal, n, threshold);
    });
}

bool GatherGuide::Table(int64_t anchor, const Vec3 &p, const Vec3 &n, LocalGuide *out) const {
    if (anchor < 0) return false;
    const std::vector<GuideRecord> &records = AnchorRecords(uint64_t(anchor));
    if (records.empty()) return false;
    // α = 0 is cosine sampling (the same directions, weights and densities, bit for bit): no
    // table to build.
    const float mix = options_.autoMix ? anchorMix_[uint64_t(anchor)] : options_.mix;
    if (!(mix > 0)) return false;
    Vec3 t1, t2;
    OrthonormalBasis(n, &t1, &t2);
    const float r = layers_.radii()[probeLevel_];
    float mass[kGuideBins], blurred[kGuideBins];
    BinGuideRecords(records, p, n, t1, t2, r * r, mass);
    BlurTable(mass, blurred);
    if (!BuildGuideCdf(blurred, out->cdf)) return false;
    out->dist = GuideDistribution(out->cdf, n);
    out->mix = mix;
    return true;
}

bool GatherGuide::Find(const Vec3 &p, const Vec3 &n, LocalGuide *out) const {
    return Table(Anchor(p, n), p, n, out);
}

}  // namespace mg
