#include "stages/layer/layer_builder.h"

#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <atomic>
#include <cmath>

#include "stages/core/stats.h"
#include "stages/layer/layer0_common.h"
#include "stages/layer/morton_point_grid.h"

namespace mg {

namespace {

// The pruning loop of ALGORITHM.md §2, shared by PruneSites and layer 0. Sequential by nature:
// whether a candidate is a site depends on every earlier site.
template <typename Neighbours>
void PruneLoop(const std::vector<Vec3> &positions, const std::vector<Vec3> &normals, float spacing,
               float normalThreshold, size_t begin, size_t end, std::vector<uint8_t> *marked,
               std::vector<uint32_t> *sites, Neighbours &&neighbours) {
    const float s2 = spacing * spacing;
    std::vector<uint8_t> &m = *marked;
    for (size_t i = begin; i < end; ++i) {
        if (m[i]) continue;
        sites->push_back(uint32_t(i));
        m[i] = 1;
        const Vec3 p = positions[i], n = normals[i];
        neighbours(uint32_t(i), [&](uint32_t j) {
            if (m[j]) return;
            if (LengthSquared(positions[j] - p) <= s2 && Dot(normals[j], n) >= normalThreshold)
                m[j] = 1;
        });
    }
}

// Smallest grid level whose cell is at least `r`, given a fine cell size.
int LevelFor(float fineCell, float r) {
    int level = 0;
    while (fineCell * float(1u << level) < r && level < 20) ++level;
    return level;
}

}  // namespace

std::vector<uint32_t> PruneSites(
    const std::vector<Vec3> &positions, const std::vector<Vec3> &normals, float spacing,
    float normalThreshold,
    const std::function<void(uint32_t, const std::function<void(uint32_t)> &)> &neighbours) {
    std::vector<uint8_t> marked(positions.size(), 0);
    std::vector<uint32_t> sites;
    PruneLoop(positions, normals, spacing, normalThreshold, 0, positions.size(), &marked, &sites,
              [&](uint32_t i, const std::function<void(uint32_t)> &f) { neighbours(i, f); });
    return sites;
}

namespace layer0 {

Grid MakeGrid(const Bounds3 &bounds, float radius0, const LayerOptions &options) {
    Grid g;
    g.spacing = radius0 * (options.spacing >= 0 ? options.spacing : kDefaultSpacing0);
    g.radius0 = radius0;
    g.thr = options.normalThreshold;
    g.edgeCorrection = options.edgeCorrection;
    g.origin = bounds.Empty() ? Vec3() : bounds.lower;
    g.fine = std::max(g.spacing, radius0 * 1e-3f);
    // Keep the grid within 2^21 cells per axis.
    g.fine = std::max(g.fine, MaxComponent(bounds.Diagonal()) / float(1u << 20));
    g.pruneLevel = LevelFor(g.fine, g.spacing);
    g.gatherLevel = LevelFor(g.fine, radius0);
    return g;
}

std::vector<uint32_t> SortPhotons(const std::vector<Photon> &in, const Grid &grid,
                                  SortedPhotons *out) {
    // Spatially coherent, deterministic visiting order: Morton order of a fine grid, input
    // order within a cell.
    out->positions.resize(in.size());
    for (size_t i = 0; i < in.size(); ++i) out->positions[i] = in[i].position;
    std::vector<uint32_t> order = out->index.Build(out->positions, grid.origin, grid.fine);
    out->normals.resize(in.size());
    out->dirs.resize(in.size());
    out->power.resize(in.size());
    for (size_t i = 0; i < order.size(); ++i) {
        const Photon &p = in[order[i]];
        out->positions[i] = p.position;
        out->normals[i] = p.normal;
        out->dirs[i] = p.direction;
        out->power[i] = p.power;
    }
    return order;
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

double CoveredFraction(const Vec3 *positions, const uint32_t *accepted, size_t count, const Vec3 &x,
                       const Vec3 &n, float radius0) {
    if (count == 0) return 1;
    // In-plane centroid of the offsets: a full disc of any smooth density has it near x; a disc
    // cut by an edge has it pushed away from the missing part.
    const Vec3d nd(n);
    Vec3d c;
    for (size_t k = 0; k < count; ++k) {
        Vec3d d = Vec3d(positions[accepted[k]]) - Vec3d(x);
        c += d - nd * Dot(d, nd);
    }
    c = c * (1.0 / double(count));
    const double cl = Length(c);
    if (!(cl >= 1e-3 * double(radius0))) return 1;
    // The photons' extent toward the missing side: ~1 for a full disc whatever the gradient
    // (a centroid alone would read a gradient as an edge), ~h / r_0 for an edge at distance h.
    const Vec3d u = c * (-1.0 / cl);
    double t = -1;
    for (size_t k = 0; k < count; ++k)
        t = std::max(t, Dot(Vec3d(positions[accepted[k]]) - Vec3d(x), u));
    t = std::clamp(t / double(radius0), -1.0, 1.0);
    // Disc minus the circular segment beyond distance t (unit radius), over the disc.
    const double f = (kPiD - std::acos(t) + t * std::sqrt(1 - t * t)) / kPiD;
    return std::max(f, 0.25);
}

uint64_t EstimateSites(const SortedPhotons &set, const Grid &grid,
                       const std::vector<uint32_t> &sites, LayerEstimate *out,
                       tbb::task_arena &arena, const ProgressFn &progress) {
    // Christensen's estimate at each site: photons within r_0, related normal, front side.
    std::atomic<uint64_t> contributors{0};
    const float radius0 = grid.radius0, thr = grid.thr, r2 = radius0 * radius0;
    const double norm = 1.0 / (kPiD * double(radius0) * radius0);
    const auto &positions = set.positions, &normals = set.normals, &dirs = set.dirs;
    const auto &power = set.power;
    const bool correct = grid.edgeCorrection;
    // The accepted photons of the current site, for the edge correction's second pass (no second
    // spatial query). Each site's result depends on its own photons only, in query order, so it
    // is the same for any thread count.
    tbb::enumerable_thread_specific<std::vector<uint32_t>> acceptedPerThread;
    arena.execute([&] {
        tbb::parallel_for(tbb::blocked_range<size_t>(0, sites.size(), 256), [&](auto range) {
            uint64_t localCount = 0;
            std::vector<uint32_t> &accepted = acceptedPerThread.local();
            for (size_t s = range.begin(); s != range.end(); ++s) {
                uint32_t i = sites[s];
                const Vec3 x = positions[i], n = normals[i];
                Vec3d sum;
                accepted.clear();
                set.index.ForEachCandidate(x, radius0, grid.gatherLevel, [&](uint32_t j) {
                    if (LengthSquared(positions[j] - x) > r2) return;
                    if (Dot(normals[j], n) < thr || Dot(dirs[j], n) >= 0) return;
                    sum += Vec3d(power[j]);
                    ++localCount;
                    if (correct) accepted.push_back(j);
                });
                double scale = norm;
                if (correct)
                    scale = norm / CoveredFraction(positions.data(), accepted.data(),
                                                   accepted.size(), x, n, radius0);
                LayerEstimate &e = out[s];
                for (int a = 0; a < 3; ++a) {
                    e.position[a] = x[a];
                    e.irradiance[a] = float(sum[a] * scale);
                }
                EncodeOct16(n, e.normal);
                e.radius = radius0;
            }
            contributors += localCount;
            if (progress) progress(range.size());
        });
    });
    return contributors;
}

}  // namespace layer0

LayerHeader Layer0Header(const PhotonHeader &photons, const PhotonTrailer &trailer,
                         float radius0, const LayerOptions &options) {
    LayerHeader h;
    const float diagonal = Length(photons.sceneBounds.Diagonal());
    h.level = 0;
    h.radius = radius0 > 0 ? radius0 : kDefaultRadiusFraction * diagonal;
    h.sceneHash = photons.sceneHash;
    h.parentHash = trailer.contentHash;
    h.origin = photons.origin;
    h.sceneDiagonal = diagonal;
    h.radius0 = h.radius;
    h.factor = options.factor;
    h.spacing = options.spacing >= 0 ? options.spacing : kDefaultSpacing0;
    h.normalThreshold = options.normalThreshold;
    h.emittedPhotons = photons.emittedCount;
    return h;
}

LayerHeader NextLayerHeader(const LayerHeader &parent, const LayerOptions &options) {
    LayerHeader h = parent;
    h.level = parent.level + 1;
    h.radius = parent.radius * options.factor;
    h.parentHash = parent.contentHash;
    h.factor = options.factor;
    h.normalThreshold = options.normalThreshold;
    h.spacing = options.spacing >= 0 ? options.spacing : kDefaultSpacingK;
    return h;
}

std::vector<LayerEstimate> BuildLayer0(const std::vector<Photon> &input, float radius0,
                                       const LayerOptions &options, LayerBuildStats *stats,
                                       const ProgressFn &progress) {
    double t0 = NowSeconds();
    Bounds3 bounds;
    for (const Photon &p : input) bounds.Extend(p.position);
    const layer0::Grid grid = layer0::MakeGrid(bounds, radius0, options);
    layer0::SortedPhotons set;
    layer0::SortPhotons(input, grid, &set);
    std::vector<uint8_t> marked(set.size(), 0);
    std::vector<uint32_t> sites;
    layer0::VisitRange(set, grid, 0, set.size(), &marked, &sites);
    double t1 = NowSeconds();
    // Progress counts candidates: the pruned ones are done now, the sites as they are estimated.
    if (progress) progress(set.size() - sites.size());

    std::vector<LayerEstimate> out(sites.size());
    tbb::task_arena arena(options.threads > 0 ? options.threads : tbb::task_arena::automatic);
    uint64_t contributors = layer0::EstimateSites(set, grid, sites, out.data(), arena, progress);
    if (stats) {
        stats->candidates = input.size();
        stats->sites = sites.size();
        stats->pruneSeconds = t1 - t0;
        stats->estimateSeconds = NowSeconds() - t1;
        stats->meanContributors = sites.empty() ? 0 : double(contributors) / sites.size();
    }
    return out;
}

std::vector<LayerEstimate> BuildNextLayer(const IrradianceLayer &parent, float radius,
                                          const LayerOptions &options, LayerBuildStats *stats,
                                          const ProgressFn &progress) {
    const float spacing = radius * (options.spacing >= 0 ? options.spacing : kDefaultSpacingK);
    const float thr = options.normalThreshold;
    double t0 = NowSeconds();
    const uint64_t n = parent.size();
    // The parent is already in a spatially coherent (cell Morton) order: visit it as stored.
    std::vector<Vec3> positions(n), normals(n);
    for (uint64_t i = 0; i < n; ++i) {
        positions[i] = parent[i].Position();
        normals[i] = parent[i].Normal();
    }
    std::vector<uint32_t> sites = PruneSites(
        positions, normals, spacing, thr, [&](uint32_t i, const std::function<void(uint32_t)> &f) {
            parent.ForEachWithin(positions[i], spacing,
                                 [&](const LayerEstimate &, uint64_t j) { f(uint32_t(j)); });
        });
    double t1 = NowSeconds();
    if (progress) progress(n - sites.size());

    // Mean of the parent estimates entirely inside the new disc, with related normals.
    std::vector<LayerEstimate> out(sites.size());
    std::atomic<uint64_t> contributors{0};
    tbb::task_arena arena(options.threads > 0 ? options.threads : tbb::task_arena::automatic);
    arena.execute([&] {
        tbb::parallel_for(tbb::blocked_range<size_t>(0, sites.size(), 256), [&](auto range) {
            uint64_t localCount = 0;
            for (size_t s = range.begin(); s != range.end(); ++s) {
                uint32_t i = sites[s];
                const Vec3 x = positions[i], nx = normals[i];
                Vec3d sum;
                uint64_t count = 0;
                parent.ForEachWithin(x, radius, [&](const LayerEstimate &e, uint64_t j) {
                    float d = Length(positions[j] - x);
                    if (d + e.radius > radius && j != i) return;
                    if (Dot(normals[j], nx) < thr) return;
                    sum += Vec3d(e.Irradiance());
                    ++count;
                });
                LayerEstimate &e = out[s];
                e = parent[i];
                for (int a = 0; a < 3; ++a)
                    e.irradiance[a] = float(sum[a] / double(std::max<uint64_t>(count, 1)));
                e.radius = radius;
                localCount += count;
            }
            contributors += localCount;
            if (progress) progress(range.size());
        });
    });
    if (stats) {
        stats->candidates = n;
        stats->sites = sites.size();
        stats->pruneSeconds = t1 - t0;
        stats->estimateSeconds = NowSeconds() - t1;
        stats->meanContributors = sites.empty() ? 0 : double(contributors) / sites.size();
    }
    return out;
}

}  // namespace mg
