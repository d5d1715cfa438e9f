#pragma once
// The directional distribution of guided gathering (gather_guide.h): a piecewise-constant
// density on the unit square of the polar cosine map around a normal, rows along s = sin²θ and
// columns along φ/2π. Every bin covers the same projected solid angle (1/kGuideBins of π), so
// a table of equal values is exactly cosine sampling. Pure maths: no scene, no layers.
#include <algorithm>
#include <cmath>

#include "stages/core/math.h"

namespace mg {

// GuideDistribution Definitions
// 16 × 32: measured on cornell-box-spot (96², 4 spp, M = 64, footprint) the gather noise fell
// from 4.6e-4 (8 × 16) to 3.6e-4 with the same records (α = 0.5); a table built at each
// shading point from 2048 probes of its own (no parallax, visibility exact) did no better than
// the records at 8 × 16 (4.8e-4): the bins' size, not the records, limited it (ALGORITHM.md §3).
constexpr int kGuideRows = 16;  // along s = sin²θ ∈ [0, 1)
constexpr int kGuideCols = 32;  // along φ / 2π ∈ [0, 1)
constexpr int kGuideBins = kGuideRows * kGuideCols;
// Row CDF (kGuideRows + 1 values) followed by one column CDF per row (kGuideCols + 1 each).
constexpr int kGuideCdfFloats = kGuideRows + 1 + kGuideRows * (kGuideCols + 1);

// Fills `cdf` (kGuideCdfFloats) from kGuideBins non-negative, finite bin values (row-major).
// Returns false, leaving cdf unspecified, when they do not sum to a positive finite number.
bool BuildGuideCdf(const float *values, float *cdf);

// The bin (row · kGuideCols + column) of the direction (x, y, z) in a frame, z > 0, any
// length: the row from s = sin²θ = (x² + y²) / (x² + y² + z²), the column of φ without atan2
// (the octant from the signs and |x| against |y|, then comparisons with tan 11.25°, 22.5°,
// 33.75°).
// Inline: the tables bin every record of an anchor at each shading point.
static_assert(kGuideCols == 32, "GuideBinOf splits octants in four");
inline int GuideBinOf(float x, float y, float z) {
    const float r2 = x * x + y * y;
    const int row = std::min(int(r2 / (r2 + z * z) * kGuideRows), kGuideRows - 1);
    const float ax = std::fabs(x), ay = std::fabs(y), hi = std::max(ax, ay), lo = std::min(ax, ay);
    // tan of 11.25°, 22.5°, 33.75°: the 11.25° steps of an octant, from its axis.
    constexpr float kTan1 = 0.19891237f, kTan2 = 0.41421356f, kTan3 = 0.66817864f;
    // The 11.25° step of the angle inside its quadrant, 0..7, measured from the x axis; then
    // the quadrant: [0°, 90°) q, [90°, 180°) 15 − q, [180°, 270°) 16 + q, [270°, 360°) 31 − q.
    // Without branches (the signs of a table's records are unpredictable).
    const int k = int(lo >= kTan1 * hi) + int(lo >= kTan2 * hi) + int(lo >= kTan3 * hi);
    const int q = ax >= ay ? k : 7 - k;
    const int below = int(y < 0), flip = int(x < 0) ^ below;
    const int col = 16 * below + flip * (15 - 2 * q) + q;
    return row * kGuideCols + col;
}

// The density p(ω) = q(bin(ω)) · cos θ / π over the hemisphere of the unit normal n, q the
// table normalised to mean 1 (so ∫ p dω = 1), θ measured from n. A view of a CDF it does not own.
class GuideDistribution {
   public:
    GuideDistribution() = default;
    GuideDistribution(const float *cdf, const Vec3 &n);

    // The direction (world, unit) at (u1, u2) ∈ [0, 1)²: u1 picks the row by the row CDF,
    // u2 the column by that row's CDF, and the remainders place the point in the bin. The map
    // is monotone in each coordinate, so stratified (u1, u2) give stratified directions.
    Vec3 Sample(float u1, float u2) const;
    // Per steradian, for any unit direction (0 below the hemisphere or in an empty bin).
    float Pdf(const Vec3 &w) const;
    // q of bin (row, col): the table value divided by the table's mean.
    float BinDensity(int row, int col) const;
    const Vec3 &normal() const { return n_; }

   private:
    const float *cdf_ = nullptr;
    Vec3 n_, t1_, t2_;
};

}  // namespace mg
