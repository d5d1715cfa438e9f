// mg-bench layers: every mg-layer call of the chain (time, peak RSS, estimates, file size),
// the mipmap against the photon file, and fixed-radius query throughput per layer against
// in-memory indexes over the same points.
#include <cstdio>

#include "formats/layer/layer_file.h"
#include "stages/core/cli.h"
#include "stages/run/pipeline.h"
#include "tools/bench/bench_util.h"
#include "tools/bench/benches.h"
#include "tools/bench/layer_query_rate.h"

namespace mg::bench {

namespace {

const char kHelp[] =
    "usage: mg-bench layers [options]\n"
    "Emits photons, builds the layer chain with mg-layer as mg-run does, and measures each\n"
    "layer's fixed-radius query (ForEachWithin at the layer radius, random points on the\n"
    "estimates' surfaces, one thread) against an implicit kd-tree and an unordered_map grid.\n"
    "  --scene S       scene (default: the bundled scenes/room-spot.gltf)\n"
    "  --counts LIST   photon counts (default 1e6,1e7)\n"
    "  --queries Q     queries per layer (default 200000)\n"
    "  --repeats K     timed passes per index, median reported (default 3)\n"
    "  --threads T     threads for mg-emit and mg-layer (default: all cores)\n"
    "  --out DIR       layers.csv, layer_queries.csv go here (default mg-bench-out)\n"
    "  --verbose       echo each stage's command line\n";

}  // namespace

int LayersBench(int argc, char **argv) {
    std::string scene, counts = "1e6,1e7", out = "mg-bench-out";
    int threads = 0, repeats = 3;
    uint64_t queries = 200000;
    bool verbose = false;
    ArgParser args("mg-bench layers", kHelp);
    args.AddOption("--scene", &scene);
    args.AddOption("--counts", &counts);
    args.AddOption("--queries", &queries);
    args.AddOption("--repeats", &repeats);
    args.AddOption("--threads", &threads);
    args.AddOption("--out", &out);
    args.AddFlag("--verbose", &verbose);
    if (!args.Parse(argc, argv)) return 0;
    if (threads < 0 || repeats < 1 || queries < 1)
        throw UsageError("--threads >= 0, --repeats >= 1, --queries >= 1");
    const std::vector<uint64_t> n = ParseCounts(counts, "--counts");
    StageRunner runner(ExecutableDir(), threads, verbose);
    if (scene.empty()) scene = DefaultScene(runner.binDir());
    MakeDirs(out);

    Table calls({"photons", "level", "radius", "input", "estimates", "wall_s", "stage_total_s",
                 "prune_s", "estimate_s", "peak_rss_MB", "file_MB", "file/photon_file"});
    Table totals({"photons", "photon_file_MB", "layers", "mipmap_MB", "mipmap/photon_file",
                  "chain_wall_s", "max_peak_rss_MB"});
    Table q({"photons", "level", "radius", "estimates", "hits/query", "layer_Mq/s", "kdtree_Mq/s",
             "hashgrid_Mq/s", "layer/kdtree", "layer/hashgrid", "hits_agree"});
    bool allAgree = true;
    for (uint64_t photons : n) {
        const std::string scratch = MakeScratchDir("mg-bench-layers");
        try {
            std::string photonFile = scratch + "/photons.mgph";
            EmitPhotonFile(runner, scene, photons, photonFile);
            const uint64_t photonBytes = FileBytes(photonFile);
            LayerChain chain = BuildLayerChain(runner, photonFile, scratch);
            std::remove(photonFile.c_str());
            double maxRss = 0;
            for (size_t k = 0; k < chain.files.size(); ++k) {
                const JsonValue &s = chain.runs[k].stats;
                uint64_t bytes = FileBytes(chain.files[k]);
                maxRss = std::max(maxRss, s.Number("peak_rss_bytes"));
                calls.AddRow({CountLabel(photons), std::to_string(k),
                              Fmt(s.Number("parameters.radius"), "%.4g"),
                              Fmt(s.Number("counts.candidates"), "%.0f"),
                              Fmt(s.Number("counts.estimates"), "%.0f"),
                              Fmt(chain.runs[k].wallSeconds, "%.3f"),
                              Fmt(s.Number("times.total_s"), "%.3f"),
                              Fmt(s.Number("times.prune_s"), "%.3f"),
                              Fmt(s.Number("times.estimate_s"), "%.3f"),
                              Mb(uint64_t(s.Number("peak_rss_bytes"))), Mb(bytes),
                              Fmt(double(bytes) / double(photonBytes), "%.4f")});
                IrradianceLayer layer(chain.files[k]);
                const float r = layer.header().radius;
                std::vector<Vec3> points = QueryPointsOnLayer(layer, queries, 11 + k);
                QueryRates rates = MeasureQueryRates(layer, points, r, repeats);
                allAgree = allAgree && rates.agree;
                q.AddRow({CountLabel(photons), std::to_string(k), Fmt(r, "%.4g"),
                          std::to_string(layer.size()), Fmt(rates.hitsPerQuery, "%.1f"),
                          Fmt(rates.layerPerS / 1e6, "%.3f"), Fmt(rates.kdTreePerS / 1e6, "%.3f"),
                          Fmt(rates.hashGridPerS / 1e6, "%.3f"),
                          Fmt(rates.layerPerS / rates.kdTreePerS, "%.2f"),
                          Fmt(rates.layerPerS / rates.hashGridPerS, "%.2f"),
                          rates.agree ? "yes" : "NO"});
            }
            totals.AddRow({CountLabel(photons), Mb(photonBytes), std::to_string(chain.files.size()),
                           Mb(chain.totalBytes),
                           Fmt(double(chain.totalBytes) / double(photonBytes), "%.4f"),
                           Fmt(chain.wallSeconds, "%.3f"), Mb(uint64_t(maxRss))});
        } catch (...) {
            RemoveTree(scratch);
            throw;
        }
        RemoveTree(scratch);
    }
    std::printf(
        "mg-bench layers: %s, threads %d (0 = all cores)\n\n== mg-layer calls ==\n%s\n"
        "== mipmap vs photon file ==\n%s\n"
        "== fixed-radius queries at the layer radius (%llu queries, one thread, median "
        "of %d; layer/x = the layer file's speed over x) ==\n%s",
        scene.c_str(), threads, calls.Format().c_str(), totals.Format().c_str(),
        (unsigned long long)queries, repeats, q.Format().c_str());
    calls.WriteCsv(out + "/layers.csv");
    totals.WriteCsv(out + "/layers_totals.csv");
    q.WriteCsv(out + "/layer_queries.csv");
    std::printf("-> %s/layers.csv, layers_totals.csv, layer_queries.csv\n", out.c_str());
    if (!allAgree) {
        std::fprintf(stderr, "mg-bench layers: the indexes disagree on the hits (see table)\n");
        return 1;
    }
    return 0;
}

}  // namespace mg::bench
