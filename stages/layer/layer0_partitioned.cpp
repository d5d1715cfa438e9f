// Layer 0 out of core (ALGORITHM.md §2; README.md here, "Out of core").
//
// The in-memory build visits photons in fine-cell Morton order (input order within a cell); each
// unmarked photon becomes a site and marks related photons within the spacing s; then each site
// sums photons within r_0. Pruning is sequential and needs only neighbours within s; the sums
// need r_0 but are exact integers (layer0_common.h), so they can be made in any order:
//   pass 1  read the photon file: the extent of all photons -> the very grid of the in-memory build
//   pass 2  read it again: runs of (position, normal) records stably sorted by bucket (a fine
//           cell, edge >= s, by Morton code), spilled to scratch files
//   pass 3  prune in ranges of buckets in Morton order (own photons under the budget). A range
//           loads its own photons only, adds the earlier sites within reach (s plus rounding
//           slack: at most 3 rings of buckets; kept in memory, numbered per bucket), sorts them
//           on the global grid, replays those sites' marks and visits its own photons. Later
//           photons cannot change a mark of the range, so they are not needed. Sites come out
//           in the global visiting order.
//   pass 4  read the photon file a third time and scatter each photon into the sums of the
//           sites within r_0, found in a candidate list per bucket (the sites and their sums are in memory: a few per cent of the
//           photons). With the edge correction a fourth read finds each site's extent.
// Identity with the in-memory build: an own photon is marked iff an earlier site within s has a
// related normal; every such site is either visited in the range or one of the earlier sites
// loaded with it, so the marks and sites are the same; each sum has the same integer terms.
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_pipeline.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <cstring>
#include <memory>
#include <numeric>
#include <stdexcept>
#include <unordered_set>

#include "formats/common/format_error.h"
#include "stages/core/cli.h"
#include "stages/core/stats.h"
#include "formats/photons/photon_set.h"
#include "stages/layer/layer0_common.h"
#include "stages/layer/layer_builder.h"
#include "stages/layer/spill_file.h"

namespace mg {

using layer0::PrunePoint;
static_assert(sizeof(PrunePoint) == 24, "spilled photons are raw 24-byte records");

PartitionOptions PartitionOptionsForBudget(uint64_t budgetBytes, uint64_t baselineBytes,
                                           uint64_t photons) {
    // Fixed costs: what the process holds already and a reserve of a bit per photon (the run
    // cursors, 3 KiB a run, and slack; it was the site bits of an earlier version). A quarter of
    // the rest stays free for the sites found so far (24 bytes each), the bucket tables and
    // allocator slack; the sums of pass 4 and the writer may use all of it.
    const uint64_t fixed = baselineBytes + photons / 8 + (16u << 20);
    if (budgetBytes <= fixed)
        throw std::invalid_argument("memory budget " + SizeText(budgetBytes) +
                                    " is below what the build needs before any photon (" +
                                    SizeText(fixed) + ")");
    const uint64_t usable = (budgetBytes - fixed) / 4 * 3;
    PartitionOptions o;
    o.runPhotons = std::max<uint64_t>(usable / kRunBytesPerPhoton, 1u << 12);
    o.rangePhotons = std::max<uint64_t>(usable / kRangeBytesPerPhoton, 1u << 12);
    o.siteBytes = budgetBytes - fixed;
    return o;
}

namespace {

// All runs go to one records file, one after another, and their span tables (one span per
// bucket present in the run, in bucket order) to a second file: what stays in memory per run
// is its place in the span file and a small read buffer, not a span per bucket (which at 10^8
// photons would have been 91 runs x 41 000 buckets x 24 bytes).
struct Span {
    uint64_t bucket, begin, count;  // bucket code; records [begin, begin + count) of the file
};

struct Run {
    uint64_t firstSpan = 0, spanCount = 0;  // in the span file
};

struct Spill {
    std::unique_ptr<SpillFile> records, spans;
    std::vector<Run> runs;
};

// Stable-sorts buffered photons by bucket and appends them as one run.
void SpillRun(const std::vector<PrunePoint> &points, const std::vector<uint64_t> &buckets,
              Spill *spill) {
    if (points.empty()) return;
    std::vector<uint32_t> order(points.size());
    std::iota(order.begin(), order.end(), 0u);
    std::stable_sort(order.begin(), order.end(),
                     [&](uint32_t a, uint32_t b) { return buckets[a] < buckets[b]; });
    const uint64_t base = spill->records->size() / sizeof(PrunePoint);
    std::vector<Span> spans;
    constexpr size_t kBlock = 1u << 16;  // records per write (1.5 MiB)
    std::vector<PrunePoint> block;
    block.reserve(kBlock);
    for (size_t i = 0; i < order.size(); ++i) {
        const uint64_t b = buckets[order[i]];
        if (spans.empty() || spans.back().bucket != b) spans.push_back({b, base + i, 0});
        ++spans.back().count;
        block.push_back(points[order[i]]);
        if (block.size() == kBlock) {
            spill->records->Append(block.data(), block.size() * sizeof(PrunePoint));
            block.clear();
        }
    }
    spill->records->Append(block.data(), block.size() * sizeof(PrunePoint));
    Run run;
    run.firstSpan = spill->spans->size() / sizeof(Span);
    run.spanCount = spans.size();
    spill->spans->Append(spans.data(), spans.size() * sizeof(Span));
    spill->runs.push_back(run);
}

// Reads one run's spans in order through a buffer of kSpans.
class SpanCursor {
   public:
    static constexpr size_t kSpans = 128;  // 3 KiB a run
    SpanCursor(const SpillFile *file, const Run &run) : file_(file), run_(run) {}
    bool Done() const { return next_ == run_.spanCount; }
    const Span &Peek() {
        if (next_ >= loaded_) {
            const uint64_t n = std::min<uint64_t>(kSpans, run_.spanCount - next_);
            buffer_.resize(n);
            file_->ReadAt((run_.firstSpan + next_) * sizeof(Span), buffer_.data(), n * sizeof(Span));
            bufferStart_ = next_;
            loaded_ = next_ + n;
        }
        return buffer_[next_ - bufferStart_];
    }
    void Next() { ++next_; }

   private:
    const SpillFile *file_;
    Run run_;
    uint64_t next_ = 0, loaded_ = 0, bufferStart_ = 0;
    std::vector<Span> buffer_;
};

class BucketTable {
   public:
    // Merges the runs' spans, run by run: every non-empty bucket and its photon count.
    BucketTable(const Spill &spill, int rings) : rings_(rings) {
        std::vector<uint64_t> codes, counts;
        for (const Run &run : spill.runs) {
            SpanCursor cursor(spill.spans.get(), run);
            codes.clear();
            counts.clear();
            size_t k = 0;
            for (; !cursor.Done(); cursor.Next()) {
                const Span &sp = cursor.Peek();
                for (; k < codes_.size() && codes_[k] < sp.bucket; ++k) {
                    codes.push_back(codes_[k]);
                    counts.push_back(counts_[k]);
                }
                codes.push_back(sp.bucket);
                counts.push_back(sp.count);
                if (k < codes_.size() && codes_[k] == sp.bucket) counts.back() += counts_[k++];
            }
            codes.insert(codes.end(), codes_.begin() + k, codes_.end());
            counts.insert(counts.end(), counts_.begin() + k, counts_.end());
            codes_.swap(codes);
            counts_.swap(counts);
        }
    }
    size_t size() const { return codes_.size(); }
    uint64_t code(size_t k) const { return codes_[k]; }
    uint64_t count(size_t k) const { return counts_[k]; }
    size_t Index(uint64_t code) const {
        return size_t(std::lower_bound(codes_.begin(), codes_.end(), code) - codes_.begin());
    }
    // Indices of the non-empty buckets within `rings` buckets of bucket k (Chebyshev), k excluded.
    void Neighbours(size_t k, std::vector<size_t> *out) const {
        out->clear();
        const uint64_t c = codes_[k];
        const int64_t x = CompactBits3(c), y = CompactBits3(c >> 1), z = CompactBits3(c >> 2);
        const int64_t maxCoord = int64_t(MortonPointGrid::kMaxCoord);
        const int64_t h = rings_;
        for (int64_t dz = -h; dz <= h; ++dz)
            for (int64_t dy = -h; dy <= h; ++dy)
                for (int64_t dx = -h; dx <= h; ++dx) {
                    const int64_t nx = x + dx, ny = y + dy, nz = z + dz;
                    if ((dx | dy | dz) == 0 || nx < 0 || ny < 0 || nz < 0 || nx > maxCoord ||
                        ny > maxCoord || nz > maxCoord)
                        continue;
                    const uint64_t nc = MortonCode3(uint32_t(nx), uint32_t(ny), uint32_t(nz));
                    const size_t n = Index(nc);
                    if (n < codes_.size() && codes_[n] == nc) out->push_back(n);
                }
    }

   private:
    int rings_;
    std::vector<uint64_t> codes_, counts_;
};

// Appends the photons of buckets [b0, b1) run by run, one read per run (a run's spans are in
// bucket order, so the range is one stretch of it). Ranges come in bucket order, so each run's
// cursor only moves forward. Within a bucket the photons arrive in run order, which is input
// order: what the stable sort by fine code needs.
void LoadBuckets(const Spill &spill, std::vector<SpanCursor> *cursors, const BucketTable &table,
                 size_t b0, size_t b1, std::vector<PrunePoint> *points) {
    const uint64_t lo = table.code(b0), hi = table.code(b1 - 1);
    for (SpanCursor &cursor : *cursors) {
        while (!cursor.Done() && cursor.Peek().bucket < lo) cursor.Next();  // none: all consumed
        if (cursor.Done() || cursor.Peek().bucket > hi) continue;
        const uint64_t begin = cursor.Peek().begin;
        uint64_t end = begin;
        for (; !cursor.Done() && cursor.Peek().bucket <= hi; cursor.Next())
            end = cursor.Peek().begin + cursor.Peek().count;
        const size_t old = points->size();
        points->resize(old + (end - begin));
        spill.records->ReadAt(begin * sizeof(PrunePoint), points->data() + old,
                              (end - begin) * sizeof(PrunePoint));
    }
}

// Pass 4: the sites a photon may add to, as one candidate list per list cell (the buckets'
// fine cells, or cells 2^l times larger when the lists of finer ones would not fit `maxListBytes`):
// the sites within r_0 (the gather query) plus the cell's half diagonal of its centre. A photon
// then costs one lookup of its cell and a short list of distance tests (~100 at l = 0).
class SiteScatter {
   public:
    SiteScatter(const layer0::Grid &grid, const std::vector<Vec3> &positions,
                const std::vector<Vec3> &normals, const BucketTable &buckets,
                uint64_t maxListBytes)
        : grid_(grid) {
        MortonPointGrid index;  // cells >= r_0
        order_ = index.Build(positions, grid.origin, grid.fine * float(1u << grid.gatherLevel));
        x_.resize(order_.size());
        n_.resize(order_.size());
        for (size_t j = 0; j < order_.size(); ++j) {
            x_[j] = positions[order_[j]];
            n_[j] = normals[order_[j]];
        }
        // Count the entries level by level; build the first level that fits.
        for (level_ = 0;; ++level_) {
            cells_.clear();
            for (size_t k = 0; k < buckets.size(); ++k) {
                const uint64_t c = buckets.code(k) >> (3 * level_);
                if (cells_.empty() || cells_.back() != c) cells_.push_back(c);
            }
            uint64_t entries = 0;
            for (uint64_t c : cells_) ForEachListed(index, c, [&](uint32_t) { ++entries; });
            if (entries * 4 + cells_.size() * 16 <= maxListBytes || cells_.size() <= 1 ||
                level_ >= 20)
                break;
        }
        first_.assign(cells_.size() + 1, 0);
        for (size_t k = 0; k < cells_.size(); ++k) {
            ForEachListed(index, cells_[k], [&](uint32_t j) { list_.push_back(j); });
            first_[k + 1] = list_.size();
        }
    }
    size_t size() const { return x_.size(); }
    int level() const { return level_; }
    uint64_t listBytes() const { return list_.size() * 4 + cells_.size() * 16; }
    // Calls f(j, x, n) for every site j the photon contributes to.
    template <typename F>
    void ForEachSite(const Photon &p, F &&f) const {
        const uint64_t code = FineCellCode(p.position, grid_.origin, grid_.fine) >> (3 * level_);
        const size_t k = size_t(std::lower_bound(cells_.begin(), cells_.end(), code) - cells_.begin());
        if (k == cells_.size() || cells_[k] != code)
            throw std::runtime_error("a photon outside every bucket: the photon file changed");
        for (uint64_t e = first_[k]; e < first_[k + 1]; ++e) {
            const uint32_t j = list_[e];
            if (layer0::Contributes(grid_, p.position, p.normal, p.direction, x_[j], n_[j]))
                f(j, x_[j], n_[j]);
        }
    }
    uint32_t VisitIndex(size_t j) const { return order_[j]; }
    const Vec3 &position(size_t j) const { return x_[j]; }
    const Vec3 &normal(size_t j) const { return n_[j]; }

   private:
    // Sites within reach of cell c's centre (level_): a photon lies in its computed cell up to
    // rounding (< 1/4 fine cell), so within 0.87 cell + 1/4 fine cell of the centre.
    template <typename F>
    void ForEachListed(const MortonPointGrid &index, uint64_t c, F &&f) const {
        const float cell = grid_.fine * float(1u << level_);
        const float reach = grid_.gatherQuery + 0.87f * cell + 0.25f * grid_.fine;
        const Vec3 centre = grid_.origin + Vec3(float(CompactBits3(c)) + 0.5f,
                                                float(CompactBits3(c >> 1)) + 0.5f,
                                                float(CompactBits3(c >> 2)) + 0.5f) * cell;
        index.ForEachCandidate(centre, reach, 0, [&](uint32_t j) {
            if (LengthSquared(x_[j] - centre) <= reach * reach) f(j);
        });
    }

    const layer0::Grid &grid_;
    int level_ = 0;
    std::vector<uint32_t> order_;
    std::vector<Vec3> x_, n_;
    std::vector<uint64_t> cells_, first_;
    std::vector<uint32_t> list_;
};

// Streams the photon file through f(photon, localState), then (with `samples`) its surface
// samples through g(sample, localState): one thread reads and checks chunks in order while the
// others each process a whole chunk (a pipeline of threads + 1 chunks in flight), so reading
// overlaps the work; `seen` checks the file is the one read before.
struct StreamChunk {
    std::vector<Photon> photons;
    std::vector<SurfaceSample> samples;
};
template <typename State, typename F, typename G>
void StreamPhotons(const std::vector<std::string> &paths, uint64_t expected, tbb::task_arena &arena,
                   tbb::enumerable_thread_specific<State> &states, F &&f, bool samples, G &&g,
                   PassProgress &progress) {
    using Chunk = std::shared_ptr<StreamChunk>;
    PhotonSetReader reader(paths);
    uint64_t seen = 0;
    bool inSamples = false;
    arena.execute([&] {
        tbb::parallel_pipeline(
            size_t(arena.max_concurrency()) + 1,
            tbb::make_filter<void, Chunk>(tbb::filter_mode::serial_in_order,
                                          [&](tbb::flow_control &fc) -> Chunk {
                                              auto chunk = std::make_shared<StreamChunk>();
                                              if (!inSamples) {
                                                  if (reader.NextChunk(&chunk->photons)) {
                                                      seen += chunk->photons.size();
                                                      return chunk;
                                                  }
                                                  inSamples = true;
                                              }
                                              if (!samples || !reader.NextSampleChunk(&chunk->samples)) {
                                                  fc.stop();
                                                  return nullptr;
                                              }
                                              return chunk;
                                          }) &
                tbb::make_filter<Chunk, void>(tbb::filter_mode::parallel, [&](const Chunk &chunk) {
                    State &state = states.local();
                    for (const Photon &p : chunk->photons) f(p, state);
                    for (const SurfaceSample &x : chunk->samples) g(x, state);
                    progress.Add(chunk->photons.size() + chunk->samples.size());
                }));
    });
    if (samples) reader.trailer();  // the rest of the file, checked
    if (seen != expected)
        throw FormatError(paths[0], FormatError::kNoOffset, "the photon file changed between two reads");
}

// Pass 1: the photons' extent fixes the grid and the units of the sums; the whole file
// (samples and trailer too) is checked once here.
struct PhotonSetExtent {
    layer0::PhotonExtent photons;
    double sampleArea = 0;
    uint64_t sampleCount = 0;
};
PhotonSetExtent ReadExtent(const std::vector<std::string> &photonPaths, PassProgress &progress,
                           PartitionStats *ps) {
    PhotonSetExtent out;
    std::vector<Photon> chunk;
    // The counts the trailer claims size the bars (the reads check them).
    const PhotonTrailer claimed = PeekPhotonSet(photonPaths);
    progress.Begin("extent", claimed.storedCount + claimed.sampleCount);
    PhotonSetReader reader(photonPaths);
    while (reader.NextChunk(&chunk)) {
        for (const Photon &p : chunk) out.photons.Add(p);
        progress.Add(chunk.size());
    }
    std::vector<SurfaceSample> samples;
    while (reader.NextSampleChunk(&samples)) progress.Add(samples.size());
    out.sampleArea = reader.header().sampleArea;
    out.sampleCount = reader.trailer().sampleCount;
    ps->photonContentHash = reader.trailer().contentHash;
    return out;
}

// Pass 2: runs spilled in bucket order.
Spill SpillRuns(const std::vector<std::string> &photonPaths, const layer0::Grid &grid,
                const PartitionOptions &partition, uint64_t total, PassProgress &progress) {
    std::vector<Photon> chunk;
    progress.Begin("runs", total);
    Spill spill;
    spill.records = std::make_unique<SpillFile>(partition.spillDirectory);
    spill.spans = std::make_unique<SpillFile>(partition.spillDirectory);
    {
        const size_t runPhotons = size_t(std::max<uint64_t>(partition.runPhotons, 1));
        std::vector<PrunePoint> buf;
        std::vector<uint64_t> buckets;
        buf.reserve(std::min<uint64_t>(runPhotons, total));
        buckets.reserve(std::min<uint64_t>(runPhotons, total));
        PhotonSetReader reader(photonPaths);
        uint64_t seen = 0;
        while (reader.NextChunk(&chunk)) {
            for (const Photon &p : chunk) {
                buf.push_back({p.position, p.normal});
                buckets.push_back(FineCellCode(p.position, grid.origin, grid.fine));
                if (buf.size() == runPhotons) {
                    SpillRun(buf, buckets, &spill);
                    buf.clear();
                    buckets.clear();
                }
            }
            seen += chunk.size();
            progress.Add(chunk.size());
        }
        SpillRun(buf, buckets, &spill);
        if (seen != total)
            throw FormatError(photonPaths[0], FormatError::kNoOffset,
                              "the photon file changed between two reads");
    }
    return spill;
}

// Pass 3: prune in ranges of buckets in Morton order. A range needs, besides its own
// photons, only the earlier sites within reach (their marks); later photons do not matter
// to it. Sites come out in bucket order, so bucket b's sites are [siteFirst[b],
// siteFirst[b + 1]) of the sites found so far: the halo costs no I/O.
struct PrunedSites {
    std::vector<Vec3> positions, normals;  // in visiting order
};
PrunedSites PruneRanges(const Spill &spill, const BucketTable &table, const layer0::Grid &grid,
                        const PartitionOptions &partition, uint64_t total, PassProgress &progress,
                        PartitionStats *ps) {
    std::vector<SpanCursor> cursors;
    for (const Run &run : spill.runs) cursors.emplace_back(spill.spans.get(), run);
    PrunedSites out;
    std::vector<Vec3> &sitePositions = out.positions, &siteNormals = out.normals;
    std::vector<uint64_t> siteFirst(table.size() + 1, 0);
    std::vector<size_t> nbrs, halo;
    // Progress: a unit per own photon once its range is loaded and sorted, one as it is visited.
    progress.Begin("pruning", 2 * total);
    for (size_t k = 0; k < table.size();) {
        // Grow the range [i0, k) while its photons and the halo's sites fit.
        const size_t i0 = k;
        std::unordered_set<size_t> around;  // earlier buckets within reach
        uint64_t own = 0, haloSites = 0;
        while (k < table.size()) {
            table.Neighbours(k, &nbrs);
            uint64_t delta = 0;
            for (size_t n : nbrs)
                if (n < i0 && !around.count(n)) delta += siteFirst[n + 1] - siteFirst[n];
            if (k > i0 && own + table.count(k) + haloSites + delta > partition.rangePhotons) break;
            own += table.count(k);
            haloSites += delta;
            for (size_t n : nbrs)
                if (n < i0) around.insert(n);
            ++k;
        }
        const size_t i1 = k;
        if (own + haloSites > partition.rangePhotons) ++ps->oversizedRanges;
        halo.assign(around.begin(), around.end());
        std::sort(halo.begin(), halo.end());

        double tl = NowSeconds();
        // The halo's sites first (their buckets precede the range, so they sort first too),
        // then the range's own photons.
        std::vector<PrunePoint> loaded;
        loaded.reserve(own + haloSites);
        for (size_t b : halo)
            for (uint64_t i = siteFirst[b]; i < siteFirst[b + 1]; ++i)
                loaded.push_back({sitePositions[i], siteNormals[i]});
        const size_t ownBegin = loaded.size();
        LoadBuckets(spill, &cursors, table, i0, i1, &loaded);
        if (loaded.size() != ownBegin + own)
            throw FormatError(spill.records->name(), FormatError::kNoOffset,
                              "scratch files disagree with their index");
        ps->loadedPhotons += own;
        ps->haloSites += haloSites;
        ps->maxRangePhotons = std::max<uint64_t>(ps->maxRangePhotons, loaded.size());
        ++ps->ranges;
        ps->loadSeconds += NowSeconds() - tl;

        layer0::SortedPhotons set;
        layer0::SortPrunePoints(loaded, grid, &set);
        std::vector<PrunePoint>().swap(loaded);
        progress.Add(own);
        std::vector<uint8_t> marked(set.size(), 0);
        // The halo's sites were visited already; their marks reach into the range.
        std::fill(marked.begin(), marked.begin() + ownBegin, 1);
        for (size_t i = 0; i < ownBegin; ++i) layer0::MarkAround(set, grid, uint32_t(i), &marked);
        std::vector<uint32_t> sites;
        layer0::VisitRange(set, grid, ownBegin, set.size(), &marked, &sites, progress);
        // Sites in visiting order, numbered per bucket (their fine codes ascend with them).
        size_t b = i0;
        for (uint32_t s : sites) {
            const uint64_t code = FineCellCode(set.positions[s], grid.origin, grid.fine);
            while (table.code(b) < code) siteFirst[++b] = sitePositions.size();
            sitePositions.push_back(set.positions[s]);
            siteNormals.push_back(set.normals[s]);
        }
        while (b < i1) siteFirst[++b] = sitePositions.size();
    }
    return out;
}

// Pass 4: scatter the photons into the sites' sums. Each thread adds into its own copy of
// the sums (integers: the combined sums do not depend on how photons were shared out); the
// copies that fit the budget decide how many threads run.
// The candidate lists and the sample index first (a pass of their own: the estimates'
// rate is the stream's).
std::vector<LayerEstimate> ScatterEstimates(const std::vector<std::string> &photonPaths,
                                            const layer0::Grid &grid, const BucketTable &table,
                                            const PrunedSites &sites, const LayerOptions &options,
                                            const PartitionOptions &partition, uint64_t total,
                                            uint64_t sampleCount, PassProgress &progress,
                                            LayerBuildStats *stats, PartitionStats *ps,
                                            uint64_t *contributorsOut) {
    const bool area = options.estimate == LayerEstimateKind::kArea;
    const std::vector<Vec3> &sitePositions = sites.positions, &siteNormals = sites.normals;
    progress.Begin("site lists", 1);
    const size_t nSites = sitePositions.size();
    const bool adaptive = area && grid.Adaptive();
    const uint64_t perCopy =
        nSites * (sizeof(layer0::SiteSums) + sizeof(double) +
                  (area ? (2 + (adaptive ? kInnerDiscs : 0)) * sizeof(uint32_t) : 0));
    const uint64_t siteHeld = nSites * kSiteBytes + table.size() * 24;
    if (siteHeld + perCopy > partition.siteBytes)
        throw std::runtime_error(std::to_string(nSites) + " sites need " +
                                 SizeText(siteHeld + perCopy) +
                                 " for their sums: over the memory budget (--memory)");
    // The candidate lists may take half of what is left after one copy of the sums.
    const SiteScatter scatter(grid, sitePositions, siteNormals, table,
                              (partition.siteBytes - siteHeld - perCopy) / 2);
    std::unique_ptr<layer0::SiteIndex> sampleIndex;
    if (area) sampleIndex = std::make_unique<layer0::SiteIndex>(grid, sitePositions, siteNormals);
    const uint64_t held = siteHeld + scatter.listBytes();
    ps->scatterListLevel = scatter.level();
    ps->scatterListBytes = scatter.listBytes();
    int threads = options.threads > 0 ? options.threads : tbb::this_task_arena::max_concurrency();
    threads = int(std::clamp<uint64_t>(
        partition.siteBytes > held ? (partition.siteBytes - held) / std::max<uint64_t>(perCopy, 1) : 1,
        1, uint64_t(threads)));
    ps->scatterThreads = threads;
    progress.Add(1);
    progress.Begin("estimates", total + (area ? sampleCount : 0));
    tbb::task_arena arena(threads);
    using Sums = std::vector<layer0::SiteSums>;
    struct ScatterState {
        Sums sums;
        layer0::SampleCounts counts;
    };
    tbb::enumerable_thread_specific<ScatterState> partial(
        [&] { return ScatterState{Sums(nSites), layer0::SampleCounts(area ? nSites : 0, adaptive)}; });
    StreamPhotons(
        photonPaths, total, arena, partial,
        [&](const Photon &p, ScatterState &local) {
            const layer0::FixedPower power = layer0::ToFixed(grid, p.power);
            scatter.ForEachSite(p, [&](uint32_t j, const Vec3 &x, const Vec3 &n) {
                layer0::AddPhoton(grid, p.position, power, x, n, &local.sums[j]);
            });
        },
        area, [&](const SurfaceSample &x, ScatterState &local) { sampleIndex->AddSample(x, &local.counts); },
        progress);
    Sums sums(nSites);
    layer0::SampleCounts counts(area ? nSites : 0, adaptive);
    for (const ScatterState &local : partial) {
        for (size_t j = 0; j < nSites; ++j) sums[j].Add(local.sums[j]);
        counts.Add(local.counts);
    }
    partial.clear();
    sampleIndex.reset();

    std::vector<double> maxExtent(nSites, -1);
    if (grid.edgeCorrection) {
        std::vector<Vec3d> side(nSites);
        for (size_t j = 0; j < nSites; ++j) side[j] = layer0::MissingSide(grid, sums[j]);
        progress.Begin("extents", total);
        using Extents = std::vector<double>;
        tbb::enumerable_thread_specific<Extents> partialMax([&] { return Extents(nSites, -1); });
        StreamPhotons(photonPaths, total, arena, partialMax,
                      [&](const Photon &p, Extents &local) {
                          scatter.ForEachSite(p, [&](uint32_t j, const Vec3 &x, const Vec3 &) {
                              local[j] = std::max(local[j], layer0::ExtentToward(p.position, x, side[j]));
                          });
                      },
                      false, [](const SurfaceSample &, Extents &) {}, progress);
        for (const Extents &local : partialMax)
            for (size_t j = 0; j < nSites; ++j) maxExtent[j] = std::max(maxExtent[j], local[j]);
    }
    // Into visiting order (the sample counts are in it already), then the estimates.
    std::vector<layer0::SiteSums> visitSums(nSites);
    std::vector<double> visitExtent(nSites);
    uint64_t contributors = 0;
    for (size_t j = 0; j < nSites; ++j) {
        visitSums[scatter.VisitIndex(j)] = sums[j];
        visitExtent[scatter.VisitIndex(j)] = maxExtent[j];
        contributors += sums[j].count;
    }
    std::vector<LayerEstimate> out = layer0::FinishSites(
        grid, sitePositions, siteNormals, visitSums, visitExtent, counts, sampleCount, stats);
    *contributorsOut = contributors;
    return out;
}

}  // namespace

std::vector<LayerEstimate> BuildLayer0Partitioned(const std::vector<std::string> &photonPaths,
                                                  float radius0,
                                                  const LayerOptions &options,
                                                  const PartitionOptions &partition,
                                                  LayerBuildStats *stats,
                                                  PartitionStats *partitionStats,
                                                  PassProgress *progressOrNull) {
    PassProgress quiet("", true);
    PassProgress &progress = progressOrNull ? *progressOrNull : quiet;
    PartitionStats ps;
    double t0 = NowSeconds();
    const PhotonSetExtent read = ReadExtent(photonPaths, progress, &ps);
    const layer0::PhotonExtent &extent = read.photons;
    const double sampleArea = read.sampleArea;
    const uint64_t sampleCount = read.sampleCount;
    const bool area = options.estimate == LayerEstimateKind::kArea;
    if (area && !(sampleArea > 0))
        throw std::invalid_argument("the area estimate needs surface samples (mg-emit writes them; "
                                    "--estimate paper does without)");
    if (area && options.edgeCorrection)
        throw std::invalid_argument("the edge correction applies to the paper estimate only");
    const uint64_t total = extent.count;
    if (total >= (uint64_t(1) << 32))
        throw FormatError(photonPaths[0], FormatError::kNoOffset, "more than 2^32-1 photons");
    const layer0::Grid grid = layer0::MakeGrid(extent, radius0, options, sampleArea);
    // Halo of the pruning: a photon of the range needs every photon within s of it. In fine
    // cells, computed coordinates carry at most 1/4 cell of float rounding each (they stay
    // below 2^21), so such photons lie within floor(s / fine + 1/2) + 1 cells (Chebyshev) of
    // it; one more for safety. The fine cell is at least s: at most 3 rings (7^3 neighbours).
    const int rings = int(std::floor(double(grid.spacing) / double(grid.fine) + 0.5)) + 2;
    double t1 = NowSeconds();
    ps.boundsSeconds = t1 - t0;

    Spill spill = SpillRuns(photonPaths, grid, partition, total, progress);
    const BucketTable table(spill, rings);
    ps.runs = spill.runs.size();
    ps.buckets = table.size();
    ps.spillBytes = spill.records->size() + spill.spans->size();
    double t2 = NowSeconds();
    ps.partitionSeconds = t2 - t1;

    const PrunedSites sites = PruneRanges(spill, table, grid, partition, total, progress, &ps);
    spill = Spill();  // closes (and so frees) the scratch files
    double t3 = NowSeconds();
    ps.pruneSeconds = t3 - t2;

    uint64_t contributors = 0;
    std::vector<LayerEstimate> out = ScatterEstimates(photonPaths, grid, table, sites, options,
                                                      partition, total, sampleCount, progress,
                                                      stats, &ps, &contributors);
    ps.scatterSeconds = NowSeconds() - t3;
    if (stats)
        stats->SetTotals(total, out.size(), contributors, ps.pruneSeconds, ps.scatterSeconds);
    if (partitionStats) *partitionStats = ps;
    return out;
}

}  // namespace mg
