#include "stages/render/differentials.h"

#include <algorithm>
#include <cmath>

#include "formats/layer/layer_file.h"

namespace mg {

// FootprintFormula Methods
const char *FootprintFormulaName(FootprintFormula formula) {
    return formula == FootprintFormula::kPaper ? "paper" : "solid-angle";
}

bool ParseFootprintFormula(const std::string &name, FootprintFormula *out) {
    if (name == "paper") {
        *out = FootprintFormula::kPaper;
    } else if (name == "solid-angle") {
        *out = FootprintFormula::kSolidAngle;
    } else {
        return false;
    }
    return true;
}

// Initial Differential Methods
float InitialGatherBeta(FootprintFormula formula, int M, float cosTheta) {
    // Written so that NaN falls to the floor too.
    double c = cosTheta >= kMinGatherCos ? double(std::min(cosTheta, kMaxGatherCos)) : kMinGatherCos;
    double m = std::max(M, 1);
    if (formula == FootprintFormula::kPaper) return float(std::sqrt(2.0 / m) / c);
    return float(1.0 / std::sqrt(m * c));
}

RayDifferential InitialGatherDifferential(FootprintFormula formula, int M, const Vec3 &d,
                                          float cosTheta) {
    float beta = InitialGatherBeta(formula, M, cosTheta);
    Vec3 t1, t2;
    OrthonormalBasis(d, &t1, &t2);
    RayDifferential rd;
    rd.dDdu = t1 * beta;
    rd.dDdv = t2 * beta;
    return rd;
}

// Transfer Methods
namespace {

// d·n with |d·n| ≥ kMinHitCos·|d|·|n| and its sign kept (+0 counts as positive).
double ClampedDot(const Vec3d &d, const Vec3d &n) {
    double dn = Dot(d, n);
    double floor = double(kMinHitCos) * std::sqrt(Dot(d, d) * Dot(n, n));
    if (!(std::fabs(dn) >= floor)) dn = std::copysign(floor, dn);
    return dn;
}

Vec3d TransferOne(const Vec3d &d, double t, const Vec3d &n, double dn, const Vec3d &dP,
                  const Vec3d &dD) {
    Vec3d q = dP + dD * t;
    double dt = dn != 0 ? -Dot(q, n) / dn : 0;  // dn is 0 only for a zero d or n
    return q + d * dt;
}

}  // namespace

void TransferDifferential(const Vec3 &d, float t, const Vec3 &nY, RayDifferential *rd) {
    const Vec3d dd(d), nd(nY);
    const double dn = ClampedDot(dd, nd);
    rd->dPdu = Vec3(TransferOne(dd, t, nd, dn, Vec3d(rd->dPdu), Vec3d(rd->dDdu)));
    rd->dPdv = Vec3(TransferOne(dd, t, nd, dn, Vec3d(rd->dPdv), Vec3d(rd->dDdv)));
}

Vec3 TransferDirectionDifferential(const Vec3 &d, float t, const Vec3 &nY, const Vec3 &dD) {
    const Vec3d dd(d), nd(nY);
    return Vec3(TransferOne(dd, t, nd, ClampedDot(dd, nd), Vec3d(), Vec3d(dD)));
}

// Footprint Methods
Footprint MakeFootprint(const Vec3 &dPdu, const Vec3 &dPdv, float maxRadius) {
    Footprint fp;
    if (!IsFinite(dPdu) || !IsFinite(dPdv)) {
        fp.radius = maxRadius;
        return fp;
    }
    // In double: a finite float vector can have a squared length beyond FLT_MAX.
    double r = std::sqrt(std::max(LengthSquared(Vec3d(dPdu)), LengthSquared(Vec3d(dPdv))));
    double scale = r > double(maxRadius) ? double(maxRadius) / r : 1.0;
    fp.a = Vec3(Vec3d(dPdu) * scale);
    fp.b = Vec3(Vec3d(dPdv) * scale);
    fp.radius = float(std::min(r, double(maxRadius)));
    return fp;
}

Footprint GatherRayFootprint(FootprintFormula formula, int M, const Vec3 &d, float cosTheta,
                             float t, const Vec3 &nY, float maxRadius) {
    RayDifferential rd = InitialGatherDifferential(formula, M, d, cosTheta);
    TransferDifferential(d, t, nY, &rd);
    return MakeFootprint(rd.dPdu, rd.dPdv, maxRadius);
}

// Layer Choice Methods
LayerChoice ChooseLayer(float R, const std::vector<float> &radii) {
    LayerChoice choice;
    const int numLayers = int(radii.size());
    if (numLayers == 0) {
        choice.layer = -1;
        choice.nearestOnly = true;
        return choice;
    }
    if (!(R >= radii[0])) {
        choice.nearestOnly = true;
        return choice;
    }
    choice.layer = std::clamp(ClosestLayer(R, radii) - 1, 0, numLayers - 1);
    return choice;
}

int ClosestLayer(float R, const std::vector<float> &radii) {
    // Step up while R is beyond the geometric mean of this radius and the next (compared
    // squared, in double, so no logarithm and no overflow).
    const double r2 = double(R) * double(R);
    int k = 0;
    while (k + 1 < int(radii.size()) && r2 > double(radii[k]) * double(radii[k + 1])) ++k;
    return k;
}

EllipseAxes FootprintAxes(const Footprint &fp, const Vec3 &n) {
    EllipseAxes axes;
    const Vec3d a(fp.a), b(fp.b);
    const double aa = Dot(a, a), bb = Dot(b, b), ab = Dot(a, b);
    Vec3 t1, t2;
    if (!(aa > 0 || bb > 0)) {  // a disc of the search radius
        OrthonormalBasis(n, &t1, &t2);
        axes.major = t1;
        axes.minor = t2;
        axes.majorLength = axes.minorLength = fp.radius;
        return axes;
    }
    // Eigenvalues of the Gram matrix [[aa, ab], [ab, bb]]: the squared semi-axes.
    // (No hypot: squares of floats squared again stay far inside double's range.)
    const double e = 0.5 * (aa - bb), half = 0.5 * (aa + bb), d = std::sqrt(e * e + ab * ab);
    const double l1 = half + d, l2 = std::max(half - d, 0.0);
    // Eigenvector of l1 in (alpha, beta), from the better conditioned of the two forms.
    double va = ab, vb = l1 - aa;
    if (std::fabs(l1 - bb) + std::fabs(ab) > std::fabs(va) + std::fabs(vb)) va = l1 - bb, vb = ab;
    Vec3d major = a * va + b * vb;
    if (!(LengthSquared(major) > 0)) major = aa >= bb ? a : b;
    axes.major = Vec3(Normalize(major));
    Vec3 minor = Cross(n, axes.major);
    if (LengthSquared(minor) > 0) {
        axes.minor = Normalize(minor);
    } else {
        OrthonormalBasis(n, &t1, &t2);
        axes.minor = t2;
    }
    axes.majorLength = float(std::sqrt(l1));
    axes.minorLength = float(std::sqrt(l2));
    return axes;
}

Footprint ClampAnisotropy(const Footprint &fp, const Vec3 &n, float maxAniso) {
    const EllipseAxes axes = FootprintAxes(fp, n);
    const float minor = std::max(axes.minorLength, axes.majorLength / std::max(maxAniso, 1.0f));
    Footprint out;
    out.a = axes.major * axes.majorLength;
    out.b = axes.minor * minor;
    out.radius = fp.radius;
    return out;
}

LayerChoice ChooseFootprintLayer(const Footprint &fp, const std::vector<float> &radii) {
    LayerChoice choice = ChooseLayer(Length(fp.b), radii);
    if (radii.empty()) return choice;
    choice.nearestOnly = !(fp.radius >= radii[0]);
    if (choice.nearestOnly) choice.layer = 0;
    return choice;
}

std::vector<float> LayerRadii(float r0, float f, int numLayers) {
    std::vector<float> radii(std::max(numLayers, 0));
    float r = r0;
    for (float &radius : radii) {
        radius = r;
        r = NextLayerRadius(r, f);
    }
    return radii;
}

// FootprintEllipse Methods
FootprintEllipse::FootprintEllipse(const Vec3 &a, const Vec3 &b, float radius) {
    constexpr double kMinSin2 = 1e-6;  // a and b closer than 0.06° to parallel: a segment
    radius2_ = radius * radius;
    isDisc_ = true;
    const Vec3d ad(a), bd(b);
    const double aa = Dot(ad, ad), bb = Dot(bd, bd), ab = Dot(ad, bd);
    const double det = aa * bb - ab * ab;
    if (!(aa > 0) || !(bb > 0) || !(det > kMinSin2 * aa * bb) || !std::isfinite(det)) return;
    const Vec3 dualA(Vec3d(ad * bb - bd * ab) / det), dualB(Vec3d(bd * aa - ad * ab) / det);
    if (!IsFinite(dualA) || !IsFinite(dualB)) return;
    dualA_ = dualA;
    dualB_ = dualB;
    isDisc_ = false;
}

void FootprintEllipse::Coordinates(const Vec3 &d, float *alpha, float *beta) const {
    if (isDisc_) {
        float len = Length(d);
        *alpha = radius2_ > 0 ? len / std::sqrt(radius2_) : (len > 0 ? INFINITY : 0.0f);
        *beta = 0;
        return;
    }
    *alpha = Dot(dualA_, d);
    *beta = Dot(dualB_, d);
}

}  // namespace mg
