// Layer 0 out of core (ALGORITHM.md §2; README.md here, "Out of core").
//
// The in-memory build visits photons in fine-cell Morton order (input order within a cell) and
// each site marks related photons within the spacing s; each estimate sums photons within r_0.
// A bucket is a coarse Morton cell (edge 2^L fine cells), so a fine-order prefix is a union of
// whole buckets; the halo of a bucket is the buckets within ceil(H / 2^L) rings, H being the reach
// h = max(r_0, s) in fine cells plus rounding slack, so everything a photon needs is loaded.
//   pass 1  read the photon file: bounds of all photons -> the very grid of the in-memory build
//   pass 2  read it again: runs of photons, stably sorted by bucket, spilled to scratch files
//   pass 3  walk the buckets in Morton order in ranges (contiguous buckets, own + halo photons
//           under the budget). A range loads its buckets and their neighbours, sorts them on the
//           global grid (the same stable order, restricted), pre-marks every photon of an
//           earlier range and replays the marks of the earlier ranges' sites found in the halo
//           (one site bit per photon, kept for every bucket), visits its own photons, and estimates
//           its sites with the halo present. Sites come out in the global visiting order.
// Identity with the in-memory build: a candidate query returns the loaded subsequence of the
// in-memory candidate list, and every photon that can pass a distance test (within h of a
// photon of the range) is loaded; so marks, sites and every floating-point sum (same terms,
// same order) are the same.
#include <tbb/task_arena.h>

#include <algorithm>
#include <cstring>
#include <memory>
#include <numeric>
#include <stdexcept>
#include <unordered_set>

#include "formats/common/format_error.h"
#include "stages/core/stats.h"
#include "stages/layer/layer0_common.h"
#include "stages/layer/layer_builder.h"
#include "stages/layer/spill_file.h"

namespace mg {

static_assert(sizeof(Photon) == 48, "spilled photons are raw 48-byte records");

PartitionOptions PartitionOptionsForBudget(uint64_t budgetBytes, uint64_t baselineBytes,
                                           uint64_t photons) {
    // Fixed costs: what the process holds already and one site bit per photon. A quarter of the
    // rest stays free for the estimates (32 bytes a site; WriteLayerFile needs 80 at its peak),
    // the bucket tables and allocator slack.
    const uint64_t fixed = baselineBytes + photons / 8 + (16u << 20);
    if (budgetBytes <= fixed)
        throw std::invalid_argument("memory budget " + std::to_string(budgetBytes >> 20) +
                                    " MiB is below what the build needs before any photon (" +
                                    std::to_string(fixed >> 20) + " MiB)");
    const uint64_t usable = (budgetBytes - fixed) / 4 * 3;
    PartitionOptions o;
    o.runPhotons = std::max<uint64_t>(usable / kRunBytesPerPhoton, 1u << 12);
    o.rangePhotons = std::max<uint64_t>(usable / kRangeBytesPerPhoton, 1u << 12);
    return o;
}

namespace {

struct Span {
    uint64_t bucket, begin, count;  // bucket code; records [begin, begin + count) of a run
};

struct Run {
    std::unique_ptr<SpillFile> file;
    std::vector<Span> spans;  // by bucket code
};

// Stable-sorts buffered photons by bucket and appends them to a new scratch file.
void SpillRun(const std::vector<Photon> &photons, const std::vector<uint64_t> &buckets,
              const std::string &dir, std::vector<Run> *runs) {
    if (photons.empty()) return;
    std::vector<uint32_t> order(photons.size());
    std::iota(order.begin(), order.end(), 0u);
    std::stable_sort(order.begin(), order.end(),
                     [&](uint32_t a, uint32_t b) { return buckets[a] < buckets[b]; });
    Run run;
    run.file = std::make_unique<SpillFile>(dir);
    constexpr size_t kBlock = 1u << 16;  // records per write (3 MiB)
    std::vector<Photon> block;
    block.reserve(kBlock);
    for (size_t i = 0; i < order.size(); ++i) {
        const uint64_t b = buckets[order[i]];
        if (run.spans.empty() || run.spans.back().bucket != b) run.spans.push_back({b, i, 0});
        ++run.spans.back().count;
        block.push_back(photons[order[i]]);
        if (block.size() == kBlock) {
            run.file->Append(block.data(), block.size() * sizeof(Photon));
            block.clear();
        }
    }
    run.file->Append(block.data(), block.size() * sizeof(Photon));
    runs->push_back(std::move(run));
}

class BucketTable {
   public:
    // Merges the runs' spans: every non-empty bucket, its photon count and the index of its
    // first photon in bucket order (which addresses its site bits).
    BucketTable(const std::vector<Run> &runs, int level, int rings)
        : level_(level), rings_(rings) {
        std::vector<std::pair<uint64_t, uint64_t>> all;
        for (const Run &r : runs)
            for (const Span &s : r.spans) all.push_back({s.bucket, s.count});
        std::sort(all.begin(), all.end());
        for (const auto &[code, count] : all) {
            if (codes_.empty() || codes_.back() != code) {
                codes_.push_back(code);
                counts_.push_back(0);
            }
            counts_.back() += count;
        }
        first_.resize(codes_.size() + 1, 0);
        for (size_t k = 0; k < codes_.size(); ++k) first_[k + 1] = first_[k] + counts_[k];
    }
    size_t size() const { return codes_.size(); }
    uint64_t code(size_t k) const { return codes_[k]; }
    uint64_t count(size_t k) const { return counts_[k]; }
    uint64_t first(size_t k) const { return first_[k]; }
    // Indices of the non-empty buckets within `rings` buckets of bucket k (Chebyshev), k excluded.
    void Neighbours(size_t k, std::vector<size_t> *out) const {
        out->clear();
        const uint64_t c = codes_[k];
        const int64_t x = CompactBits3(c), y = CompactBits3(c >> 1), z = CompactBits3(c >> 2);
        const int64_t maxCoord = int64_t(MortonPointGrid::kMaxCoord >> level_);
        const int64_t h = rings_;
        for (int64_t dz = -h; dz <= h; ++dz)
            for (int64_t dy = -h; dy <= h; ++dy)
                for (int64_t dx = -h; dx <= h; ++dx) {
                    const int64_t nx = x + dx, ny = y + dy, nz = z + dz;
                    if ((dx | dy | dz) == 0 || nx < 0 || ny < 0 || nz < 0 || nx > maxCoord ||
                        ny > maxCoord || nz > maxCoord)
                        continue;
                    const uint64_t nc = SpreadBits3(uint32_t(nx)) | SpreadBits3(uint32_t(ny)) << 1 |
                                        SpreadBits3(uint32_t(nz)) << 2;
                    auto it = std::lower_bound(codes_.begin(), codes_.end(), nc);
                    if (it != codes_.end() && *it == nc)
                        out->push_back(size_t(it - codes_.begin()));
                }
    }

   private:
    int level_, rings_;
    std::vector<uint64_t> codes_, counts_, first_;
};

// Appends bucket k's photons (runs in order: input order) to *out.
void LoadBucket(const std::vector<Run> &runs, uint64_t code, std::vector<Photon> *out) {
    for (const Run &r : runs) {
        auto it = std::lower_bound(r.spans.begin(), r.spans.end(), code,
                                   [](const Span &s, uint64_t c) { return s.bucket < c; });
        if (it == r.spans.end() || it->bucket != code) continue;
        const size_t old = out->size();
        out->resize(old + it->count);
        r.file->ReadAt(it->begin * sizeof(Photon), out->data() + old, it->count * sizeof(Photon));
    }
}

}  // namespace

std::vector<LayerEstimate> BuildLayer0Partitioned(const std::string &photonPath, float radius0,
                                                  const LayerOptions &options,
                                                  const PartitionOptions &partition,
                                                  LayerBuildStats *stats,
                                                  PartitionStats *partitionStats,
                                                  const ProgressFn &progress) {
    PartitionStats ps;
    double t0 = NowSeconds();
    // Pass 1: the photon bounds fix the grid.
    Bounds3 bounds;
    uint64_t total = 0;
    std::vector<Photon> chunk;
    {
        PhotonReader reader(photonPath);
        while (reader.NextChunk(&chunk)) {
            for (const Photon &p : chunk) bounds.Extend(p.position);
            total += chunk.size();
        }
    }
    if (total >= (uint64_t(1) << 32))
        throw FormatError(photonPath, FormatError::kNoOffset, "more than 2^32-1 photons");
    const layer0::Grid grid = layer0::MakeGrid(bounds, radius0, options);
    // Reach: a photon of the range needs every photon within h = max(r_0, s) of it. In fine
    // cells, computed coordinates carry at most 1/4 cell of float rounding each (they stay
    // below 2^21), so such photons lie within H = floor(h / fine + 1/2) + 1 cells (Chebyshev)
    // of it; one more for safety. Buckets of edge E = 2^L >= H / 3 fine cells and a halo of
    // ceil(H / E) rings keep the halo within a third of H of the minimum while the rings stay
    // few (at most 7^3 neighbours).
    const float reach = std::max(grid.radius0, grid.spacing);
    const int64_t haloCells = int64_t(std::floor(double(reach) / double(grid.fine) + 0.5)) + 2;
    int level = 0;
    while (3 * (int64_t(1) << level) < haloCells && level < 20) ++level;
    const int rings = int((haloCells + (int64_t(1) << level) - 1) >> level);
    ps.bucketLevel = level;
    const int shift = 3 * level;
    double t1 = NowSeconds();
    ps.boundsSeconds = t1 - t0;

    // Pass 2: runs spilled in bucket order.
    std::vector<Run> runs;
    {
        const size_t runPhotons = size_t(std::max<uint64_t>(partition.runPhotons, 1));
        std::vector<Photon> buf;
        std::vector<uint64_t> buckets;
        buf.reserve(std::min<uint64_t>(runPhotons, total));
        buckets.reserve(std::min<uint64_t>(runPhotons, total));
        PhotonReader reader(photonPath);
        uint64_t seen = 0;
        while (reader.NextChunk(&chunk)) {
            for (const Photon &p : chunk) {
                buf.push_back(p);
                buckets.push_back(FineCellCode(p.position, grid.origin, grid.fine) >> shift);
                if (buf.size() == runPhotons) {
                    SpillRun(buf, buckets, partition.spillDirectory, &runs);
                    buf.clear();
                    buckets.clear();
                }
            }
            seen += chunk.size();
        }
        SpillRun(buf, buckets, partition.spillDirectory, &runs);
        if (seen != total)
            throw FormatError(photonPath, FormatError::kNoOffset,
                              "the photon file changed between two reads");
    }
    std::vector<Photon>().swap(chunk);
    const BucketTable table(runs, level, rings);
    ps.runs = runs.size();
    ps.buckets = table.size();
    for (const Run &r : runs) ps.spillBytes += r.file->size();
    double t2 = NowSeconds();
    ps.partitionSeconds = t2 - t1;

    // Pass 3: ranges of buckets in Morton order.
    std::vector<uint8_t> siteBits((total + 7) / 8, 0);  // by photon index in bucket order
    auto isSite = [&](uint64_t g) { return (siteBits[g >> 3] >> (g & 7)) & 1; };
    std::vector<LayerEstimate> out;
    tbb::task_arena arena(options.threads > 0 ? options.threads : tbb::task_arena::automatic);
    uint64_t contributors = 0;
    double pruneSeconds = 0, estimateSeconds = 0;
    std::vector<size_t> nbrs, loadList;
    for (size_t k = 0; k < table.size();) {
        // Grow the range [i0, k) while own + halo photons fit; the halo is the set of
        // neighbours outside the range (neighbours ahead join the range as it grows).
        const size_t i0 = k;
        std::unordered_set<size_t> around;
        uint64_t inMemory = 0;
        while (k < table.size()) {
            table.Neighbours(k, &nbrs);
            int64_t delta = around.count(k) ? 0 : int64_t(table.count(k));
            for (size_t n : nbrs)
                if (n > k && !around.count(n))
                    delta += int64_t(table.count(n));
                else if (n < i0 && !around.count(n))
                    delta += int64_t(table.count(n));
            if (k > i0 && inMemory + uint64_t(delta) > partition.rangePhotons) break;
            inMemory += uint64_t(delta);
            around.insert(k);
            for (size_t n : nbrs)
                if (n > k || n < i0) around.insert(n);
            ++k;
        }
        const size_t i1 = k;
        loadList.assign(around.begin(), around.end());
        std::sort(loadList.begin(), loadList.end());

        double tl = NowSeconds();
        std::vector<Photon> loaded;
        loaded.reserve(inMemory);
        size_t ownBegin = 0, ownEnd = 0;
        for (size_t b : loadList) {
            if (b == i0) ownBegin = loaded.size();
            LoadBucket(runs, table.code(b), &loaded);
            if (b + 1 == i1) ownEnd = loaded.size();
        }
        if (loaded.size() != inMemory)
            throw FormatError(runs.front().file->name(), FormatError::kNoOffset,
                              "scratch files disagree with their index");
        ps.loadedPhotons += loaded.size();
        ps.maxRangePhotons = std::max<uint64_t>(ps.maxRangePhotons, loaded.size());
        ++ps.ranges;
        double tp = NowSeconds();
        ps.loadSeconds += tp - tl;

        // Buckets are prefixes of the fine code, so sorting keeps each bucket's block in place:
        // the range's own photons stay [ownBegin, ownEnd).
        layer0::SortedPhotons set;
        std::vector<uint32_t> ids = layer0::SortPhotons(loaded, grid, &set);
        std::vector<Photon>().swap(loaded);
        // ids[i]: from the load index to the photon's index in bucket order (its site bit).
        for (size_t j = 0, start = 0; j < loadList.size(); ++j) {
            const size_t b = loadList[j], end = start + size_t(table.count(b));
            for (size_t i = start; i < end; ++i) ids[i] = uint32_t(table.first(b) + ids[i] - start);
            start = end;
        }
        std::vector<uint8_t> marked(set.size(), 0);
        // Everything before the range was visited already; its sites mark into the range.
        std::fill(marked.begin(), marked.begin() + ownBegin, 1);
        for (size_t i = 0; i < ownBegin; ++i)
            if (isSite(ids[i])) layer0::MarkAround(set, grid, uint32_t(i), &marked);
        std::vector<uint32_t> sites;
        layer0::VisitRange(set, grid, ownBegin, ownEnd, &marked, &sites);
        for (uint32_t s : sites) siteBits[ids[s] >> 3] |= uint8_t(1u << (ids[s] & 7));
        double te = NowSeconds();
        pruneSeconds += te - tp;

        const size_t first = out.size();
        out.resize(first + sites.size());
        contributors += layer0::EstimateSites(set, grid, sites, out.data() + first, arena, {});
        estimateSeconds += NowSeconds() - te;
        if (progress) progress(ownEnd - ownBegin);
    }
    if (stats) {
        stats->candidates = total;
        stats->sites = out.size();
        stats->pruneSeconds = pruneSeconds;
        stats->estimateSeconds = estimateSeconds;
        stats->meanContributors = out.empty() ? 0 : double(contributors) / out.size();
    }
    if (partitionStats) *partitionStats = ps;
    return out;
}

}  // namespace mg
