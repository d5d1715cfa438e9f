#include "stages/render/guide_distribution.h"

#include <algorithm>
#include <cmath>

namespace mg {

// GuideDistribution Methods
bool BuildGuideCdf(const float *values, float *cdf) {
    double rowSum[kGuideRows], total = 0;
    for (int r = 0; r < kGuideRows; ++r) {
        rowSum[r] = 0;
        for (int c = 0; c < kGuideCols; ++c) {
            const float v = values[r * kGuideCols + c];
            if (!(v >= 0) || !std::isfinite(v)) return false;
            rowSum[r] += v;
        }
        total += rowSum[r];
    }
    if (!(total > 0) || !std::isfinite(total)) return false;
    // Cumulative sums in double, rounded once: the CDFs are non-decreasing and end at 1 exactly.
    double run = 0;
    cdf[0] = 0;
    for (int r = 0; r < kGuideRows; ++r) {
        run += rowSum[r];
        cdf[r + 1] = float(run / total);
    }
    cdf[kGuideRows] = 1;
    for (int r = 0; r < kGuideRows; ++r) {
        float *col = cdf + kGuideRows + 1 + r * (kGuideCols + 1);
        col[0] = 0;
        double c = 0;
        for (int k = 0; k < kGuideCols; ++k) {
            c += values[r * kGuideCols + k];
            // An empty row is never sampled (its row CDF step is 0); any valid CDF will do.
            col[k + 1] = rowSum[r] > 0 ? float(c / rowSum[r]) : float(k + 1) / kGuideCols;
        }
        col[kGuideCols] = 1;
    }
    return true;
}

GuideDistribution::GuideDistribution(const float *cdf, const Vec3 &n) : cdf_(cdf), n_(n) {
    OrthonormalBasis(n_, &t1_, &t2_);
}

namespace {

// The step of `cdf` (count + 1 values, 0 … 1) that holds u ∈ [0, 1), and u's position in it.
int Invert(const float *cdf, int count, float u, float *remainder) {
    int i = int(std::upper_bound(cdf, cdf + count + 1, u) - cdf) - 1;
    i = std::clamp(i, 0, count - 1);
    const float width = cdf[i + 1] - cdf[i];
    float a = width > 0 ? (u - cdf[i]) / width : 0.5f;
    *remainder = std::clamp(a, 0.0f, std::nextafter(1.0f, 0.0f));
    return i;
}

}  // namespace

Vec3 GuideDistribution::Sample(float u1, float u2) const {
    float a, b;
    const int r = Invert(cdf_, kGuideRows, u1, &a);
    const int c = Invert(cdf_ + kGuideRows + 1 + r * (kGuideCols + 1), kGuideCols, u2, &b);
    const float s = std::min((r + a) / kGuideRows, std::nextafter(1.0f, 0.0f));
    const float phi = 2 * kPi * ((c + b) / kGuideCols);
    const float sinTheta = std::sqrt(s), cosTheta = std::sqrt(1 - s);
    return t1_ * (sinTheta * std::cos(phi)) + t2_ * (sinTheta * std::sin(phi)) + n_ * cosTheta;
}

float GuideDistribution::BinDensity(int row, int col) const {
    const float *c = cdf_ + kGuideRows + 1 + row * (kGuideCols + 1);
    return (cdf_[row + 1] - cdf_[row]) * (c[col + 1] - c[col]) * float(kGuideBins);
}

float GuideDistribution::Pdf(const Vec3 &w) const {
    const float cosTheta = Dot(w, n_);
    if (!(cosTheta > 0)) return 0;
    const int bin = GuideBinOf(Dot(w, t1_), Dot(w, t2_), cosTheta);
    return BinDensity(bin / kGuideCols, bin % kGuideCols) * cosTheta * (1 / kPi);
}

}  // namespace mg
