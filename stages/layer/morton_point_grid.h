#pragma once
// An in-memory spatial index over points sorted by the Morton code of a fine grid cell.
// Because a Morton code shifted right by 3l bits is the code of the enclosing cell 2^l times
// larger, one sort serves queries at every power-of-two coarser cell size: a cell's points
// are one contiguous range, found by binary search on the sorted codes.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <vector>

#include "stages/core/math.h"
#include "stages/core/morton.h"

namespace mg {

class MortonPointGrid {
   public:
    // Sorts nothing itself: Build() returns the permutation that sorts `points` (stable, so
    // ties keep input order) and keeps the sorted codes. The caller reorders its data. The grid
    // origin is given (the out-of-core build loads subsets of the photons but must index them on
    // the grid of the whole set). A stable LSD radix sort of the codes; `progress` receives
    // points.size() units in all, spread over its passes.
    std::vector<uint32_t> Build(const std::vector<Vec3> &points, const Vec3 &origin,
                                float fineCell,
                                const std::function<void(uint64_t)> &progress = {});

    // Calls f(sortedIndex) for points (in sorted order) within cells overlapping the box of
    // radius r around p, at grid level l (cell = fineCell * 2^l). The caller tests distance.
    template <typename F>
    void ForEachCandidate(const Vec3 &p, float r, int level, F &&f) const;
    // How many candidates ForEachCandidate(p, r, level) visits (binary searches only).
    uint64_t CountCandidates(const Vec3 &p, float r, int level) const {
        uint64_t count = 0;
        ForEachCandidateSpan(p, r, level, [&](size_t b, size_t e) { count += e - b; });
        return count;
    }

    static constexpr uint32_t kMaxCoord = (1u << 21) - 1;

   private:
    // Calls f(begin, end) for each cell's run [begin, end) of sorted indices.
    template <typename F>
    void ForEachCandidateSpan(const Vec3 &p, float r, int level, F &&f) const;
    std::vector<uint64_t> codes_;  // sorted
    Vec3 origin_;
    float fineCell_ = 1;
};


// Morton code (MortonCode3) of p's fine cell: the single definition Build() and the out-of-core
// partition use. The builder's cell convention: float (p - origin) / cell, truncated, clamped
// to [0, kMaxCoord]. The layer file's grid (layer_detail::CellCoord: double, floor, clamped to
// its dims) is a different grid with its own origin and cell size; making them one would move
// points between cells here, so the pruning order and the layer-0 bytes would change.
inline uint64_t FineCellCode(const Vec3 &p, const Vec3 &origin, float fineCell) {
    uint32_t c[3];
    for (int a = 0; a < 3; ++a) {
        float f = (p[a] - origin[a]) / fineCell;
        c[a] = f > 0 ? uint32_t(std::min<float>(f, float(MortonPointGrid::kMaxCoord))) : 0;
    }
    return MortonCode3(c[0], c[1], c[2]);
}

template <typename F>
void MortonPointGrid::ForEachCandidate(const Vec3 &p, float r, int level, F &&f) const {
    ForEachCandidateSpan(p, r, level, [&](size_t b, size_t e) {
        for (size_t i = b; i != e; ++i) f(uint32_t(i));
    });
}

template <typename F>
void MortonPointGrid::ForEachCandidateSpan(const Vec3 &p, float r, int level, F &&f) const {
    if (codes_.empty()) return;
    const float cell = fineCell_ * float(1u << level);
    const uint32_t maxCoord = kMaxCoord >> level;
    int64_t lo[3], hi[3];
    for (int a = 0; a < 3; ++a) {
        float l = (p[a] - r - origin_[a]) / cell, h = (p[a] + r - origin_[a]) / cell;
        if (!(std::isfinite(l) && std::isfinite(h))) return;
        lo[a] = std::max<int64_t>(0, int64_t(std::floor(l)));
        hi[a] = std::min<int64_t>(maxCoord, int64_t(std::floor(h)));
        if (lo[a] > hi[a]) return;
    }
    const int shift = 3 * level;
    for (int64_t z = lo[2]; z <= hi[2]; ++z)
        for (int64_t y = lo[1]; y <= hi[1]; ++y)
            for (int64_t x = lo[0]; x <= hi[0]; ++x) {
                uint64_t code = MortonCode3(uint32_t(x), uint32_t(y), uint32_t(z));
                uint64_t first = code << shift, last = (code + 1) << shift;
                auto b = std::lower_bound(codes_.begin(), codes_.end(), first);
                auto e = std::lower_bound(b, codes_.end(), last);
                if (b != e) f(size_t(b - codes_.begin()), size_t(e - codes_.begin()));
            }
}

}  // namespace mg
