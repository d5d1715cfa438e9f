// mg-layer: one level of the irradiance-estimate mipmap (ALGORITHM.md §2).
//
// Reads:  PHOTONS (photon file v2) -> writes layer 0 (several files: the shards of one
//         emission, mg-emit --shard, in any order; the same bytes as from the whole file), or
//         L(k-1)  (layer file v2)  -> writes layer k, from that layer only;
//         told apart by their magic, "-" (stdin) too
// Writes: a layer file v2 (formats/layer/README.md); "-" is stdout, a device or a FIFO is
//         written in place
// Options:
//   -o LAYER            output file (required)
//   --estimate E        area (default): layer 0 divides each site's photon power by the area of
//                       the photon file's surface samples that pass the same tests, and records
//                       each site's Voronoi area; layer k and the renderer average by area
//                       (README.md here, "The area estimate"). paper: ALGORITHM.md §2 exactly
//                       (the disc area pi r_0^2, plain means). Layer k follows its parent; the
//                       option there may only repeat it. --edge-correction implies paper
//   --radius R0         layer-0 radius (default 0.03 x the scene's bounding-box diagonal,
//                       x sqrt(1e6 / N) for N > 1e6 emitted paths: stages/core/defaults.h)
//   --spacing S         site spacing as a fraction of the layer radius
//                       (default 0.25 for layer 0, 0.75 for layer k)
//   --factor F          r_k = F * r_(k-1) (default 2)
//   --normal-threshold  n.n for related normals (default 0.9)
//   --edge-correction   layer 0, paper estimate only, off by default: divide each estimate by the fraction of
//                       its disc its photons cover (the disc minus the segment beyond their extent
//                       toward the side their centroid leans away from). A deviation from
//                       ALGORITHM.md §2, whose fixed-area estimate loses up to half its value at
//                       edges and corners (README.md here, "Edge correction")
//   --adaptive-radius C the area estimate's radius per site: r_0 / 2 (then r_0 / 4) where the
//                       photon count inside it is more than C standard deviations from its share
//                       of the r_0 disc's, i.e. at a sharp change of the irradiance (default 3;
//                       0 = r_0 everywhere; README.md here, "Adaptive radius")
//   --max-levels N      refuse to build level >= N (default 16)
//   --stop-before-copy  layer k: when it would be a copy of its parent (mg-run's end of the
//                       chain), write nothing and exit 3, as at the radius rule (mg-slurm)
//   --threads T         worker threads (default all); output bytes do not depend on it
//   --memory SIZE       peak-memory budget, e.g. 256M or 2G (default: half the physical
//                       memory). Layer 0 from a photon file whose in-memory build would not fit
//                       is built out of core: (position, normal) records spilled to scratch
//                       files in Morton-ordered buckets and pruned range by range, then the
//                       photon file streamed past the sites (README.md, "Out of core"); the
//                       output bytes do not depend on the budget. Layer k checks that its
//                       parent fits.
//   --temp-dir DIR      scratch files (default: the output's directory; $TMPDIR or /tmp for
//                       stdout). They are unlinked as soon as created, so none is left behind.
//                       Photons from stdin are first copied there (layer 0 reads them more than once).
//   --stats FILE        JSON summary (memory_budget_bytes, peak_rss_bytes, the partition);
//                       --quiet: no progress
// Exit:   0 a layer written (with a note when it is a copy of its parent: no two related
//         estimates within the new radius; mg-run stops before such a level); 3 the chain is
//         complete (the parent's radius exceeds the scene diagonal): nothing written, a line on
//         stderr; 1 an error; 2 bad usage
#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <memory>
#include <stdexcept>

#include "formats/common/atomic_file.h"
#include "formats/common/binary_io.h"
#include "formats/common/content_hash.h"
#include "formats/common/format_error.h"
#include "formats/layer/layer_file.h"
#include "formats/photons/photon_file.h"
#include "formats/photons/photon_set.h"
#include "stages/core/cli.h"
#include "stages/core/progress.h"
#include "stages/core/stats.h"
#include "stages/core/stdio_args.h"
#include "stages/layer/layer_builder.h"
#include "stages/layer/spill_file.h"

namespace {

const char kHelp[] =
    "usage: mg-layer PHOTONS -o L0 [options]      build layer 0 from photons\n"
    "       mg-layer SHARD... -o L0 [options]     the same from the shards of an emission\n"
    "       mg-layer L(k-1) -o Lk [options]       build layer k from layer k-1\n"
    "  -o LAYER             output layer file (\"-\" = stdout)\n"
    "  --estimate E         area|paper (default area: divide by the sampled area that passes\n"
    "                       the photons' tests; paper: the disc pi r0^2, plain means)\n"
    "  --radius R0          layer-0 radius (default 0.03 x scene diagonal, x sqrt(1e6 / N)\n"
    "                       above N = 1e6 emitted photon paths)\n"
    "  --spacing S          site spacing / layer radius (default 0.25 layer 0, 0.75 layer k)\n"
    "  --factor F           radius factor between layers (default 2)\n"
    "  --normal-threshold T related normals: n.n >= T (default 0.9)\n"
    "  --edge-correction    layer 0, paper estimate: correct for the part of the disc off\n"
    "                       the surface (edges); implies --estimate paper; off by default\n"
    "  --adaptive-radius C  area estimate: halve a site's radius (twice at most) where the\n"
    "                       photons inside are C standard deviations off an even share\n"
    "                       (default 3; 0 = the fixed radius r0)\n"
    "  --max-levels N       refuse to build level >= N (default 16)\n"
    "  --stop-before-copy   layer k: exit 3 (nothing written) when it would copy its\n"
    "                       parent, where mg-run ends the chain\n"
    "  --threads T          worker threads (default: all cores)\n"
    "  --memory SIZE        peak-memory budget, e.g. 256M, 2G (default: half the physical\n"
    "                       memory); layer 0 is built out of core when it would not fit\n"
    "  --temp-dir DIR       scratch files (default: the output's directory, or $TMPDIR)\n"
    "  --stats FILE         write a JSON summary\n"
    "  --quiet              no progress output\n"
    "exit status: 0 written (a note when it copies its parent: the chain was complete);\n"
    "3 the chain is complete (the parent's radius exceeds the scene diagonal), nothing\n"
    "written; 1 error; 2 bad usage\n";

// Told apart by the magic, stdin too (PeekStdin gives the bytes back to the reader).
bool IsLayerFile(const std::string &path) {
    unsigned char magic[8] = {};
    size_t n = 0;
    if (path == "-") {
        n = mg::PeekStdin(magic, sizeof magic);
    } else {
        FILE *f = std::fopen(path.c_str(), "rb");
        if (!f) throw mg::FormatError(path, mg::FormatError::kNoOffset, "cannot open");
        n = std::fread(magic, 1, sizeof magic, f);
        std::fclose(f);
    }
    return n == 8 && std::memcmp(magic, mg::kLayerMagic, 8) == 0;
}

// Photons from stdin copied to a named scratch file (layer 0 reads the file more than once); removed
// when this goes out of scope, on error too, and by the signal handler (a registered temporary).
class StdinCopy {
   public:
    explicit StdinCopy(const std::string &dir) {
        std::string pattern = dir + "/mg-layer-stdin.XXXXXX";
        std::vector<char> name(pattern.begin(), pattern.end());
        name.push_back('\0');
        int fd = -1;
        {
            mg::TemporaryChange change;  // no signal between creating and registering
            fd = mkstemp(name.data());
            if (fd >= 0) slot_ = mg::RegisterTemporary(name.data());
        }
        if (fd < 0)
            throw mg::FormatError(pattern, mg::FormatError::kNoOffset,
                                  std::string("cannot create: ") + std::strerror(errno));
        path_ = name.data();
        mg::FileReader in("-");  // starts with the bytes the magic check peeked at
        std::vector<char> buf(1 << 20);
        for (;;) {
            size_t n = in.ReadSome(buf.data(), buf.size());
            if (n == 0) break;
            for (size_t done = 0; done < n;) {
                ssize_t w = write(fd, buf.data() + done, n - done);
                if (w < 0 && errno == EINTR) continue;
                if (w <= 0) {
                    close(fd);
                    throw mg::FormatError(path_, mg::FormatError::kNoOffset,
                                          std::string("write failed: ") + std::strerror(errno));
                }
                done += size_t(w);
            }
        }
        if (close(fd) != 0)
            throw mg::FormatError(path_, mg::FormatError::kNoOffset, "copying stdin failed");
    }
    ~StdinCopy() {
        std::remove(path_.c_str());
        mg::UnregisterTemporary(slot_);
    }
    const std::string &path() const { return path_; }

   private:
    std::string path_;
    int slot_ = -1;
};

}  // namespace

int main(int argc, char **argv) {
    return mg::RunMain("mg-layer", [&] {
        std::vector<std::string> positional;
        std::string output, statsPath, memoryText, tempDir, estimateName = "area";
        double radius = 0, spacing = -1, factor = mg::kDefaultFactor,
               threshold = mg::kDefaultNormalThreshold;
        int threads = 0, maxLevels = 16;
        bool quiet = false, edgeCorrection = false, stopBeforeCopy = false;
        mg::ArgParser args("mg-layer", kHelp);
        args.AddPositional(&positional, 1, 65537, "PHOTONS or L(k-1), the input file");
        args.AddOption("-o", &output);
        args.AddOption("--estimate", &estimateName);
        args.AddOption("--radius", &radius);
        args.AddOption("--spacing", &spacing);
        args.AddOption("--factor", &factor);
        args.AddOption("--normal-threshold", &threshold);
        args.AddOption("--max-levels", &maxLevels);
        args.AddOption("--threads", &threads);
        args.AddOption("--memory", &memoryText);
        args.AddOption("--temp-dir", &tempDir);
        args.AddOption("--stats", &statsPath);
        args.AddFlag("--quiet", &quiet);
        args.AddFlag("--edge-correction", &edgeCorrection);
        double adaptive = mg::kDefaultAdaptiveConfidence;
        args.AddOption("--adaptive-radius", &adaptive);
        args.AddFlag("--stop-before-copy", &stopBeforeCopy);
        if (!args.Parse(argc, argv)) return 0;
        if (output.empty()) throw mg::UsageError("-o LAYER is required");
        mg::AtMostOneStdout({{"-o", output}, {"--stats", statsPath}});
        if (tempDir == "-") throw mg::UsageError("--temp-dir -: a directory is needed");
        if (args.Given("--radius") && !(radius > 0)) throw mg::UsageError("--radius must be > 0");
        if (args.Given("--spacing") && !(spacing >= 0))
            throw mg::UsageError("--spacing must be >= 0");
        if (!(factor > 1)) throw mg::UsageError("--factor must be > 1");
        if (!(threshold >= -1 && threshold <= 1))
            throw mg::UsageError("--normal-threshold must be in [-1, 1]");
        mg::RequireThreadCount(threads);
        mg::RequireInRange("--max-levels", maxLevels, 1, 1e6);

        // Half the physical memory by default: room for the page cache and other processes.
        const uint64_t budget =
            args.Given("--memory") ? mg::ParseSize(memoryText) : mg::PhysicalMemoryBytes() / 2;
        if (budget == 0) throw mg::UsageError("--memory must be > 0");

        mg::LayerOptions opt;
        if (!mg::ParseLayerEstimateKind(estimateName, &opt.estimate))
            throw mg::UsageError("--estimate must be area or paper");
        if (edgeCorrection && !args.Given("--estimate")) opt.estimate = mg::LayerEstimateKind::kPaper;
        if (edgeCorrection && opt.estimate != mg::LayerEstimateKind::kPaper)
            throw mg::UsageError("--edge-correction corrects the paper estimate (--estimate paper); "
                                 "the area estimate needs none");
        opt.spacingFraction = float(spacing);
        opt.factor = float(factor);
        opt.normalThreshold = float(threshold);
        opt.threads = threads;
        opt.edgeCorrection = edgeCorrection;
        if (!(adaptive >= 0 && adaptive <= 1e3))
            throw mg::UsageError("--adaptive-radius must be in [0, 1000]");
        if (args.Given("--adaptive-radius") && adaptive > 0 &&
            opt.estimate != mg::LayerEstimateKind::kArea)
            throw mg::UsageError("--adaptive-radius applies to the area estimate");
        opt.adaptiveConfidence = opt.estimate == mg::LayerEstimateKind::kArea ? float(adaptive) : 0;
        const std::string &input = positional[0];
        mg::LayerHeader h;
        mg::LayerBuildStats stats;
        std::vector<mg::LayerEstimate> estimates;
        double t0 = mg::NowSeconds(), readSeconds = 0;
        bool partitioned = false;
        // One bar per pass, "layer N: <pass>" (README.md here, "Progress").
        std::unique_ptr<mg::PassProgress> progress;
        mg::PartitionStats partitionStats;
        if (positional.size() > 1)
            for (const std::string &p : positional) {
                if (p == "-") throw mg::UsageError("shards are read from files, not stdin");
                if (IsLayerFile(p))
                    throw mg::FormatError(p, 0, "a layer file among photon shards: give one "
                                                "layer alone (layer k) or the shards (layer 0)");
            }
        if (positional.size() == 1 && IsLayerFile(input)) {
            if (args.Given("--radius")) throw mg::UsageError("--radius applies to layer 0 only");
            if (edgeCorrection) throw mg::UsageError("--edge-correction applies to layer 0 only");
            if (args.Given("--adaptive-radius"))
                throw mg::UsageError("--adaptive-radius applies to layer 0 only");
            mg::IrradianceLayer parent(input);
            parent.Verify();  // every estimate is read anyway: a damaged parent must not pass
            const mg::LayerHeader &ph = parent.header();
            if (args.Given("--estimate") && opt.estimate != ph.estimate)
                throw mg::UsageError(std::string("--estimate ") + estimateName + ": " + input +
                                     " holds the " + mg::LayerEstimateKindName(ph.estimate) +
                                     " estimate, and a layer follows its parent");
            opt.estimate = ph.estimate;
            if (int(ph.level) + 1 >= maxLevels)
                throw mg::UsageError("level " + std::to_string(ph.level + 1) + " >= --max-levels " +
                                     std::to_string(maxLevels));
            // Not an error: nothing is left to build. Exit 3 tells it apart from a failure (1)
            // and bad usage (2); nothing is written.
            if (ph.radius >= ph.sceneDiagonal) {
                if (!quiet)
                    std::fprintf(stderr,
                                 "mg-layer: %s: the chain is complete: radius %g already exceeds "
                                 "the scene diagonal %g; nothing written (exit status 3)\n",
                                 input.c_str(), ph.radius, ph.sceneDiagonal);
                return 3;
            }
            // A copy of the parent is still written (scripts that stop by the radius rule get
            // the chain they always got), with a note; mg-run stops before it, and so does
            // --stop-before-copy (exit 3, nothing written: the chain mg-run makes).
            if (stopBeforeCopy && mg::NextLayerIsCopy(parent, opt)) {
                if (!quiet)
                    std::fprintf(stderr,
                                 "mg-layer: %s: the chain is complete: level %u would be a copy "
                                 "of level %u; nothing written (exit status 3)\n",
                                 input.c_str(), ph.level + 1, ph.level);
                return 3;
            }
            if (!quiet && mg::NextLayerIsCopy(parent, opt))
                std::fprintf(stderr,
                             "mg-layer: note: %s: level %u will be a copy of level %u (no two "
                             "related estimates within its radius): the chain was complete at "
                             "level %u, where mg-run stops\n",
                             input.c_str(), ph.level + 1, ph.level, ph.level);
            h = mg::NextLayerHeader(ph, opt);
            // Layer k holds its parent's positions and normals, its estimates and the writer's
            // copy; the parent is mapped (its pages count while touched).
            const uint64_t need = mg::CurrentRssBytes() + parent.size() * mg::kNextLayerBytesPerParent;
            if (need > budget)
                throw mg::UsageError("--memory: level " + std::to_string(h.level) + " from " +
                                     std::to_string(parent.size()) + " estimates needs about " +
                                     mg::SizeText(need) + ", over the budget of " +
                                     mg::SizeText(budget));
            progress = std::make_unique<mg::PassProgress>("layer " + std::to_string(h.level), quiet);
            estimates = mg::BuildNextLayer(parent, h.radius, opt, &stats, progress.get());
        } else try {
            if (stopBeforeCopy)
                throw mg::UsageError("--stop-before-copy applies to layer k (from layer k-1)");
            const std::string spillDir = mg::SpillDirectoryFor(tempDir, output);
            std::unique_ptr<StdinCopy> stdinCopy;
            if (input == "-") stdinCopy = std::make_unique<StdinCopy>(spillDir);
            std::vector<std::string> photonPaths = positional;
            if (stdinCopy) photonPaths = {stdinCopy->path()};
            mg::PhotonHeader photonHeader;
            mg::PhotonTrailer trailer = mg::PeekPhotonSet(photonPaths, &photonHeader);
            if (opt.estimate == mg::LayerEstimateKind::kArea && !(photonHeader.sampleArea > 0))
                throw mg::FormatError(input, mg::FormatError::kNoOffset,
                                      "has no surface samples (mg-emit --surface-samples 0): the "
                                      "area estimate needs them; emit again or use --estimate paper");
            // In memory when its measured peak fits the budget, else out of core.
            const uint64_t baseline = mg::CurrentRssBytes();
            const uint64_t samples =
                opt.estimate == mg::LayerEstimateKind::kArea ? trailer.sampleCount : 0;
            partitioned = baseline + trailer.storedCount * mg::kInMemoryBytesPerPhoton +
                              samples * mg::kInMemoryBytesPerSample >
                          budget;
            h = mg::Layer0Header(photonHeader, trailer, args.Given("--radius") ? float(radius) : 0,
                                 opt);
            if (!(h.radius > 0))
                throw mg::FormatError(input, mg::FormatError::kNoOffset,
                                      "the scene bounds are empty: give --radius");
            progress = std::make_unique<mg::PassProgress>("layer 0", quiet);
            if (partitioned) {
                // The reader checks every chunk and the content hash on both passes.
                mg::PartitionOptions po;
                try {
                    po = mg::PartitionOptionsForBudget(budget, baseline, trailer.storedCount);
                } catch (const std::invalid_argument &e) {
                    throw mg::UsageError(std::string("--memory: ") + e.what());
                }
                po.spillDirectory = spillDir;
                estimates = mg::BuildLayer0Partitioned(photonPaths, h.radius, opt, po, &stats,
                                                       &partitionStats, progress.get());
                trailer.contentHash = partitionStats.photonContentHash;
            } else {
                mg::SampleSet samples;
                samples.area = photonHeader.sampleArea;
                const bool area = opt.estimate == mg::LayerEstimateKind::kArea;
                progress->Begin("reading", trailer.storedCount + (area ? trailer.sampleCount : 0));
                std::vector<mg::Photon> photons =
                    mg::ReadAllPhotonSet(photonPaths, nullptr, &trailer, area ? &samples.samples : nullptr,
                                       [&](uint64_t k) { progress->Add(k); });
                readSeconds = mg::NowSeconds() - t0;
                estimates = mg::BuildLayer0(photons, samples, h.radius, opt, &stats, progress.get());
            }
            h.parentHash = trailer.contentHash;
        } catch (const mg::FormatError &e) {
            // Photons from stdin are read from a scratch copy: name the input the user gave.
            if (input == "-" && e.path() != "-" && e.path() != output)
                throw mg::FormatError("-", e.offset(), e.detail());
            throw;
        }
        // Sorting, the cell table, the checksums and the write: one step, short beside the build.
        const uint64_t estimateCount = estimates.size();
        progress->Begin("writing", estimateCount);
        uint64_t hash = mg::WriteLayerFile(output, h, std::move(estimates));
        progress->Add(estimateCount);
        progress->Finish();
        double total = mg::NowSeconds() - t0;
        if (!statsPath.empty()) {
            mg::StageStats summary("mg-layer");
            mg::JsonObject &params = summary.parameters, &counts = summary.counts,
                           &times = summary.times;
            params.Set("input", input)
                .Set("output", output)
                .Set("level", uint64_t(h.level))
                .Set("radius", double(h.radius))
                .Set("radius0", double(h.radius0))
                .Set("spacing", double(h.spacingFraction))
                .Set("factor", double(h.factor))
                .Set("normal_threshold", double(h.normalThreshold))
                .Set("estimate", mg::LayerEstimateKindName(h.estimate))
                .Set("edge_correction", edgeCorrection)
                .Set("threads", threads)
                .Set("temp_dir", tempDir);
            counts.Set("candidates", stats.candidates)
                .Set("estimates", stats.sites)
                .Set("mean_contributors", stats.meanContributors);
            if (h.estimate == mg::LayerEstimateKind::kArea && h.level == 0)
                counts.Set("surface_samples", stats.samples)
                    .Set("mean_accepted_samples", stats.meanAcceptedSamples)
                    .Set("sites_without_area", stats.sitesWithoutArea)
                    .Set("unassigned_samples", stats.unassignedSamples);
            if (h.estimate == mg::LayerEstimateKind::kArea && h.level > 0)
                counts.Set("unassigned_parents", stats.unassignedParents)
                    .Set("zero_area_sites", stats.zeroAreaSites);
            times.Set("read_s", readSeconds)
                .Set("prune_s", stats.pruneSeconds)
                .Set("estimate_s", stats.estimateSeconds)
                .Set("total_s", total);
            mg::JsonObject partition;
            partition.Set("mode", partitioned ? "partitioned" : "in-memory");
            if (partitioned) {
                const mg::PartitionStats &ps = partitionStats;
                partition.Set("runs", ps.runs)
                    .Set("buckets", ps.buckets)
                    .Set("ranges", ps.ranges)
                    .Set("loaded_photons", ps.loadedPhotons)
                    .Set("halo_sites", ps.haloSites)
                    .Set("max_range_photons", ps.maxRangePhotons)
                    .Set("oversized_ranges", ps.oversizedRanges)
                    .Set("spill_bytes", ps.spillBytes)
                    .Set("scatter_threads", ps.scatterThreads)
                    .Set("scatter_list_level", ps.scatterListLevel)
                    .Set("scatter_list_bytes", ps.scatterListBytes);
                times.Set("bounds_s", ps.boundsSeconds)
                    .Set("partition_s", ps.partitionSeconds)
                    .Set("load_s", ps.loadSeconds)
                    .Set("scatter_s", ps.scatterSeconds);
            }
            summary.sections.Set("partition", partition);
            summary.memoryBudget = budget;
            summary.identity.Set("content_hash", mg::HashToHex(hash))
                .Set("parent_hash", mg::HashToHex(h.parentHash));
            summary.Write(statsPath);
        }
        if (!quiet && output != "-")
            std::fprintf(stderr,
                         "mg-layer: level %u, radius %g: %llu estimates from %llu in %.2fs -> %s\n",
                         h.level, h.radius, (unsigned long long)stats.sites,
                         (unsigned long long)stats.candidates, total, output.c_str());
        return 0;
    });
}
