#pragma once
// The directional distribution of guided gathering (gather_guide.h): a piecewise-constant
// density on the unit square of the polar cosine map around a normal, rows along s = sin²θ and
// columns along φ/2π. Every bin covers the same projected solid angle (1/kGuideBins of π), so
// a table of equal values is exactly cosine sampling. Pure maths: no scene, no layers.
#include "stages/core/math.h"

namespace mg {

// GuideDistribution Definitions
constexpr int kGuideRows = 8;   // along s = sin²θ ∈ [0, 1)
constexpr int kGuideCols = 16;  // along φ / 2π ∈ [0, 1)
constexpr int kGuideBins = kGuideRows * kGuideCols;
// Row CDF (kGuideRows + 1 values) followed by one column CDF per row (kGuideCols + 1 each).
constexpr int kGuideCdfFloats = kGuideRows + 1 + kGuideRows * (kGuideCols + 1);

// Fills `cdf` (kGuideCdfFloats) from kGuideBins non-negative, finite bin values (row-major).
// Returns false, leaving cdf unspecified, when they do not sum to a positive finite number.
bool BuildGuideCdf(const float *values, float *cdf);

// The bin (row · kGuideCols + column) of the direction (x, y, z) in a frame, z > 0, any
// length: the row from s = sin²θ = (x² + y²) / (x² + y² + z²), the column of φ without atan2
// (the octant from the signs and |x| against |y|, then one comparison with tan 22.5°).
int GuideBinOf(float x, float y, float z);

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
