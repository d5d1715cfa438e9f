// mg-bench render: each gather mode against rays-only (the same rays without lookups), the
// paper's total-time comparison of photon final gathering against footprint, and footprint's
// peak RSS as the photon count grows.
#include <cstdio>

#include "stages/core/cli.h"
#include "stages/run/pipeline.h"
#include "tools/bench/bench_util.h"
#include "tools/bench/benches.h"
#include "tools/bench/maps.h"

namespace mg::bench {

namespace {

const char kHelp[] =
    "usage: mg-bench render [options]\n"
    "  --scene S            scene (default: the bundled scenes/room-spot.gltf)\n"
    "  --photons N          photons for the per-mode table (default 1e6)\n"
    "  --fg-samples M       gather rays per camera hit (default 200)\n"
    "  --height H           image height (default 128)\n"
    "  --paper-photons LIST the paper's comparison: photon counts (default 5e5,1e6)\n"
    "  --paper-samples LIST ... and gather samples (default 200,800,1800)\n"
    "  --paper-height H     ... image height (default 32)\n"
    "  --rss-photons LIST   footprint peak RSS for layers from these counts (default 1e5,1e6,1e7)\n"
    "  --skip LIST          parts to skip: modes, paper, rss\n"
    "  --threads T          threads per stage (default: all cores)\n"
    "  --out DIR            render_modes.csv, render_paper.csv, render_rss.csv (default\n"
    "                       mg-bench-out)\n"
    "  --verbose            echo each stage's command line\n";

}  // namespace

int RenderBench(int argc, char **argv) {
    std::string scene, out = "mg-bench-out", paperPhotons = "5e5,1e6",
                       paperSamples = "200,800,1800", rssPhotons = "1e5,1e6,1e7", skip;
    uint64_t photons = 1000000;
    int samples = 200, height = 128, paperHeight = 32, threads = 0;
    bool verbose = false;
    ArgParser args("mg-bench render", kHelp);
    args.AddOption("--scene", &scene);
    args.AddOption("--photons", &photons);
    args.AddOption("--fg-samples", &samples);
    args.AddOption("--height", &height);
    args.AddOption("--paper-photons", &paperPhotons);
    args.AddOption("--paper-samples", &paperSamples);
    args.AddOption("--paper-height", &paperHeight);
    args.AddOption("--rss-photons", &rssPhotons);
    args.AddOption("--skip", &skip);
    args.AddOption("--threads", &threads);
    args.AddOption("--out", &out);
    args.AddFlag("--verbose", &verbose);
    if (!args.Parse(argc, argv)) return 0;
    if (samples < 1 || height < 1 || paperHeight < 1 || threads < 0 || photons < 1)
        throw UsageError("a count option is out of range (see --help)");
    for (size_t s = 0; s <= skip.size() && !skip.empty();) {
        size_t c = skip.find(',', s);
        std::string part = skip.substr(s, c == std::string::npos ? std::string::npos : c - s);
        if (part != "modes" && part != "paper" && part != "rss")
            throw UsageError("--skip takes modes, paper, rss");
        if (c == std::string::npos) break;
        s = c + 1;
    }
    auto skipped = [&](const std::string &part) {
        return ("," + skip + ",").find("," + part + ",") != std::string::npos;
    };
    const std::vector<uint64_t> paperN = ParseCounts(paperPhotons, "--paper-photons"),
                                paperM = ParseCounts(paperSamples, "--paper-samples"),
                                rssN = ParseCounts(rssPhotons, "--rss-photons");
    StageRunner runner(ExecutableDir(), threads, verbose);
    if (scene.empty()) scene = DefaultScene(runner.binDir());
    MakeDirs(out);
    const std::string scratch = MakeScratchDir("mg-bench-render");
    MapCache maps(runner, scene, scratch);
    std::printf("mg-bench render: %s, threads %d (0 = all cores)\n", scene.c_str(), threads);
    try {
        // Per mode, against rays-only.
        if (!skipped("modes")) {
            const PreparedMaps &m = maps.Get(photons);
            const char *modes[] = {"rays-only", "footprint", "atlas", "nearest", "photons", "path"};
            Table t({"mode", "render_s", "wall_s", "gather_rays", "gather_Mrays/s",
                     "render/rays-only", "lookups", "fallbacks", "peak_rss_MB"});
            double raysOnly = 0, footprint = 0;
            for (const char *mode : modes) {
                StageRun r = RenderWith(runner, scene, mode, samples, height, &m,
                                        scratch + "/" + mode + ".exr");
                const JsonValue &s = r.stats;
                double renderS = s.Number("times.render_s");
                if (std::string(mode) == "rays-only") raysOnly = renderS;
                if (std::string(mode) == "footprint") footprint = renderS;
                t.AddRow({mode, Fmt(renderS, "%.3f"), Fmt(r.wallSeconds, "%.3f"),
                          Fmt(s.Number("counts.gather_rays"), "%.0f"),
                          Fmt(s.Number("times.gather_rays_per_s") / 1e6, "%.3f"),
                          Fmt(renderS / raysOnly, "%.2f"), Fmt(s.Number("counts.lookups"), "%.0f"),
                          Fmt(s.Number("counts.fallbacks"), "%.0f"),
                          Mb(uint64_t(s.Number("peak_rss_bytes")))});
            }
            std::printf("\n== gather modes: %s photons, M = %d, height %d ==\n%s",
                        CountLabel(photons).c_str(), samples, height, t.Format().c_str());
            std::printf("footprint / rays-only = %.2f (target <= 1.5: %s)\n", footprint / raysOnly,
                        footprint <= 1.5 * raysOnly ? "met" : "NOT met");
            std::fflush(stdout);
            t.WriteCsv(out + "/render_modes.csv");
        }

        // The paper's benchmark: total time, photons (emit + render) against footprint
        // (emit + layers + render), each stage's whole process wall time.
        if (!skipped("paper")) {
            Table t({"photons", "M", "emit_s", "layers_s", "footprint_render_s",
                     "footprint_total_s", "photons_render_s", "photons_total_s",
                     "photons/footprint", "footprint_below_photons_%"});
            for (uint64_t n : paperN) {
                const PreparedMaps &m = maps.Get(n);
                for (uint64_t M : paperM) {
                    StageRun fp = RenderWith(runner, scene, "footprint", int(M), paperHeight, &m,
                                             scratch + "/paper-footprint.exr");
                    StageRun ph = RenderWith(runner, scene, "photons", int(M), paperHeight, &m,
                                             scratch + "/paper-photons.exr");
                    double fpTotal = m.emit.wallSeconds + m.chain.wallSeconds + fp.wallSeconds;
                    double phTotal = m.emit.wallSeconds + ph.wallSeconds;
                    t.AddRow({CountLabel(n), std::to_string(M), Fmt(m.emit.wallSeconds, "%.3f"),
                              Fmt(m.chain.wallSeconds, "%.3f"), Fmt(fp.wallSeconds, "%.3f"),
                              Fmt(fpTotal, "%.3f"), Fmt(ph.wallSeconds, "%.3f"),
                              Fmt(phTotal, "%.3f"), Fmt(phTotal / fpTotal, "%.2f"),
                              Fmt(100 * (1 - fpTotal / phTotal), "%.1f")});
                }
            }
            std::printf(
                "\n== the paper's comparison: total time, height %d (paper: footprint "
                "9-32%% below photons) ==\n%s",
                paperHeight, t.Format().c_str());
            std::fflush(stdout);
            t.WriteCsv(out + "/render_paper.csv");
        }

        // Footprint memory must not depend on the photon count: only layers are mapped.
        if (!skipped("rss")) {
            Table t(
                {"photons", "layers", "mipmap_MB", "layer0_estimates", "render_s", "peak_rss_MB"});
            for (uint64_t n : rssN) {
                const PreparedMaps &m = maps.Get(n);
                StageRun r = RenderWith(runner, scene, "footprint", samples, height, &m,
                                        scratch + "/rss-footprint.exr");
                t.AddRow({CountLabel(n), std::to_string(m.chain.files.size()),
                          Mb(m.chain.totalBytes),
                          Fmt(m.chain.runs[0].stats.Number("counts.estimates"), "%.0f"),
                          Fmt(r.stats.Number("times.render_s"), "%.3f"),
                          Mb(uint64_t(r.stats.Number("peak_rss_bytes")))});
                // Keep the small ones for later parts; the 1e7 photon file is large.
                if (n > photons) maps.Drop(n);
            }
            std::printf(
                "\n== footprint peak RSS against the photon count (M = %d, height %d) ==\n%s",
                samples, height, t.Format().c_str());
            t.WriteCsv(out + "/render_rss.csv");
        }
    } catch (...) {
        RemoveTree(scratch);
        throw;
    }
    RemoveTree(scratch);
    std::printf("-> CSV under %s\n", out.c_str());
    return 0;
}

}  // namespace mg::bench
