#include "stages/layer/morton_point_grid.h"

#include <algorithm>
#include <numeric>

namespace mg {


std::vector<uint32_t> MortonPointGrid::Build(const std::vector<Vec3> &points, const Bounds3 &bounds,
                                             float fineCell) {
    return Build(points, bounds.Empty() ? Vec3() : bounds.lower, fineCell);
}

std::vector<uint32_t> MortonPointGrid::Build(const std::vector<Vec3> &points, const Vec3 &origin,
                                             float fineCell) {
    origin_ = origin;
    fineCell_ = fineCell;
    std::vector<uint64_t> codes(points.size());
    for (size_t i = 0; i < points.size(); ++i) codes[i] = FineCellCode(points[i], origin, fineCell);
    std::vector<uint32_t> order(points.size());
    std::iota(order.begin(), order.end(), 0u);
    std::stable_sort(order.begin(), order.end(),
                     [&](uint32_t a, uint32_t b) { return codes[a] < codes[b]; });
    codes_.resize(points.size());
    for (size_t i = 0; i < order.size(); ++i) codes_[i] = codes[order[i]];
    return order;
}

}  // namespace mg
