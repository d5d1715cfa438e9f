#pragma once
// In-memory fixed-radius indexes over the same points a layer file holds: the alternatives
// the memory-mapped layer's query is measured against, on synthetic layers by
// mg-layer-query-bench (layer_query_bench.cpp here) and on the real chain by mg-bench layers.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <unordered_map>
#include <vector>

#include "stages/core/math.h"

namespace mg::bench {

// Implicit kd-tree: the point array itself, median split on the widest axis, leaves of <= 8.
class ImplicitKdTree {
   public:
    explicit ImplicitKdTree(std::vector<Vec3> points) : p_(std::move(points)), axis_(p_.size()) {
        Build(0, p_.size());
    }
    // Calls f() for every point within r of q; returns the count.
    template <typename F>
    size_t ForEachWithin(const Vec3 &q, float r, F &&f) const {
        const float r2 = r * r;
        size_t stack[128][2], found = 0;
        int top = 0;
        stack[top][0] = 0, stack[top][1] = p_.size(), ++top;
        while (top > 0) {
            --top;
            size_t lo = stack[top][0], hi = stack[top][1];
            if (hi - lo <= kLeaf) {
                for (size_t i = lo; i < hi; ++i) found += Test(q, r2, i, f);
                continue;
            }
            size_t mid = lo + (hi - lo) / 2;
            found += Test(q, r2, mid, f);
            float d = q[axis_[mid]] - p_[mid][axis_[mid]];
            if (d <= r) stack[top][0] = lo, stack[top][1] = mid, ++top;
            if (d >= -r) stack[top][0] = mid + 1, stack[top][1] = hi, ++top;
        }
        return found;
    }
    size_t Bytes() const { return p_.size() * (sizeof(Vec3) + 1); }

   private:
    static constexpr size_t kLeaf = 8;
    template <typename F>
    bool Test(const Vec3 &q, float r2, size_t i, F &f) const {
        float dx = p_[i].x - q.x, dy = p_[i].y - q.y, dz = p_[i].z - q.z;
        if (dx * dx + dy * dy + dz * dz > r2) return false;
        f(p_[i]);
        return true;
    }
    void Build(size_t lo, size_t hi) {
        if (hi - lo <= kLeaf) return;
        Bounds3 b;
        for (size_t i = lo; i < hi; ++i) b.Extend(p_[i]);
        Vec3 d = b.Diagonal();
        int a = d.x >= d.y && d.x >= d.z ? 0 : (d.y >= d.z ? 1 : 2);
        size_t mid = lo + (hi - lo) / 2;
        std::nth_element(p_.begin() + lo, p_.begin() + mid, p_.begin() + hi,
                         [a](const Vec3 &u, const Vec3 &v) { return u[a] < v[a]; });
        axis_[mid] = uint8_t(a);
        Build(lo, mid);
        Build(mid + 1, hi);
    }
    std::vector<Vec3> p_;
    std::vector<uint8_t> axis_;
};

// The obvious grid: std::unordered_map from a cell key to the points in that cell.
class HashGrid {
   public:
    HashGrid(const std::vector<Vec3> &points, float cell, const Bounds3 &bounds)
        : origin_(bounds.lower), inv_(1 / cell) {
        for (const Vec3 &p : points) cells_[Key(Cell(p))].push_back(p);
    }
    template <typename F>
    size_t ForEachWithin(const Vec3 &q, float r, F &&f) const {
        const float r2 = r * r;
        size_t found = 0;
        C3 lo = Cell(q - Vec3(r, r, r)), hi = Cell(q + Vec3(r, r, r));
        for (int64_t z = lo.c[2]; z <= hi.c[2]; ++z)
            for (int64_t y = lo.c[1]; y <= hi.c[1]; ++y)
                for (int64_t x = lo.c[0]; x <= hi.c[0]; ++x) {
                    auto it = cells_.find(Key({{x, y, z}}));
                    if (it == cells_.end()) continue;
                    for (const Vec3 &p : it->second) {
                        float dx = p.x - q.x, dy = p.y - q.y, dz = p.z - q.z;
                        if (dx * dx + dy * dy + dz * dz <= r2) f(p), ++found;
                    }
                }
        return found;
    }

   private:
    struct C3 {
        int64_t c[3];
    };
    C3 Cell(const Vec3 &p) const {
        // Offset by 2^20 cells so that points a little outside the bounds keep positive keys.
        C3 out;
        for (int a = 0; a < 3; ++a)
            out.c[a] = int64_t(std::floor((p[a] - origin_[a]) * inv_)) + (int64_t(1) << 20);
        return out;
    }
    static uint64_t Key(const C3 &c) {
        return uint64_t(c.c[0]) | uint64_t(c.c[1]) << 21 | uint64_t(c.c[2]) << 42;
    }
    Vec3 origin_;
    float inv_;
    std::unordered_map<uint64_t, std::vector<Vec3>> cells_;
};

}  // namespace mg::bench
