// mg-bench bias: how far each gather mode's image is from the truth, scene by scene, with the
// settings a user gets. For every scene, mg-run renders it with only --width/--height (plus
// --run-args) once per mode, and the image is compared with a cached path-traced reference
// made of two independent halves (seeds 1 and 2): their difference gives the reference's own
// noise per pixel and per tile, so a tile is judged only where the reference has converged.
// Prints mean bias and relMSE (with the reference's own share removed), the 16x16 tiles off by
// more than 5 %, the stage times and the layer bytes; writes bias.csv, tiles-<scene>-<mode>.csv
// and a bias map PNG per scene and mode (tile ratio, blue low, red high, grey where the
// reference has not converged).
#include <algorithm>
#include <cmath>
#include <cstdio>

#include "formats/common/content_hash.h"
#include "formats/image/image.h"
#include "stages/core/cli.h"
#include "stages/run/pipeline.h"
#include "tools/bench/bench_util.h"
#include "tools/bench/benches.h"
#include "tools/bench/bias_common.h"
#include "tools/compare/image_metrics.h"

namespace mg::bench {

namespace {

const char kHelp[] =
    "usage: mg-bench bias [options]\n"
    "  --scenes LIST      names from the list below (default: all that are present)\n"
    "  --modes LIST       footprint,atlas,nearest,photons (default: all four)\n"
    "  --run-args \"...\"   extra mg-run options for every render (e.g. \"--estimate paper\")\n"
    "  --tag T            label of this configuration in the tables and file names\n"
    "                     (default: default)\n"
    "  --ref-spp S, --ref-samples M  each reference half: S camera samples x M paths\n"
    "                     (default 64 x 128; two halves: 16384 paths a pixel)\n"
    "  --ref-cache DIR    cached references (default docs/bench/reference)\n"
    "  --tile N           tile edge in pixels (default 16)\n"
    "  --shared DIR       where the living room and modern hall are (default ../shared/scenes\n"
    "                     beside the source tree; skipped with a note when absent)\n"
    "  --threads T        threads per stage (default: all cores)\n"
    "  --out DIR          bias.csv, tiles and maps (default mg-bench-out)\n"
    "  --verbose          echo each stage's command line\n"
    "Scenes and sizes: room-spot 128x128, room-slab 128x128, room-area 128x128, cornell-box\n"
    "128x128, cornell-box-spot 128x128, living-room 160x90, modern-hall 160x90.\n";

struct TileSummary {
    int tiles = 0, converged = 0, offBy5 = 0;
    double worst = 1;  // converged tile ratio furthest from 1
};

// Tile ratios of `test` to the reference (the mean of halves a and b) and the reference's
// standard error per tile, se^2 = sum((a-b)/2)^2 / n^2 over the tile's pixels (an unbiased
// estimate of the variance of the tile mean of (a+b)/2). Writes the CSV and the map.
TileSummary Tiles(const Image &test, const Image &halfA, const Image &halfB, int tile,
                  const std::string &csvPath, const std::string &pngPath) {
    const std::vector<double> t = PixelSums(test), a = PixelSums(halfA), b = PixelSums(halfB);
    const int w = test.width, h = test.height, tw = (w + tile - 1) / tile,
              th = (h + tile - 1) / tile;
    double refMean = 0;
    for (size_t i = 0; i < a.size(); ++i) refMean += 0.5 * (a[i] + b[i]) / double(a.size());
    refMean = std::max(refMean, 1e-30);
    TileSummary s;
    std::string csv = "tile_x,tile_y,ratio,reference_se_rel,converged\n";
    std::vector<uint8_t> rgb(size_t(w) * h * 3, 0);
    for (int ty = 0; ty < th; ++ty)
        for (int tx = 0; tx < tw; ++tx) {
            double st = 0, sr = 0, var = 0;
            int n = 0;
            for (int y = ty * tile; y < std::min(h, (ty + 1) * tile); ++y)
                for (int x = tx * tile; x < std::min(w, (tx + 1) * tile); ++x) {
                    const size_t i = size_t(y) * w + x;
                    st += t[i];
                    sr += 0.5 * (a[i] + b[i]);
                    var += 0.25 * (a[i] - b[i]) * (a[i] - b[i]);
                    ++n;
                }
            const double ratio = sr > 0 ? st / sr : NAN, seRel = sr > 0 ? std::sqrt(var) / sr : NAN;
            const bool converged = seRel < 0.01;
            ++s.tiles;
            if (converged) {
                ++s.converged;
                if (std::abs(ratio - 1) > 0.05) ++s.offBy5;
                if (std::abs(ratio - 1) > std::abs(s.worst - 1)) s.worst = ratio;
            }
            char line[160];
            std::snprintf(line, sizeof line, "%d,%d,%.5f,%.5f,%d\n", tx, ty, ratio, seRel,
                          int(converged));
            csv += line;
            // Diverging tint: ratio 0.8 full blue, 1 white, 1.2 full red; grey: not converged.
            uint8_t c[3] = {128, 128, 128};
            if (converged && std::isfinite(ratio)) {
                const double d = std::clamp((ratio - 1) / 0.2, -1.0, 1.0);
                const uint8_t fade = uint8_t(std::lround(255 * (1 - std::abs(d))));
                c[0] = d < 0 ? fade : 255;
                c[1] = fade;
                c[2] = d > 0 ? fade : 255;
            }
            for (int y = ty * tile; y < std::min(h, (ty + 1) * tile); ++y)
                for (int x = tx * tile; x < std::min(w, (tx + 1) * tile); ++x) {
                    // a one-pixel dark grid between tiles
                    // shaded by the reference so the scene shows through the tint
                    const size_t i = size_t(y) * w + x;
                    const double shade =
                        (x % tile == 0 || y % tile == 0)
                            ? 0.5
                            : std::clamp(std::sqrt(0.5 * (a[i] + b[i]) / (2 * refMean)), 0.3, 1.0);
                    for (int k = 0; k < 3; ++k)
                        rgb[i * 3 + k] = uint8_t(std::lround(c[k] * shade));
                }
        }
    WriteTextFile(csvPath, csv);
    WritePng(pngPath, w, h, rgb);
    return s;
}

}  // namespace

int BiasBench(int argc, char **argv) {
    std::string scenesText, modesText = "footprint,atlas,nearest,photons", runArgs, tag = "default",
                            refCache = std::string(MG_BENCH_SOURCE_DIR) + "/docs/bench/reference",
                            shared = std::string(MG_BENCH_SOURCE_DIR) + "/../shared/scenes",
                            out = "mg-bench-out";
    int refSpp = 64, refSamples = 128, tile = 16, threads = 0;
    bool verbose = false;
    ArgParser args("mg-bench bias", kHelp);
    args.AddOption("--scenes", &scenesText);
    args.AddOption("--modes", &modesText);
    args.AddOption("--run-args", &runArgs);
    args.AddOption("--tag", &tag);
    args.AddOption("--ref-spp", &refSpp);
    args.AddOption("--ref-samples", &refSamples);
    args.AddOption("--ref-cache", &refCache);
    args.AddOption("--tile", &tile);
    args.AddOption("--shared", &shared);
    args.AddOption("--threads", &threads);
    args.AddOption("--out", &out);
    args.AddFlag("--verbose", &verbose);
    if (!args.Parse(argc, argv)) return 0;
    if (refSpp < 1) throw UsageError("--ref-spp must be at least 1");
    if (refSamples < 1) throw UsageError("--ref-samples must be at least 1");
    if (tile < 1) throw UsageError("--tile must be at least 1");
    if (threads < 0) throw UsageError("--threads must be 0 (all cores) or more");
    const std::vector<std::string> modes = SplitList(modesText), extra = SplitWords(runArgs);
    for (const std::string &m : modes)
        if (m != "footprint" && m != "atlas" && m != "nearest" && m != "photons")
            throw UsageError("--modes takes footprint, atlas, nearest, photons");
    const std::vector<BiasScene> scenes = SelectScenes(shared, SplitList(scenesText));
    StageRunner runner(ExecutableDir(), threads, verbose);
    MakeDirs(out);
    const std::string scratch = MakeScratchDir("mg-bench-bias");
    Table t({"scene", "config", "mode", "mean/ref_-1_%", "relmse", "relmse_ref_share",
             "tiles_converged", "tiles_off_5%", "worst_tile", "emit_s", "layers_s", "render_s",
             "cpu_s", "layer_bytes"});
    try {
        for (const BiasScene &s : scenes) {
            const std::vector<std::string> size = {"--width", std::to_string(s.width), "--height",
                                                   std::to_string(s.height)};
            const TwoHalfReference ref = PathReference(runner, s, refSpp, refSamples, refCache);
            const Image &reference = ref.mean;
            const Image *half = ref.half;
            for (const std::string &mode : modes) {
                const std::string dir = scratch + "/" + s.name + "-" + mode;
                std::vector<std::string> run = {runner.binDir() + "/mg-run", s.path, "-o", dir,
                                                "--gather", mode, "--quiet"};
                run.insert(run.end(), size.begin(), size.end());
                run.insert(run.end(), extra.begin(), extra.end());
                if (threads > 0) run.insert(run.end(), {"--threads", std::to_string(threads)});
                const double cpu0 = ChildrenCpuSeconds();
                RunStage(run, verbose);
                const double cpu = ChildrenCpuSeconds() - cpu0;
                const JsonValue summary = ReadJsonFile(dir + "/summary.json");
                const Image test = ReadExr(dir + "/image.exr");
                const CompareResult c = CompareImages(test, reference);
                const std::string stem = s.name + "-" + tag + "-" + mode;
                const TileSummary ts = Tiles(test, half[0], half[1], tile,
                                             out + "/tiles-" + stem + ".csv",
                                             out + "/biasmap-" + stem + ".png");
                const double refShare = ReferenceRelMse(half[0], half[1], c.epsilon);
                t.AddRow({s.name, tag, mode, Fmt(100 * (c.combined.biasRatio - 1), "%+.2f"),
                          Fmt(RelMseBeyondReference(test, ref, c.epsilon), "%.3g"),
                          Fmt(refShare, "%.2g"),
                          std::to_string(ts.converged) + "/" + std::to_string(ts.tiles),
                          std::to_string(ts.offBy5), Fmt(ts.worst, "%.3f"),
                          Fmt(summary.Number("times.emit_s"), "%.2f"),
                          Fmt(summary.Number("times.layers_s"), "%.2f"),
                          Fmt(summary.Number("times.render_s"), "%.2f"), Fmt(cpu, "%.1f"),
                          std::to_string(uint64_t(summary.Number("sizes.layer_files_bytes")))});
                std::fprintf(stderr, "bias: %s %s %s: %+.2f %%\n", s.name.c_str(), tag.c_str(),
                             mode.c_str(), 100 * (c.combined.biasRatio - 1));
                RemoveTree(dir);
            }
        }
    } catch (...) {
        RemoveTree(scratch);
        throw;
    }
    RemoveTree(scratch);
    t.WriteCsv(out + "/bias-" + tag + ".csv");
    std::printf(
        "\n== Bias against the path reference (two halves of %d x %d paths a pixel; relmse against "
        "the seed-2 half less its own noise, 2 x relmse_ref_share, the mean's share; tiles of "
        "%dx%d, judged where the reference's se < 1 %%) ==\n%s",
        refSpp, refSamples, tile, tile, t.Format().c_str());
    std::printf("-> %s/bias-%s.csv, tiles-*.csv, biasmap-*.png\n", out.c_str(), tag.c_str());
    return 0;
}

}  // namespace mg::bench
