#include "stages/layer/morton_point_grid.h"

#include <algorithm>
#include <numeric>

namespace mg {


std::vector<uint32_t> MortonPointGrid::Build(const std::vector<Vec3> &points, const Vec3 &origin,
                                             float fineCell,
                                             const std::function<void(uint64_t)> &progress) {
    origin_ = origin;
    fineCell_ = fineCell;
    const size_t n = points.size();
    std::vector<uint64_t> codes(n);
    uint64_t used = 0;  // every bit set in some code: the passes needed
    for (size_t i = 0; i < n; ++i) used |= codes[i] = FineCellCode(points[i], origin, fineCell);
    // Stable LSD radix sort, kRadixBits a pass over the bits in use: ties keep input order, as
    // std::stable_sort by code did (the same permutation, in linear time).
    constexpr int kRadixBits = 11;
    int bits = 0;
    while (bits < 64 && (used >> bits) != 0) ++bits;
    const int passes = (bits + kRadixBits - 1) / kRadixBits;
    // Progress: n units spread over the loops over the points (the codes, then a count and a
    // scatter per pass), reported every kBlock points.
    constexpr size_t kBlock = size_t(1) << 16;
    const uint64_t steps = (1 + 2 * uint64_t(passes)) * n;
    uint64_t stepsDone = 0, reported = 0;
    auto advance = [&](size_t k) {
        stepsDone += k;
        const uint64_t target =
            stepsDone >= steps ? n : uint64_t(double(n) * double(stepsDone) / double(steps));
        if (progress && target > reported) progress(target - reported);
        reported = target;
    };
    if (n > 0) advance(n);
    std::vector<uint32_t> order(n), orderTmp(passes > 0 ? n : 0);
    std::iota(order.begin(), order.end(), 0u);
    std::vector<uint64_t> codesTmp(passes > 0 ? n : 0);
    for (int pass = 0; pass < passes; ++pass) {
        const int shift = pass * kRadixBits;
        constexpr size_t kBuckets = size_t(1) << kRadixBits;
        std::vector<size_t> start(kBuckets + 1, 0);
        for (size_t b = 0; b < n; b += kBlock) {
            const size_t e = std::min(n, b + kBlock);
            for (size_t i = b; i < e; ++i) ++start[((codes[i] >> shift) & (kBuckets - 1)) + 1];
            advance(e - b);
        }
        for (size_t k = 0; k < kBuckets; ++k) start[k + 1] += start[k];
        for (size_t b = 0; b < n; b += kBlock) {
            const size_t e = std::min(n, b + kBlock);
            for (size_t i = b; i < e; ++i) {
                const size_t to = start[(codes[i] >> shift) & (kBuckets - 1)]++;
                codesTmp[to] = codes[i];
                orderTmp[to] = order[i];
            }
            advance(e - b);
        }
        codes.swap(codesTmp);
        order.swap(orderTmp);
    }
    codes_ = std::move(codes);
    return order;
}

}  // namespace mg
