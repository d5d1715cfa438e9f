#pragma once
// Stratified final-gather directions (ALGORITHM.md §3): cosine-weighted, or guided (a mixture
// of a GatherGuide's distribution and the cosine, gather_guide.h).
//
// The unit square is cut into M strata of equal area, one jittered sample each, and every
// sample goes through a map from the square to the hemisphere of the normal: the concentric
// map (CosineHemisphere) for cosine sampling. Equal-area strata keep the estimator
// (1/M)·Σ L_j cos θ_j / p_j unbiased; near-square strata are what makes stratification pay off
// (a 1×M strip stratifies one dimension only). Across a pixel's camera samples each stratum is
// cut once more (PixelGatherStrata), so the spp × M directions of one pixel are one stratified
// set.
#include <cstdint>
#include <vector>

#include "stages/core/math.h"
#include "stages/core/rng.h"
#include "stages/render/guide_distribution.h"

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

// PixelGatherStrata Definitions
// The strata of one pixel's gather rays. Each of the M strata (GatherStrataColumns(M)) is cut
// into spp sub-strata of equal area, laid out inside it as GatherStrataColumns(spp) lays out
// the unit square; camera sample s takes sub-stratum perm_j[s] of stratum j, perm_j a random
// permutation drawn per pixel. So every camera sample has one point in each of the M strata (as
// it would alone), and the spp · M points of the pixel have one in each sub-stratum: together
// they are one stratified set of spp · M. With spp = 1 this is GatherDirections' layout, with
// the same random numbers in the same order.
class PixelGatherStrata {
   public:
    PixelGatherStrata(int M, int spp);
    // Draws the permutations for a new pixel (nothing is drawn when spp = 1).
    void Shuffle(Rng &rng);
    // The M jittered points (u1, u2) of camera sample s into square[0 .. 2M), stratum order.
    void Points(int sample, Rng &rng, float *square) const;
    int M() const { return M_; }
    int spp() const { return spp_; }

   private:
    int M_, spp_;
    std::vector<int> cols_, subCols_;
    std::vector<int> rowOf_;     // per stratum: its row (the rows of GatherStrataColumns(M))
    std::vector<int> subRowOf_;  // per sub-stratum index: its row in the spp layout
    std::vector<uint32_t> perm_;  // M × spp
};

// The sample position in a pixel of camera sample s of spp: one jittered point (jx, jy) in
// each cell of GatherStrataColumns(spp) (for spp = n² the n × n grid).
void PixelSamplePosition(int spp, const std::vector<int> &cols, int s, float jx, float jy,
                         float *sx, float *sy);

// GatherRays Definitions
// The directions of one shading point and what the estimator needs of each: cos θ to the
// shading normal, the weight cos θ / (π p) (1 for cosine sampling) and π p, the cosine a
// cosine-sampled ray of the same density would have (it sizes the ray's footprint,
// differentials.h).
struct GatherRays {
    std::vector<Vec3> dirs;
    std::vector<float> cosTheta, weight, equivalentCos;
};

// Maps M points of the unit square (square[0 .. 2M)) to directions around the unit normal n.
// guide == nullptr: the concentric cosine map, weight 1, equivalentCos = cos θ (exactly
// GatherDirections). Otherwise the one-sample mixture of the guide and the cosine with
// probability α = mix for the guide: a point with u1 < α is drawn from the guide at
// (u1 / α, u2), the others from the cosine map at ((u1 − α) / (1 − α), u2), and every direction
// has the mixture's density p = α p_guide + (1 − α) max(cos θ, 0)/π, whichever drew it (the
// balance heuristic). Directions below n get weight 0. mix must be in [0, 1).
void MapGatherDirections(const Vec3 &n, const GuideDistribution *guide, float mix,
                         const float *square, int M, GatherRays *out);

// π p(w) of that distribution for any unit direction w: cos θ⁺ without a guide, else
// α π p_guide(w) + (1 − α) cos θ⁺ (θ measured from n).
float GatherPiPdf(const Vec3 &n, const GuideDistribution *guide, float mix, const Vec3 &w);

}  // namespace mg
