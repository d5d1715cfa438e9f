#include "tools/bench/layer_query_rate.h"

#include <algorithm>

#include "stages/core/rng.h"
#include "stages/core/stats.h"
#include "tools/bench/point_index.h"

namespace mg::bench {

std::vector<Vec3> QueryPointsOnLayer(const IrradianceLayer &layer, size_t count, uint64_t seed) {
    std::vector<Vec3> out;
    if (layer.size() == 0) return out;
    const float r = layer.header().radius;
    for (size_t i = 0; i < count; ++i) {
        Rng rng(seed, i);
        const LayerEstimate &e = layer[std::min<uint64_t>(
            uint64_t(rng.UniformD() * double(layer.size())), layer.size() - 1)];
        Vec3 n = e.Normal(), t1, t2;
        OrthonormalBasis(n, &t1, &t2);
        float rho = r * std::sqrt(rng.Uniform()), phi = 2 * kPi * rng.Uniform();
        out.push_back(e.Position() + t1 * (rho * std::cos(phi)) + t2 * (rho * std::sin(phi)));
    }
    return out;
}

namespace {

template <typename Q>
double MedianRate(const std::vector<Vec3> &points, int repeats, std::vector<uint32_t> *hits,
                  Q &&query) {
    std::vector<double> rates;
    for (int k = 0; k < std::max(1, repeats); ++k) {
        double t0 = NowSeconds();
        for (size_t i = 0; i < points.size(); ++i) (*hits)[i] = uint32_t(query(points[i]));
        double s = NowSeconds() - t0;
        rates.push_back(points.size() / std::max(s, 1e-9));
    }
    std::sort(rates.begin(), rates.end());
    return rates[rates.size() / 2];
}

}  // namespace

QueryRates MeasureQueryRates(const IrradianceLayer &layer, const std::vector<Vec3> &points,
                             float radius, int repeats) {
    QueryRates out;
    out.queries = points.size();
    std::vector<Vec3> positions(layer.size());
    Bounds3 bounds;
    for (uint64_t i = 0; i < layer.size(); ++i) bounds.Extend(positions[i] = layer[i].Position());
    for (const Vec3 &p : points) bounds.Extend(p);
    double t0 = NowSeconds();
    ImplicitKdTree kd(positions);
    out.kdBuildS = NowSeconds() - t0;
    t0 = NowSeconds();
    HashGrid grid(positions, kLayerCellSizeFactor * radius, bounds);
    out.gridBuildS = NowSeconds() - t0;

    // A running sum the optimiser cannot drop: every index touches each hit's position.
    float sink = 0;
    std::vector<uint32_t> layerHits(points.size()), kdHits(points.size()), gridHits(points.size());
    out.layerPerS = MedianRate(points, repeats, &layerHits, [&](const Vec3 &q) {
        size_t n = 0;
        layer.ForEachWithin(q, radius, [&](const LayerEstimate &e, uint64_t) {
            sink += e.position[0];
            ++n;
        });
        return n;
    });
    out.kdTreePerS = MedianRate(points, repeats, &kdHits, [&](const Vec3 &q) {
        return kd.ForEachWithin(q, radius, [&](const Vec3 &p) { sink += p.x; });
    });
    out.hashGridPerS = MedianRate(points, repeats, &gridHits, [&](const Vec3 &q) {
        return grid.ForEachWithin(q, radius, [&](const Vec3 &p) { sink += p.x; });
    });
    uint64_t total = 0;
    for (size_t i = 0; i < points.size(); ++i) {
        total += layerHits[i];
        if (layerHits[i] != kdHits[i] || layerHits[i] != gridHits[i]) out.agree = false;
    }
    out.hitsPerQuery = points.empty() ? 0 : double(total) / double(points.size());
    volatile float keep = sink;
    (void)keep;
    return out;
}

}  // namespace mg::bench
