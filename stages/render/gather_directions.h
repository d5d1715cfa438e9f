#pragma once
// Stratified, cosine-weighted final-gather directions (ALGORITHM.md §3).
//
// The unit square is cut into M strata of equal area, one jittered sample each, and every
// sample goes through the concentric map (CosineHemisphere) into the frame of the normal.
// Equal-area strata keep the estimator (π/M)·Σ L_j unbiased; near-square strata are what
// makes stratification pay off (a 1×M strip stratifies one dimension only).
#include <vector>

#include "stages/core/math.h"
#include "stages/core/rng.h"

namespace mg {

// GatherDirections Layout
// Rows of the unit square (along u2) and the number of strata in each row (along u1).
// Row i spans u2 ∈ [Σ_{j<i} cols[j] / M, Σ_{j≤i} cols[j] / M): its height is cols[i] / M and
// its strata are 1 / cols[i] wide, so every stratum has area exactly 1/M.
// When M = rows·cols with cols ≤ 2·rows (rows the largest divisor ≤ √M) this is the plain
// rows × cols grid (50 → 5×10, 200 → 10×20, 800 → 25×32, 1800 → 40×45). Otherwise (primes and
// other badly factoring M) rows = round(√M) and the columns are spread as evenly as possible
// (7 → rows of 2, 2, 3), so strata stay within a factor of about 2 of square.
// M < 1 is treated as 1.
std::vector<int> GatherStrataColumns(int M);

// A float u with lo ≤ u < hi (compared in double) at fraction xi ∈ [0, 1) of the interval, for
// intervals much wider than a float ulp.
float JitterInStratum(double lo, double hi, float xi);

// M directions (unit, world space) on the hemisphere around the unit normal n, one per stratum
// in row-major order, and the cosine of each to n (the local z, the value the pdf cos/π was
// evaluated at; never negative). squareSamples, if given, receives the 2·M jittered points
// (u1, u2) of the unit square, for tests and debugging. The vectors are resized to M.
void GatherDirections(const Vec3 &n, int M, Rng &rng, std::vector<Vec3> *dirs,
                      std::vector<float> *cosTheta, std::vector<float> *squareSamples = nullptr);

}  // namespace mg
