#include "stages/render/gather_directions.h"

#include <algorithm>
#include <cmath>

#include "stages/core/sampling.h"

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
