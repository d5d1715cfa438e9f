#pragma once
// The mass of a guide's records binned as seen from one shading point (GatherGuide::Table, and
// the mixture fit): the hot loop of a guided render, which builds a table per pixel from every
// record of the anchor (thousands). Scalar and AVX2 (run-time dispatch) give the same bits.
#include <vector>

#include "stages/core/math.h"

namespace mg {

// One probe that found light: its hit point (internal frame) and w = L · A cos θ_y, the
// radiance it saw times the projected area it stands for (A cos θ_y = Ω d² from the anchor).
// Seen from a point x at distance d_x it covers the solid angle ≈ w / (L d_x²).
struct GuideRecord {
    float p[3];
    float w;
};

enum class GuideBinningKernel { kScalar, kAvx2 };

// The table of records as seen from p (unit normal n, frame t1, t2): mass[kGuideBins] gets,
// in record order, each record's L Ω_p cos θ_p = w cos θ_p / d_p² in the bin of its direction
// (GuideBinOf), d_p² floored at minD2 (the map's resolution) so that a record next to p cannot
// take the whole table; records at or below p's horizon add nothing.
void BinGuideRecords(const std::vector<GuideRecord> &records, const Vec3 &p, const Vec3 &n,
                     const Vec3 &t1, const Vec3 &t2, float minD2, float *mass,
                     GuideBinningKernel kernel);
// The fastest kernel this CPU runs.
GuideBinningKernel BestGuideBinningKernel();
inline void BinGuideRecords(const std::vector<GuideRecord> &records, const Vec3 &p, const Vec3 &n,
                            const Vec3 &t1, const Vec3 &t2, float minD2, float *mass) {
    static const GuideBinningKernel best = BestGuideBinningKernel();
    BinGuideRecords(records, p, n, t1, t2, minD2, mass, best);
}

}  // namespace mg
