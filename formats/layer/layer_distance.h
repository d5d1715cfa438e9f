#pragma once
// The layer queries' squared distances and the least of them (IrradianceLayer::Nearest), in
// SSE2 and, where the CPU has it, AVX2: every path does the same float operations in the same
// order, so the answers do not depend on which runs.
#include <algorithm>
#include <cmath>
#include <cstdint>

#if defined(__SSE2__)
#include <emmintrin.h>
#include <immintrin.h>
#include <xmmintrin.h>
#endif

#include "formats/common/cpu_features.h"
#include "formats/common/math.h"
#include "formats/layer/layer_estimate.h"

namespace mg {
namespace layer_detail {

// d2[j] = |e[j].position - p|^2 for j < n (n <= 4), computed as dx*dx + dy*dy + dz*dz in float
// in that order, the queries' one distance.
inline void Distance2x4(const LayerEstimate *e, uint32_t n, const Vec3 &p, float d2[4]) {
#if defined(__SSE2__)
    if (n == 4) {
        __m128 x = _mm_loadu_ps(e[0].position), y = _mm_loadu_ps(e[1].position),
               z = _mm_loadu_ps(e[2].position), w = _mm_loadu_ps(e[3].position);
        _MM_TRANSPOSE4_PS(x, y, z, w);
        const __m128 dx = _mm_sub_ps(x, _mm_set1_ps(p.x)), dy = _mm_sub_ps(y, _mm_set1_ps(p.y)),
                     dz = _mm_sub_ps(z, _mm_set1_ps(p.z));
        const __m128 v = _mm_add_ps(_mm_add_ps(_mm_mul_ps(dx, dx), _mm_mul_ps(dy, dy)),
                                    _mm_mul_ps(dz, dz));
        _mm_storeu_ps(d2, v);
        return;
    }
#endif
    for (uint32_t j = 0; j < n; ++j) {
        const float dx = e[j].position[0] - p.x, dy = e[j].position[1] - p.y,
                    dz = e[j].position[2] - p.z;
        d2[j] = dx * dx + dy * dy + dz * dz;
    }
}
#if defined(MG_AVX2_TARGET)
// Distance2x4 on eight estimates e[0..7] with AVX2 (no FMA: every lane rounds as the scalar
// code does). For CPUs where CpuHasAvx2().
__attribute__((target("avx2"))) inline void Distance2x8(const LayerEstimate *e, const Vec3 &p,
                                                        float d2[8]) {
    // Estimates j and j + 4 in the low and high halves (no lambda: it would not be avx2 code).
#define MG_PAIR(j)                                                                      \
    _mm256_insertf128_ps(_mm256_castps128_ps256(_mm_loadu_ps(e[j].position)),          \
                         _mm_loadu_ps(e[(j) + 4].position), 1)
    const __m256 a = MG_PAIR(0), b = MG_PAIR(1), c = MG_PAIR(2), d = MG_PAIR(3);
#undef MG_PAIR
    const __m256 ab = _mm256_unpacklo_ps(a, b), cd = _mm256_unpacklo_ps(c, d),
                 abz = _mm256_unpackhi_ps(a, b), cdz = _mm256_unpackhi_ps(c, d);
    const __m256 x = _mm256_shuffle_ps(ab, cd, 0x44), y = _mm256_shuffle_ps(ab, cd, 0xEE),
                 z = _mm256_shuffle_ps(abz, cdz, 0x44);
    const __m256 dx = _mm256_sub_ps(x, _mm256_set1_ps(p.x)), dy = _mm256_sub_ps(y, _mm256_set1_ps(p.y)),
                 dz = _mm256_sub_ps(z, _mm256_set1_ps(p.z));
    const __m256 v = _mm256_add_ps(_mm256_add_ps(_mm256_mul_ps(dx, dx), _mm256_mul_ps(dy, dy)),
                                   _mm256_mul_ps(dz, dz));
    _mm256_storeu_ps(d2, v);
}
// Distance2x8 over e[0 .. n - n % 8), in one call: an avx2 function is not inlined into its
// caller, so a call per eight estimates cost more than the distances. Returns n - n % 8.
__attribute__((target("avx2"))) inline uint32_t Distance2Avx2(const LayerEstimate *e, uint32_t n,
                                                               const Vec3 &p, float *d2) {
    uint32_t i = 0;
    for (; i + 8 <= n; i += 8) Distance2x8(e + i, p, d2 + i);
    return i;
}
#endif

// d2[j] = |e[j].position - p|^2 for every j < n: AVX2 eight at a time where the CPU has it,
// then Distance2x4.
inline void Distances(const LayerEstimate *e, uint32_t n, const Vec3 &p, float *d2) {
    uint32_t i = 0;
#if defined(MG_AVX2_TARGET)
    if (n >= 8 && CpuHasAvx2()) i = Distance2Avx2(e, n, p, d2);
#endif
    for (; i < n; i += 4) Distance2x4(e + i, std::min<uint32_t>(4, n - i), p, d2 + i);
}

// The lane j < n of the least d2[j] (the lowest such j on ties; NaN lanes are skipped); false
// when every lane is NaN or n is 0. LowestDistanceFrom folds lanes first..n-1 into
// (*best, *lane, *found); the tail after the AVX2 part.
inline void LowestDistanceFrom(const float *d2, uint32_t first, uint32_t n, float *best,
                               uint32_t *lane, bool *found) {
    for (uint32_t j = first; j < n; ++j)
        if (d2[j] < *best || (!*found && d2[j] == d2[j])) {
            *best = d2[j];
            *lane = j;
            *found = true;
        }
}
#if defined(MG_AVX2_TARGET)
// LowestDistance's first n - n % 8 lanes, eight at a time: each SIMD lane keeps the least of
// its residue class (the earliest on ties), then the least of those, lowest index on ties.
__attribute__((target("avx2"))) inline uint32_t LowestDistanceAvx2(const float *d2, uint32_t n,
                                                                  float *best, uint32_t *lane,
                                                                  bool *found) {
    __m256 vmin = _mm256_set1_ps(INFINITY);
    __m256i vidx = _mm256_set1_epi32(-1), idx = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
    const __m256i none = _mm256_set1_epi32(-1), eight = _mm256_set1_epi32(8);
    uint32_t i = 0;
    for (; i + 8 <= n; i += 8) {
        const __m256 v = _mm256_loadu_ps(d2 + i);
        const __m256 untaken = _mm256_castsi256_ps(_mm256_cmpeq_epi32(vidx, none));
        const __m256 take = _mm256_or_ps(_mm256_cmp_ps(v, vmin, _CMP_LT_OQ),
                                         _mm256_and_ps(untaken, _mm256_cmp_ps(v, v, _CMP_ORD_Q)));
        vmin = _mm256_blendv_ps(vmin, v, take);
        vidx = _mm256_castps_si256(
            _mm256_blendv_ps(_mm256_castsi256_ps(vidx), _mm256_castsi256_ps(idx), take));
        idx = _mm256_add_epi32(idx, eight);
    }
    // The least over the lanes, then the lowest index among the lanes that hold it.
    __m256 m = _mm256_min_ps(vmin, _mm256_permute2f128_ps(vmin, vmin, 1));
    m = _mm256_min_ps(m, _mm256_shuffle_ps(m, m, _MM_SHUFFLE(1, 0, 3, 2)));
    m = _mm256_min_ps(m, _mm256_shuffle_ps(m, m, _MM_SHUFFLE(2, 3, 0, 1)));
    const unsigned taken = unsigned(_mm256_movemask_ps(
        _mm256_castsi256_ps(_mm256_cmpgt_epi32(vidx, none))));
    unsigned atMin = unsigned(_mm256_movemask_ps(_mm256_cmp_ps(vmin, m, _CMP_EQ_OQ))) & taken;
    if (!atMin) return i;  // no lane taken: every d2 so far NaN
    alignas(32) int32_t k[8];
    _mm256_store_si256(reinterpret_cast<__m256i *>(k), vidx);
    uint32_t low = uint32_t(k[__builtin_ctz(atMin)]);
    for (atMin &= atMin - 1; atMin; atMin &= atMin - 1)
        low = std::min(low, uint32_t(k[__builtin_ctz(atMin)]));
    *best = _mm256_cvtss_f32(m);
    *lane = low;
    *found = true;
    return i;
}
#endif
inline bool LowestDistance(const float *d2, uint32_t n, uint32_t *lane) {
    float best = 0;
    bool found = false;
    uint32_t first = 0;
#if defined(MG_AVX2_TARGET)
    // Short cells (the coarser layers' few estimates) are cheaper one at a time.
    if (n >= 16 && CpuHasAvx2()) first = LowestDistanceAvx2(d2, n, &best, lane, &found);
#endif
    LowestDistanceFrom(d2, first, n, &best, lane, &found);
    return found;
}
}  // namespace layer_detail
}  // namespace mg
