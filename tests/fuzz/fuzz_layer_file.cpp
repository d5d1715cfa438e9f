// Fuzz target: layer files (IrradianceLayer open, Verify, and the ForEachWithin,
// ForEachCellWithin and Nearest queries on the mapped data). Input: one mode byte, then the
// file. Mode bit 0 recomputes every CRC32C and bit 1 also the trailer's size and the content
// hash, so that mutations reach the field and cell-table checks behind the checksums. Queries
// run on every file that opens, verified or not (open alone must make them safe: ASan catches
// any read outside the mapping); on files that also pass Verify() their answers are compared
// with a brute-force scan, for radii from 0 and denormals to infinity.
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <vector>

#include "formats/common/content_hash.h"
#include "formats/common/crc32c.h"
#include "formats/common/format_error.h"
#include "formats/layer/layer_file.h"
#include "stages/core/rng.h"
#include "tests/fuzz/fuzz_util.h"

namespace {

using namespace mg;
using namespace mg::fuzz;

constexpr uint8_t kFixCrc = 1, kFixTotals = 2;
// Layout (formats/layer/README.md): file offsets of the fields the repair touches.
constexpr size_t kPreamble = 16, kHeaderV1 = 192, kHashField = kPreamble + 64;
constexpr size_t kEntryBytes = 32, kTrailerBytes = 16;
constexpr uint32_t kTrailerMagic = 0x544C474D;  // "MGLT"
constexpr size_t kMaxBruteForce = 4096;

void Repair(Bytes *file, uint8_t mode) {
    Bytes &b = *file;
    const size_t size = b.size();
    if (size < kPreamble + kHeaderV1 + kTrailerBytes) return;
    const uint32_t headerBytes = Get<uint32_t>(b, kPreamble);
    if (headerBytes < kHeaderV1 || headerBytes > size - kPreamble - kTrailerBytes) return;
    const size_t headerEnd = kPreamble + headerBytes, trailer = size - kTrailerBytes;
    if (mode & kFixTotals) {
        Put<uint64_t>(&b, trailer, size);
        Put(&b, trailer + 8, kTrailerMagic);
    }
    // Section table: CRCs of the sections it names, then the content hash over them.
    const uint8_t *est = nullptr, *cells = nullptr;
    uint64_t estBytes = 0, cellBytes = 0;
    size_t tableCrc = 0;
    if (headerEnd + 8 <= trailer) {
        const uint32_t count = Get<uint32_t>(b, headerEnd);
        if (count <= (trailer - headerEnd - 8) / kEntryBytes) {
            tableCrc = headerEnd + 8 + size_t(count) * kEntryBytes;
            for (uint32_t i = 0; i < count; ++i) {
                const size_t e = headerEnd + 8 + i * kEntryBytes;
                const uint32_t kind = Get<uint32_t>(b, e);
                const uint64_t offset = Get<uint64_t>(b, e + 8), length = Get<uint64_t>(b, e + 16);
                if (offset > trailer || length > trailer - offset) continue;
                if (mode & kFixCrc) Put(&b, e + 24, Crc32c(b.data() + offset, length));
                if (kind == 1 && !est) est = b.data() + offset, estBytes = length;
                if (kind == 2 && !cells) cells = b.data() + offset, cellBytes = length;
            }
            if (tableCrc + 8 > trailer) tableCrc = 0;
        }
    }
    if ((mode & kFixTotals) && est && cells) {
        ContentHasher h;
        h.Update(est, estBytes);
        h.Update(cells, cellBytes);
        h.Update(b.data() + kPreamble, 64);
        h.Update(b.data() + kHashField + 8, kHeaderV1 - 4 - 64 - 8);
        Put(&b, kHashField, h.Digest());
    }
    if (mode & kFixCrc) {
        Put(&b, headerEnd - 4, Crc32c(b.data(), headerEnd - 4));
        if (tableCrc) Put(&b, tableCrc, Crc32c(b.data() + headerEnd, tableCrc - headerEnd));
        Put(&b, trailer + 12, Crc32c(b.data() + trailer, 12));
    }
}

float Dist2(const LayerEstimate &e, const Vec3 &p) {
    // The same float expression the queries use.
    float dx = e.position[0] - p.x, dy = e.position[1] - p.y, dz = e.position[2] - p.z;
    return dx * dx + dy * dy + dz * dz;
}

void Query(const IrradianceLayer &layer, const Vec3 &p, float radius, bool verified) {
    const uint64_t n = layer.size();
    const bool brute = verified && n <= kMaxBruteForce;
    uint64_t found = 0;
    std::vector<char> seen(brute ? n : 0, 0);
    layer.ForEachWithin(p, radius, [&](const LayerEstimate &e, uint64_t i) {
        FUZZ_CHECK(i < n && &e == &layer[i]);
        FUZZ_CHECK(Dist2(e, p) <= radius * radius);
        if (brute) {
            FUZZ_CHECK(!seen[i]);
            seen[i] = 1;
        }
        ++found;
    });
    // ForEachCellWithin with the caller's own float test, as the renderer uses it.
    uint64_t inCells = 0;
    layer.ForEachCellWithin(p, radius, [&](const IrradianceLayer::CellRange &c) {
        FUZZ_CHECK(c.count > 0 && uint64_t(c.begin) + c.count <= n);
        FUZZ_CHECK(c.estimates == layer.data() + c.begin);
        for (uint32_t i = 0; i < c.count; ++i)
            inCells += Dist2(c.estimates[i], p) <= radius * radius;
    });
    FUZZ_CHECK(inCells == found);
    const Vec3 axis = Normalize(Vec3(0.3f, -0.5f, 0.8f));
    auto facing = [&](const LayerEstimate &e) { return Dot(e.Normal(), axis) > 0.2f; };
    const int64_t any = layer.Nearest(p, radius, [](const LayerEstimate &) { return true; });
    const int64_t faced = layer.Nearest(p, radius, facing);
    FUZZ_CHECK(any >= -1 && any < int64_t(n) && faced >= -1 && faced < int64_t(n));
    if (any >= 0) FUZZ_CHECK(Dist2(layer[any], p) <= radius * radius);
    if (faced >= 0) FUZZ_CHECK(facing(layer[faced]));
    if (!brute) return;
    // Where the float distance overflows (a point 1e30 away) "within" loses its meaning: the
    // grid answers by true distance, a float scan by inf <= inf. Compare only finite cases.
    if (!std::isfinite(radius * radius) && radius != INFINITY) return;
    for (uint64_t i = 0; i < n; ++i)
        if (!std::isfinite(Dist2(layer[i], p)) && radius != INFINITY) return;
    uint64_t expected = 0;
    int64_t bestAny = -1, bestFaced = -1;
    float dAny = radius * radius, dFaced = dAny;
    for (uint64_t i = 0; i < n; ++i) {
        const float d2 = Dist2(layer[i], p);
        if (d2 <= radius * radius) ++expected;
        if (d2 < dAny || (d2 == dAny && bestAny < 0)) bestAny = int64_t(i), dAny = d2;
        if ((d2 < dFaced || (d2 == dFaced && bestFaced < 0)) && facing(layer[i]))
            bestFaced = int64_t(i), dFaced = d2;
    }
    if (found != expected || any != bestAny || faced != bestFaced) {
        std::fprintf(stderr,
                     "query p=(%.9g %.9g %.9g) r=%.9g: ForEachWithin %llu of %llu, Nearest %lld "
                     "(brute force %lld), facing %lld (%lld)\n",
                     p.x, p.y, p.z, radius, (unsigned long long)found, (unsigned long long)expected,
                     (long long)any, (long long)bestAny, (long long)faced, (long long)bestFaced);
        FUZZ_CHECK(!"query disagrees with brute force");
    }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
    if (size == 0) return 0;
    Bytes file(data + 1, data + size);
    Repair(&file, data[0]);
    const std::string path = WriteTemp("input.mglayer", file);
    try {
        IrradianceLayer layer(path);
        bool verified = true;
        try {
            layer.Verify();
        } catch (const FormatError &) {
            verified = false;
        }
        const LayerHeader &h = layer.header();
        FUZZ_CHECK(h.radius > 0 && std::isfinite(h.radius));
        // Query points: some estimates, the bounds' corners and centre, pseudo-random points
        // around the bounds, and far away; radii from zero to infinity.
        std::vector<Vec3> points;
        for (uint64_t i = 0; i < layer.size() && i < 3; ++i)
            if (IsFinite(layer[i * (layer.size() / 3)].Position()))
                points.push_back(layer[i * (layer.size() / 3)].Position());
        Bounds3 b = h.bounds;
        if (IsFinite(b.lower) && IsFinite(b.upper)) {
            points.push_back(b.lower);
            points.push_back(b.upper);
            points.push_back(b.Center());
            Rng rng(HashBytes(data, size), 0);
            Vec3 d = b.Diagonal() + Vec3(h.radius, h.radius, h.radius);
            for (int k = 0; k < 3; ++k) {
                Vec3 u(rng.Uniform(), rng.Uniform(), rng.Uniform());
                Vec3 q = b.lower - d * 0.25f + Vec3(u.x * d.x, u.y * d.y, u.z * d.z) * 1.5f;
                if (IsFinite(q)) points.push_back(q);
            }
        }
        points.push_back(Vec3(1e30f, -1e30f, 3e38f));
        const float radii[] = {0,
                               std::numeric_limits<float>::denorm_min(),
                               1e-40f,
                               h.radius,
                               3 * h.radius,
                               float(layer.cellSize()) * 4,
                               1e30f,
                               INFINITY};
        for (const Vec3 &p : points)
            for (float r : radii)
                if (r >= 0) Query(layer, p, r, verified);
    } catch (const FormatError &) {
    }
    return 0;
}
