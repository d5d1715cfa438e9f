#pragma once
// Speed-against-error curves compared at equal time and at equal error (ALGORITHM.md §5), by
// linear interpolation in log-log space along each curve: between two measured points a
// power law y = c x^k, the form error-versus-time curves of Monte Carlo methods take.
#include <optional>
#include <vector>

namespace mg::bench {

struct CurvePoint {
    double x = 0, y = 0;
};
// Points in measurement order (e.g. increasing M); x need not be monotonic.
using Curve = std::vector<CurvePoint>;

// y at x, interpolating log y linearly in log x on the first segment whose x-range contains x
// (an exact hit on a point returns its y). nullopt outside the curve or for values <= 0.
std::optional<double> LogLogAt(const Curve &curve, double x);

// The same points with x and y swapped (error-versus-time -> time-versus-error).
Curve Swapped(const Curve &curve);

// Geometric middle of the overlap of the two curves' x-ranges; nullopt when they do not
// overlap or a value is <= 0.
std::optional<double> OverlapMiddle(const Curve &a, const Curve &b);

struct CurveRatio {
    double at = 0;     // the time (equal-time) or the error (equal-error) compared at
    double ratio = 0;  // b over a: > 1 means curve a is better
};

// Curves of (time, error). Equal time: error_b(t) / error_a(t) at the middle of the time
// overlap. Equal error: time_b(e) / time_a(e) at the middle of the error overlap.
std::optional<CurveRatio> EqualTimeErrorRatio(const Curve &a, const Curve &b);
std::optional<CurveRatio> EqualErrorTimeRatio(const Curve &a, const Curve &b);

}  // namespace mg::bench
