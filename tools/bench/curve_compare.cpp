#include "tools/bench/curve_compare.h"

#include <algorithm>
#include <cmath>

namespace mg::bench {

std::optional<double> LogLogAt(const Curve &curve, double x) {
    if (!(x > 0)) return std::nullopt;
    for (const CurvePoint &p : curve)
        if (p.x == x && p.y > 0) return p.y;
    for (size_t i = 0; i + 1 < curve.size(); ++i) {
        const CurvePoint &a = curve[i], &b = curve[i + 1];
        if (!(a.x > 0 && b.x > 0 && a.y > 0 && b.y > 0) || a.x == b.x) continue;
        if (x < std::min(a.x, b.x) || x > std::max(a.x, b.x)) continue;
        double t = std::log(x / a.x) / std::log(b.x / a.x);
        return std::exp(std::log(a.y) + t * std::log(b.y / a.y));
    }
    return std::nullopt;
}

Curve Swapped(const Curve &curve) {
    Curve out;
    for (const CurvePoint &p : curve) out.push_back({p.y, p.x});
    return out;
}

std::optional<double> OverlapMiddle(const Curve &a, const Curve &b) {
    if (a.empty() || b.empty()) return std::nullopt;
    auto range = [](const Curve &c, double *lo, double *hi) {
        *lo = INFINITY, *hi = -INFINITY;
        for (const CurvePoint &p : c) *lo = std::min(*lo, p.x), *hi = std::max(*hi, p.x);
    };
    double alo, ahi, blo, bhi;
    range(a, &alo, &ahi);
    range(b, &blo, &bhi);
    double lo = std::max(alo, blo), hi = std::min(ahi, bhi);
    if (!(lo > 0) || lo > hi) return std::nullopt;
    return std::sqrt(lo * hi);
}

namespace {

std::optional<CurveRatio> RatioAtMiddle(const Curve &a, const Curve &b) {
    std::optional<double> at = OverlapMiddle(a, b);
    if (!at) return std::nullopt;
    std::optional<double> ya = LogLogAt(a, *at), yb = LogLogAt(b, *at);
    if (!ya || !yb) return std::nullopt;
    return CurveRatio{*at, *yb / *ya};
}

}  // namespace

std::optional<CurveRatio> EqualTimeErrorRatio(const Curve &a, const Curve &b) {
    return RatioAtMiddle(a, b);
}

std::optional<CurveRatio> EqualErrorTimeRatio(const Curve &a, const Curve &b) {
    return RatioAtMiddle(Swapped(a), Swapped(b));
}

}  // namespace mg::bench
