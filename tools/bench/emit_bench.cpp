// mg-bench emit: mg-emit's photon and ray rates against the raw Embree rate on the same scene,
// measured in the same run with the same thread count.
#include <cstdio>

#include "stages/core/cli.h"
#include "stages/core/stats.h"
#include "stages/run/pipeline.h"
#include "stages/scene/scene.h"
#include "tools/bench/bench_util.h"
#include "tools/bench/benches.h"
#include "tools/bench/ray_cast_rate.h"

namespace mg::bench {

namespace {

const char kHelp[] =
    "usage: mg-bench emit [options]\n"
    "Runs mg-emit at each count; casts as many random closest-hit rays with RayTracer on the\n"
    "same scene and thread count, in this process, and prints the ratio.\n"
    "  --scene S       scene (default: the bundled scenes/room-spot.gltf)\n"
    "  --counts LIST   photon counts (default 1e5,1e6,1e7)\n"
    "  --threads T     worker threads for mg-emit and the raw rays (default: all cores)\n"
    "  --out DIR       emit.csv goes here (default mg-bench-out)\n"
    "  --verbose       echo each stage's command line\n";

}  // namespace

int EmitBench(int argc, char **argv) {
    std::string scene, counts = "1e5,1e6,1e7", out = "mg-bench-out";
    int threads = 0;
    bool verbose = false;
    ArgParser args("mg-bench emit", kHelp);
    args.AddOption("--scene", &scene);
    args.AddOption("--counts", &counts);
    args.AddOption("--threads", &threads);
    args.AddOption("--out", &out);
    args.AddFlag("--verbose", &verbose);
    if (!args.Parse(argc, argv)) return 0;
    if (threads < 0) throw UsageError("--threads must be >= 0");
    const std::vector<uint64_t> n = ParseCounts(counts, "--counts");
    StageRunner runner(ExecutableDir(), threads, verbose);
    if (scene.empty()) scene = DefaultScene(runner.binDir());
    MakeDirs(out);
    const std::string scratch = MakeScratchDir("mg-bench-emit");

    LoadOptions quiet;
    quiet.quiet = true;
    Scene sc = LoadScene(scene, quiet);
    RayTracer tracer(sc);
    Table table({"photons", "emit_s", "photons/s", "stored", "rays", "rays/s", "raw_surface_rays/s",
                 "raw_interior_rays/s", "emit/raw_surface", "emit/raw_interior", "peak_rss_MB"});
    std::vector<double> rss;
    try {
        for (uint64_t photons : n) {
            std::string file = scratch + "/photons-" + CountLabel(photons) + ".mgph";
            StageRun run = EmitPhotonFile(runner, scene, photons, file);
            std::remove(file.c_str());
            const JsonValue &s = run.stats;
            uint64_t rays = uint64_t(s.Number("counts.rays_cast"));
            double raysPerS = s.Number("times.rays_per_s");
            RayCastRate surface = CastRandomRays(sc, tracer, RaySource::kSurface, rays, threads);
            RayCastRate interior = CastRandomRays(sc, tracer, RaySource::kInterior, rays, threads);
            rss.push_back(s.Number("peak_rss_bytes"));
            table.AddRow({CountLabel(photons), Fmt(s.Number("times.emit_s"), "%.3f"),
                          Fmt(s.Number("times.photons_per_s"), "%.4g"),
                          Fmt(s.Number("counts.stored"), "%.0f"), Fmt(double(rays), "%.0f"),
                          Fmt(raysPerS, "%.4g"), Fmt(surface.RaysPerSecond(), "%.4g"),
                          Fmt(interior.RaysPerSecond(), "%.4g"),
                          Fmt(raysPerS / surface.RaysPerSecond(), "%.3f"),
                          Fmt(raysPerS / interior.RaysPerSecond(), "%.3f"),
                          Mb(uint64_t(rss.back()))});
        }
    } catch (...) {
        RemoveTree(scratch);
        throw;
    }
    RemoveTree(scratch);
    std::printf("mg-bench emit: %s, threads %d (0 = all cores)\n%s", scene.c_str(), threads,
                table.Format().c_str());
    // Memory must not grow with the photon count: the writer streams chunks.
    for (size_t i = 0; i < n.size(); ++i)
        for (size_t j = 0; j < n.size(); ++j)
            if (n[i] == 1000000 && n[j] == 10000000)
                std::printf("peak RSS 1e7 / 1e6 = %.3f (%s 1.2x)\n", rss[j] / rss[i],
                            rss[j] <= 1.2 * rss[i] ? "within" : "NOT within");
    table.WriteCsv(out + "/emit.csv");
    std::printf("-> %s/emit.csv\n", out.c_str());
    return 0;
}

}  // namespace mg::bench
