// mg-bench render: each gather mode against rays-only (the same rays without lookups), the
// paper's total-time comparison of photon final gathering against footprint, and footprint's
// peak RSS as the photon count grows.
#include <cstdio>

#include "stages/core/cli.h"
#include "stages/run/pipeline.h"
#include "tools/bench/bench_util.h"
#include "tools/bench/benches.h"
#include "tools/bench/bias_common.h"
#include "tools/bench/maps.h"

namespace mg::bench {

namespace {

const char kHelp[] =
    "usage: mg-bench render [options]\n"
    "Per mode against rays-only (the same rays without lookups), one thread by default:\n"
    "  --scenes LIST        scene names (default cornell-box,room-spot; names as mg-bench bias)\n"
    "  --scene S            one scene file instead (also the paper and RSS parts' scene;\n"
    "                       default there: the bundled scenes/room-spot.gltf)\n"
    "  --modes LIST         modes besides rays-only (default footprint,atlas,nearest,photons;\n"
    "                       path too if named)\n"
    "  --photons N          photons for the per-mode table (default 1e6)\n"
    "  --fg-samples LIST    gather rays per camera hit (default 32,200)\n"
    "  --spp S              camera samples per pixel (default 4)\n"
    "  --sampling LIST      gather sampling, each a table of its own (default cosine,guided:\n"
    "                       cosine separates the lookup's cost from the guide's)\n"
    "  --height H           image height (default 128)\n"
    "  --mode-threads T     threads of the per-mode renders (default 1)\n"
    "The paper's comparison and footprint's peak RSS:\n"
    "  --paper-photons LIST the paper's comparison: photon counts (default 5e5,1e6)\n"
    "  --paper-samples LIST ... and gather samples (default 200,800,1800)\n"
    "  --paper-height H     ... image height (default 32)\n"
    "  --rss-photons LIST   footprint peak RSS for layers from these counts (default 1e5,1e6,1e7)\n"
    "  --skip LIST          parts to skip: modes, paper, rss\n"
    "  --threads T          threads per stage outside the per-mode renders (default: all cores)\n"
    "  --out DIR            render_modes.csv, render_paper.csv, render_rss.csv (default\n"
    "                       mg-bench-out)\n"
    "  --verbose            echo each stage's command line\n";

}  // namespace

int RenderBench(int argc, char **argv) {
    std::string scene, scenesText = "cornell-box,room-spot", out = "mg-bench-out",
                       paperPhotons = "5e5,1e6", paperSamples = "200,800,1800",
                       rssPhotons = "1e5,1e6,1e7", skip, samplesText = "32,200",
                       modesText = "footprint,atlas,nearest,photons", samplingText = "cosine,guided";
    uint64_t photons = 1000000;
    int height = 128, paperHeight = 32, threads = 0, modeThreads = 1, spp = 4;
    bool verbose = false;
    ArgParser args("mg-bench render", kHelp);
    args.AddOption("--scene", &scene);
    args.AddOption("--scenes", &scenesText);
    args.AddOption("--modes", &modesText);
    args.AddOption("--photons", &photons);
    args.AddOption("--fg-samples", &samplesText);
    args.AddOption("--spp", &spp);
    args.AddOption("--sampling", &samplingText);
    args.AddOption("--height", &height);
    args.AddOption("--mode-threads", &modeThreads);
    args.AddOption("--paper-photons", &paperPhotons);
    args.AddOption("--paper-samples", &paperSamples);
    args.AddOption("--paper-height", &paperHeight);
    args.AddOption("--rss-photons", &rssPhotons);
    args.AddOption("--skip", &skip);
    args.AddOption("--threads", &threads);
    args.AddOption("--out", &out);
    args.AddFlag("--verbose", &verbose);
    if (!args.Parse(argc, argv)) return 0;
    if (height < 1 || paperHeight < 1 || threads < 0 || modeThreads < 0 || photons < 1 || spp < 1)
        throw UsageError("a count option is out of range (see --help)");
    for (const std::string &part : SplitList(skip))
        if (part != "modes" && part != "paper" && part != "rss")
            throw UsageError("--skip takes modes, paper, rss");
    const std::vector<std::string> modes = SplitList(modesText), samplings = SplitList(samplingText);
    for (const std::string &m : modes)
        if (m != "footprint" && m != "atlas" && m != "nearest" && m != "photons" && m != "path")
            throw UsageError("--modes takes footprint, atlas, nearest, photons, path");
    for (const std::string &m : samplings)
        if (m != "cosine" && m != "guided") throw UsageError("--sampling takes cosine, guided");
    auto skipped = [&](const std::string &part) {
        return ("," + skip + ",").find("," + part + ",") != std::string::npos;
    };
    const std::vector<uint64_t> paperN = ParseCounts(paperPhotons, "--paper-photons"),
                                paperM = ParseCounts(paperSamples, "--paper-samples"),
                                rssN = ParseCounts(rssPhotons, "--rss-photons"),
                                modeM = ParseCounts(samplesText, "--fg-samples");
    StageRunner runner(ExecutableDir(), threads, verbose);
    // The per-mode table's scenes: --scene, else the named ones.
    std::vector<BiasScene> modeScenes;
    if (!scene.empty())
        modeScenes.push_back({scene, scene, 0, 0});
    else
        modeScenes = SelectScenes(std::string(MG_BENCH_SOURCE_DIR) + "/../shared/scenes",
                                  SplitList(scenesText));
    if (scene.empty()) scene = DefaultScene(runner.binDir());
    MakeDirs(out);
    const std::string scratch = MakeScratchDir("mg-bench-render");
    std::printf("mg-bench render: per-mode renders on %d thread(s) (0 = all cores), the rest %d\n",
                modeThreads, threads);
    try {
        // Per mode, against rays-only: the same rays (the same directions, guided or not), no
        // lookup. The guided rays-only render builds the guide's tables too, so its ratio is
        // the lookup's cost alone; the cosine tables show the lookup without any guide.
        if (!skipped("modes")) {
            StageRunner modeRunner(ExecutableDir(), modeThreads, verbose);
            Table csv({"scene", "sampling", "M", "mode", "render_s", "render/rays-only",
                       "render_cpu_s", "cpu/rays-only", "gather_Mrays/s", "lookups", "Mlookups/s", "lookup_us", "scanned/lookup",
                       "kept/lookup", "fallbacks", "peak_rss_MB"});
            for (const BiasScene &sc : modeScenes) {
                const std::string dir = scratch + "/" + std::to_string(&sc - &modeScenes[0]);
                MakeDirs(dir);
                MapCache maps(runner, sc.path, dir);
                const PreparedMaps &m = maps.Get(photons);
                std::vector<std::string> layerArgs = {"--layers"};
                layerArgs.insert(layerArgs.end(), m.chain.files.begin(), m.chain.files.end());
                for (const std::string &sampling : samplings)
                    for (uint64_t M : modeM) {
                        Table t({"mode", "render_s", "render/rays-only", "render_cpu_s",
                                 "cpu/rays-only", "gather_Mrays/s",
                                 "lookups", "Mlookups/s", "lookup_us", "scanned/lookup",
                                 "kept/lookup", "fallbacks", "peak_rss_MB"});
                        double raysOnly = 0, raysOnlyCpu = 0;
                        std::vector<std::string> all = {"rays-only"};
                        all.insert(all.end(), modes.begin(), modes.end());
                        for (const std::string &mode : all) {
                            std::vector<std::string> extra = {"--spp", std::to_string(spp),
                                                              "--gather-sampling", sampling};
                            // Layers for the guide (every mode) or the lookup.
                            const bool lookupLayers =
                                mode == "footprint" || mode == "atlas" || mode == "nearest";
                            if (sampling == "guided" && !lookupLayers)
                                extra.insert(extra.end(), layerArgs.begin(), layerArgs.end());
                            StageRun r = RenderWith(modeRunner, sc.path, mode, int(M), height, &m,
                                                    scratch + "/" + mode + ".exr", extra);
                            const JsonValue &s = r.stats;
                            const double renderS = s.Number("times.render_s");
                            const double lookups = s.Number("counts.lookups");
                            // CPU seconds too: on a loaded machine the wall time is what the
                            // scheduler gave, the CPU time what the render used (guided: both
                            // include the guide's pre-pass, the same in every mode).
                            const double cpuS = s.Number("times.render_cpu_s");
                            if (mode == "rays-only") raysOnly = renderS, raysOnlyCpu = cpuS;
                            const double net = cpuS - raysOnlyCpu;
                            std::vector<std::string> row = {
                                mode,
                                Fmt(renderS, "%.3f"),
                                Fmt(renderS / raysOnly, "%.2f"),
                                Fmt(cpuS, "%.3f"),
                                Fmt(cpuS / raysOnlyCpu, "%.2f"),
                                Fmt(s.Number("times.gather_rays_per_s") / 1e6, "%.3f"),
                                Fmt(lookups, "%.0f"),
                                Fmt(lookups / std::max(renderS, 1e-9) / 1e6, "%.3f"),
                                mode == "rays-only" ? "-" : Fmt(1e6 * net / std::max(lookups, 1.0), "%.3f"),
                                Fmt(s.Number("counts.estimates_scanned") / std::max(lookups, 1.0), "%.1f"),
                                Fmt(s.Number("counts.estimates_averaged") / std::max(lookups, 1.0), "%.1f"),
                                Fmt(s.Number("counts.fallbacks"), "%.0f"),
                                Mb(uint64_t(s.Number("peak_rss_bytes")))};
                            t.AddRow(row);
                            row.insert(row.begin(), {sc.name, sampling, std::to_string(M)});
                            csv.AddRow(row);
                        }
                        std::printf("\n== %s, %s gathering, %s photons, %d spp x M = %d, height %d ==\n%s",
                                    sc.name.c_str(), sampling.c_str(), CountLabel(photons).c_str(),
                                    spp, int(M), height, t.Format().c_str());
                        std::printf("target (issue 15): footprint <= 2.0x, atlas and nearest <= 1.3x "
                                    "rays-only; lookup_us = (render_cpu_s - rays-only's) / lookups; "
                                    "scanned = estimates tested (footprint)\n");
                        std::fflush(stdout);
                    }
            }
            csv.WriteCsv(out + "/render_modes.csv");
        }
        MakeDirs(scratch + "/paper");
        MapCache maps(runner, scene, scratch + "/paper");
        const int samples = int(modeM.back());  // the RSS part's M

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
