// mg-run: the whole pipeline, each stage a separate process passing files:
//   mg-emit SCENE -> photons.mgph -> mg-layer (level 0, 1, ... until the radius exceeds the
//   scene diagonal) -> layerK.mglayer ... -> mg-render --gather footprint -> image.exr, image.png
// The photon file is deleted as soon as the layers exist, unless --keep-photons.
//
// Reads:  SCENE (default: the bundled scenes/room-spot.gltf)
// Writes: OUTDIR/{image.exr, image.png, layer*.mglayer, *.json, summary.json}
// Options:
//   -o OUTDIR          output directory (required; created)
//   --photons N        photons to emit (default 1000000)
//   --radius R0        layer-0 radius (default: mg-layer's, 0.03 x scene diagonal)
//   --max-levels N     at most N layers (default 16)
//   --gather MODE      the render mode (default footprint)
//   --fg-samples M, --spp S, --width W, --height H (default 320), --footprint F,
//   --light-samples N (mg-render), --memory SIZE (every stage), --estimate E and
//   --edge-correction (mg-layer level 0; the coarser layers follow it),
//   --seed S, --threads T, --keep-photons, --quiet
#include <sys/stat.h>

#include <cstdio>

#include "formats/layer/layer_file.h"
#include "stages/core/cli.h"
#include "stages/core/json_reader.h"
#include "stages/core/stats.h"
#include "stages/run/pipeline.h"

namespace {

const char kHelp[] =
    "usage: mg-run [SCENE] -o OUTDIR [options]\n"
    "Runs mg-emit, mg-layer (the whole chain) and mg-render; without SCENE renders the\n"
    "bundled default scene (scenes/room-spot.gltf).\n"
    "  -o OUTDIR          output directory (created)\n"
    "  --photons N        photons to emit (default 1000000)\n"
    "  --radius R0        layer-0 radius (default 0.03 x scene diagonal)\n"
    "  --max-levels N     at most N layers (default 16)\n"
    "  --gather MODE      render mode (default footprint)\n"
    "  --fg-samples M     final-gather rays per camera hit (default 200)\n"
    "  --spp S            camera samples per pixel (default 1)\n"
    "  --width W          image width (default: height x camera aspect)\n"
    "  --height H         image height (default 320)\n"
    "  --footprint F      paper|solid-angle (default: mg-render's)\n"
    "  --light-samples N  emissive-area shadow rays per shading point (default: mg-render's)\n"
    "  --memory SIZE      memory budget of each stage (default: each stage's)\n"
    "  --estimate E       mg-layer's estimate: area (default) or paper\n"
    "  --edge-correction  mg-layer's layer-0 edge correction of the paper estimate\n"
    "  --seed S           random seed (default 1)\n"
    "  --threads T        worker threads per stage (default: all cores)\n"
    "  --keep-photons     keep OUTDIR/photons.mgph\n"
    "  --quiet            no progress output\n";

std::string DefaultScene(const std::string &binDir) {
    // build/bin/mg-run -> scenes/ in the source tree; the compile-time path as a fallback.
    for (const std::string &p : {binDir + "/../../scenes/room-spot.gltf", std::string(MG_DEFAULT_SCENE)}) {
        struct stat st {};
        if (stat(p.c_str(), &st) == 0) return p;
    }
    throw mg::UsageError("the bundled scene was not found; give SCENE");
}

}  // namespace

int main(int argc, char **argv) {
    return mg::RunMain("mg-run", [&] {
        std::vector<std::string> positional;
        std::string outDir, gather = "footprint", footprint, radius, width, spp = "1",
                            fgSamples = "200", height = "320", photons = "1000000", seed = "1",
                            threads = "0", lightSamples, memory, estimate;
        int maxLevels = 16;
        bool keepPhotons = false, quiet = false, edgeCorrection = false;
        mg::ArgParser args("mg-run", kHelp);
        args.AddPositional(&positional, 0, 1);
        args.AddOption("-o", &outDir);
        args.AddOption("--photons", &photons);
        args.AddOption("--radius", &radius);
        args.AddOption("--max-levels", &maxLevels);
        args.AddOption("--gather", &gather);
        args.AddOption("--fg-samples", &fgSamples);
        args.AddOption("--spp", &spp);
        args.AddOption("--width", &width);
        args.AddOption("--height", &height);
        args.AddOption("--footprint", &footprint);
        args.AddOption("--light-samples", &lightSamples);
        args.AddOption("--memory", &memory);
        args.AddOption("--seed", &seed);
        args.AddOption("--threads", &threads);
        args.AddFlag("--keep-photons", &keepPhotons);
        args.AddFlag("--edge-correction", &edgeCorrection);
        args.AddOption("--estimate", &estimate);
        args.AddFlag("--quiet", &quiet);
        if (!args.Parse(argc, argv)) return 0;
        if (outDir.empty()) throw mg::UsageError("-o OUTDIR is required");
        if (maxLevels < 1) throw mg::UsageError("--max-levels must be >= 1");
        const std::string bin = mg::ExecutableDir();
        const std::string scene = positional.empty() ? DefaultScene(bin) : positional[0];
        if (mkdir(outDir.c_str(), 0777) != 0 && errno != EEXIST)
            throw std::runtime_error(outDir + ": cannot create the directory");
        const bool echo = !quiet;
        std::vector<std::string> common = {"--threads", threads};
        if (quiet) common.push_back("--quiet");
        // Every stage gets the common options and the memory budget.
        auto with = [&](std::vector<std::string> v, bool budgeted = false) {
            v.insert(v.end(), common.begin(), common.end());
            if (budgeted && !memory.empty()) v.insert(v.end(), {"--memory", memory});
            return v;
        };
        mg::JsonObject times, sizes;
        double t0 = mg::NowSeconds();

        // 1. Photons.
        const std::string photonFile = outDir + "/photons.mgph";
        times.Set("emit_s", mg::RunStage(with({bin + "/mg-emit", scene, "-o", photonFile,
                                               "--photons", photons, "--seed", seed, "--stats",
                                               outDir + "/emit.json"}, true), echo));
        sizes.Set("photon_file_bytes", uint64_t(mg::FileBytes(photonFile)));

        // 2. The layer chain, one file per level, each from the previous one only.
        std::vector<std::string> layers;
        double layerSeconds = 0;
        uint64_t layerBytes = 0;
        for (int level = 0; level < maxLevels; ++level) {
            std::string out = outDir + "/layer" + std::to_string(level) + ".mglayer";
            std::vector<std::string> cmd = {bin + "/mg-layer", level == 0 ? photonFile : layers.back(),
                                            "-o", out, "--stats",
                                            outDir + "/layer" + std::to_string(level) + ".json"};
            if (level == 0 && !radius.empty()) cmd.insert(cmd.end(), {"--radius", radius});
            if (level == 0 && edgeCorrection) cmd.push_back("--edge-correction");
            if (level == 0 && !estimate.empty()) cmd.insert(cmd.end(), {"--estimate", estimate});
            layerSeconds += mg::RunStage(with(cmd, true), echo);
            layers.push_back(out);
            layerBytes += mg::FileBytes(out);
            mg::IrradianceLayer made(out);
            if (made.header().radius >= made.header().sceneDiagonal) break;
        }
        times.Set("layers_s", layerSeconds);
        sizes.Set("layer_files_bytes", layerBytes).Set("layers", uint64_t(layers.size()));
        const bool rendersPhotons = gather == "photons";
        if (!keepPhotons && !rendersPhotons) std::remove(photonFile.c_str());

        // 3. The image.
        std::vector<std::string> render = {bin + "/mg-render", scene, "-o", outDir + "/image.exr",
                                           "--gather", gather, "--fg-samples", fgSamples, "--spp",
                                           spp, "--height", height, "--seed", seed, "--png",
                                           outDir + "/image.png", "--stats",
                                           outDir + "/render.json"};
        if (!width.empty()) render.insert(render.end(), {"--width", width});
        if (!footprint.empty()) render.insert(render.end(), {"--footprint", footprint});
        if (!lightSamples.empty()) render.insert(render.end(), {"--light-samples", lightSamples});
        if (rendersPhotons) render.insert(render.end(), {"--photons", photonFile});
        else if (gather != "path" && gather != "rays-only") {
            render.push_back("--layers");
            render.insert(render.end(), layers.begin(), layers.end());
        }
        times.Set("render_s", mg::RunStage(with(render, true), echo));
        if (rendersPhotons && !keepPhotons) std::remove(photonFile.c_str());
        times.Set("total_s", mg::NowSeconds() - t0);
        sizes.Set("image_exr_bytes", uint64_t(mg::FileBytes(outDir + "/image.exr")));

        // Each stage's peak RSS (and its budget), from its own --stats.
        mg::JsonObject peaks;
        uint64_t budgetBytes = 0;
        auto peakOf = [&](const std::string &name, const std::string &statsFile) {
            const mg::JsonValue stats = mg::ReadJsonFile(statsFile);
            peaks.Set(name, uint64_t(stats.Number("peak_rss_bytes")));
            budgetBytes = uint64_t(stats.Number("memory_budget_bytes"));
        };
        peakOf("mg-emit", outDir + "/emit.json");
        for (size_t level = 0; level < layers.size(); ++level)
            peakOf("mg-layer " + std::to_string(level),
                   outDir + "/layer" + std::to_string(level) + ".json");
        peakOf("mg-render", outDir + "/render.json");
        mg::JsonObject root;
        root.Set("scene", scene).Set("photons", photons).Set("gather", gather).Set("times", times)
            .Set("sizes", sizes).Set("layer_files", layers).Set("peak_rss_bytes", peaks)
            .Set("memory_budget_bytes", budgetBytes);
        root.WriteFile(outDir + "/summary.json");
        std::printf("mg-run: %s -> %s/image.exr, %s/image.png\n%s\n", scene.c_str(), outDir.c_str(),
                    outDir.c_str(), root.ToString().c_str());
        return 0;
    });
}
