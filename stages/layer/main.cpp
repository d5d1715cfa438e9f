// mg-layer: one level of the irradiance-estimate mipmap (ALGORITHM.md §2).
//
// Reads:  PHOTONS (photon file v1) -> writes layer 0, or
//         L(k-1)  (layer file v1)  -> writes layer k, from that layer only
// Writes: a layer file v1 (formats/layer/README.md); "-" is stdout
// Options:
//   -o LAYER            output file (required)
//   --radius R0         layer-0 radius (default 0.03 x the scene's bounding-box diagonal)
//   --spacing S         site spacing as a fraction of the layer radius
//                       (default 0.25 for layer 0, 0.75 for layer k)
//   --factor F          r_k = F * r_(k-1) (default 2)
//   --normal-threshold  n.n for related normals (default 0.9)
//   --max-levels N      refuse to build level >= N (default 16)
//   --threads T         worker threads (default all); output bytes do not depend on it
//   --stats FILE        JSON summary; --quiet: no progress
#include <cstdio>
#include <cstring>

#include "formats/common/content_hash.h"
#include "formats/common/format_error.h"
#include "formats/layer/layer_file.h"
#include "formats/photons/photon_file.h"
#include "stages/core/cli.h"
#include "stages/core/progress.h"
#include "stages/core/stats.h"
#include "stages/layer/layer_builder.h"

namespace {

const char kHelp[] =
    "usage: mg-layer PHOTONS -o L0 [options]      build layer 0 from photons\n"
    "       mg-layer L(k-1) -o Lk [options]       build layer k from layer k-1\n"
    "  -o LAYER             output layer file (\"-\" = stdout)\n"
    "  --radius R0          layer-0 radius (default 0.03 x scene diagonal)\n"
    "  --spacing S          site spacing / layer radius (default 0.25 layer 0, 0.75 layer k)\n"
    "  --factor F           radius factor between layers (default 2)\n"
    "  --normal-threshold T related normals: n.n >= T (default 0.9)\n"
    "  --max-levels N       refuse to build level >= N (default 16)\n"
    "  --threads T          worker threads (default: all cores)\n"
    "  --stats FILE         write a JSON summary\n"
    "  --quiet              no progress output\n";

bool IsLayerFile(const std::string &path) {
    if (path == "-") return false;  // stdin: photons are the streaming case
    FILE *f = std::fopen(path.c_str(), "rb");
    if (!f) throw mg::FormatError(path, mg::FormatError::kNoOffset, "cannot open");
    char magic[8] = {};
    size_t n = std::fread(magic, 1, 8, f);
    std::fclose(f);
    return n == 8 && std::memcmp(magic, mg::kLayerMagic, 8) == 0;
}

}  // namespace

int main(int argc, char **argv) {
    return mg::RunMain("mg-layer", [&] {
        std::vector<std::string> positional;
        std::string output, statsPath;
        double radius = 0, spacing = -1, factor = mg::kDefaultFactor,
               threshold = mg::kDefaultNormalThreshold;
        int threads = 0, maxLevels = 16;
        bool quiet = false;
        mg::ArgParser args("mg-layer", kHelp);
        args.AddPositional(&positional, 1, 1);
        args.AddOption("-o", &output);
        args.AddOption("--radius", &radius);
        args.AddOption("--spacing", &spacing);
        args.AddOption("--factor", &factor);
        args.AddOption("--normal-threshold", &threshold);
        args.AddOption("--max-levels", &maxLevels);
        args.AddOption("--threads", &threads);
        args.AddOption("--stats", &statsPath);
        args.AddFlag("--quiet", &quiet);
        if (!args.Parse(argc, argv)) return 0;
        if (output.empty()) throw mg::UsageError("-o LAYER is required");
        if (args.Given("--radius") && !(radius > 0)) throw mg::UsageError("--radius must be > 0");
        if (args.Given("--spacing") && !(spacing >= 0)) throw mg::UsageError("--spacing must be >= 0");
        if (!(factor > 1)) throw mg::UsageError("--factor must be > 1");
        if (!(threshold >= -1 && threshold <= 1)) throw mg::UsageError("--normal-threshold must be in [-1, 1]");

        mg::LayerOptions opt;
        opt.spacing = float(spacing);
        opt.factor = float(factor);
        opt.normalThreshold = float(threshold);
        opt.threads = threads;
        const std::string &input = positional[0];
        mg::LayerHeader h;
        mg::LayerBuildStats stats;
        std::vector<mg::LayerEstimate> estimates;
        double t0 = mg::NowSeconds(), readSeconds = 0;
        if (IsLayerFile(input)) {
            if (args.Given("--radius")) throw mg::UsageError("--radius applies to layer 0 only");
            mg::IrradianceLayer parent(input);
            const mg::LayerHeader &ph = parent.header();
            if (int(ph.level) + 1 >= maxLevels)
                throw mg::UsageError("level " + std::to_string(ph.level + 1) + " >= --max-levels " + std::to_string(maxLevels));
            if (ph.radius >= ph.sceneDiagonal)
                throw mg::FormatError(input, mg::FormatError::kNoOffset,
                                      "the chain is complete: radius " + std::to_string(ph.radius) +
                                          " already exceeds the scene diagonal");
            h = ph;
            h.level = ph.level + 1;
            h.radius = ph.radius * opt.factor;
            h.parentHash = ph.contentHash;
            h.factor = opt.factor;
            h.normalThreshold = opt.normalThreshold;
            h.spacing = opt.spacing >= 0 ? opt.spacing : mg::kDefaultSpacingK;
            mg::Progress progress("layer " + std::to_string(h.level), parent.size(), quiet);
            estimates = mg::BuildNextLayer(parent, h.radius, opt, &stats,
                                           [&](uint64_t k) { progress.Add(k); });
        } else {
            mg::PhotonHeader photonHeader;
            mg::PhotonTrailer trailer;
            std::vector<mg::Photon> photons = mg::ReadAllPhotons(input, &photonHeader, &trailer);
            readSeconds = mg::NowSeconds() - t0;
            float diagonal = mg::Length(photonHeader.sceneBounds.Diagonal());
            h.level = 0;
            h.radius = args.Given("--radius") ? float(radius) : mg::kDefaultRadiusFraction * diagonal;
            if (!(h.radius > 0))
                throw mg::FormatError(input, mg::FormatError::kNoOffset,
                                      "the scene bounds are empty: give --radius");
            h.sceneHash = photonHeader.sceneHash;
            h.parentHash = trailer.contentHash;
            h.origin = photonHeader.origin;
            h.sceneDiagonal = diagonal;
            h.radius0 = h.radius;
            h.factor = opt.factor;
            h.spacing = opt.spacing >= 0 ? opt.spacing : mg::kDefaultSpacing0;
            h.normalThreshold = opt.normalThreshold;
            h.emittedPhotons = photonHeader.emittedCount;
            mg::Progress progress("layer 0", photons.size(), quiet);
            estimates = mg::BuildLayer0(photons, h.radius, opt, &stats,
                                        [&](uint64_t k) { progress.Add(k); });
        }
        uint64_t hash = mg::WriteLayerFile(output, h, std::move(estimates));
        double total = mg::NowSeconds() - t0;
        if (!statsPath.empty()) {
            mg::JsonObject params, counts, times;
            params.Set("input", input).Set("output", output).Set("level", uint64_t(h.level))
                .Set("radius", double(h.radius)).Set("radius0", double(h.radius0))
                .Set("spacing", double(h.spacing)).Set("factor", double(h.factor))
                .Set("normal_threshold", double(h.normalThreshold)).Set("threads", threads);
            counts.Set("candidates", stats.candidates).Set("estimates", stats.sites)
                .Set("mean_contributors", stats.meanContributors);
            times.Set("read_s", readSeconds).Set("prune_s", stats.pruneSeconds)
                .Set("estimate_s", stats.estimateSeconds).Set("total_s", total);
            mg::JsonObject root;
            root.Set("stage", "mg-layer").Set("parameters", params).Set("counts", counts)
                .Set("times", times).Set("peak_rss_bytes", mg::PeakRssBytes())
                .Set("content_hash", mg::HashToHex(hash))
                .Set("parent_hash", mg::HashToHex(h.parentHash));
            root.WriteFile(statsPath);
        }
        if (!quiet && output != "-")
            std::fprintf(stderr, "mg-layer: level %u, radius %g: %llu estimates from %llu in %.2fs -> %s\n",
                         h.level, h.radius, (unsigned long long)stats.sites,
                         (unsigned long long)stats.candidates, total, output.c_str());
        return 0;
    });
}
