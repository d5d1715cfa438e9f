// mg-emit: photon emission (ALGORITHM.md §1).
//
// Reads:  SCENE (.gltf or .glb; not stdin: a glTF names its buffers and images by path)
// Writes: PHOTONS, a photon file v2 (formats/photons/README.md): the photons, then zero-power
//         surface samples; "-" is stdout; a device or a FIFO (/dev/null) is written in place,
//         a regular file replaced atomically
// Options:
//   -o PHOTONS        output file (required)
//   --photons N       photon paths to emit (default 1000000)
//   --seed S          random seed (default 1)
//   --max-bounces B   cap on path length, 0 = none (default 64; Russian roulette ends paths)
//   --chunk C         emitted paths per file chunk (default 16384)
//   --surface-samples N  surface-sample points over all triangles, 0 = none (default: 512 per
//                     disc of the default r_0, surface_samples.h); each reached side of a point
//                     is one record. mg-layer's area estimate needs them
//   --threads T       worker threads (default: all cores); output bytes do not depend on it
//   --memory SIZE     peak-memory budget, e.g. 256M (default: half the physical memory). The
//                     emitter holds a wave of 4 chunks per thread; threads are capped so the
//                     wave fits (stored photons per path <= 1/(1 - largest albedo), at most
//                     --max-bounces); the output bytes do not depend on it
//   --shard I/N       photon shard I of N (0 <= I < N): only the chunks [C I/N, C (I+1)/N) of
//                     the whole run's C chunks, and the triangle sides they hit, in a shard file
//                     (photon format 2.1); I = N is the samples shard, written from the hits of
//                     all N photon shards (--hits-from). mg-layer reads the N + 1 shards as the
//                     whole file (same layer bytes). Default: the whole emission in one file
//   --hits-from F...  the N photon shards, for --shard N/N
//   --stats FILE      JSON summary: parameters, counts, timings, peak RSS ("-": stdout)
//   --light-units U   KHR_lights_punctual intensities in W/sr (default), candela (Blender's
//                     exporter's default: / 683) or watts (a Blender light's power: / 4 pi);
//                     they enter the scene hash, so mg-render must be given the same
//   --allow-missing-textures  a texture file that cannot be read: its factor alone, with a
//                     note (default: an error)
//   --no-scene-notes  do not list the scene's unmodelled features on stderr
//   --quiet           no progress bar and no notes on stderr
// Before writing, the output's size is estimated (stored photons per path measured on the
// first chunk) and a file larger than its file system's free space is refused.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <thread>

#include "formats/common/content_hash.h"
#include "formats/common/format_error.h"
#include "formats/photons/photon_file.h"
#include "formats/photons/photon_set.h"
#include "stages/core/cli.h"
#include "stages/core/progress.h"
#include "stages/core/stats.h"
#include "stages/core/stdio_args.h"
#include "stages/emit/output_size.h"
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
    "  --surface-samples N  surface-sample points, 0 = none (default: 512 per default-r0\n"
    "                    disc; mg-layer's area estimate needs them)\n"
    "  --threads T       worker threads (default: all cores)\n"
    "  --memory SIZE     peak-memory budget, e.g. 256M (default: half the physical memory)\n"
    "  --shard I/N       photon shard I of N (0 <= I < N), or the samples shard (I = N,\n"
    "                    with --hits-from); mg-layer reads all N + 1 as one file\n"
    "  --hits-from F...  the N photon shards the samples shard N/N needs\n"
    "  --stats FILE      write a JSON summary\n"
    "  --light-units U   punctual intensities: W/sr (default), candela (Blender's exporter:\n"
    "                    W/sr = cd / 683) or watts (a Blender light's power: / 4 pi)\n"
    "  --allow-missing-textures  render a texture that cannot be read as its factor alone\n"
    "  --no-scene-notes  do not list the scene's unmodelled features\n"
    "  --quiet           no progress output\n";

// The photon shards' side hits ORed, after checking they are the N photon shards of the
// emission this run describes (header: the samples shard's own).
std::vector<uint8_t> ReadShardHits(const std::vector<std::string> &paths,
                                   const mg::PhotonHeader &header) {
    mg::PhotonSetReader reader(paths, false);
    const mg::PhotonHeader &h = reader.header();
    const char *differs = h.sceneHash != header.sceneHash     ? "another scene"
                          : h.seed != header.seed              ? "another --seed"
                          : h.emittedCount != header.emittedCount ? "another --photons"
                          : h.chunkPhotons != header.chunkPhotons ? "another --chunk"
                          : h.maxBounces != header.maxBounces  ? "another --max-bounces"
                          : h.sampleArea != header.sampleArea  ? "other --surface-samples"
                                                               : nullptr;
    const mg::PhotonSetPart first = mg::OrderPhotonSet(paths, false)[0];
    if (differs)
        throw mg::FormatError(reader.path(), mg::FormatError::kNoOffset,
                              std::string("the photon shards were emitted with ") + differs +
                                  " than this samples shard");
    if (first.header.shardCount != header.shardCount)
        throw mg::FormatError(reader.path(), mg::FormatError::kNoOffset,
                              "a shard of " + std::to_string(first.header.shardCount) +
                                  ", not " + std::to_string(header.shardCount) + " shards");
    std::vector<mg::Photon> chunk;
    while (reader.NextChunk(&chunk)) {
    }
    return reader.sideHits();
}

}  // namespace

int main(int argc, char **argv) {
    return mg::RunMain("mg-emit", [&] {
        mg::EmitOptions opt;
        std::vector<std::string> positional;
        std::string output, statsPath, memoryText, lightUnits = "W/sr", shardText;
        std::vector<std::string> hitsFrom;
        uint64_t maxBounces = opt.maxBounces, chunk = opt.chunkPaths;
        bool quiet = false, allowMissingTextures = false, noSceneNotes = false;
        mg::ArgParser args("mg-emit", kHelp);
        args.AddPositional(&positional, 1, 1, "SCENE");
        args.AddOption("-o", &output);
        args.AddOption("--photons", &opt.photons);
        args.AddOption("--seed", &opt.seed);
        args.AddOption("--max-bounces", &maxBounces);
        args.AddOption("--chunk", &chunk);
        args.AddOption("--surface-samples", &opt.surfaceSamples);
        args.AddOption("--threads", &opt.threads);
        args.AddOption("--memory", &memoryText);
        args.AddOption("--light-units", &lightUnits);
        args.AddOption("--stats", &statsPath);
        args.AddOption("--shard", &shardText);
        args.AddList("--hits-from", &hitsFrom);
        args.AddFlag("--quiet", &quiet);
        args.AddFlag("--allow-missing-textures", &allowMissingTextures);
        args.AddFlag("--no-scene-notes", &noSceneNotes);
        if (!args.Parse(argc, argv)) return 0;
        if (output.empty()) throw mg::UsageError("-o PHOTONS is required");
        mg::RefuseStdin(positional[0], "the scene", "a glTF names its buffers and images by path");
        mg::AtMostOneStdout({{"-o", output}, {"--stats", statsPath}});
        if (chunk == 0 || chunk > (1u << 24)) throw mg::UsageError("--chunk must be in 1..16777216");
        if (opt.threads < 0) throw mg::UsageError("--threads must be >= 0");
        if (args.Given("--surface-samples") && opt.surfaceSamples > (uint64_t(1) << 36))
            throw mg::UsageError("--surface-samples must be in 0..2^36");
        opt.maxBounces = uint32_t(maxBounces);
        opt.chunkPaths = uint32_t(chunk);
        if (!shardText.empty())
            mg::ParsePartOf("--shard", shardText, true, &opt.shardIndex, &opt.shardCount);
        const bool samplesShard = opt.shardCount > 0 && opt.shardIndex == opt.shardCount;
        if (samplesShard != args.Given("--hits-from"))
            throw mg::UsageError("--hits-from goes with the samples shard --shard N/N, and it "
                                 "with --hits-from");
        if (samplesShard && opt.surfaceSamples == 0)
            throw mg::UsageError("--shard N/N writes the surface samples: not with "
                                 "--surface-samples 0");

        const uint64_t budget = args.Given("--memory") ? mg::ParseSize(memoryText)
                                                       : mg::PhysicalMemoryBytes() / 2;
        if (budget == 0) throw mg::UsageError("--memory must be > 0");
        double t0 = mg::NowSeconds();
        mg::LoadOptions loadOptions;
        loadOptions.quiet = quiet || noSceneNotes;
        loadOptions.allowMissingTextures = allowMissingTextures;
        loadOptions.memoryBudget = budget;
        loadOptions.program = "mg-emit";
        if (!mg::ParseLightUnits(lightUnits, &loadOptions.lightUnits))
            throw mg::UsageError("--light-units must be W/sr, candela or watts");
        mg::Scene scene = mg::LoadScene(positional[0], loadOptions);
        double loadSeconds = mg::NowSeconds() - t0;

        // The budget caps the threads: EmitPhotons traces a wave of 4 chunks per thread before
        // writing them, each chunkPaths x (stored photons per path) photons of 48 bytes, twice
        // that as vector capacity. Russian roulette survives with the largest albedo rho, so a
        // path stores at most 1/(1 - rho) photons on average, and never more than --max-bounces.
        float rho = 0;
        for (const auto &m : scene.materials) rho = std::max(rho, mg::MaxComponent(m.baseColor));
        double perPath = rho < 1 ? 1 / (1 - double(rho)) : 1e9;
        if (opt.maxBounces > 0) perPath = std::min(perPath, double(opt.maxBounces));
        const double chunkBytes = 2.0 * sizeof(mg::Photon) * double(opt.chunkPaths) * perPath;
        const uint64_t held = mg::CurrentRssBytes();
        const double room = budget > held ? double(budget - held) : 0;
        const int maxThreads = int(std::clamp(std::floor(room / (4 * chunkBytes)), 1.0, 1e6));
        const int wanted = opt.threads > 0 ? opt.threads
                                           : int(std::max(1u, std::thread::hardware_concurrency()));
        if (wanted > maxThreads) {
            if (!quiet)
                std::fprintf(stderr,
                             "mg-emit: note: %d threads instead of %d to stay within --memory\n",
                             maxThreads, wanted);
            opt.threads = maxThreads;
        }

        // The samples shard needs the photon shards' hits: they must be this run's shards.
        std::vector<uint8_t> sides;
        const mg::PhotonHeader header = mg::MakePhotonHeader(scene, opt);
        if (samplesShard) sides = ReadShardHits(hitsFrom, header);
        if (output != "-" && !samplesShard)
            mg::CheckPhotonFileFits(output, mg::EstimatePhotonFile(scene, opt),
                                    mg::FreeBytesFor(output));
        mg::PhotonWriter writer(output, header);
        mg::Progress progress("emit", header.CoveredPaths(), quiet);
        mg::EmitStats stats =
            samplesShard ? mg::EmitSamplesShard(scene, opt, sides, &writer)
                         : mg::EmitPhotons(scene, opt, &writer, [&](uint64_t n) { progress.Add(n); });
        mg::PhotonTrailer trailer = writer.Close();
        progress.Finish();

        if (!statsPath.empty()) {
            mg::StageStats summary("mg-emit");
            mg::JsonObject &params = summary.parameters, &counts = summary.counts,
                           &times = summary.times;
            params.Set("scene", positional[0]).Set("output", output).Set("photons", opt.photons)
                .Set("seed", opt.seed).Set("max_bounces", uint64_t(opt.maxBounces))
                .Set("chunk", uint64_t(opt.chunkPaths)).Set("threads", opt.threads)
                .Set("surface_samples", mg::SurfaceSamplePoints(scene, opt))
                .Set("shard", shardText.empty() ? std::string("none") : shardText);
            const mg::SurfaceSampleStats &ss = stats.samples;
            mg::JsonObject samples;
            samples.Set("points", ss.points).Set("records", ss.records)
                .Set("masked_points", ss.maskedPoints).Set("sides_hit", ss.sidesHit)
                .Set("sides_probed", ss.sidesProbed).Set("sides_reached_by_probe", ss.sidesReachedByProbe)
                .Set("probe_rays", ss.probeRays).Set("point_probe_rays", ss.pointProbeRays)
                .Set("dropped_by_point_probes", ss.droppedByPointProbes)
                .Set("surface_area", writer.header().surfaceArea)
                .Set("sample_area", writer.header().sampleArea);
            counts.Set("emitted", stats.emitted).Set("stored", stats.stored)
                .Set("rays_cast", stats.raysCast).Set("triangles", uint64_t(scene.TriangleCount()))
                .Set("stored_power", std::vector<double>{stats.storedPower.x, stats.storedPower.y, stats.storedPower.z});
            counts.Set("surface_samples", samples);
            times.Set("load_s", loadSeconds).Set("emit_s", stats.seconds)
                .Set("surface_samples_s", ss.seconds)
                .Set("photons_per_s", stats.emitted / std::max(stats.seconds, 1e-9))
                .Set("rays_per_s", stats.raysCast / std::max(stats.seconds, 1e-9));
            summary.memoryBudget = budget;
            summary.identity.Set("scene_hash", mg::HashToHex(scene.contentHash))
                .Set("content_hash", mg::HashToHex(trailer.contentHash))
                .Set("ignored", scene.ignored);
            summary.Write(statsPath);
        }
        if (!quiet && output != "-")
            std::fprintf(stderr,
                         "mg-emit: %llu photons emitted, %llu stored, %llu surface samples in "
                         "%.2fs -> %s\n",
                         (unsigned long long)stats.emitted, (unsigned long long)stats.stored,
                         (unsigned long long)stats.samples.records, stats.seconds, output.c_str());
        return 0;
    });
}
