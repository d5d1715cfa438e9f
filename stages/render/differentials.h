#pragma once
// Ray differentials for final gathering (ALGORITHM.md §3; Igehy 1999): the initial direction
// differentials of a gather ray, their transfer to the hit, the footprint radius, the choice of
// the irradiance-mipmap layer and the footprint-ellipse test.
//
// Conventions. A ray is P(s) = o + s·D. Igehy's differentials are derivatives of o and of D as
// given, so the transfer is exact for unnormalised D (camera rays: D = forward + x·right + ...)
// as long as t is the ray parameter of the hit (the distance when D is unit). Gather rays have
// unit D and ∂D ⟂ D, and then ∂D is also the derivative of the normalised direction
// normalize(D + ε ∂D) at ε = 0: the β formulas, which are radii on the unit sphere, need no
// extra projection.
//
// Clamps (all documented constants, all there so that no input gives Inf or NaN):
//  - The β formulas take the ray's density p as c = π p, the cosine a cosine-sampled ray of
//    the same density would have (c = cos θ for cosine sampling; guided rays, gather_guide.h,
//    can have c > 1). A ray drawn with density p stands for the solid angle 1/(M p)
//    (ALGORITHM.md §3), so β follows the density, not the angle.
//  - kMinGatherCos: c is clamped to ≥ 1e-3 before computing β. The exact
//    per-ray solid angle π/(M cos θ) is unbounded at θ → 90°; the clamp changes the expected
//    hemisphere coverage of `solid-angle` from 2π to 2π(1 − c/2) (−0.05 %), and makes the
//    `paper` coverage finite: 2π(2 ln(1/c) + 1) = 14.8 × 2π (derivation in the tests).
//    kMaxGatherCos = 1e6 bounds it above (a density of 3·10⁵ per steradian) so that no input
//    makes β zero or NaN.
//  - kMinHitCos: |D·n_y| / (|D| |n_y|) is clamped to ≥ 1e-6 (sign kept) in the transfer,
//    bounding the grazing stretch of the footprint at 10⁶; in practice the radius cap (the
//    scene diagonal) engages long before, so the floor only keeps the arithmetic finite. The
//    transfer is done in double, so the stretched vectors cannot overflow for any finite scene.
//  - The footprint radius is capped by the caller's maxRadius (the scene diagonal); a capped
//    footprint keeps its shape (both vectors are scaled down together), and a non-finite one
//    becomes a disc of radius maxRadius.
#include <cfloat>
#include <string>
#include <vector>

#include "stages/core/math.h"

namespace mg {

// FootprintFormula Definitions
// How the initial direction differentials are sized (ALGORITHM.md §3), with c = π p (cos θ for
// a cosine-sampled ray).
enum class FootprintFormula {
    kPaper,       // "paper": β = sqrt(2/M) / c, as printed in the paper (c = cos θ there)
    kSolidAngle,  // "solid-angle": β = 1 / sqrt(M c), each ray owns 1/(M p) = π/(M c) sr
};
// "paper" or "solid-angle".
const char *FootprintFormulaName(FootprintFormula formula);
// Returns false (and leaves *out alone) for anything but the two names above.
bool ParseFootprintFormula(const std::string &name, FootprintFormula *out);

constexpr float kMinGatherCos = 1e-3f;
constexpr float kMaxGatherCos = 1e6f;
constexpr float kMinHitCos = 1e-6f;

// Ray Differential Definitions
struct RayDifferential {
    Vec3 dPdu, dPdv;  // position differentials
    Vec3 dDdu, dDdv;  // direction differentials
};

// β of one of M gather rays drawn with density p = c / π (c = cos θ for cosine sampling): the
// radius of its footprint on the unit sphere. c is clamped to [kMinGatherCos, kMaxGatherCos]
// (NaN counts as 0), M to ≥ 1.
float InitialGatherBeta(FootprintFormula formula, int M, float cosTheta);

// Initial differentials of a gather ray with unit direction d: ∂P = 0, ∂D/∂u = β t₁,
// ∂D/∂v = β t₂ with t₁, t₂, d orthonormal. cosTheta is c = π p as for InitialGatherBeta.
RayDifferential InitialGatherDifferential(FootprintFormula formula, int M, const Vec3 &d,
                                          float cosTheta);

// Igehy's transfer of ray (d, rd) to its hit at ray parameter t on a plane with normal nY
// (any length, either side): ∂P' = ∂P + t ∂D + ∂t d with ∂t = −(∂P + t ∂D)·nY / (d·nY).
// Updates rd->dPdu and rd->dPdv; the direction differentials are left as they are (a diffuse
// hit ends the gather ray). With ∂P = 0 this is ALGORITHM.md's
// ∂P/∂u = t (∂D/∂u − ((∂D/∂u·n_y)/(D·n_y)) D).
void TransferDifferential(const Vec3 &d, float t, const Vec3 &nY, RayDifferential *rd);

// The position differential at the hit of a ray starting with ∂P = 0 (one of u, v).
Vec3 TransferDirectionDifferential(const Vec3 &d, float t, const Vec3 &nY, const Vec3 &dD);

// Footprint Definitions
// The footprint at a hit: the two position differentials and R = max(‖a‖, ‖b‖).
struct Footprint {
    Vec3 a, b;
    float radius = 0;
};

// R = max(‖dPdu‖, ‖dPdv‖), at most maxRadius. If R > maxRadius both vectors are scaled by
// maxRadius / R, so the ellipse keeps its shape and fits the search radius; if either is not
// finite the footprint becomes a disc of radius maxRadius (a = b = 0).
Footprint MakeFootprint(const Vec3 &dPdu, const Vec3 &dPdv, float maxRadius = FLT_MAX);

// Everything above for one gather ray: initial differentials, transfer to the hit (t, nY),
// capped footprint.
Footprint GatherRayFootprint(FootprintFormula formula, int M, const Vec3 &d, float cosTheta,
                             float t, const Vec3 &nY, float maxRadius = FLT_MAX);

// Layer Choice Definitions
struct LayerChoice {
    int layer = 0;             // the layer to average in (−1 when there are no layers)
    bool nearestOnly = false;  // R < r_0: take the nearest related estimate in layer 0
};

// radii: r_0 < r_1 < ... (r_k = r_0 f^k). If R < r_0 (or R is NaN): {0, nearestOnly}.
// Otherwise k = the layer whose radius is closest to R in log scale, then one finer:
// {clamp(k − 1, 0, L − 1), false}. Log scale because the radii are geometric: R is closer to
// r_k than to r_{k+1} iff R < sqrt(r_k r_{k+1}), so being too big or too small by the same
// factor weighs the same, and the choice does not change when the scene is scaled.
// Exactly at the geometric midpoint the finer layer wins.
LayerChoice ChooseLayer(float R, const std::vector<float> &radii);

// The closest-layer rule itself (ChooseLayer's k; atlas mode's layer, Christensen's rule): the
// k whose r_k is closest to R in log scale, the finer one at a geometric midpoint; 0 for R
// below r_0, NaN or no layers.
int ClosestLayer(float R, const std::vector<float> &radii);

// The ellipse's principal semi-axes (the singular vectors of [a b]): unit directions in the
// plane of a, b and lengths, major ≥ minor. A disc footprint (a = b = 0) has both = radius,
// in two directions perpendicular to n (the hit's normal, used only then and for a segment).
struct EllipseAxes {
    Vec3 major, minor;  // unit
    float majorLength = 0, minorLength = 0;
};
EllipseAxes FootprintAxes(const Footprint &fp, const Vec3 &n);

// pbrt's EWA rule: when major / minor > maxAniso the minor axis is widened to major / maxAniso
// (so a grazing footprint still spans a few estimates of the layer its minor axis picks). The
// result has orthogonal a (major) and b (minor) and the same radius; maxAniso ≥ 1.
Footprint ClampAnisotropy(const Footprint &fp, const Vec3 &n, float maxAniso);

// The layer of an area-weighted footprint average: ChooseLayer on the (clamped) minor axis
// (the layer whose radius is closest to it, then one finer), but nearestOnly only when the
// whole footprint (its major axis) is below r_0. `fp` must come from ClampAnisotropy.
LayerChoice ChooseFootprintLayer(const Footprint &fp, const std::vector<float> &radii);

// The radii r_0, r_1, ... r_{L-1} of a chain built with factor f, as the layer builder makes
// them (NextLayerRadius, formats/layer/layer_file.h).
std::vector<float> LayerRadii(float r0, float f, int numLayers);

// Footprint Ellipse Definitions
// Least squares d ≈ α a + β b in the plane of a, b (the component of d normal to the plane is
// ignored), inside when α² + β² ≤ 1. Built once per gather hit: α = ũ·d and β = w̃·d with the
// dual basis ũ = (‖b‖² a − (a·b) b) / det, w̃ = (‖a‖² b − (a·b) a) / det of the Gram matrix,
// so Contains is six multiply-adds and a compare.
// Degenerate footprints (a ∥ b to within sin² ≤ 1e-6, a zero vector, or a dual basis that does
// not fit a float) become the disc ‖d‖ ≤ radius, the conservative fallback of a search radius R.
class FootprintEllipse {
   public:
    FootprintEllipse() = default;
    FootprintEllipse(const Vec3 &a, const Vec3 &b, float radius);
    explicit FootprintEllipse(const Footprint &fp) : FootprintEllipse(fp.a, fp.b, fp.radius) {}

    bool Contains(const Vec3 &d) const {
        if (isDisc_) return Dot(d, d) <= radius2_;
        float alpha = Dot(dualA_, d), beta = Dot(dualB_, d);
        return alpha * alpha + beta * beta <= 1.0f;
    }
    // The least-squares coordinates (α, β) of d; for a disc, α = ‖d‖ / radius and β = 0.
    void Coordinates(const Vec3 &d, float *alpha, float *beta) const;
    bool IsDisc() const { return isDisc_; }
    // The dual basis (zero for a disc) and radius², for callers that test several d at a time
    // with exactly the arithmetic of Contains.
    const Vec3 &DualA() const { return dualA_; }
    const Vec3 &DualB() const { return dualB_; }
    float Radius2() const { return radius2_; }

   private:
    Vec3 dualA_, dualB_;
    float radius2_ = 0;
    bool isDisc_ = true;
};

}  // namespace mg
