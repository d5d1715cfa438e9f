#include "stages/render/gather_directions.h"

#include <algorithm>
#include <cmath>

#include "stages/core/sampling.h"
#include "stages/render/guide_distribution.h"

namespace mg {

// Rounding to float can land on hi (e.g. (9 + 0.99999994) / 10 rounds to 1.0f), which would put
// the sample in the next stratum, or at u = 1 outside CosineHemisphere's domain; nudge it back.
float JitterInStratum(double lo, double hi, float xi) {
    float u = float(lo + double(xi) * (hi - lo));
    if (double(u) >= hi) u = std::nextafter(float(hi), 0.0f);
    if (double(u) < lo) u = std::nextafter(float(lo), 1.0f);
    return u;
}

std::vector<int> GatherStrataColumns(int M) {
    M = std::max(M, 1);
    int rows = int(std::sqrt(double(M)));
    while (rows > 1 && M % rows != 0) --rows;
    if (M / rows <= 2 * rows) return std::vector<int>(rows, M / rows);
    // Badly factoring M: near-square rows of unequal length (the longer rows last).
    rows = std::max(1, int(std::lround(std::sqrt(double(M)))));
    std::vector<int> cols(rows, M / rows);
    for (int i = rows - (M % rows); i < rows; ++i) ++cols[i];
    return cols;
}

void GatherDirections(const Vec3 &n, int M, Rng &rng, std::vector<Vec3> *dirs,
                      std::vector<float> *cosTheta, std::vector<float> *squareSamples) {
    M = std::max(M, 1);
    const std::vector<int> cols = GatherStrataColumns(M);
    Vec3 t1, t2;
    OrthonormalBasis(n, &t1, &t2);
    dirs->resize(M);
    cosTheta->resize(M);
    if (squareSamples) squareSamples->resize(2 * size_t(M));
    int index = 0, rowStart = 0;
    for (int c : cols) {
        const double v0 = double(rowStart) / M, v1 = double(rowStart + c) / M;
        for (int j = 0; j < c; ++j, ++index) {
            float u1 = JitterInStratum(double(j) / c, double(j + 1) / c, rng.Uniform());
            float u2 = JitterInStratum(v0, v1, rng.Uniform());
            Vec3 local = CosineHemisphere(u1, u2);
            (*dirs)[index] = ToWorld(local, t1, t2, n);
            (*cosTheta)[index] = local.z;
            if (squareSamples) {
                (*squareSamples)[2 * index] = u1;
                (*squareSamples)[2 * index + 1] = u2;
            }
        }
        rowStart += c;
    }
}

}  // namespace mg

namespace mg {

// PixelGatherStrata Methods
PixelGatherStrata::PixelGatherStrata(int M, int spp)
    : M_(std::max(M, 1)), spp_(std::max(spp, 1)), cols_(GatherStrataColumns(M_)),
      subCols_(GatherStrataColumns(spp_)) {
    for (int i = 0; i < int(cols_.size()); ++i) rowOf_.insert(rowOf_.end(), cols_[i], i);
    for (int i = 0; i < int(subCols_.size()); ++i) subRowOf_.insert(subRowOf_.end(), subCols_[i], i);
    perm_.resize(size_t(M_) * spp_);
    for (int j = 0; j < M_; ++j)
        for (int s = 0; s < spp_; ++s) perm_[size_t(j) * spp_ + s] = uint32_t(s);
}

void PixelGatherStrata::Shuffle(Rng &rng) {
    if (spp_ == 1) return;
    // Fisher–Yates per stratum, from the identity each time: the result depends on this
    // pixel's draws only.
    for (int j = 0; j < M_; ++j) {
        uint32_t *p = &perm_[size_t(j) * spp_];
        for (int s = 0; s < spp_; ++s) p[s] = uint32_t(s);
        for (int s = spp_ - 1; s > 0; --s) {
            const int k = std::min(int(rng.Uniform() * float(s + 1)), s);
            std::swap(p[s], p[k]);
        }
    }
}

void PixelGatherStrata::Points(int sample, Rng &rng, float *square) const {
    // Stratum (row i, column j of cols[i]) spans u1 ∈ [j, j+1)/c, u2 ∈ [R, R + c)/M with
    // c = cols[i], R = the strata before row i. Its sub-stratum (row a, column b of
    // subCols[a]) spans u1 ∈ [j·d + b, j·d + b + 1)/(c·d) (d = subCols[a]) and
    // u2 ∈ [R·spp + c·A, R·spp + c·(A + d))/(M·spp) (A = the sub-strata before row a): integer
    // numerators, so spp = 1 gives GatherDirections' bounds bit for bit.
    int index = 0, rowStart = 0;
    for (int i = 0; i < int(cols_.size()); ++i) {
        const int64_t c = cols_[i];
        for (int j = 0; j < c; ++j, ++index) {
            const int sub = int(perm_[size_t(index) * spp_ + sample]);
            const int a = subRowOf_[sub];
            int subStart = 0;
            for (int r = 0; r < a; ++r) subStart += subCols_[r];
            const int64_t d = subCols_[a], b = sub - subStart;
            const double x0 = double(j * d + b) / double(c * d),
                         x1 = double(j * d + b + 1) / double(c * d);
            const int64_t ybase = int64_t(rowStart) * spp_;
            const double y0 = double(ybase + c * subStart) / double(int64_t(M_) * spp_),
                         y1 = double(ybase + c * (subStart + d)) / double(int64_t(M_) * spp_);
            square[2 * index] = JitterInStratum(x0, x1, rng.Uniform());
            square[2 * index + 1] = JitterInStratum(y0, y1, rng.Uniform());
        }
        rowStart += int(c);
    }
}

void PixelSamplePosition(int spp, const std::vector<int> &cols, int s, float jx, float jy,
                         float *sx, float *sy) {
    int row = 0, start = 0;
    while (row + 1 < int(cols.size()) && s >= start + cols[row]) start += cols[row++];
    const int c = cols[row];
    *sx = JitterInStratum(double(s - start) / c, double(s - start + 1) / c, jx);
    *sy = JitterInStratum(double(start) / spp, double(start + c) / spp, jy);
}

// GatherRays Methods
namespace {
float MixturePiPdf(const GuideDistribution &guide, float mix, const Vec3 &w, float cosPlus) {
    return mix * kPi * guide.Pdf(w) + (1 - mix) * cosPlus;
}
}  // namespace

float GatherPiPdf(const Vec3 &n, const GuideDistribution *guide, float mix, const Vec3 &w) {
    const float c = std::max(Dot(w, n), 0.0f);
    return guide ? MixturePiPdf(*guide, mix, w, c) : c;
}

void MapGatherDirections(const Vec3 &n, const GuideDistribution *guide, float mix,
                         const float *square, int M, GatherRays *out) {
    M = std::max(M, 1);
    out->dirs.resize(M);
    out->cosTheta.resize(M);
    out->weight.resize(M);
    out->equivalentCos.resize(M);
    Vec3 t1, t2;
    OrthonormalBasis(n, &t1, &t2);
    for (int j = 0; j < M; ++j) {
        const float u1 = square[2 * j], u2 = square[2 * j + 1];
        if (!guide) {
            const Vec3 local = CosineHemisphere(u1, u2);
            out->dirs[j] = ToWorld(local, t1, t2, n);
            out->cosTheta[j] = local.z;
            out->weight[j] = 1;
            out->equivalentCos[j] = local.z;
            continue;
        }
        Vec3 d;
        float cosTheta;
        if (u1 < mix) {
            d = guide->Sample(std::min(u1 / mix, std::nextafter(1.0f, 0.0f)), u2);
            cosTheta = Dot(d, n);
        } else {
            const float v1 = std::min((u1 - mix) / (1 - mix), std::nextafter(1.0f, 0.0f));
            const Vec3 local = CosineHemisphere(v1, u2);
            d = ToWorld(local, t1, t2, n);
            cosTheta = local.z;
        }
        const float c = std::max(cosTheta, 0.0f);
        // π p: the mixture's density in units of a cosine-sampled ray's.
        const float piPdf = MixturePiPdf(*guide, mix, d, c);
        out->dirs[j] = d;
        out->cosTheta[j] = cosTheta;
        out->weight[j] = c > 0 && piPdf > 0 ? c / piPdf : 0.0f;
        out->equivalentCos[j] = piPdf;
    }
}

}  // namespace mg
