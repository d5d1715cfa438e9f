#include "stages/render/guide_binning.h"

#include <algorithm>
#include <cmath>

#include <immintrin.h>

#include "formats/common/cpu_features.h"
#include "stages/render/guide_distribution.h"

namespace mg {

namespace {

inline void BinOne(const GuideRecord &rec, const Vec3 &p, const Vec3 &n, const Vec3 &t1,
                   const Vec3 &t2, float minD2, float *mass) {
    const Vec3 v = Vec3(rec.p[0], rec.p[1], rec.p[2]) - p;
    const float z = Dot(v, n);
    if (!(z > 0)) return;
    const float d2 = Dot(v, v), d = std::sqrt(d2);
    // cos θ_p / d_p² = z / d³, with d_p² floored.
    mass[GuideBinOf(Dot(v, t1), Dot(v, t2), z)] += rec.w * (z / d) / std::max(d2, minD2);
}

void BinScalar(const GuideRecord *records, size_t count, const Vec3 &p, const Vec3 &n,
               const Vec3 &t1, const Vec3 &t2, float minD2, float *mass) {
    for (size_t i = 0; i < count; ++i) BinOne(records[i], p, n, t1, t2, minD2, mass);
}

#if defined(MG_AVX2_TARGET)
// BinOne on eight records at a time: the same operations in the same order (no FMA: the target
// is avx2 alone), then the masses added to the table one record at a time, in record order.
#pragma GCC push_options
#pragma GCC target("avx2")
void BinAvx2(const GuideRecord *records, size_t count, const Vec3 &p, const Vec3 &n,
             const Vec3 &t1, const Vec3 &t2, float minD2, float *mass) {
    const __m256 px = _mm256_set1_ps(p.x), py = _mm256_set1_ps(p.y), pz = _mm256_set1_ps(p.z);
    const __m256 nx = _mm256_set1_ps(n.x), ny = _mm256_set1_ps(n.y), nz = _mm256_set1_ps(n.z);
    const __m256 ax1 = _mm256_set1_ps(t1.x), ay1 = _mm256_set1_ps(t1.y),
                 az1 = _mm256_set1_ps(t1.z);
    const __m256 ax2 = _mm256_set1_ps(t2.x), ay2 = _mm256_set1_ps(t2.y),
                 az2 = _mm256_set1_ps(t2.z);
    const __m256 floor2 = _mm256_set1_ps(minD2), zero = _mm256_setzero_ps();
    const __m256 rows = _mm256_set1_ps(float(kGuideRows));
    const __m256 tan1 = _mm256_set1_ps(0.19891237f), tan2 = _mm256_set1_ps(0.41421356f),
                 tan3 = _mm256_set1_ps(0.66817864f);
    const __m256 signMask = _mm256_set1_ps(-0.0f);
    const __m256i lastRow = _mm256_set1_epi32(kGuideRows - 1), seven = _mm256_set1_epi32(7),
                  fifteen = _mm256_set1_epi32(15), cols = _mm256_set1_epi32(kGuideCols);
    alignas(32) int bins[8];
    alignas(32) float vals[8];
    size_t i = 0;
    for (; i + 8 <= count; i += 8) {
        // Records i..i+7 (x y z w each) to lanes: 0-3 hold records i, i+2, i+4, i+6 and
        // 4-7 records i+1, i+3, i+5, i+7 (two 4 × 4 transposes, one per 128-bit half).
        const float *f = records[i].p;
        const __m256 a = _mm256_loadu_ps(f), b = _mm256_loadu_ps(f + 8),
                     c = _mm256_loadu_ps(f + 16), d = _mm256_loadu_ps(f + 24);
        const __m256 ab0 = _mm256_unpacklo_ps(a, b), ab1 = _mm256_unpackhi_ps(a, b),
                     cd0 = _mm256_unpacklo_ps(c, d), cd1 = _mm256_unpackhi_ps(c, d);
        const __m256 rx = _mm256_shuffle_ps(ab0, cd0, 0x44), ry = _mm256_shuffle_ps(ab0, cd0, 0xEE),
                     rz = _mm256_shuffle_ps(ab1, cd1, 0x44), rw = _mm256_shuffle_ps(ab1, cd1, 0xEE);
        const __m256 vx = _mm256_sub_ps(rx, px), vy = _mm256_sub_ps(ry, py),
                     vz = _mm256_sub_ps(rz, pz);
        auto dot = [&](__m256 ux, __m256 uy, __m256 uz) {
            return _mm256_add_ps(_mm256_add_ps(_mm256_mul_ps(vx, ux), _mm256_mul_ps(vy, uy)),
                                 _mm256_mul_ps(vz, uz));
        };
        const __m256 z = dot(nx, ny, nz);
        const int above = _mm256_movemask_ps(_mm256_cmp_ps(z, zero, _CMP_GT_OQ));
        if (!above) continue;
        const __m256 d2 = dot(vx, vy, vz), dist = _mm256_sqrt_ps(d2);
        // std::max(d2, minD2) keeps d2 unless d2 < minD2.
        const __m256 val = _mm256_div_ps(_mm256_mul_ps(rw, _mm256_div_ps(z, dist)),
                                         _mm256_max_ps(floor2, d2));
        const __m256 x = dot(ax1, ay1, az1), y = dot(ax2, ay2, az2);
        // GuideBinOf, lane by lane.
        const __m256 r2 = _mm256_add_ps(_mm256_mul_ps(x, x), _mm256_mul_ps(y, y));
        const __m256 s = _mm256_div_ps(r2, _mm256_add_ps(r2, _mm256_mul_ps(z, z)));
        const __m256i row = _mm256_min_epi32(_mm256_cvttps_epi32(_mm256_mul_ps(s, rows)), lastRow);
        const __m256 absX = _mm256_andnot_ps(signMask, x), absY = _mm256_andnot_ps(signMask, y);
        const __m256 hi = _mm256_max_ps(absX, absY), lo = _mm256_min_ps(absX, absY);
        // Each true comparison is −1.
        const __m256i k = _mm256_sub_epi32(
            _mm256_setzero_si256(),
            _mm256_add_epi32(
                _mm256_add_epi32(
                    _mm256_castps_si256(_mm256_cmp_ps(lo, _mm256_mul_ps(tan1, hi), _CMP_GE_OQ)),
                    _mm256_castps_si256(_mm256_cmp_ps(lo, _mm256_mul_ps(tan2, hi), _CMP_GE_OQ))),
                _mm256_castps_si256(_mm256_cmp_ps(lo, _mm256_mul_ps(tan3, hi), _CMP_GE_OQ))));
        const __m256i xMajor = _mm256_castps_si256(_mm256_cmp_ps(absX, absY, _CMP_GE_OQ));
        const __m256i q = _mm256_blendv_epi8(_mm256_sub_epi32(seven, k), k, xMajor);
        const __m256i below = _mm256_castps_si256(_mm256_cmp_ps(y, zero, _CMP_LT_OQ));
        const __m256i left = _mm256_castps_si256(_mm256_cmp_ps(x, zero, _CMP_LT_OQ));
        const __m256i flip = _mm256_xor_si256(left, below);  // −1 where flipped
        // col = 16 below + flip (15 − 2q) + q
        const __m256i flipped = _mm256_and_si256(flip, _mm256_sub_epi32(fifteen, _mm256_add_epi32(q, q)));
        const __m256i col = _mm256_add_epi32(
            _mm256_add_epi32(_mm256_and_si256(below, _mm256_set1_epi32(16)), flipped), q);
        _mm256_store_si256(reinterpret_cast<__m256i *>(bins),
                           _mm256_add_epi32(_mm256_mullo_epi32(row, cols), col));
        _mm256_store_ps(vals, val);
        for (int j = 0; j < 8; ++j) {
            const int lane = (j & 1) * 4 + (j >> 1);  // record i + j
            if (above >> lane & 1) mass[bins[lane]] += vals[lane];
        }
    }
    BinScalar(records + i, count - i, p, n, t1, t2, minD2, mass);
}
#pragma GCC pop_options
#endif

}  // namespace

void BinGuideRecords(const std::vector<GuideRecord> &records, const Vec3 &p, const Vec3 &n,
                     const Vec3 &t1, const Vec3 &t2, float minD2, float *mass,
                     GuideBinningKernel kernel) {
    std::fill(mass, mass + kGuideBins, 0.0f);
#if defined(MG_AVX2_TARGET)
    if (kernel == GuideBinningKernel::kAvx2 && CpuHasAvx2())
        return BinAvx2(records.data(), records.size(), p, n, t1, t2, minD2, mass);
#endif
    BinScalar(records.data(), records.size(), p, n, t1, t2, minD2, mass);
}

GuideBinningKernel BestGuideBinningKernel() {
    return CpuHasAvx2() ? GuideBinningKernel::kAvx2 : GuideBinningKernel::kScalar;
}

}  // namespace mg
