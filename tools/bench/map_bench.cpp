// mg-bench map: the irradiance map itself against the truth, where the camera sees it. For each
// scene, mg-run builds the layers (a 16-pixel render, discarded); then, at the camera's hit
// through each pixel centre, the nearest estimate of layer --level on the hit's surface
// (NearestFacing, as the nearest mode and the footprint's fallback read it) is compared with
// the irradiance there by path tracing (direct light plus --samples cosine paths). Prints the
// ratio map / path per tile (the map's own bias, separate from the gather that averages it) and
// over the image; writes map-<scene>-L<level>.csv and a per-pixel ratio PNG (blue low, red high,
// saturating at a factor 1.4). This is how docs/BIAS.md causes 7 and 9 were found.
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "formats/image/image.h"
#include "formats/layer/layer_chain.h"
#include "stages/core/cli.h"
#include "stages/core/sampling.h"
#include "stages/render/integrator.h"
#include "stages/render/irradiance_lookup.h"
#include "stages/render/layer_stack.h"
#include "stages/run/pipeline.h"
#include "tools/bench/bench_util.h"
#include "tools/bench/benches.h"
#include "tools/bench/bias_common.h"

namespace mg::bench {

namespace {

const char kHelp[] =
    "usage: mg-bench map [options]\n"
    "  --scenes LIST      names (see mg-bench bias --help; default: all that are present)\n"
    "  --level K          the layer whose estimates are compared (default 0)\n"
    "  --samples N        cosine paths a pixel for the path-traced irradiance (default 1024)\n"
    "  --run-args \"...\"   extra mg-run options for the layers (e.g. \"--estimate paper\")\n"
    "  --tile N           tile edge in pixels (default 16)\n"
    "  --shared DIR       where the living room and modern hall are\n"
    "  --threads T, --out DIR, --verbose\n";

struct MapSamples {
    std::vector<double> map, path;  // R+G+B irradiance per pixel; both 0 where nothing was hit
};

MapSamples MapAtCameraHits(const Scene &scene, const LayerStack &layers, int level, int samples,
                           int w, int h, int threads) {
    const RayTracer tracer(scene);
    const LightDistribution lights(scene);
    MapSamples out;
    out.map.assign(size_t(w) * h, 0);
    out.path.assign(size_t(w) * h, 0);
    const Camera &cam = scene.camera;
    const CameraRays cameraRays(cam, w, h);
    const float eps = scene.RayEpsilon();
    RenderOptions paths;  // path mode's defaults: 4 shadow rays a vertex, at most 64 vertices
    tbb::task_arena arena(threads > 0 ? threads : tbb::task_arena::automatic);
    arena.execute([&] {
        tbb::parallel_for(0, h, [&](int y) {
            EnableFlushToZero();
            for (int x = 0; x < w; ++x) {
                const size_t pixel = size_t(y) * w + x;
                Rng rng(7, pixel);
                const Vec3 dir = cameraRays.Direction(x + 0.5f, y + 0.5f);
                RayHit hit;
                if (!tracer.Intersect(cam.position, dir, 0.0f, INFINITY, &hit)) continue;
                const SurfacePoint sp = MakeSurfacePoint(scene, hit.triangle, hit.u, hit.v, dir,
                                                         cam.position + dir * hit.t);
                if (MaxComponent(sp.albedo) <= 0) continue;  // an emitter: no estimate there
                const GatherHit gh{sp.p, sp.ng, dir, hit.t, 1.0f};
                const LayerEstimate *e = NearestFacing(layers, level, gh);
                Rgb map(0, 0, 0);
                if (e) map = Rgb(e->irradiance[0], e->irradiance[1], e->irradiance[2]);
                uint64_t shadowRays = 0, pathRays = 0;
                Rgb direct = DirectIrradiance(scene, tracer, lights, sp.p, sp.ng, sp.ns, rng, 64,
                                              &shadowRays);
                Vec3d indirect;
                Vec3 t1, t2;
                OrthonormalBasis(sp.ns, &t1, &t2);
                const Vec3 org = sp.p + sp.ng * eps;
                for (int s = 0; s < samples; ++s) {
                    const Vec3 d =
                        ToWorld(CosineHemisphere(rng.Uniform(), rng.Uniform()), t1, t2, sp.ns);
                    if (Dot(d, sp.ng) <= 0) continue;
                    RayHit g;
                    if (!tracer.Intersect(org, d, 0.0f, INFINITY, &g)) continue;
                    const SurfacePoint ys =
                        MakeSurfacePoint(scene, g.triangle, g.u, g.v, d, org + d * g.t);
                    if (MaxComponent(ys.albedo) <= 0) continue;  // next-event estimation has it
                    indirect += Vec3d(PathRadiance(scene, tracer, lights, ys, rng, paths,
                                                   &shadowRays, &pathRays));
                }
                const Rgb e2 = direct + Rgb(indirect * (kPiD / samples));
                out.map[pixel] = double(map.x) + map.y + map.z;
                out.path[pixel] = double(e2.x) + e2.y + e2.z;
            }
        });
    });
    return out;
}

void WriteRatioPng(const std::string &path, const MapSamples &m, int w, int h) {
    const int zoom = 4;
    std::vector<uint8_t> rgb(size_t(w) * h * zoom * zoom * 3, 128);
    for (int y = 0; y < h * zoom; ++y)
        for (int x = 0; x < w * zoom; ++x) {
            const size_t i = size_t(y / zoom) * w + x / zoom;
            uint8_t *p = &rgb[3 * (size_t(y) * w * zoom + x)];
            if (!(m.path[i] > 0)) continue;
            // log2(ratio) / log2(1.4): -1 full blue, 0 white, +1 full red.
            const double v = std::clamp(std::log2(m.map[i] / m.path[i]) / std::log2(1.4), -1.0, 1.0);
            const uint8_t fade = uint8_t(255 * (1 - std::fabs(v)));
            p[0] = v < 0 ? fade : 255;
            p[1] = fade;
            p[2] = v > 0 ? fade : 255;
        }
    WritePng(path, w * zoom, h * zoom, rgb);
}

}  // namespace

int MapBench(int argc, char **argv) {
    std::string scenesText, runArgs, shared = std::string(MG_BENCH_SOURCE_DIR) + "/../shared/scenes",
                                     out = "mg-bench-out";
    int level = 0, samples = 1024, tile = 16, threads = 0;
    bool verbose = false;
    ArgParser args("mg-bench map", kHelp);
    args.AddOption("--scenes", &scenesText);
    args.AddOption("--level", &level);
    args.AddOption("--samples", &samples);
    args.AddOption("--run-args", &runArgs);
    args.AddOption("--tile", &tile);
    args.AddOption("--shared", &shared);
    args.AddOption("--threads", &threads);
    args.AddOption("--out", &out);
    args.AddFlag("--verbose", &verbose);
    if (!args.Parse(argc, argv)) return 0;
    RequireInRange("--level", level, 0, 64);
    RequireInRange("--samples", samples, 1, 1e7);
    RequireInRange("--tile", tile, 1, 4096);
    if (threads < 0) throw UsageError("--threads must be 0 (all cores) or more");
    const std::vector<BiasScene> scenes = SelectScenes(shared, SplitList(scenesText));
    const std::vector<std::string> extra = SplitWords(runArgs);
    StageRunner runner(ExecutableDir(), threads, verbose);
    MakeDirs(out);
    const std::string scratch = MakeScratchDir("mg-bench-map");
    Table summary({"scene", "level", "map/path", "tiles", "tiles_off_5%", "lowest_tile",
                   "highest_tile", "no_estimate_%"});
    try {
        for (const BiasScene &s : scenes) {
            const std::string dir = scratch + "/" + s.name;
            std::vector<std::string> run = {runner.binDir() + "/mg-run", s.path, "-o", dir,
                                            "--quiet", "--height", "16", "--spp", "1",
                                            "--fg-samples", "1"};
            run.insert(run.end(), extra.begin(), extra.end());
            if (threads > 0) run.insert(run.end(), {"--threads", std::to_string(threads)});
            RunStage(run, verbose);
            LoadOptions lo;
            lo.quiet = true;
            const Scene scene = LoadScene(s.path, lo);
            const LayerStack layers(LayerChainFiles(dir), scene, false);
            if (size_t(level) >= layers.size())
                throw UsageError("--level " + std::to_string(level) + ": " + s.name + " has " +
                                 std::to_string(layers.size()) + " layers");
            const MapSamples m =
                MapAtCameraHits(scene, layers, level, samples, s.width, s.height, threads);
            const std::string stem = s.name + "-L" + std::to_string(level);
            Table tiles({"tile_x", "tile_y", "map/path"});
            double allMap = 0, allPath = 0, lowest = 1e30, highest = 0;
            int count = 0, off = 0;
            uint64_t hits = 0, missing = 0;
            for (int ty = 0; ty * tile < s.height; ++ty)
                for (int tx = 0; tx * tile < s.width; ++tx) {
                    double a = 0, b = 0;
                    for (int y = ty * tile; y < std::min(s.height, (ty + 1) * tile); ++y)
                        for (int x = tx * tile; x < std::min(s.width, (tx + 1) * tile); ++x) {
                            const size_t i = size_t(y) * s.width + x;
                            a += m.map[i];
                            b += m.path[i];
                            hits += m.path[i] > 0;
                            missing += m.path[i] > 0 && !(m.map[i] > 0);
                        }
                    allMap += a;
                    allPath += b;
                    if (!(b > 0)) continue;
                    const double r = a / b;
                    tiles.AddRow({std::to_string(tx), std::to_string(ty), Fmt(r, "%.4f")});
                    lowest = std::min(lowest, r);
                    highest = std::max(highest, r);
                    ++count;
                    off += std::fabs(r - 1) > 0.05;
                }
            tiles.WriteCsv(out + "/map-" + stem + ".csv");
            WriteRatioPng(out + "/map-" + stem + ".png", m, s.width, s.height);
            summary.AddRow({s.name, std::to_string(level),
                            Fmt(allPath > 0 ? allMap / allPath : 0, "%.4f"), std::to_string(count),
                            std::to_string(off), Fmt(lowest, "%.3f"), Fmt(highest, "%.3f"),
                            Fmt(hits ? 100.0 * double(missing) / double(hits) : 0, "%.2f")});
            RemoveTree(dir);
        }
    } catch (...) {
        RemoveTree(scratch);
        throw;
    }
    RemoveTree(scratch);
    summary.WriteCsv(out + "/map-L" + std::to_string(level) + ".csv");
    std::printf("\n== The map at the camera's hits against path-traced irradiance there (%d paths "
                "a pixel; tiles of %dx%d; the tiles' own noise is about 1/sqrt(%d x pixels)) ==\n%s",
                samples, tile, tile, samples, summary.Format().c_str());
    std::printf("-> %s/map-L%d.csv, map-<scene>-L%d.csv/.png\n", out.c_str(), level, level);
    return 0;
}

}  // namespace mg::bench
