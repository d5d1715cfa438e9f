// mg-bench: benchmarks of the pipeline. Each subcommand runs the stage executables beside it
// (build/bin) as separate processes and reads their --stats JSON, or calls the libraries
// directly, and prints ratios measured side by side in one run (never wall-clock pass/fail).
//
// Reads:  a scene (default: the bundled scenes/room-spot.gltf)
// Writes: CSV tables (and PNG plots for sweep) under --out DIR (default mg-bench-out);
//         intermediate photon and layer files in a scratch directory under $TMPDIR, removed
// Subcommands and their options (defaults):
//   emit    [--scene S] [--counts 1e5,1e6,1e7] [--threads T] [--out DIR]
//           photons/s, rays/s, raw RayTracer rays/s on the same scene, ratio, peak RSS
//   layers  [--counts 1e6,1e7] [--queries 200000] [--repeats 3]
//           each mg-layer call: time, peak RSS, estimates, sizes; query rate per layer
//           against an in-memory kd-tree and unordered_map grid
//   render  [--photons 1e6] [--fg-samples 200] [--height 128] [--paper-photons 5e5,1e6]
//           [--paper-samples 200,800,1800] [--paper-height 32] [--rss-photons 1e5,1e6,1e7]
//           [--skip modes,paper,rss]: modes against rays-only; photons vs footprint total
//           time; footprint peak RSS against the photon count
//   sweep   [--quick] [--photons 2e5,1e6] [--radii 0.03,0.06] [--samples 50,...,1800]
//           [--modes ...] [--formulas solid-angle,paper] [--height 48] [--ref-samples 8192]
//           [--ref-cache DIR] [--seed 1]: speed against error, plots, equal-time and
//           equal-error ratios; --radii-scene LIST gives r0 in scene units
//   paper   [--scene room-area] [--configs 1e6:0.05,5e5:0.05,5e5:0.1] [--samples 200,800,1800]
//           [--height 48] [--ref-samples 8192] [--from-sweep CSV]: the paper's section 5 table,
//           emission excluded, with each image's error against the path-traced reference
//   cornell [--scene cornell-box.gltf] [--reference EXR] [--photons 1e6] [--fg-samples 200]
//           [--height 256] [--modes footprint,photons]: against Tungsten's reference
//   bias    [--scenes LIST] [--modes LIST] [--run-args "..."] [--tag T] [--ref-spp 64]
//           [--ref-samples 128] [--ref-cache DIR] [--tile 16]: each mode's mean bias, relMSE
//           and tiles against two-half path references, with mg-run's defaults
//   equal-time [--scene living-room] [--path-spp 16,...] [--configs P:S:M,...] [--budgets
//           30,120]: relMSE against CPU time, mg-run against path tracing
//   map     [--scenes LIST] [--level 0] [--samples 1024] [--run-args "..."] [--tile 16]: the
//           layer's nearest estimate at each camera hit against path-traced irradiance there
//   cycles  [--scenes LIST] [--height H] [--cycles-spp 16,64,256,1024] [--reference auto|path]
//           [--blender PATH] [--max-mean-diff P]: mg-run's defaults against Blender's Cycles
//           (tools/bench/cycles/render_cycles.py) at equal CPU time; skipped without blender
//   Regenerating docs/bench: tools/bench/regenerate.sh
//   Every subcommand: --threads T (default all cores), --out DIR, --verbose, --help.
#include <cstdio>
#include <cstring>
#include <string>

#include "stages/core/cli.h"
#include "tools/bench/benches.h"

namespace {

const char kHelp[] =
    "usage: mg-bench SUBCOMMAND [options]   (mg-bench SUBCOMMAND --help for its options)\n"
    "  emit     photons/s and rays/s of mg-emit against raw Embree on the same scene\n"
    "           [--scene S] [--counts 1e5,1e6,1e7] [--threads T] [--out DIR]\n"
    "  layers   the mg-layer chain: time, peak RSS, sizes, query rate vs in-memory indexes\n"
    "           [--counts 1e6,1e7] [--queries 200000] [--repeats 3]\n"
    "  render   gather modes against rays-only; photons vs footprint total time (the paper's\n"
    "           table); footprint peak RSS against the photon count\n"
    "           [--photons 1e6] [--fg-samples 200] [--height 128] [--paper-photons 5e5,1e6]\n"
    "           [--paper-samples 200,800,1800] [--paper-height 32] [--rss-photons 1e5,1e6,1e7]\n"
    "  sweep    speed against error against a cached path-traced reference; CSV, plots,\n"
    "           equal-time / equal-error ratios [--quick] [--photons ...] [--radii ...]\n"
    "           [--samples ...] [--radii-scene ...] [--height 48] [--ref-samples 8192]\n"
    "  paper    the paper's section 5 table (photons vs footprint total time, emission\n"
    "           excluded) with error columns [--scene room-area] [--configs 1e6:0.05,...]\n"
    "           [--samples 200,800,1800] [--height 48] [--from-sweep sweep.csv]\n"
    "  cornell  the Cornell box against Tungsten's reference [--photons 1e6] [--fg-samples\n"
    "           200] [--height 256] [--modes footprint,photons]\n"
    "  bias     every mode's bias per scene with mg-run's defaults against cached path\n"
    "           references: mean, relMSE, 16x16 tiles off by > 5 %, bias maps\n"
    "           [--scenes ...] [--modes ...] [--run-args \"...\"] [--tag T]\n"
    "  equal-time  relMSE against CPU time: mg-run configurations against path tracing on\n"
    "           one scene [--scene living-room] [--path-spp ...] [--configs P:S:M,...]\n"
    "  map      the irradiance map itself at the camera's hits against path-traced\n"
    "           irradiance there, per tile [--scenes ...] [--level K] [--samples 1024]\n"
    "  cycles   mg-run's defaults against Blender's Cycles on the same glTF at equal CPU time\n"
    "           (skipped when blender is missing) [--scenes ...] [--height H]\n"
    "           [--cycles-spp 16,64,256,1024] [--reference auto|path]\n"
    "  every subcommand: --threads T (default all cores), --out DIR (default mg-bench-out),\n"
    "  --verbose (echo stage commands)\n"
    "Timings are from one run on whatever else the machine is doing: compare the ratios.\n";

}  // namespace

int main(int argc, char **argv) {
    return mg::RunMain("mg-bench", [&] {
        if (argc < 2 || !std::strcmp(argv[1], "--help") || !std::strcmp(argv[1], "-h")) {
            std::fputs(kHelp, argc < 2 ? stderr : stdout);
            return argc < 2 ? 2 : 0;
        }
        if (!std::strcmp(argv[1], "--version")) {
            std::printf("mg-bench (mipgather) 0.1.0\n");
            return 0;
        }
        const std::string sub = argv[1];
        if (sub == "emit") return mg::bench::EmitBench(argc - 1, argv + 1);
        if (sub == "layers") return mg::bench::LayersBench(argc - 1, argv + 1);
        if (sub == "render") return mg::bench::RenderBench(argc - 1, argv + 1);
        if (sub == "sweep") return mg::bench::SweepBench(argc - 1, argv + 1);
        if (sub == "paper") return mg::bench::PaperBench(argc - 1, argv + 1);
        if (sub == "cornell") return mg::bench::CornellBench(argc - 1, argv + 1);
        if (sub == "bias") return mg::bench::BiasBench(argc - 1, argv + 1);
        if (sub == "equal-time") return mg::bench::EqualTimeBench(argc - 1, argv + 1);
        if (sub == "map") return mg::bench::MapBench(argc - 1, argv + 1);
        if (sub == "cycles") return mg::bench::CyclesBench(argc - 1, argv + 1);
        throw mg::UsageError("unknown subcommand '" + sub + "' (see --help)");
    });
}
