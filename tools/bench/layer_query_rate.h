#pragma once
// Fixed-radius query throughput on one mapped layer file against in-memory indexes over the
// same estimate positions, measured side by side (mg-bench layers).
#include <cstdint>
#include <vector>

#include "formats/layer/layer_file.h"

namespace mg::bench {

// `count` query points on the estimates' surfaces: a random estimate, then a uniform point in
// the disc of the layer radius about it, in the plane of its normal.
std::vector<Vec3> QueryPointsOnLayer(const IrradianceLayer &layer, size_t count, uint64_t seed);

struct QueryRates {
    size_t queries = 0;
    double layerPerS = 0, kdTreePerS = 0, hashGridPerS = 0;  // queries per second, one thread
    double hitsPerQuery = 0;                                 // from the layer file
    double kdBuildS = 0, gridBuildS = 0;
    bool agree = true;  // every index found the same number of hits for every query
};

// Median of `repeats` timed passes of ForEachWithin(p, radius) over the points, per index.
QueryRates MeasureQueryRates(const IrradianceLayer &layer, const std::vector<Vec3> &points,
                             float radius, int repeats);

}  // namespace mg::bench
