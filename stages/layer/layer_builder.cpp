#include "stages/layer/layer_builder.h"

#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <stdexcept>

#include "stages/core/stats.h"
#include "stages/layer/layer0_common.h"
#include "stages/layer/morton_point_grid.h"

namespace mg {

namespace {


// Smallest grid level whose cell is at least `r`, given a fine cell size.
int LevelFor(float fineCell, float r) {
    int level = 0;
    while (fineCell * float(1u << level) < r && level < 20) ++level;
    return level;
}

}  // namespace

namespace layer0 {

Grid MakeGrid(const PhotonExtent &extent, float radius0, const LayerOptions &options,
              double sampleArea) {
    const Bounds3 &bounds = extent.bounds;
    Grid g;
    g.estimate = options.estimate;
    g.sampleArea = sampleArea;
    g.sheetTolerance = options.estimate == LayerEstimateKind::kArea ? kSheetTolerance * radius0
                                                                     : INFINITY;
    g.spacing = radius0 * options.SpacingFractionFor(0);
    g.radius0 = radius0;
    g.thr = options.normalThreshold;
    g.edgeCorrection = options.edgeCorrection;
    if (options.estimate == LayerEstimateKind::kArea && options.adaptiveConfidence > 0) {
        g.confidence = options.adaptiveConfidence;
        for (int i = 0; i < kInnerDiscs; ++i) {
            const float r = radius0 / float(2 << i);  // r_0 / 2, r_0 / 4
            g.innerRadius2[i] = r * r;
        }
    }
    g.origin = bounds.Empty() ? Vec3() : bounds.lower;
    g.fine = std::max(g.spacing, radius0 * 1e-3f);
    // Keep the grid within 2^21 cells per axis.
    g.fine = std::max(g.fine, MaxComponent(bounds.Diagonal()) / float(1u << 20));
    g.pruneLevel = LevelFor(g.fine, g.spacing);
    g.gatherLevel = LevelFor(g.fine, radius0);
    // Cell coordinates (p - origin) / cell and query bounds (p +- r - origin) / cell are each off
    // by a few float ulps of the largest coordinate, the distance test by a few ulps of r_0;
    // 2^-18 of their sum is far above either.
    float maxAbs = 0;
    for (int a = 0; a < 3; ++a)
        maxAbs = std::max({maxAbs, std::abs(bounds.lower[a]), std::abs(bounds.upper[a])});
    if (bounds.Empty()) maxAbs = 0;
    g.gatherQuery = radius0 + (maxAbs + MaxComponent(bounds.Diagonal()) + radius0) * 0x1p-18f;
    // Units: a term is at most 2^(62 - countBits) units, so count terms sum below 2^62.
    int countBits = 1;
    while (countBits < 63 && (uint64_t(1) << countBits) <= extent.count) ++countBits;
    int powerExp = 0, radiusExp = 0;
    std::frexp(double(extent.maxPower), &powerExp);  // maxPower <= 2^powerExp
    std::frexp(double(radius0), &radiusExp);         // |in-plane offset| <= r_0 (1 + eps) < 2^(radiusExp + 1)
    g.powerUnit = std::ldexp(1.0, powerExp + countBits - 62);
    g.offsetUnit = std::ldexp(1.0, radiusExp + 1 + countBits - 62);
    return g;
}

namespace {
template <typename Record, bool kFull>
void SortRecords(const std::vector<Record> &in, const Grid &grid, SortedPhotons *out,
                 PassProgress *progress) {
    // Spatially coherent, deterministic visiting order: Morton order of a fine grid, input
    // order within a cell. Progress: kSortUnits per record.
    out->positions.resize(in.size());
    for (size_t i = 0; i < in.size(); ++i) out->positions[i] = in[i].position;
    std::vector<uint32_t> order = out->index.Build(
        out->positions, grid.origin, grid.fine, [&](uint64_t k) {
            if (progress) progress->Add(k * kSortIndexUnits);
        });
    out->normals.resize(in.size());
    if constexpr (kFull) {
        out->dirs.resize(in.size());
        out->power.resize(in.size());
    }
    for (size_t b = 0; b < order.size(); b += kVisitSlice) {
        const size_t e = std::min(order.size(), b + kVisitSlice);
        for (size_t i = b; i < e; ++i) {
            const Record &p = in[order[i]];
            out->positions[i] = p.position;
            out->normals[i] = p.normal;
            if constexpr (kFull) {
                out->dirs[i] = p.direction;
                out->power[i] = p.power;
            }
        }
        if (progress) progress->Add((e - b) * (kSortUnits - kSortIndexUnits));
    }
}
}  // namespace

void SortPhotons(const std::vector<Photon> &in, const Grid &grid, SortedPhotons *out,
                 PassProgress *progress) {
    SortRecords<Photon, true>(in, grid, out, progress);
}

void SortPrunePoints(const std::vector<PrunePoint> &in, const Grid &grid, SortedPhotons *out,
                     PassProgress *progress) {
    SortRecords<PrunePoint, false>(in, grid, out, progress);
}

void MarkAround(const SortedPhotons &set, const Grid &grid, uint32_t site,
                std::vector<uint8_t> *marked) {
    // A one-candidate PruneLoop on an already marked site: only its marking runs.
    std::vector<uint32_t> ignored;
    uint8_t wasMarked = (*marked)[site];
    (*marked)[site] = 0;
    VisitRange(set, grid, site, site + 1, marked, &ignored);
    (*marked)[site] = std::max<uint8_t>(wasMarked, 1);
}

void VisitRange(const SortedPhotons &set, const Grid &grid, size_t begin, size_t end,
                std::vector<uint8_t> *marked, std::vector<uint32_t> *sites) {
    PruneLoop(set.positions, set.normals, grid.spacing, grid.thr, begin, end, marked, sites,
              [&](uint32_t i, auto &&f) {
                  set.index.ForEachCandidate(set.positions[i], grid.spacing, grid.pruneLevel, f);
              });
}

void VisitRange(const SortedPhotons &set, const Grid &grid, size_t begin, size_t end,
                std::vector<uint8_t> *marked, std::vector<uint32_t> *sites,
                PassProgress &progress) {
    for (size_t b = begin; b < end; b += kVisitSlice) {
        const size_t e = std::min(end, b + kVisitSlice);
        VisitRange(set, grid, b, e, marked, sites);
        progress.Add(e - b);
    }
}

FixedPower ToFixed(const Grid &g, const Rgb &power) {
    const double toPower = 1.0 / g.powerUnit;  // a power of two: exact
    FixedPower f;
    for (int a = 0; a < 3; ++a) f.c[a] = std::llrint(double(power[a]) * toPower);
    return f;
}

void AddPhoton(const Grid &g, const Vec3 &photon, const FixedPower &power, const Vec3 &x,
               const Vec3 &n, SiteSums *sums) {
    for (int a = 0; a < 3; ++a) sums->power[a] += power.c[a];
    ++sums->count;
    if (g.Adaptive()) {
        const float d2 = LengthSquared(photon - x);
        for (int i = 0; i < kInnerDiscs && d2 <= g.innerRadius2[i]; ++i) {
            for (int a = 0; a < 3; ++a) sums->innerPower[i][a] += power.c[a];
            ++sums->innerCount[i];
        }
    }
    if (!g.edgeCorrection) return;
    // In-plane offset: a full disc of any smooth density has its centroid near x; a disc cut by
    // an edge has it pushed away from the missing part.
    const Vec3d nd(n), d = Vec3d(photon) - Vec3d(x), inPlane = d - nd * Dot(d, nd);
    const double toOffset = 1.0 / g.offsetUnit;
    for (int a = 0; a < 3; ++a) sums->offset[a] += std::llrint(inPlane[a] * toOffset);
}

Vec3d MissingSide(const Grid &g, const SiteSums &sums) {
    if (sums.count == 0) return Vec3d();
    Vec3d c;
    for (int a = 0; a < 3; ++a) c[a] = double(sums.offset[a]) * g.offsetUnit / double(sums.count);
    const double cl = Length(c);
    if (!(cl >= 1e-3 * double(g.radius0))) return Vec3d();
    return c * (-1.0 / cl);
}

double CoveredFraction(const Vec3d &u, double maxExtent, float radius0) {
    if (u.x == 0 && u.y == 0 && u.z == 0) return 1;
    // The photons' extent toward the missing side: ~1 for a full disc whatever the gradient
    // (a centroid alone would read a gradient as an edge), ~h / r_0 for an edge at distance h.
    const double t = std::clamp(maxExtent / double(radius0), -1.0, 1.0);
    // Disc minus the circular segment beyond distance t (unit radius), over the disc.
    const double f = (kPiD - std::acos(t) + t * std::sqrt(1 - t * t)) / kPiD;
    return std::max(f, 0.25);
}

int ChooseDisc(const Grid &g, const SiteSums &sums, uint32_t acceptedSamples,
               const uint32_t *innerAccepted) {
    if (!innerAccepted || !g.Adaptive()) return kInnerDiscs;
    // Where the irradiance is even across a disc of N photons, power P and M samples, an inner
    // disc of m samples holds n ~ Binomial(N, q) of the photons, q its true share of the area,
    // which m / M measures with a relative variance of v (1 - q) / m (v: the samples' count
    // variance against a binomial one's): n - N m / M has variance N q (1 - q) (1 + v N q / m).
    // The test weighs power, in units of the outer disc's mean photon (p = P / N: then a
    // bright side of heavier photons counts too), so n is the inner power / p. An inner disc
    // further than `confidence` standard deviations from its share sees a change of the
    // irradiance inside the outer one (the edge of a spot or of a shadow): the radius halves
    // and the test repeats inside. The spread comes from the outer disc's share, not from n,
    // so a low and a high inner disc are taken alike and an even field is not biased. A disc
    // of fewer than kMinSamples samples is too small to weigh.
    constexpr uint32_t kMinSamples = 16;
    // mg-emit places samples as a low-discrepancy (R2) sequence per triangle, whose count in a
    // disc varies far less than a binomial one: 0.045 (r_0 / 2) and 0.056 (r_0 / 4) of the
    // binomial variance on a plane (3 000 random discs); 0.1 leaves room for triangle seams.
    // With the full binomial variance the test saw only the dim side of an edge (the bright
    // side's few-% change hid in the sample noise): the living room's map lost 0.6 %.
    constexpr double kSampleCountVariance = 0.1;
    auto total = [](const int64_t *p) { return double(p[0]) + double(p[1]) + double(p[2]); };
    int chosen = kInnerDiscs;
    uint64_t outerCount = sums.count;
    double outerPower = total(sums.power);
    uint32_t outerSamples = acceptedSamples;
    for (int d = 0; d < kInnerDiscs; ++d) {  // r_0 / 2, then r_0 / 4
        const uint32_t m = innerAccepted[d];
        if (m < kMinSamples || m >= outerSamples || outerCount == 0 || !(outerPower > 0)) break;
        const double photon = outerPower / double(outerCount),
                     n = total(sums.innerPower[d]) / photon,
                     share = double(m) / double(outerSamples),
                     expected = double(outerCount) * share,
                     sd = std::sqrt(expected * (1 - share) * (1 + kSampleCountVariance * expected / double(m)));
        if (!(std::fabs(n - expected) > double(g.confidence) * sd)) break;
        chosen = d;
        outerCount = sums.innerCount[d];
        outerPower = total(sums.innerPower[d]);
        outerSamples = m;
    }
    return chosen;
}

LayerEstimate FinishEstimate(const Grid &g, const Vec3 &x, const Vec3 &n, const SiteSums &sums,
                             double maxExtent, uint32_t acceptedSamples, uint32_t cellSamples,
                             const uint32_t *innerAccepted) {
    const double disc = kPiD * double(g.radius0) * g.radius0;
    double divisor = disc, area = disc;
    const int64_t *power = sums.power;
    if (g.estimate == LayerEstimateKind::kArea) {
        const int d = ChooseDisc(g, sums, acceptedSamples, innerAccepted);
        if (d < kInnerDiscs) {
            power = sums.innerPower[d];
            acceptedSamples = innerAccepted[d];
        }
        divisor = acceptedSamples > 0 ? double(acceptedSamples) * g.sampleArea
                                      : std::min(g.sampleArea, disc);
        area = double(cellSamples) * g.sampleArea;
    } else if (g.edgeCorrection) {
        divisor *= CoveredFraction(MissingSide(g, sums), maxExtent, g.radius0);
    }
    const double scale = g.powerUnit / divisor;
    LayerEstimate e;
    for (int a = 0; a < 3; ++a) {
        e.position[a] = x[a];
        e.irradiance[a] = float(double(power[a]) * scale);
    }
    EncodeOct16(n, e.normal);
    e.area = float(area);
    return e;
}

uint64_t SumSites(const SortedPhotons &set, const Grid &grid, const std::vector<uint32_t> &sites,
                  SiteSums *sumsOut, double *maxExtentOut, tbb::task_arena &arena,
                  PassProgress &progress) {
    std::atomic<uint64_t> contributors{0};
    const auto &positions = set.positions, &normals = set.normals, &dirs = set.dirs;
    const auto &power = set.power;
    const bool correct = grid.edgeCorrection;
    // Progress counts the candidates each site visits (CountSiteCandidates): sites in bright
    // regions cost many times the mean.
    // The accepted photons of the current site, for the edge correction's second pass (no second
    // spatial query).
    tbb::enumerable_thread_specific<std::vector<uint32_t>> acceptedPerThread;
    arena.execute([&] {
        tbb::parallel_for(tbb::blocked_range<size_t>(0, sites.size(), 256), [&](auto range) {
            uint64_t localCount = 0, visited = 0;
            std::vector<uint32_t> &accepted = acceptedPerThread.local();
            for (size_t s = range.begin(); s != range.end(); ++s) {
                const uint32_t i = sites[s];
                const Vec3 x = positions[i], n = normals[i];
                SiteSums sums;
                accepted.clear();
                set.index.ForEachCandidate(x, grid.gatherQuery, grid.gatherLevel, [&](uint32_t j) {
                    ++visited;
                    if (!Contributes(grid, positions[j], normals[j], dirs[j], x, n)) return;
                    AddPhoton(grid, positions[j], ToFixed(grid, power[j]), x, n, &sums);
                    if (correct) accepted.push_back(j);
                });
                double maxExtent = -1;
                if (correct) {
                    const Vec3d u = MissingSide(grid, sums);
                    for (uint32_t j : accepted)
                        maxExtent = std::max(maxExtent, ExtentToward(positions[j], x, u));
                }
                sumsOut[s] = sums;
                maxExtentOut[s] = maxExtent;
                localCount += sums.count;
            }
            contributors += localCount;
            progress.Add(visited);
        });
    });
    return contributors;
}

uint64_t CountSiteCandidates(const SortedPhotons &set, const Grid &grid,
                             const std::vector<uint32_t> &sites, tbb::task_arena &arena) {
    std::atomic<uint64_t> total{0};
    arena.execute([&] {
        tbb::parallel_for(tbb::blocked_range<size_t>(0, sites.size(), 1024), [&](auto range) {
            uint64_t local = 0;
            for (size_t s = range.begin(); s != range.end(); ++s)
                local += set.index.CountCandidates(set.positions[sites[s]], grid.gatherQuery,
                                                   grid.gatherLevel);
            total += local;
        });
    });
    return total;
}

SiteIndex::SiteIndex(const Grid &grid, const std::vector<Vec3> &positions,
                     const std::vector<Vec3> &normals)
    : grid_(grid) {
    order_ = index_.Build(positions, grid.origin, grid.fine * float(1u << grid.gatherLevel));
    x_.resize(order_.size());
    n_.resize(order_.size());
    for (size_t k = 0; k < order_.size(); ++k) {
        x_[k] = positions[order_[k]];
        n_[k] = normals[order_[k]];
    }
}

void SiteIndex::AddSample(const SurfaceSample &s, SampleCounts *counts) const {
    float bestD2 = INFINITY;
    uint32_t best = UINT32_MAX;
    index_.ForEachCandidate(s.position, grid_.gatherQuery, 0, [&](uint32_t k) {
        float d2;
        if (!SampleAccepted(grid_, s, x_[k], n_[k], &d2)) return;
        const uint32_t j = order_[k];
        ++counts->accepted[j];
        if (!counts->innerAccepted[0].empty())
            for (int i = 0; i < kInnerDiscs && d2 <= grid_.innerRadius2[i]; ++i)
                ++counts->innerAccepted[i][j];
        if (d2 < bestD2 || (d2 == bestD2 && j < best)) bestD2 = d2, best = j;
    });
    if (best == UINT32_MAX) {
        ++counts->unassigned;
    } else {
        ++counts->cell[best];
    }
}

SampleCounts CountSamples(const SiteIndex &index, const std::vector<SurfaceSample> &samples,
                          tbb::task_arena &arena, PassProgress &progress) {
    const bool inner = index.grid().Adaptive();
    tbb::enumerable_thread_specific<SampleCounts> partial(
        [&] { return SampleCounts(index.size(), inner); });
    arena.execute([&] {
        tbb::parallel_for(tbb::blocked_range<size_t>(0, samples.size(), 4096), [&](auto range) {
            SampleCounts &local = partial.local();
            for (size_t i = range.begin(); i != range.end(); ++i) index.AddSample(samples[i], &local);
            progress.Add(range.size());
        });
    });
    SampleCounts total(index.size(), inner);
    for (const SampleCounts &local : partial) total.Add(local);
    return total;
}

std::vector<LayerEstimate> FinishSites(const Grid &grid, const std::vector<Vec3> &positions,
                                       const std::vector<Vec3> &normals,
                                       const std::vector<SiteSums> &sums,
                                       const std::vector<double> &maxExtent,
                                       const SampleCounts &counts, uint64_t samples,
                                       LayerBuildStats *stats) {
    const bool area = grid.estimate == LayerEstimateKind::kArea;
    std::vector<LayerEstimate> out(positions.size());
    uint64_t accepted = 0, without = 0;
    for (size_t j = 0; j < out.size(); ++j) {
        const uint32_t a = area ? counts.accepted[j] : 0, c = area ? counts.cell[j] : 0;
        uint32_t inner[kInnerDiscs];
        const bool adaptive = area && !counts.innerAccepted[0].empty();
        for (int i = 0; adaptive && i < kInnerDiscs; ++i) inner[i] = counts.innerAccepted[i][j];
        out[j] = FinishEstimate(grid, positions[j], normals[j], sums[j], maxExtent[j], a, c,
                                adaptive ? inner : nullptr);
        accepted += a;
        without += area && a == 0;
    }
    if (stats && area) {
        stats->samples = samples;
        stats->sitesWithoutArea = without;
        stats->unassignedSamples = counts.unassigned;
        stats->meanAcceptedSamples = out.empty() ? 0 : double(accepted) / double(out.size());
    }
    return out;
}

}  // namespace layer0

LayerHeader Layer0Header(const PhotonHeader &photons, const PhotonTrailer &trailer,
                         float radius0, const LayerOptions &options) {
    LayerHeader h;
    const float diagonal = Length(photons.sceneBounds.Diagonal());
    h.level = 0;
    h.radius = radius0 > 0 ? radius0 : DefaultRadius0(diagonal, photons.emittedCount);
    h.sceneHash = photons.sceneHash;
    h.parentHash = trailer.contentHash;
    h.origin = photons.origin;
    h.sceneDiagonal = diagonal;
    h.radius0 = h.radius;
    h.factor = options.factor;
    h.spacingFraction = options.SpacingFractionFor(0);
    h.normalThreshold = options.normalThreshold;
    h.emittedPhotons = photons.emittedCount;
    h.estimate = options.estimate;
    return h;
}

LayerHeader NextLayerHeader(const LayerHeader &parent, const LayerOptions &options) {
    LayerHeader h = parent;
    h.level = parent.level + 1;
    h.radius = NextLayerRadius(parent.radius, options.factor);
    h.parentHash = parent.contentHash;
    h.factor = options.factor;
    h.normalThreshold = options.normalThreshold;
    h.spacingFraction = options.SpacingFractionFor(h.level);
    return h;
}

std::vector<LayerEstimate> BuildLayer0(const std::vector<Photon> &input, const SampleSet &samples,
                                       float radius0, const LayerOptions &options,
                                       LayerBuildStats *stats, PassProgress *progressOrNull) {
    PassProgress quiet("", true);
    PassProgress &progress = progressOrNull ? *progressOrNull : quiet;
    const bool area = options.estimate == LayerEstimateKind::kArea;
    if (area && !(samples.area > 0))
        throw std::invalid_argument("the area estimate needs surface samples (mg-emit writes them; "
                                    "--estimate paper does without)");
    if (area && options.edgeCorrection)
        throw std::invalid_argument("the edge correction applies to the paper estimate only");
    double t0 = NowSeconds();
    const uint64_t n = input.size();
    // Sorting: the extent (one unit per photon), then the Morton order and the reordered arrays
    // (layer0::kSortUnits per photon).
    progress.Begin("sorting", n * (1 + layer0::kSortUnits));
    layer0::PhotonExtent extent;
    for (size_t b = 0; b < n; b += layer0::kVisitSlice) {
        const size_t e = std::min<size_t>(n, b + layer0::kVisitSlice);
        for (size_t i = b; i < e; ++i) extent.Add(input[i]);
        progress.Add(e - b);
    }
    const layer0::Grid grid = layer0::MakeGrid(extent, radius0, options, samples.area);
    layer0::SortedPhotons set;
    layer0::SortPhotons(input, grid, &set, &progress);
    progress.Begin("pruning", n);
    std::vector<uint8_t> marked(set.size(), 0);
    std::vector<uint32_t> sites;
    layer0::VisitRange(set, grid, 0, set.size(), &marked, &sites, progress);
    double t1 = NowSeconds();

    tbb::task_arena arena(options.threads > 0 ? options.threads : tbb::task_arena::automatic);
    progress.Begin("estimates", layer0::CountSiteCandidates(set, grid, sites, arena));
    std::vector<layer0::SiteSums> sums(sites.size());
    std::vector<double> maxExtent(sites.size(), -1);
    const uint64_t contributors =
        layer0::SumSites(set, grid, sites, sums.data(), maxExtent.data(), arena, progress);
    std::vector<Vec3> positions(sites.size()), normals(sites.size());
    for (size_t s = 0; s < sites.size(); ++s) {
        positions[s] = set.positions[sites[s]];
        normals[s] = set.normals[sites[s]];
    }
    layer0::SampleCounts counts(sites.size());
    if (area) {
        progress.Begin("areas", samples.samples.size());
        counts = layer0::CountSamples(layer0::SiteIndex(grid, positions, normals), samples.samples,
                                      arena, progress);
    }
    std::vector<LayerEstimate> out = layer0::FinishSites(
        grid, positions, normals, sums, maxExtent, counts, samples.samples.size(), stats);
    if (stats)
        stats->SetTotals(input.size(), sites.size(), contributors, t1 - t0, NowSeconds() - t1);
    return out;
}

bool NextLayerIsCopy(const IrradianceLayer &parent, const LayerOptions &options) {
    const float radius = NextLayerRadius(parent.header().radius, options.factor);
    const float reach =
        radius * std::max(1.0f, options.SpacingFractionFor(parent.header().level + 1));
    for (uint64_t i = 0; i < parent.size(); ++i) {
        const Vec3 x = parent[i].Position(), nx = parent[i].Normal();
        bool related = false;
        parent.ForEachWithin(x, reach, [&](const LayerEstimate &e, uint64_t j) {
            if (!related && j != i && Dot(e.Normal(), nx) >= options.normalThreshold)
                related = true;
        });
        if (related) return false;
    }
    return true;
}

std::vector<LayerEstimate> BuildNextLayer(const IrradianceLayer &parent, float radius,
                                          const LayerOptions &options, LayerBuildStats *stats,
                                          PassProgress *progressOrNull) {
    PassProgress quiet("", true);
    PassProgress &progress = progressOrNull ? *progressOrNull : quiet;
    const float spacing = radius * options.SpacingFractionFor(parent.header().level + 1);
    const float thr = options.normalThreshold;
    const float parentRadius = parent.header().radius;
    const bool byArea = parent.header().estimate == LayerEstimateKind::kArea;
    double t0 = NowSeconds();
    const uint64_t n = parent.size();
    // The parent is already in a spatially coherent (cell Morton) order: visit it as stored.
    std::vector<Vec3> positions(n), normals(n);
    for (uint64_t i = 0; i < n; ++i) {
        positions[i] = parent[i].Position();
        normals[i] = parent[i].Normal();
    }
    // PruneSites in slices, each reported.
    progress.Begin("pruning", n);
    std::vector<uint8_t> marked(n, 0);
    std::vector<uint32_t> sites;
    for (uint64_t b = 0; b < n; b += layer0::kVisitSlice) {
        const uint64_t e = std::min<uint64_t>(n, b + layer0::kVisitSlice);
        PruneLoop(positions, normals, spacing, thr, b, e, &marked, &sites, [&](uint32_t i, auto &&f) {
            parent.ForEachWithin(positions[i], spacing,
                                 [&](const LayerEstimate &, uint64_t j) { f(uint32_t(j)); });
        });
        progress.Add(e - b);
    }
    double t1 = NowSeconds();

    // Values: the mean of the parent estimates entirely inside the new disc, with related
    // normals (the site itself always counts), weighted by their areas for the area estimate.
    progress.Begin("estimates", sites.size());
    std::vector<LayerEstimate> out(sites.size());
    std::atomic<uint64_t> contributors{0}, zeroArea{0};
    tbb::task_arena arena(options.threads > 0 ? options.threads : tbb::task_arena::automatic);
    arena.execute([&] {
        tbb::parallel_for(tbb::blocked_range<size_t>(0, sites.size(), 256), [&](auto range) {
            uint64_t localCount = 0, localZero = 0;
            for (size_t s = range.begin(); s != range.end(); ++s) {
                uint32_t i = sites[s];
                const Vec3 x = positions[i], nx = normals[i];
                Vec3d sum, weighted;
                double weight = 0;
                uint64_t count = 0;
                parent.ForEachWithin(x, radius, [&](const LayerEstimate &e, uint64_t j) {
                    float d = Length(positions[j] - x);
                    if (d + parentRadius > radius && j != i) return;
                    if (Dot(normals[j], nx) < thr) return;
                    sum += Vec3d(e.Irradiance());
                    weighted += Vec3d(e.Irradiance()) * double(e.area);
                    weight += double(e.area);
                    ++count;
                });
                LayerEstimate &e = out[s];
                e = parent[i];
                const bool weigh = byArea && weight > 0;
                localZero += byArea && !weigh;
                const Vec3d mean = weigh ? weighted / weight
                                         : sum / double(std::max<uint64_t>(count, 1));
                for (int a = 0; a < 3; ++a) e.irradiance[a] = float(mean[a]);
                e.area = float(kPiD * double(radius) * radius);  // the paper's: its disc
                localCount += count;
            }
            contributors += localCount;
            zeroArea += localZero;
            progress.Add(range.size());
        });
    });

    // Areas: each parent's area goes to its nearest related site (ties: the earlier site).
    // Pruning marked every parent from a related site within the spacing, so one is in reach.
    uint64_t unassigned = 0;
    if (byArea) {
        progress.Begin("areas", n);
        Vec3 origin = positions.empty() ? Vec3() : parent.header().bounds.lower;
        const float extent = positions.empty() ? 0 : MaxComponent(parent.header().bounds.Diagonal());
        float maxAbs = 0;
        for (int a = 0; a < 3; ++a)
            maxAbs = std::max({maxAbs, std::abs(parent.header().bounds.lower[a]),
                               std::abs(parent.header().bounds.upper[a])});
        // Query reach: the spacing plus a margin above any float rounding of a cell coordinate.
        const float reach = spacing + (maxAbs + extent + spacing) * 0x1p-18f;
        const float cell = std::max({spacing, radius * 1e-3f, extent / float(1u << 20)});
        std::vector<Vec3> sitePositions(sites.size());
        for (size_t s = 0; s < sites.size(); ++s) sitePositions[s] = positions[sites[s]];
        MortonPointGrid index;
        const std::vector<uint32_t> order = index.Build(sitePositions, origin, cell);
        std::vector<uint32_t> owner(n, UINT32_MAX);
        arena.execute([&] {
            tbb::parallel_for(tbb::blocked_range<uint64_t>(0, n, 1024), [&](auto range) {
                for (uint64_t j = range.begin(); j != range.end(); ++j) {
                    float bestD2 = INFINITY;
                    uint32_t best = UINT32_MAX;
                    index.ForEachCandidate(positions[j], reach, 0, [&](uint32_t k) {
                        const uint32_t s = order[k];
                        const float d2 = LengthSquared(positions[j] - sitePositions[s]);
                        if (d2 > spacing * spacing || Dot(normals[j], normals[sites[s]]) < thr)
                            return;
                        if (d2 < bestD2 || (d2 == bestD2 && s < best)) bestD2 = d2, best = s;
                    });
                    owner[j] = best;
                }
                progress.Add(range.size());
            });
        });
        std::vector<double> area(sites.size(), 0);
        for (uint64_t j = 0; j < n; ++j) {
            if (owner[j] == UINT32_MAX) {
                ++unassigned;
                continue;
            }
            area[owner[j]] += double(parent[j].area);
        }
        for (size_t s = 0; s < sites.size(); ++s) out[s].area = float(area[s]);
    }
    if (stats) {
        stats->SetTotals(n, sites.size(), contributors, t1 - t0, NowSeconds() - t1);
        stats->unassignedParents = unassigned;
        stats->zeroAreaSites = zeroArea;
    }
    return out;
}

}  // namespace mg
