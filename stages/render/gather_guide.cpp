#include "stages/render/gather_guide.h"

#include <algorithm>
#include <ctime>

#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>
#include <cmath>
#include <string>

#include "stages/core/cli.h"
#include "stages/core/rng.h"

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
    arena.execute([&] {
        tbb::parallel_for(size_t(0), planned.size(), [&](size_t i) {
            EnableFlushToZero();
            const uint64_t a = planned[i];
            std::call_once(once_[a], [&] { Build(a, probes[i]); });
        });
    });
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
    auto cast = [&](int bin, float s, float u) {
        const float phi = 2 * kPi * u;
        const float sinTheta = std::sqrt(std::min(s, 1.0f)),
                    cosTheta = std::sqrt(std::max(0.0f, 1 - s));
        const Vec3 dir =
            t1 * (sinTheta * std::cos(phi)) + t2 * (sinTheta * std::sin(phi)) + n * cosTheta;
        RayHit hit;
        ++rays;
        if (!tracer_.Intersect(org, dir, 0.0f, INFINITY, &hit)) return 0.0f;
        const SurfacePoint y =
            MakeSurfacePoint(scene_, hit.triangle, hit.u, hit.v, dir, org + dir * hit.t);
        if (MaxComponent(y.albedo) <= 0) return 0.0f;
        // The nearest estimate that faces the probe and lies on the hit's side.
        const int64_t e = probe.Nearest(y.p, reach, [&](const LayerEstimate &est) {
            return Dot(dir, DecodeOct16Unnormalized(est.normal)) < 0 &&
                   RelatedOct16(est.normal, y.ng, threshold);
        });
        if (e < 0) return 0.0f;
        const Rgb l = y.albedo * probe[uint64_t(e)].Irradiance();
        const float v = (l.x + l.y + l.z) / 3;
        if (!(v > 0) || !std::isfinite(v)) return 0.0f;
        found.push_back({y.p, v, std::max(cosTheta, kMinProbeCos), bin});
        return v;
    };
    auto binS = [](int bin, float xi) { return ((bin / kGuideCols) + xi) / kGuideRows; };
    auto binU = [](int bin, float xi) { return ((bin % kGuideCols) + xi) / kGuideCols; };

    // Pass 1: two probes per bin, one in each half along φ.
    double first[kGuideBins], total = 0;
    int perBin[kGuideBins];
    for (int b = 0; b < kGuideBins; ++b) {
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
        int extra[kGuideBins], given = 0;
        double frac[kGuideBins];
        for (int b = 0; b < kGuideBins; ++b) {
            const double share = rest * first[b] / total;
            extra[b] = int(share);
            frac[b] = share - extra[b];
            given += extra[b];
        }
        std::vector<int> order(kGuideBins);
        for (int b = 0; b < kGuideBins; ++b) order[b] = b;
        std::stable_sort(order.begin(), order.end(),
                         [&](int a, int b) { return frac[a] > frac[b]; });
        for (int i = 0; given < rest; ++i, ++given) ++extra[order[i % kGuideBins]];
        for (int b = 0; b < kGuideBins; ++b) {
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
        const float omega = kPi / (float(kGuideBins) * float(perBin[p.bin]) * p.cosTheta);
        out.push_back({{p.y.x, p.y.y, p.y.z}, p.l * omega * Dot(d, d)});
    }
    ++built_;
    records_ += out.size();
    probeRays_ += rays;
    buildNanos_ += uint64_t(std::max(0.0, ThreadCpuSeconds() - start) * 1e9);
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
    // Each record as seen from p: mass L Ω_p cos θ_p = w cos θ_p / d_p² in the bin of its
    // direction. d_p² is floored at the probe layer's r² (the map's resolution there), so a
    // record next to p cannot take the whole table.
    Vec3 t1, t2;
    OrthonormalBasis(n, &t1, &t2);
    const float r = layers_.radii()[probeLevel_], minD2 = r * r;
    float mass[kGuideBins] = {};
    for (const GuideRecord &rec : records) {
        const Vec3 v = Vec3(rec.p[0], rec.p[1], rec.p[2]) - p;
        const float z = Dot(v, n);
        if (!(z > 0)) continue;
        const float d2 = Dot(v, v), d = std::sqrt(d2);
        // cos θ_p / d_p² = z / d³, with d_p² floored.
        mass[GuideBinOf(Dot(v, t1), Dot(v, t2), z)] += rec.w * (z / d) / std::max(d2, minD2);
    }
    // Each bin keeps 40 % of its mass and takes 60 % of its 8 neighbours' mean (φ wraps; rows
    // beyond the pole and the horizon do not exist): the probes leave gaps and spikes that a
    // proposal should not follow. Measured on cornell-box-spot (64², 4 spp, M = 64, footprint):
    // gather variance 1.05e-3 unblurred, 9.0e-4 / 8.5e-4 / 9.2e-4 / 1.10e-3 with 30 / 60 / 80 /
    // 100 % (cosine: 1.81e-3); with 256 probes per anchor 2.16e-3 unblurred, 1.01e-3 blurred.
    constexpr float kBlur = 0.6f;
    float blurred[kGuideBins];
    for (int r = 0; r < kGuideRows; ++r)
        for (int c = 0; c < kGuideCols; ++c) {
            float sum = 0;
            int n = 0;
            for (int dr = -1; dr <= 1; ++dr) {
                const int rr = r + dr;
                if (rr < 0 || rr >= kGuideRows) continue;
                for (int dc = -1; dc <= 1; ++dc) {
                    if (dr == 0 && dc == 0) continue;
                    sum += mass[rr * kGuideCols + (c + dc + kGuideCols) % kGuideCols];
                    ++n;
                }
            }
            blurred[r * kGuideCols + c] = (1 - kBlur) * mass[r * kGuideCols + c] + kBlur * sum / n;
        }
    if (!BuildGuideCdf(blurred, out->cdf)) return false;
    out->dist = GuideDistribution(out->cdf, n);
    return true;
}

bool GatherGuide::Find(const Vec3 &p, const Vec3 &n, LocalGuide *out) const {
    return Table(Anchor(p, n), p, n, out);
}

}  // namespace mg
