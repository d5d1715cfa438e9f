// mg-emit: photon emission (ALGORITHM.md §1).
//
// Reads:  SCENE (.gltf or .glb)
// Writes: PHOTONS, a photon file v1 (formats/photons/README.md); "-" is stdout
// Options:
//   -o PHOTONS        output file (required)
//   --photons N       photon paths to emit (default 1000000)
//   --seed S          random seed (default 1)
//   --max-bounces B   cap on path length, 0 = none (default 64; Russian roulette ends paths)
//   --chunk C         emitted paths per file chunk (default 16384)
//   --threads T       worker threads (default: all cores); output bytes do not depend on it
//   --stats FILE      JSON summary: parameters, counts, timings, peak RSS
//   --quiet           no progress bar and no notes on stderr
#include <cstdio>

#include "formats/common/content_hash.h"
#include "formats/photons/photon_file.h"
#include "stages/core/cli.h"
#include "stages/core/progress.h"
#include "stages/core/stats.h"
#include "stages/emit/photon_emitter.h"
#include "stages/scene/scene.h"

namespace {

const char kHelp[] =
    "usage: mg-emit SCENE -o PHOTONS [options]\n"
    "Emits photons from the scene's lights and stores every diffuse hit.\n"
    "  -o PHOTONS        output photon file (\"-\" = stdout)\n"
    "  --photons N       photon paths to emit (default 1000000)\n"
    "  --seed S          random seed (default 1)\n"
    "  --max-bounces B   cap on path length, 0 = none (default 64)\n"
    "  --chunk C         emitted paths per file chunk (default 16384)\n"
    "  --threads T       worker threads (default: all cores)\n"
    "  --stats FILE      write a JSON summary\n"
    "  --quiet           no progress output\n";

}  // namespace

int main(int argc, char **argv) {
    return mg::RunMain("mg-emit", [&] {
        mg::EmitOptions opt;
        std::vector<std::string> positional;
        std::string output, statsPath;
        uint64_t maxBounces = opt.maxBounces, chunk = opt.chunkPaths;
        bool quiet = false;
        mg::ArgParser args("mg-emit", kHelp);
        args.AddPositional(&positional, 1, 1);
        args.AddOption("-o", &output);
        args.AddOption("--photons", &opt.photons);
        args.AddOption("--seed", &opt.seed);
        args.AddOption("--max-bounces", &maxBounces);
        args.AddOption("--chunk", &chunk);
        args.AddOption("--threads", &opt.threads);
        args.AddOption("--stats", &statsPath);
        args.AddFlag("--quiet", &quiet);
        if (!args.Parse(argc, argv)) return 0;
        if (output.empty()) throw mg::UsageError("-o PHOTONS is required");
        if (chunk == 0 || chunk > (1u << 24)) throw mg::UsageError("--chunk must be in 1..16777216");
        if (opt.threads < 0) throw mg::UsageError("--threads must be >= 0");
        opt.maxBounces = uint32_t(maxBounces);
        opt.chunkPaths = uint32_t(chunk);

        double t0 = mg::NowSeconds();
        mg::LoadOptions loadOptions;
        loadOptions.quiet = quiet;
        mg::Scene scene = mg::LoadScene(positional[0], loadOptions);
        double loadSeconds = mg::NowSeconds() - t0;

        mg::PhotonWriter writer(output, mg::MakePhotonHeader(scene, opt));
        mg::Progress progress("emit", opt.photons, quiet);
        mg::EmitStats stats = mg::EmitPhotons(scene, opt, &writer, [&](uint64_t n) { progress.Add(n); });
        mg::PhotonTrailer trailer = writer.Close();
        progress.Finish();

        if (!statsPath.empty()) {
            mg::JsonObject params, counts, times;
            params.Set("scene", positional[0]).Set("output", output).Set("photons", opt.photons)
                .Set("seed", opt.seed).Set("max_bounces", uint64_t(opt.maxBounces))
                .Set("chunk", uint64_t(opt.chunkPaths)).Set("threads", opt.threads);
            counts.Set("emitted", stats.emitted).Set("stored", stats.stored)
                .Set("rays_cast", stats.raysCast).Set("triangles", uint64_t(scene.TriangleCount()))
                .Set("stored_power", std::vector<double>{stats.storedPower.x, stats.storedPower.y, stats.storedPower.z});
            times.Set("load_s", loadSeconds).Set("emit_s", stats.seconds)
                .Set("photons_per_s", stats.emitted / std::max(stats.seconds, 1e-9))
                .Set("rays_per_s", stats.raysCast / std::max(stats.seconds, 1e-9));
            mg::JsonObject root;
            root.Set("stage", "mg-emit").Set("parameters", params).Set("counts", counts)
                .Set("times", times).Set("peak_rss_bytes", mg::PeakRssBytes())
                .Set("scene_hash", mg::HashToHex(scene.contentHash))
                .Set("content_hash", mg::HashToHex(trailer.contentHash))
                .Set("ignored", scene.ignored);
            root.WriteFile(statsPath);
        }
        if (!quiet && output != "-")
            std::fprintf(stderr, "mg-emit: %llu photons emitted, %llu stored in %.2fs -> %s\n",
                         (unsigned long long)stats.emitted, (unsigned long long)stats.stored,
                         stats.seconds, output.c_str());
        return 0;
    });
}
