// mg-bench cornell: an external reference. Renders the bundled Cornell box (a glTF conversion
// of Bitterli's Tungsten scene) with each gather mode and compares it with Tungsten's 1024^2
// render, box-filtered down to the test resolution (mg-compare --downsample-reference N).
// Both images are radiance in the same units (emission read as radiance, Lambertian BSDFs), so
// no scale factor is applied: the mean ratio is the finding.
#include <algorithm>
#include <cmath>
#include <cstdio>

#include "formats/image/image.h"
#include "stages/core/cli.h"
#include "stages/run/pipeline.h"
#include "tools/bench/bench_util.h"
#include "tools/bench/benches.h"
#include "tools/bench/maps.h"
#include "tools/compare/image_metrics.h"

namespace mg::bench {

namespace {

const char kHelp[] =
    "usage: mg-bench cornell [options]\n"
    "  --scene S          scene (default: the bundled scenes/cornell-box/cornell-box.gltf)\n"
    "  --reference EXR    reference (default: reference-tungsten.exr beside the scene)\n"
    "  --photons N        photons (default 1e6)\n"
    "  --fg-samples M     gather samples (default 200)\n"
    "  --height H         image height; the reference's height must be a multiple (default\n"
    "                     256: the 1024^2 reference is box-filtered over 4x4 blocks)\n"
    "  --modes LIST       of footprint, atlas, nearest, photons, path (default\n"
    "                     footprint,photons)\n"
    "  --path-samples M   gather samples of path mode when listed (default 64)\n"
    "  --spp S            camera samples per pixel (default 1)\n"
    "  --seed S           render seed (default 1)\n"
    "  --threads T        threads per stage (default: all cores)\n"
    "  --out DIR          cornell.csv, cornell-<mode>.png, cornell-reference.png (default\n"
    "                     mg-bench-out)\n"
    "  --verbose          echo each stage's command line\n";

std::string SceneDir(const std::string &scene) {
    size_t slash = scene.rfind('/');
    return slash == std::string::npos ? "." : scene.substr(0, slash);
}

void WritePreview(const Image &image, const std::string &path) {
    WritePng(path, image.width, image.height, ToneMapSrgb(image));
}

// Pixels away from the emitter: at spp 1 a pixel on the light's edge is all light (radiance
// 17) or none, so a handful of edge pixels move the whole-image mean by about 1% at 256^2.
// Masked: every pixel whose reference luminance exceeds 1 (lit walls stay below 0.5) and its
// 8 neighbours.
std::vector<char> SurfaceMask(const Image &reference) {
    const std::vector<float> &r = *reference.FindChannel("R"), &g = *reference.FindChannel("G"),
                             &b = *reference.FindChannel("B");
    const int w = reference.width, h = reference.height;
    std::vector<char> keep(size_t(w) * h, 1);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            size_t i = size_t(y) * w + x;
            if (0.2126 * r[i] + 0.7152 * g[i] + 0.0722 * b[i] <= 1.0) continue;
            for (int dy = -1; dy <= 1; ++dy)
                for (int dx = -1; dx <= 1; ++dx)
                    if (x + dx >= 0 && x + dx < w && y + dy >= 0 && y + dy < h)
                        keep[size_t(y + dy) * w + x + dx] = 0;
        }
    return keep;
}

// Mean of R+G+B over the kept pixels.
double MaskedMean(const Image &image, const std::vector<char> &keep) {
    double sum = 0;
    size_t n = 0;
    for (const char *c : {"R", "G", "B"}) {
        const std::vector<float> &v = *image.FindChannel(c);
        for (size_t i = 0; i < v.size(); ++i)
            if (keep[i]) sum += v[i], ++n;
    }
    return n ? sum / double(n) : NAN;
}

}  // namespace

int CornellBench(int argc, char **argv) {
    std::string scene, referencePath, out = "mg-bench-out", modesText = "footprint,photons";
    uint64_t photons = 1000000, seed = 1;
    int samples = 200, height = 256, pathSamples = 64, spp = 1, threads = 0;
    bool verbose = false;
    ArgParser args("mg-bench cornell", kHelp);
    args.AddOption("--scene", &scene);
    args.AddOption("--reference", &referencePath);
    args.AddOption("--photons", &photons);
    args.AddOption("--fg-samples", &samples);
    args.AddOption("--height", &height);
    args.AddOption("--modes", &modesText);
    args.AddOption("--path-samples", &pathSamples);
    args.AddOption("--spp", &spp);
    args.AddOption("--seed", &seed);
    args.AddOption("--threads", &threads);
    args.AddOption("--out", &out);
    args.AddFlag("--verbose", &verbose);
    if (!args.Parse(argc, argv)) return 0;
    if (samples < 1 || height < 1 || pathSamples < 1 || spp < 1 || threads < 0 || photons < 1)
        throw UsageError("a count option is out of range (see --help)");
    std::vector<std::string> modes;
    for (size_t s = 0;;) {
        size_t c = modesText.find(',', s);
        modes.push_back(modesText.substr(s, c == std::string::npos ? std::string::npos : c - s));
        const std::string &m = modes.back();
        if (m != "footprint" && m != "atlas" && m != "nearest" && m != "photons" && m != "path")
            throw UsageError("--modes takes footprint, atlas, nearest, photons, path");
        if (c == std::string::npos) break;
        s = c + 1;
    }
    StageRunner runner(ExecutableDir(), threads, verbose);
    if (scene.empty()) {
        scene = runner.binDir() + "/../../scenes/cornell-box/cornell-box.gltf";
        if (!FileExists(scene))
            scene = std::string(MG_BENCH_SCENES_DIR) + "/cornell-box/cornell-box.gltf";
    }
    if (referencePath.empty()) referencePath = SceneDir(scene) + "/reference-tungsten.exr";
    const Image full = ReadExr(referencePath);
    if (full.height % height != 0 || full.width % (full.height / height) != 0)
        throw UsageError("--height " + std::to_string(height) + " does not divide the " +
                         std::to_string(full.width) + "x" + std::to_string(full.height) +
                         " reference");
    const int factor = full.height / height;
    const Image reference = factor > 1 ? BoxDownsample(full, factor) : full;
    const std::vector<char> surfaces = SurfaceMask(reference);
    const double refSurfaceMean = MaskedMean(reference, surfaces);
    MakeDirs(out);
    WritePreview(reference, out + "/cornell-reference.png");

    const std::string scratch = MakeScratchDir("mg-bench-cornell");
    MapCache maps(runner, scene, scratch);
    Table t({"mode", "photons", "M", "width", "height", "render_s", "mean_R", "mean_G", "mean_B",
             "ref_mean_R", "ref_mean_G", "ref_mean_B", "mean/ref_-1_%", "surfaces_mean/ref_-1_%",
             "relmse", "rmse", "psnr_dB"});
    std::printf("mg-bench cornell: %s against %s (%dx%d, box-filtered %dx%d)\n", scene.c_str(),
                referencePath.c_str(), full.width, full.height, factor, factor);
    try {
        for (const std::string &mode : modes) {
            const bool path = mode == "path";
            const PreparedMaps *m = path ? nullptr : &maps.Get(photons);
            const std::string exr = scratch + "/cornell-" + mode + ".exr";
            const int M = path ? pathSamples : samples;
            StageRun r = RenderWith(runner, scene, mode, M, height, m, exr,
                                    {"--width", std::to_string(full.width / factor), "--seed",
                                     std::to_string(seed), "--spp", std::to_string(spp)});
            const Image test = ReadExr(exr);
            WritePreview(test, out + "/cornell-" + mode + ".png");
            CompareResult c = CompareImages(test, reference);
            std::vector<std::string> row = {mode,
                                            path ? "-" : CountLabel(photons),
                                            std::to_string(M),
                                            std::to_string(test.width),
                                            std::to_string(test.height),
                                            Fmt(r.stats.Number("times.render_s"), "%.2f")};
            for (int ch = 0; ch < 3; ++ch) row.push_back(Fmt(c.channel[ch].meanTest, "%.5g"));
            for (int ch = 0; ch < 3; ++ch) row.push_back(Fmt(c.channel[ch].meanReference, "%.5g"));
            row.insert(row.end(),
                       {Fmt(100 * (c.combined.biasRatio - 1), "%.2f"),
                        Fmt(100 * (MaskedMean(test, surfaces) / refSurfaceMean - 1), "%.2f"),
                        Fmt(c.combined.relMse, "%.4g"), Fmt(c.combined.rmse, "%.4g"),
                        Fmt(c.combined.psnr, "%.2f")});
            t.AddRow(row);
            std::fprintf(stderr, "cornell: %s done in %.1f s\n", mode.c_str(), r.wallSeconds);
        }
    } catch (...) {
        RemoveTree(scratch);
        throw;
    }
    RemoveTree(scratch);
    t.WriteCsv(out + "/cornell.csv");
    std::printf(
        "\n== Cornell box against Tungsten (radiance, no scale factor; surfaces: without the "
        "emitter and its edge pixels: %.1f%% of the image kept) ==\n%s",
        100.0 * std::count(surfaces.begin(), surfaces.end(), 1) / surfaces.size(),
        t.Format().c_str());
    std::printf("-> %s/cornell.csv and previews\n", out.c_str());
    return 0;
}

}  // namespace mg::bench
