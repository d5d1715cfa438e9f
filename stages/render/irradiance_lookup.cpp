#include "stages/render/irradiance_lookup.h"

#include <algorithm>
#include <atomic>
#include <cstddef>
#include <cstring>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif
#if (defined(__x86_64__) || defined(__i386__)) && defined(__GNUC__) && !defined(__clang__)
#include <immintrin.h>
#endif

#include "formats/common/cpu_features.h"
#include "formats/common/rng.h"

namespace mg {

const char *GatherModeName(GatherMode mode) {
    switch (mode) {
        case GatherMode::kFootprint:
            return "footprint";
        case GatherMode::kAtlas:
            return "atlas";
        case GatherMode::kNearest:
            return "nearest";
        case GatherMode::kPhotons:
            return "photons";
        case GatherMode::kPath:
            return "path";
        case GatherMode::kRaysOnly:
            return "rays-only";
    }
    return "?";
}

bool ParseGatherMode(const std::string &name, GatherMode *out) {
    for (GatherMode m : {GatherMode::kFootprint, GatherMode::kAtlas, GatherMode::kNearest,
                         GatherMode::kPhotons, GatherMode::kPath, GatherMode::kRaysOnly})
        if (name == GatherModeName(m)) {
            *out = m;
            return true;
        }
    return false;
}

const LayerEstimate *NearestFacing(const LayerStack &layers, int first, const GatherHit &hit) {
    // From the chosen layer to finer ones only, within each layer's own reach: a coarser
    // layer's reach crosses walls (a light in a closed box would light the room outside).
    for (int k = std::min(first, int(layers.size()) - 1); k >= 0; --k) {
        const IrradianceLayer &layer = layers[k];
        const HitSurface surface(hit, layers.normalThreshold(k));
        auto accept = [&](const LayerEstimate &e) { return surface.Accepts(e); };
        int64_t i = layer.Nearest(hit.p, layers.radii()[k], accept);
        if (i >= 0) return &layer[uint64_t(i)];
    }
    return nullptr;
}

namespace {

// The cells where the estimates EllipseTest accepts can lie: every accepted offset d has
// |alpha|, |beta| <= 1 (the ellipse, whose least-squares coordinates are linear in d) and
// |h| = |n.d| <= sqrt(cone) R (the tangent-plane cone inside the sphere), a parallelepiped
// whose bounding box, capped by the sphere's, bounds the cells to visit. The sphere alone
// visits cells across a thin footprint's whole radius, and above and below the surface; finer
// culling (per row, per cell) cost as much as the estimates it skipped (measured: the same
// render time). Bounds in double, widened past the float tests' rounding (a few ulp of |v| R
// for each linear form v).
struct FootprintCells {
    FootprintCells(const IrradianceLayer &layer, const Vec3 &p, float radius,
                   const FootprintEllipse &ellipse, const Vec3 &n, float cone) {
        const double cs = layer.cellSize(), *origin = layer.gridOrigin();
        const double R = radius;
        // Rows of M: the three forms (a disc's are zero: then the box is the sphere's).
        const Vec3d m0(ellipse.IsDisc() ? Vec3() : ellipse.DualA()),
            m1(ellipse.IsDisc() ? Vec3() : ellipse.DualB()), m2(n);
        const double bound[3] = {1 + 1e-4 + 64e-7 * Length(m0) * R + 1e-30,
                                 1 + 1e-4 + 64e-7 * Length(m1) * R + 1e-30,
                                 std::sqrt(double(cone)) * (1 + 1e-4) * R + 64e-7 * Length(m2) * R +
                                     1e-30};
        // The parallelepiped |M d|_j <= bound_j: d = M^-1 w, half-extent_i = sum_j |M^-1_ij| b_j.
        const Vec3d c0 = Cross(m1, m2), c1 = Cross(m2, m0), c2 = Cross(m0, m1);
        const double det = Dot(m0, c0);
        const double inv[3][3] = {{c0.x, c1.x, c2.x}, {c0.y, c1.y, c2.y}, {c0.z, c1.z, c2.z}};
        const double reach = R * (1 + 1e-5) + 1e-30;
        for (int a = 0; a < 3; ++a) {
            double half = reach;
            if (std::isfinite(det) && std::fabs(det) > 0) {
                double e = 0;
                for (int j = 0; j < 3; ++j) e += std::fabs(inv[a][j]) * bound[j];
                e = e / std::fabs(det) * (1 + 1e-9);
                if (e < half) half = e;
            }
            const double g = (double(p[a]) - origin[a]) / cs, hg = half / cs,
                         pad = 1e-9 * (std::fabs(g) + hg + 1);
            // The cells floor(g') of every g' within hg of g (the pad covers the rounding of
            // the writer's cell formula); clamped before the conversion.
            lo[a] = FloorToInt(std::clamp(g - hg - pad, -4.0, 4e18));
            hi[a] = FloorToInt(std::clamp(g + hg + pad, -4.0, 4e18));
        }
    }
    int64_t lo[3], hi[3];  // inclusive cell ranges (ForEachCellInBox clamps them to the grid)
};

// FootprintLookup's per-estimate test: within R of y (|d|² ≤ R² in float, as ForEachWithin),
// inside the ellipse (FootprintEllipse::Contains), above the shading point's horizon (m.d ≥
// -t m.ω for its normal m, i.e. on the side of its tangent plane it sees: a footprint reaching
// behind a surface would average light the shading point cannot receive, as where a spot-lit
// patch of ceiling lies just behind the plane of a box's face, docs/BIAS.md cause 11), and on
// the hit's surface (HitSurface: offset
// within the tangent-plane cone, facing the ray, related normal), summing the irradiance of
// those that pass in index order, in double -- and, for area layers, the irradiance times the
// estimate's area and the areas. Three kernels run it over a list of estimates: a scalar one
// (the definition, calling HitSurface::Accepts), SSE2 four at a time and AVX2 eight at a time,
// chosen at run time (FootprintKernel). All three do the same float operations in the same
// order, so the same estimates pass, and only passing estimates are added, in index order, so
// the sums are bit-identical (tests compare them with each other and with OnHitSurface).
struct EllipseTest {
    EllipseTest(const HitSurface &surface_, float radius, const FootprintEllipse &ellipse,
                const GatherHit &hit, bool weighted_)
        : surface(surface_), p(surface_.p), dir(surface_.dir), n(surface_.n),
          horizon(hit.originNormal), r2(radius * radius), discR2(ellipse.Radius2()),
          cone(surface_.cone), thr2(surface_.related2), disc(ellipse.IsDisc()),
          weighted(weighted_) {
        if (!disc) {
            a = ellipse.DualA();
            b = ellipse.DualB();
        }
        // The shading point is p - t dir: its tangent plane is m.d = -t m.dir. Unknown (m = 0):
        // every estimate passes.
        const float md = horizon.x * dir.x + horizon.y * dir.y + horizon.z * dir.z;
        horizonMin = horizon.x == 0 && horizon.y == 0 && horizon.z == 0 ? -INFINITY : -hit.t * md;
    }
    HitSurface surface;
    // The SIMD kernels' copies of surface's constants (p, dir, n, cone, thr2 = related2).
    Vec3 p, dir, n, a, b;
    Vec3 horizon;  // the shading point's normal m; an estimate passes when m.d >= horizonMin
    float horizonMin;
    float r2, discR2, cone, thr2;
    bool disc, weighted;
    bool AboveHorizon(float dx, float dy, float dz) const {
        return horizon.x * dx + horizon.y * dy + horizon.z * dz >= horizonMin;
    }
};

struct EllipseSums {
    Vec3d sum, weightedSum;
    double weight = 0;
    uint64_t count = 0;
    // One passing estimate (the running sums continue across cells: a per-cell partial sum
    // would round differently).
    void Add(const LayerEstimate &e, bool weighted) {
        const Vec3d irradiance(double(e.irradiance[0]), double(e.irradiance[1]),
                               double(e.irradiance[2]));
        sum += irradiance;
        if (weighted) {
            const double area = double(e.area);
            weightedSum += irradiance * area;
            weight += area;
        }
        ++count;
    }
    // The estimates *q[i] whose bit i is set in mask, in index order.
    void AddMasked(const LayerEstimate *const *q, unsigned mask, bool weighted) {
        for (; mask; mask &= mask - 1) Add(*q[__builtin_ctz(mask)], weighted);
    }
};

// The estimates a kernel tests, in the order their sums take them: the cells' estimates (one in
// stride with thinning) in visiting order, collected by FootprintLookup into one list so
// that a kernel runs over full groups across cells.
struct EstimateList {
    static constexpr uint32_t kCapacity = 256;  // flushed to the kernel when full
    const LayerEstimate *e[kCapacity];
    uint32_t size = 0;
    // Appends base + i, base + i + stride, ... below count until the list is full; returns the
    // next i. Not inlined: inside the lookup's large loop the compiler spills this one's
    // registers (13 instructions an estimate against 5 here).
    __attribute__((noinline)) uint64_t Append(const LayerEstimate *base, uint64_t i,
                                              uint64_t count, uint32_t stride) {
        uint32_t n = size;
        for (; i < count && n < kCapacity; i += stride) e[n++] = base + i;
        size = n;
        return i;
    }
};

void SumScalar(const EllipseTest &t, const EstimateList &list, EllipseSums *s) {
    for (uint32_t k = 0; k < list.size; ++k) {
        const LayerEstimate &e = *list.e[k];
        const float dx = e.position[0] - t.p.x, dy = e.position[1] - t.p.y,
                    dz = e.position[2] - t.p.z;
        const float d2 = dx * dx + dy * dy + dz * dz;
        if (!(d2 <= t.r2)) continue;
        if (t.disc) {
            if (!(d2 <= t.discR2)) continue;
        } else {
            const float alpha = t.a.x * dx + t.a.y * dy + t.a.z * dz,
                        beta = t.b.x * dx + t.b.y * dy + t.b.z * dz;
            if (!(alpha * alpha + beta * beta <= 1.0f)) continue;
        }
        if (!t.AboveHorizon(dx, dy, dz)) continue;
        if (!t.surface.Accepts(Vec3(dx, dy, dz), d2, DecodeOct16Unnormalized(e.normal))) continue;
        s->Add(e, t.weighted);
    }
}

#if defined(__SSE2__)
void SumSse2(const EllipseTest &t, const EstimateList &list, EllipseSums *s) {
    const __m128 px = _mm_set1_ps(t.p.x), py = _mm_set1_ps(t.p.y), pz = _mm_set1_ps(t.p.z);
    const __m128 r2 = _mm_set1_ps(t.r2), one = _mm_set1_ps(1.0f);
    const __m128 ax = _mm_set1_ps(t.a.x), ay = _mm_set1_ps(t.a.y), az = _mm_set1_ps(t.a.z);
    const __m128 bx = _mm_set1_ps(t.b.x), by = _mm_set1_ps(t.b.y), bz = _mm_set1_ps(t.b.z);
    const __m128 discR2 = _mm_set1_ps(t.discR2);
    const __m128 dirX = _mm_set1_ps(t.dir.x), dirY = _mm_set1_ps(t.dir.y),
                 dirZ = _mm_set1_ps(t.dir.z);
    const __m128 nX = _mm_set1_ps(t.n.x), nY = _mm_set1_ps(t.n.y), nZ = _mm_set1_ps(t.n.z);
    const __m128 cone = _mm_set1_ps(t.cone), thr2 = _mm_set1_ps(t.thr2);
    const __m128 mX = _mm_set1_ps(t.horizon.x), mY = _mm_set1_ps(t.horizon.y),
                 mZ = _mm_set1_ps(t.horizon.z), horizonMin = _mm_set1_ps(t.horizonMin);
    const __m128i k32767 = _mm_set1_epi32(32767), zeroI = _mm_setzero_si128();
    // The mask of e0..e3 that pass (bit i for e_i); the caller drops bits past the cell's end.
    auto group = [&](const LayerEstimate *e0, const LayerEstimate *e1, const LayerEstimate *e2,
                     const LayerEstimate *e3) -> unsigned {
        __m128 x = _mm_loadu_ps(e0->position), y = _mm_loadu_ps(e1->position),
               z = _mm_loadu_ps(e2->position), nrm = _mm_loadu_ps(e3->position);
        _MM_TRANSPOSE4_PS(x, y, z, nrm);  // x, y, z, packed normal of 4 estimates
        const __m128 dx = _mm_sub_ps(x, px), dy = _mm_sub_ps(y, py), dz = _mm_sub_ps(z, pz);
        const __m128 d2 =
            _mm_add_ps(_mm_add_ps(_mm_mul_ps(dx, dx), _mm_mul_ps(dy, dy)), _mm_mul_ps(dz, dz));
        __m128 in = _mm_cmple_ps(d2, r2);
        if (t.disc) {
            in = _mm_and_ps(in, _mm_cmple_ps(d2, discR2));
        } else {
            const __m128 alpha = _mm_add_ps(_mm_add_ps(_mm_mul_ps(ax, dx), _mm_mul_ps(ay, dy)),
                                            _mm_mul_ps(az, dz));
            const __m128 beta = _mm_add_ps(_mm_add_ps(_mm_mul_ps(bx, dx), _mm_mul_ps(by, dy)),
                                           _mm_mul_ps(bz, dz));
            const __m128 q = _mm_add_ps(_mm_mul_ps(alpha, alpha), _mm_mul_ps(beta, beta));
            in = _mm_and_ps(in, _mm_cmple_ps(q, one));
        }
        const __m128 md = _mm_add_ps(_mm_add_ps(_mm_mul_ps(mX, dx), _mm_mul_ps(mY, dy)),
                                     _mm_mul_ps(mZ, dz));
        in = _mm_and_ps(in, _mm_cmpge_ps(md, horizonMin));
        const __m128 h = _mm_add_ps(_mm_add_ps(_mm_mul_ps(nX, dx), _mm_mul_ps(nY, dy)),
                                    _mm_mul_ps(nZ, dz));
        in = _mm_and_ps(in, _mm_cmple_ps(_mm_mul_ps(h, h), _mm_mul_ps(cone, d2)));
        if (!_mm_movemask_ps(in)) return 0;
        // DecodeOct16Unnormalized, four at a time: the int16 pair sits in the fourth float.
        const __m128i v = _mm_castps_si128(nrm);
        __m128i ox = _mm_srai_epi32(_mm_slli_epi32(v, 16), 16), oy = _mm_srai_epi32(v, 16);
        const __m128i sx = _mm_srai_epi32(ox, 31), sy = _mm_srai_epi32(oy, 31);
        const __m128i absX = _mm_sub_epi32(_mm_xor_si128(ox, sx), sx),
                      absY = _mm_sub_epi32(_mm_xor_si128(oy, sy), sy);
        const __m128i oz = _mm_sub_epi32(_mm_sub_epi32(k32767, absX), absY);
        const __m128i fold = _mm_cmpgt_epi32(zeroI, oz);  // z < 0: the lower hemisphere
        // (32767 - |y|) · sign(x) and (32767 - |x|) · sign(y), sign(0) = +1.
        const __m128i fx = _mm_sub_epi32(_mm_xor_si128(_mm_sub_epi32(k32767, absY), sx), sx);
        const __m128i fy = _mm_sub_epi32(_mm_xor_si128(_mm_sub_epi32(k32767, absX), sy), sy);
        ox = _mm_or_si128(_mm_and_si128(fold, fx), _mm_andnot_si128(fold, ox));
        oy = _mm_or_si128(_mm_and_si128(fold, fy), _mm_andnot_si128(fold, oy));
        const __m128 fx4 = _mm_cvtepi32_ps(ox), fy4 = _mm_cvtepi32_ps(oy),
                     fz4 = _mm_cvtepi32_ps(oz);
        const __m128 facing = _mm_add_ps(
            _mm_add_ps(_mm_mul_ps(dirX, fx4), _mm_mul_ps(dirY, fy4)), _mm_mul_ps(dirZ, fz4));
        in = _mm_and_ps(in, _mm_cmplt_ps(facing, _mm_setzero_ps()));
        // Related normal (RelatedOct16): n.v >= 0 and (n.v)^2 >= t^2 |v|^2.
        const __m128 nv = _mm_add_ps(_mm_add_ps(_mm_mul_ps(nX, fx4), _mm_mul_ps(nY, fy4)),
                                     _mm_mul_ps(nZ, fz4));
        const __m128 vv = _mm_add_ps(_mm_add_ps(_mm_mul_ps(fx4, fx4), _mm_mul_ps(fy4, fy4)),
                                     _mm_mul_ps(fz4, fz4));
        in = _mm_and_ps(in, _mm_cmpge_ps(nv, _mm_setzero_ps()));
        in = _mm_and_ps(in, _mm_cmpge_ps(_mm_mul_ps(nv, nv), _mm_mul_ps(thr2, vv)));
        return unsigned(_mm_movemask_ps(in));
    };
    const uint32_t n = list.size;
    uint32_t k = 0;
    for (; k + 4 <= n; k += 4)
        if (unsigned m = group(list.e[k], list.e[k + 1], list.e[k + 2], list.e[k + 3]))
            s->AddMasked(list.e + k, m, t.weighted);
    if (k < n) {  // the tail repeats the last estimate; its extra lanes are dropped
        const LayerEstimate *q[4];
        for (uint32_t j = 0; j < 4; ++j) q[j] = list.e[std::min(k + j, n - 1)];
        if (unsigned m = group(q[0], q[1], q[2], q[3]) & ((1u << (n - k)) - 1))
            s->AddMasked(q, m, t.weighted);
    }
}
#endif

#if defined(MG_AVX2_TARGET)
// The SSE2 kernel's operations on eight lanes (no FMA: the target is avx2 alone, so no
// multiply-add is fused and every lane rounds as the scalar code does). The pragma, unlike a
// function attribute, also covers the lambdas inside.
#pragma GCC push_options
#pragma GCC target("avx2")
void SumAvx2(const EllipseTest &t, const EstimateList &list, EllipseSums *s) {
    const __m256 px = _mm256_set1_ps(t.p.x), py = _mm256_set1_ps(t.p.y),
                 pz = _mm256_set1_ps(t.p.z);
    const __m256 r2 = _mm256_set1_ps(t.r2), one = _mm256_set1_ps(1.0f);
    const __m256 ax = _mm256_set1_ps(t.a.x), ay = _mm256_set1_ps(t.a.y),
                 az = _mm256_set1_ps(t.a.z);
    const __m256 bx = _mm256_set1_ps(t.b.x), by = _mm256_set1_ps(t.b.y),
                 bz = _mm256_set1_ps(t.b.z);
    const __m256 discR2 = _mm256_set1_ps(t.discR2);
    const __m256 dirX = _mm256_set1_ps(t.dir.x), dirY = _mm256_set1_ps(t.dir.y),
                 dirZ = _mm256_set1_ps(t.dir.z);
    const __m256 nX = _mm256_set1_ps(t.n.x), nY = _mm256_set1_ps(t.n.y),
                 nZ = _mm256_set1_ps(t.n.z);
    const __m256 cone = _mm256_set1_ps(t.cone), thr2 = _mm256_set1_ps(t.thr2);
    const __m256 mX = _mm256_set1_ps(t.horizon.x), mY = _mm256_set1_ps(t.horizon.y),
                 mZ = _mm256_set1_ps(t.horizon.z), horizonMin = _mm256_set1_ps(t.horizonMin);
    const __m256 zero = _mm256_setzero_ps();
    const __m256i k32767 = _mm256_set1_epi32(32767), zeroI = _mm256_setzero_si256();
    // Lanes 0-3 hold e[0..3], lanes 4-7 e[4..7]: the 4x4 transpose runs in each 128-bit half.
    auto group = [&](const LayerEstimate *const *q) -> unsigned {
        auto row = [&](int j) {
            return _mm256_insertf128_ps(_mm256_castps128_ps256(_mm_loadu_ps(q[j]->position)),
                                        _mm_loadu_ps(q[j + 4]->position), 1);
        };
        const __m256 r0 = row(0), r1 = row(1), r2v = row(2), r3 = row(3);
        const __m256 t0 = _mm256_unpacklo_ps(r0, r1), t1 = _mm256_unpacklo_ps(r2v, r3),
                     t2 = _mm256_unpackhi_ps(r0, r1), t3 = _mm256_unpackhi_ps(r2v, r3);
        const __m256 x = _mm256_shuffle_ps(t0, t1, _MM_SHUFFLE(1, 0, 1, 0)),
                     y = _mm256_shuffle_ps(t0, t1, _MM_SHUFFLE(3, 2, 3, 2)),
                     z = _mm256_shuffle_ps(t2, t3, _MM_SHUFFLE(1, 0, 1, 0)),
                     nrm = _mm256_shuffle_ps(t2, t3, _MM_SHUFFLE(3, 2, 3, 2));
        const __m256 dx = _mm256_sub_ps(x, px), dy = _mm256_sub_ps(y, py),
                     dz = _mm256_sub_ps(z, pz);
        const __m256 d2 = _mm256_add_ps(_mm256_add_ps(_mm256_mul_ps(dx, dx), _mm256_mul_ps(dy, dy)),
                                        _mm256_mul_ps(dz, dz));
        __m256 in = _mm256_cmp_ps(d2, r2, _CMP_LE_OQ);
        if (t.disc) {
            in = _mm256_and_ps(in, _mm256_cmp_ps(d2, discR2, _CMP_LE_OQ));
        } else {
            const __m256 alpha = _mm256_add_ps(
                _mm256_add_ps(_mm256_mul_ps(ax, dx), _mm256_mul_ps(ay, dy)), _mm256_mul_ps(az, dz));
            const __m256 beta = _mm256_add_ps(
                _mm256_add_ps(_mm256_mul_ps(bx, dx), _mm256_mul_ps(by, dy)), _mm256_mul_ps(bz, dz));
            const __m256 qq =
                _mm256_add_ps(_mm256_mul_ps(alpha, alpha), _mm256_mul_ps(beta, beta));
            in = _mm256_and_ps(in, _mm256_cmp_ps(qq, one, _CMP_LE_OQ));
        }
        const __m256 md = _mm256_add_ps(
            _mm256_add_ps(_mm256_mul_ps(mX, dx), _mm256_mul_ps(mY, dy)), _mm256_mul_ps(mZ, dz));
        in = _mm256_and_ps(in, _mm256_cmp_ps(md, horizonMin, _CMP_GE_OQ));
        const __m256 h = _mm256_add_ps(_mm256_add_ps(_mm256_mul_ps(nX, dx), _mm256_mul_ps(nY, dy)),
                                       _mm256_mul_ps(nZ, dz));
        in = _mm256_and_ps(in,
                           _mm256_cmp_ps(_mm256_mul_ps(h, h), _mm256_mul_ps(cone, d2), _CMP_LE_OQ));
        if (!_mm256_movemask_ps(in)) return 0;
        const __m256i v = _mm256_castps_si256(nrm);
        __m256i ox = _mm256_srai_epi32(_mm256_slli_epi32(v, 16), 16), oy = _mm256_srai_epi32(v, 16);
        const __m256i sx = _mm256_srai_epi32(ox, 31), sy = _mm256_srai_epi32(oy, 31);
        const __m256i absX = _mm256_sub_epi32(_mm256_xor_si256(ox, sx), sx),
                      absY = _mm256_sub_epi32(_mm256_xor_si256(oy, sy), sy);
        const __m256i oz = _mm256_sub_epi32(_mm256_sub_epi32(k32767, absX), absY);
        const __m256i fold = _mm256_cmpgt_epi32(zeroI, oz);
        const __m256i fx = _mm256_sub_epi32(_mm256_xor_si256(_mm256_sub_epi32(k32767, absY), sx), sx);
        const __m256i fy = _mm256_sub_epi32(_mm256_xor_si256(_mm256_sub_epi32(k32767, absX), sy), sy);
        ox = _mm256_blendv_epi8(ox, fx, fold);
        oy = _mm256_blendv_epi8(oy, fy, fold);
        const __m256 fx8 = _mm256_cvtepi32_ps(ox), fy8 = _mm256_cvtepi32_ps(oy),
                     fz8 = _mm256_cvtepi32_ps(oz);
        const __m256 facing = _mm256_add_ps(
            _mm256_add_ps(_mm256_mul_ps(dirX, fx8), _mm256_mul_ps(dirY, fy8)), _mm256_mul_ps(dirZ, fz8));
        in = _mm256_and_ps(in, _mm256_cmp_ps(facing, zero, _CMP_LT_OQ));
        const __m256 nv = _mm256_add_ps(
            _mm256_add_ps(_mm256_mul_ps(nX, fx8), _mm256_mul_ps(nY, fy8)), _mm256_mul_ps(nZ, fz8));
        const __m256 vv = _mm256_add_ps(
            _mm256_add_ps(_mm256_mul_ps(fx8, fx8), _mm256_mul_ps(fy8, fy8)), _mm256_mul_ps(fz8, fz8));
        in = _mm256_and_ps(in, _mm256_cmp_ps(nv, zero, _CMP_GE_OQ));
        in = _mm256_and_ps(in, _mm256_cmp_ps(_mm256_mul_ps(nv, nv), _mm256_mul_ps(thr2, vv),
                                             _CMP_GE_OQ));
        return unsigned(_mm256_movemask_ps(in));
    };
    static_assert(offsetof(LayerEstimate, area) == offsetof(LayerEstimate, irradiance) + 12,
                  "one 16-byte load takes the irradiance and the area");
    // EllipseSums::Add's double sums, four lanes at once: (E_r, E_g, E_b, area) summed gives
    // sum and weight, times area weightedSum (its fourth lane unused); the same double
    // operations in the same order as Add, so the same bits.
    __m256d sum4 = _mm256_setr_pd(s->sum.x, s->sum.y, s->sum.z, s->weight),
            weighted4 = _mm256_setr_pd(s->weightedSum.x, s->weightedSum.y, s->weightedSum.z, 0);
    uint64_t count = s->count;
    auto add = [&](const LayerEstimate *const *q, unsigned mask) {
        for (; mask; mask &= mask - 1) {
            const __m256d v = _mm256_cvtps_pd(_mm_loadu_ps(q[__builtin_ctz(mask)]->irradiance));
            sum4 = _mm256_add_pd(sum4, v);
            weighted4 = _mm256_add_pd(weighted4, _mm256_mul_pd(v, _mm256_permute4x64_pd(v, 0xFF)));
            ++count;
        }
    };
    const uint32_t n = list.size;
    uint32_t k = 0;
    for (; k + 8 <= n; k += 8)
        if (unsigned m = group(list.e + k)) add(list.e + k, m);
    if (k < n) {  // the tail repeats the last estimate; its extra lanes are dropped
        const LayerEstimate *q[8];
        for (uint32_t j = 0; j < 8; ++j) q[j] = list.e[std::min(k + j, n - 1)];
        if (unsigned m = group(q) & ((1u << (n - k)) - 1)) add(q, m);
    }
    alignas(32) double out[4], outWeighted[4];
    _mm256_store_pd(out, sum4);
    _mm256_store_pd(outWeighted, weighted4);
    s->sum = Vec3d(out[0], out[1], out[2]);
    s->count = count;
    if (t.weighted) {
        s->weight = out[3];
        s->weightedSum = Vec3d(outWeighted[0], outWeighted[1], outWeighted[2]);
    }
}
#pragma GCC pop_options
#endif

using SumFn = void (*)(const EllipseTest &, const EstimateList &, EllipseSums *);

SumFn KernelFunction(FootprintKernel k) {
    switch (k) {
#if defined(MG_AVX2_TARGET)
        case FootprintKernel::kAvx2:
            return SumAvx2;
#endif
#if defined(__SSE2__)
        case FootprintKernel::kSse2:
            return SumSse2;
#endif
        default:
            return SumScalar;
    }
}

FootprintKernel BestKernel() {
    if (CpuHasAvx2()) return FootprintKernel::kAvx2;
#if defined(__SSE2__)
    return FootprintKernel::kSse2;
#else
    return FootprintKernel::kScalar;
#endif
}

std::atomic<FootprintKernel> gKernel{BestKernel()};

// Which estimates a thinned footprint average reads: those whose index in their cell is this
// mod the stride (the order within a cell is by the estimates' bytes, so that is a uniform
// subsample). A property of the estimate and the hit, not of the cells visited, so
// the cell culling can change without changing an image; hashed from the hit's position so
// that neighbouring lookups read different subsets (one fixed subset would be a sparser
// layer, its noise the same in every lookup).
uint32_t ThinningPhase(const Vec3 &p, uint32_t stride) {
    uint32_t bits[3];
    std::memcpy(&bits[0], &p.x, 4);
    std::memcpy(&bits[1], &p.y, 4);
    std::memcpy(&bits[2], &p.z, 4);
    const uint64_t h = MixBits((uint64_t(bits[0]) << 32 | bits[1]) ^ MixBits(bits[2]));
    return uint32_t(h % stride);
}

// A single estimate's answer (nearest lookups, fallbacks) added to what the lookup found so
// far: one estimate used, or none at all (empty, zero contribution).
LookupResult Counted(const LayerEstimate *e, LookupResult result) {
    if (!e) {
        result.empty = true;
        return result;
    }
    ++result.estimatesAveraged;
    result.irradiance = e->Irradiance();
    return result;
}

// Nearest related estimate of one layer (layer 0 for `nearest`, the closest layer for
// `atlas`), falling back along the chain.
class NearestLookup : public IrradianceLookup {
   public:
    NearestLookup(const LayerStack &layers, const LookupOptions &o, bool atlas)
        : layers_(layers), options_(o), atlas_(atlas) {}

    LookupResult Irradiance(const GatherHit &hit) const override {
        LookupResult result;
        if (layers_.size() == 0) {
            result.empty = true;
            return result;
        }
        int layer = 0;
        if (atlas_) {
            Footprint fp =
                GatherRayFootprint(options_.formula, options_.gatherSamples, hit.direction,
                                   hit.cosTheta, hit.t, hit.n, options_.maxFootprint);
            // Area layers: the footprint's clamped minor axis (as the footprint lookup); the
            // paper's layers: R, its larger differential.
            float R = fp.radius;
            if (layers_.estimate() == LayerEstimateKind::kArea && options_.maxAnisotropy > 0)
                R = Length(ClampAnisotropy(fp, hit.n, options_.maxAnisotropy).b);
            layer = ClosestLayer(R, layers_.radii());
        }
        const IrradianceLayer &l = layers_[layer];
        const HitSurface surface(hit, layers_.normalThreshold(layer));
        auto related = [&](const LayerEstimate &e) { return surface.Accepts(e); };
        // An estimate stands for its own disc: search within the layer's radius.
        int64_t i = l.Nearest(hit.p, layers_.radii()[layer], related);
        if (i >= 0) {
            result.estimatesAveraged = 1;
            result.layer = layer;
            result.irradiance = l[uint64_t(i)].Irradiance();
            return result;
        }
        result.fallback = true;
        // The primary search was layer `layer` itself; look in the finer ones.
        const LayerEstimate *e = layer > 0 ? NearestFacing(layers_, layer - 1, hit) : nullptr;
        return Counted(e, result);
    }

   private:
    const LayerStack &layers_;
    LookupOptions options_;
    bool atlas_;
};

// The paper's lookup: the mean of the estimates inside the footprint ellipse, in the layer
// one finer than the one closest to the footprint.
class FootprintLookup : public IrradianceLookup {
   public:
    FootprintLookup(const LayerStack &layers, const LookupOptions &o)
        : layers_(layers), options_(o) {
        for (size_t k = 0; k < layers.size(); ++k)
            strides_.push_back(ThinningStride(o.thinningSpacing, layers[k].header().spacingFraction));
    }

    LookupResult Irradiance(const GatherHit &hit) const override {
        LookupResult result;
        if (layers_.size() == 0) {
            result.empty = true;
            return result;
        }
        Footprint fp = GatherRayFootprint(options_.formula, options_.gatherSamples, hit.direction,
                                          hit.cosTheta, hit.t, hit.n, options_.maxFootprint);
        // Area layers: the level from the minor axis with the anisotropy clamped, estimates
        // weighted by their areas. The paper's: the level from R, the plain mean.
        const bool byArea = layers_.estimate() == LayerEstimateKind::kArea;
        LayerChoice choice;
        if (byArea && options_.maxAnisotropy > 0) {
            fp = ClampAnisotropy(fp, hit.n, options_.maxAnisotropy);
            choice = ChooseFootprintLayer(fp, layers_.radii());
        } else {
            choice = ChooseLayer(fp.radius, layers_.radii());
        }
        if (choice.nearestOnly) {
            result.nearestOnly = true;
            const LayerEstimate *e = NearestFacing(layers_, 0, hit);
            result.fallback = !e;
            return Counted(e, result);
        }
        const IrradianceLayer &layer = layers_[choice.layer];
        const FootprintEllipse ellipse(fp);
        const HitSurface surface(hit, layers_.normalThreshold(choice.layer));
        const EllipseTest test(surface, fp.radius, ellipse, hit, byArea);
        const SumFn sum = KernelFunction(gKernel.load(std::memory_order_relaxed));
        EllipseSums acc;
        EstimateList list;

        const FootprintCells box(layer, hit.p, fp.radius, ellipse, hit.n, surface.cone);
        const uint32_t stride = strides_[size_t(choice.layer)];
        const uint32_t phase = stride > 1 ? ThinningPhase(hit.p, stride) : 0;
        uint64_t scanned = 0, cells = 0;
        layer.ForEachCellInBox(box.lo, box.hi, [&](const IrradianceLayer::CellRange &cell) {
            // Thinning: the estimates whose index in their cell is the lookup's phase mod
            // stride, appended until the list is full (then summed) or the cell done.
            for (uint64_t i = phase; i < cell.count;) {
                if (list.size == EstimateList::kCapacity) {
                    sum(test, list, &acc);
                    list.size = 0;
                }
                const uint32_t before = list.size;
                i = list.Append(cell.estimates, i, cell.count, stride);
                scanned += list.size - before;
            }
            ++cells;
        });
        sum(test, list, &acc);
        result.estimatesScanned = scanned;
        result.cellsVisited = cells;
        const uint64_t count = acc.count;
        result.layer = choice.layer;
        if (count > 0) {
            result.estimatesAveraged = count;
            if (byArea && acc.weight > 0) {
                result.irradiance = Rgb(acc.weightedSum / acc.weight);
                return result;
            }
            result.unweighted = byArea;
            result.irradiance = Rgb(acc.sum / double(count));
            return result;
        }
        result.fallback = true;
        const LayerEstimate *e = NearestFacing(layers_, choice.layer, hit);
        return Counted(e, result);
    }

   private:
    const LayerStack &layers_;
    LookupOptions options_;
    std::vector<uint32_t> strides_;  // per layer (ThinningStride)
};

class PhotonLookup : public IrradianceLookup {
   public:
    PhotonLookup(const PhotonKnn &photons, const LookupOptions &o)
        : photons_(photons), options_(o) {}
    LookupResult Irradiance(const GatherHit &hit) const override {
        PhotonKnn::Result r = photons_.Estimate(hit.p, hit.n, options_.knn, options_.knnRadius);
        LookupResult result;
        result.estimatesAveraged = uint64_t(r.found);
        result.empty = r.found == 0;
        result.irradiance = r.irradiance;
        return result;
    }

   private:
    const PhotonKnn &photons_;
    LookupOptions options_;
};

// Casts the same rays and does no lookup: the pure ray-casting cost, for benchmarks.
class RaysOnlyLookup : public IrradianceLookup {
   public:
    LookupResult Irradiance(const GatherHit &) const override { return LookupResult(); }
};

}  // namespace

uint32_t ThinningStride(float thinningSpacing, float layerSpacing) {
    if (!(thinningSpacing > 0) || !(layerSpacing > 0)) return 1;
    const double ratio = double(thinningSpacing) / double(layerSpacing);
    return uint32_t(std::clamp(std::floor(ratio * ratio + 1e-6), 1.0, 1e6));
}

const char *FootprintKernelName(FootprintKernel kernel) {
    switch (kernel) {
        case FootprintKernel::kScalar:
            return "scalar";
        case FootprintKernel::kSse2:
            return "sse2";
        case FootprintKernel::kAvx2:
            return "avx2";
    }
    return "?";
}

FootprintKernel ActiveFootprintKernel() { return gKernel.load(); }

bool SetFootprintKernel(FootprintKernel kernel) {
    bool available = kernel == FootprintKernel::kScalar;
#if defined(__SSE2__)
    available = available || kernel == FootprintKernel::kSse2;
#endif
    available = available || (kernel == FootprintKernel::kAvx2 && CpuHasAvx2());
    if (available) gKernel.store(kernel);
    return available;
}

std::unique_ptr<IrradianceLookup> MakeLookup(GatherMode mode, const LookupOptions &options,
                                             const LayerStack *layers, const PhotonKnn *photons) {
    switch (mode) {
        case GatherMode::kFootprint:
            return std::make_unique<FootprintLookup>(*layers, options);
        case GatherMode::kAtlas:
            return std::make_unique<NearestLookup>(*layers, options, true);
        case GatherMode::kNearest:
            return std::make_unique<NearestLookup>(*layers, options, false);
        case GatherMode::kPhotons:
            return std::make_unique<PhotonLookup>(*photons, options);
        case GatherMode::kRaysOnly:
            return std::make_unique<RaysOnlyLookup>();
        case GatherMode::kPath:
            return nullptr;
    }
    return nullptr;
}

}  // namespace mg
