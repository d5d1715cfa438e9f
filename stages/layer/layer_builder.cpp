#include "stages/layer/layer_builder.h"

#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <atomic>
#include <cmath>

#include "stages/core/stats.h"
#include "stages/layer/morton_point_grid.h"

namespace mg {

std::vector<uint32_t> PruneSites(
    const std::vector<Vec3> &positions, const std::vector<Vec3> &normals, float spacing,
    float normalThreshold,
    const std::function<void(uint32_t, const std::function<void(uint32_t)> &)> &neighbours) {
    // Sequential by nature: whether a candidate is a site depends on every earlier site.
    std::vector<uint8_t> marked(positions.size(), 0);
    std::vector<uint32_t> sites;
    const float s2 = spacing * spacing;
    for (uint32_t i = 0; i < positions.size(); ++i) {
        if (marked[i]) continue;
        sites.push_back(i);
        marked[i] = 1;
        const Vec3 p = positions[i], n = normals[i];
        neighbours(i, [&](uint32_t j) {
            if (marked[j]) return;
            if (LengthSquared(positions[j] - p) <= s2 && Dot(normals[j], n) >= normalThreshold)
                marked[j] = 1;
        });
    }
    return sites;
}

namespace {

// Smallest grid level whose cell is at least `r`, given a fine cell size.
int LevelFor(float fineCell, float r) {
    int level = 0;
    while (fineCell * float(1u << level) < r && level < 20) ++level;
    return level;
}

}  // namespace

std::vector<LayerEstimate> BuildLayer0(const std::vector<Photon> &input, float radius0,
                                       const LayerOptions &options, LayerBuildStats *stats,
                                       const ProgressFn &progress) {
    const float spacing = radius0 * (options.spacing >= 0 ? options.spacing : kDefaultSpacing0);
    const float thr = options.normalThreshold;
    double t0 = NowSeconds();
    // Spatially coherent, deterministic visiting order: Morton order of a fine grid, input
    // order within a cell.
    std::vector<Vec3> positions(input.size());
    Bounds3 bounds;
    for (size_t i = 0; i < input.size(); ++i) {
        positions[i] = input[i].position;
        bounds.Extend(positions[i]);
    }
    MortonPointGrid grid;
    float fine = std::max(spacing, radius0 * 1e-3f);
    // Keep the grid within 2^21 cells per axis.
    fine = std::max(fine, MaxComponent(bounds.Diagonal()) / float(1u << 20));
    std::vector<uint32_t> order = grid.Build(positions, bounds, fine);
    std::vector<Vec3> normals(input.size()), dirs(input.size());
    std::vector<Rgb> power(input.size());
    for (size_t i = 0; i < order.size(); ++i) {
        const Photon &p = input[order[i]];
        positions[i] = p.position;
        normals[i] = p.normal;
        dirs[i] = p.direction;
        power[i] = p.power;
    }
    const int pruneLevel = LevelFor(fine, spacing), gatherLevel = LevelFor(fine, radius0);
    std::vector<uint32_t> sites = PruneSites(
        positions, normals, spacing, thr, [&](uint32_t i, const std::function<void(uint32_t)> &f) {
            grid.ForEachCandidate(positions[i], spacing, pruneLevel, f);
        });
    double t1 = NowSeconds();

    // Christensen's estimate at each site: photons within r_0, related normal, front side.
    std::vector<LayerEstimate> out(sites.size());
    std::atomic<uint64_t> contributors{0};
    const float r2 = radius0 * radius0;
    const double norm = 1.0 / (kPiD * double(radius0) * radius0);
    tbb::task_arena arena(options.threads > 0 ? options.threads : tbb::task_arena::automatic);
    arena.execute([&] {
        tbb::parallel_for(tbb::blocked_range<size_t>(0, sites.size(), 256), [&](auto range) {
            uint64_t localCount = 0;
            for (size_t s = range.begin(); s != range.end(); ++s) {
                uint32_t i = sites[s];
                const Vec3 x = positions[i], n = normals[i];
                Vec3d sum;
                grid.ForEachCandidate(x, radius0, gatherLevel, [&](uint32_t j) {
                    if (LengthSquared(positions[j] - x) > r2) return;
                    if (Dot(normals[j], n) < thr || Dot(dirs[j], n) >= 0) return;
                    sum += Vec3d(power[j]);
                    ++localCount;
                });
                LayerEstimate &e = out[s];
                for (int a = 0; a < 3; ++a) {
                    e.position[a] = x[a];
                    e.irradiance[a] = float(sum[a] * norm);
                }
                EncodeOct16(n, e.normal);
                e.radius = radius0;
            }
            contributors += localCount;
            if (progress) progress(range.size());
        });
    });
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
                for (int a = 0; a < 3; ++a) e.irradiance[a] = float(sum[a] / double(std::max<uint64_t>(count, 1)));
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
