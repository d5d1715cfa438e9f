// mg-bench cycles: what a user of Blender's Cycles gets from mg-run, at equal time. For each
// scene, in one run on one machine: mg-run with its defaults (only --height set; timed whole:
// emit + layers + render), then Cycles (Blender on the CPU, tools/bench/cycles/render_cycles.py,
// the glTF imported with matching light units, Lambertian materials, one-sided emission and a
// box filter) at several samples per pixel, both against one reference: the cached two-half
// path reference of mg-bench bias (or, --reference tungsten, Tungsten's render of the Cornell
// box, whose mean is printed either way). Cycles' time is its render alone (bpy.ops.render.render; CPU
// from the Blender process's rusage over that call), Blender's start-up and import reported
// apart. mg-run's CPU time is the rusage of its processes. The ratio is Cycles' error x time
// at mg-run's CPU time (log-log interpolation between Cycles' rows, 1/time beyond them) over
// mg-run's, and the best Cycles row's error x time over mg-run's.
// Without blender on PATH (or --blender) it says so and exits 0.
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <stdexcept>

#include "formats/image/image.h"
#include "stages/core/cli.h"
#include "stages/run/pipeline.h"
#include "tools/bench/bench_util.h"
#include "tools/bench/benches.h"
#include "tools/bench/bias_common.h"
#include "tools/compare/image_metrics.h"

namespace mg::bench {

namespace {

const char kHelp[] =
    "usage: mg-bench cycles [options]\n"
    "  --scenes LIST      of cornell-box, cornell-box-spot, living-room, modern-hall (default:\n"
    "                     all four that are present; any mg-bench bias scene is accepted)\n"
    "  --height H         image height of both renderers; the width follows the scene's\n"
    "                     aspect (default 0: 256 for cornell-box, against Tungsten's reference;\n"
    "                     mg-bench bias's size for the others, whose path references are cached)\n"
    "  --cycles-spp LIST  Cycles' samples per pixel (default 16,64,256,1024)\n"
    "  --run-args \"...\"   extra mg-run options (default none: mg-run's defaults)\n"
    "  --reference R      path: the cached two-half path reference of mg-bench bias (default);\n"
    "                     tungsten: reference-tungsten.exr beside the scene where present and\n"
    "                     the height divides it (its emitter's edge pixels differ from the glTF's:\n"
    "                     a relMSE floor near 1e-3). Tungsten's mean is printed either way.\n"
    "  --ref-spp S, --ref-samples M  each path reference half: S x M paths a pixel (64 x 128)\n"
    "  --ref-cache DIR    cached path references (default docs/bench/reference)\n"
    "  --shared DIR       where the living room and modern hall are (default ../shared/scenes)\n"
    "  --blender PATH     Blender (default: blender on PATH; absent: skipped, exit 0)\n"
    "  --script PATH      the Blender script (default tools/bench/cycles/render_cycles.py)\n"
    "  --seed S           Cycles' seed (default 1)\n"
    "  --max-mean-diff P  exit 1 when Cycles' mean at its highest spp differs from the\n"
    "                     reference's by more than P % on any scene (default 0: never)\n"
    "  --threads T        threads of both renderers (default: all cores)\n"
    "  --out DIR          cycles.csv, cycles-<scene>.png (mg-run | Cycles at the nearest\n"
    "                     equal time | reference) (default mg-bench-out)\n"
    "  --verbose          echo each command line\n";

struct Row {
    std::string renderer, settings;
    double cpu = 0, wall = 0, relMse = 0, bias = 0;
    double excluded = 0;  // Cycles: the Blender process's start-up and import, not counted
    Image image;
};

// Cycles' relMSE at CPU time t on the log-log line through its rows; beyond them, as 1/time
// (Cycles is unbiased: its error is noise).
double CyclesRelMseAt(std::vector<Row> rows, double t) {
    std::sort(rows.begin(), rows.end(), [](const Row &a, const Row &b) { return a.cpu < b.cpu; });
    if (rows.empty()) return NAN;
    if (t <= rows.front().cpu) return rows.front().relMse * rows.front().cpu / t;
    if (t >= rows.back().cpu) return rows.back().relMse * rows.back().cpu / t;
    for (size_t i = 1; i < rows.size(); ++i)
        if (t <= rows[i].cpu) {
            const double u = std::log(t / rows[i - 1].cpu) / std::log(rows[i].cpu / rows[i - 1].cpu);
            return std::exp((1 - u) * std::log(rows[i - 1].relMse) + u * std::log(rows[i].relMse));
        }
    return NAN;
}

// An executable named `name` on PATH, or "" (a name with a slash is taken as it is).
std::string FindExecutable(const std::string &name) {
    if (name.find('/') != std::string::npos) return access(name.c_str(), X_OK) == 0 ? name : "";
    const char *path = std::getenv("PATH");
    std::string p = path ? path : "";
    for (size_t s = 0; s <= p.size();) {
        size_t c = p.find(':', s);
        if (c == std::string::npos) c = p.size();
        const std::string candidate = (c > s ? p.substr(s, c - s) : ".") + "/" + name;
        if (access(candidate.c_str(), X_OK) == 0) return candidate;
        s = c + 1;
    }
    return "";
}

// Runs argv with its output in `log` (printed when it fails); returns the wall seconds.
double RunLogged(const std::vector<std::string> &argv, const std::string &log, bool verbose) {
    std::vector<std::string> cmd = {"/bin/sh", "-c", "log=$1; shift; exec \"$@\" >\"$log\" 2>&1",
                                    "sh", log};
    cmd.insert(cmd.end(), argv.begin(), argv.end());
    try {
        return RunStage(cmd, verbose);
    } catch (const std::exception &) {
        std::fprintf(stderr, "%s", ReadTextFile(log).c_str());
        throw;
    }
}

// The three images side by side, 4 px apart, at one exposure (the reference's).
void WriteSideBySide(const std::string &path, const std::vector<const Image *> &images) {
    const float exposure = AutoExposure(*images.back());
    const int gap = 4, h = images.front()->height;
    int w = 0;
    for (const Image *im : images) w += im->width + gap;
    w -= gap;
    std::vector<uint8_t> rgb(size_t(w) * h * 3, 255);
    int x0 = 0;
    for (const Image *im : images) {
        const std::vector<uint8_t> part = ToneMapSrgb(*im, exposure);
        for (int y = 0; y < std::min(h, im->height); ++y)
            std::copy_n(&part[size_t(y) * im->width * 3], size_t(im->width) * 3,
                        &rgb[(size_t(y) * w + x0) * 3]);
        x0 += im->width + gap;
    }
    WritePng(path, w, h, rgb);
}

}  // namespace

int CyclesBench(int argc, char **argv) {
    std::string scenesText, sppText = "16,64,256,1024", runArgs, referenceMode = "path",
                refCache = std::string(MG_BENCH_SOURCE_DIR) + "/docs/bench/reference",
                shared = std::string(MG_BENCH_SOURCE_DIR) + "/../shared/scenes",
                blender = "blender",
                script = std::string(MG_BENCH_SOURCE_DIR) + "/tools/bench/cycles/render_cycles.py",
                out = "mg-bench-out";
    int height = 0, refSpp = 64, refSamples = 128, threads = 0;
    uint64_t seed = 1;
    double maxMeanDiff = 0;
    bool verbose = false;
    ArgParser args("mg-bench cycles", kHelp);
    args.AddOption("--scenes", &scenesText);
    args.AddOption("--height", &height);
    args.AddOption("--cycles-spp", &sppText);
    args.AddOption("--run-args", &runArgs);
    args.AddOption("--reference", &referenceMode);
    args.AddOption("--ref-spp", &refSpp);
    args.AddOption("--ref-samples", &refSamples);
    args.AddOption("--ref-cache", &refCache);
    args.AddOption("--shared", &shared);
    args.AddOption("--blender", &blender);
    args.AddOption("--script", &script);
    args.AddOption("--seed", &seed);
    args.AddOption("--max-mean-diff", &maxMeanDiff);
    args.AddOption("--threads", &threads);
    args.AddOption("--out", &out);
    args.AddFlag("--verbose", &verbose);
    if (!args.Parse(argc, argv)) return 0;
    RequireInRange("--height", height, 0, 16384);
    RequireInRange("--ref-spp", refSpp, 1, 1 << 20);
    RequireInRange("--ref-samples", refSamples, 1, 1 << 20);
    RequireInRange("--threads", threads, 0, 4096);
    RequireInRange("--max-mean-diff", maxMeanDiff, 0, 1e9);
    if (referenceMode != "tungsten" && referenceMode != "path")
        throw UsageError("--reference takes path or tungsten, not '" + referenceMode + "'");
    const std::vector<double> spps = ParseNumbers(sppText, "--cycles-spp");
    for (double s : spps)
        if (s < 1 || s != std::floor(s) || s > 1 << 24)
            throw UsageError("--cycles-spp takes whole numbers from 1 to 16777216");
    std::vector<std::string> names = SplitList(scenesText);
    if (names.empty()) names = {"cornell-box", "cornell-box-spot", "living-room", "modern-hall"};
    const std::vector<std::string> extra = SplitWords(runArgs);

    const std::string blenderPath = FindExecutable(blender);
    if (blenderPath.empty()) {
        std::printf("mg-bench cycles: skipped: %s is not an executable on PATH (install Blender, "
                    "e.g. apt-get install blender python3-numpy, or pass --blender PATH)\n",
                    blender.c_str());
        return 0;
    }
    if (!FileExists(script)) throw UsageError("--script " + script + ": no such file");
    const std::vector<BiasScene> scenes = SelectScenes(shared, names);
    StageRunner runner(ExecutableDir(), threads, verbose);
    MakeDirs(out);
    const std::string scratch = MakeScratchDir("mg-bench-cycles");
    Table t({"scene", "size", "renderer", "settings", "cpu_s", "wall_s", "excluded_s", "relmse",
             "mean/ref_-1_%", "relmse_x_cpu_s"});
    Table ratios({"scene", "reference", "mg-run_cpu_s", "mg-run_relmse", "cycles_relmse_at_mg-run_cpu",
                  "ratio_at_equal_time", "best_cycles_row", "ratio_best_row",
                  "cycles_top_mean/ref_-1_%"});
    bool disagrees = false;
    try {
        for (BiasScene s : scenes) {
            const int h = height > 0 ? height : (s.name == "cornell-box" ? 256 : s.height);
            // mg-run with only --height: the width is what it makes of the camera's aspect.
            const std::string runDir = scratch + "/" + s.name + "-mg-run";
            std::vector<std::string> run = {runner.binDir() + "/mg-run", s.path, "-o", runDir,
                                            "--height", std::to_string(h), "--quiet"};
            run.insert(run.end(), extra.begin(), extra.end());
            if (threads > 0) run.insert(run.end(), {"--threads", std::to_string(threads)});
            std::vector<Row> rows;
            double cpu0 = ChildrenCpuSeconds();
            Row mg;
            mg.renderer = "mg-run";
            mg.settings = "defaults" + (runArgs.empty() ? std::string() : " " + runArgs);
            mg.wall = RunLogged(run, runDir + ".log", verbose);
            mg.cpu = ChildrenCpuSeconds() - cpu0;
            mg.image = ReadExr(runDir + "/image.exr");
            const JsonValue summary = ReadJsonFile(runDir + "/summary.json");
            mg.settings += " (emit " + Fmt(summary.Number("times.emit_s"), "%.1f") + " + layers " +
                           Fmt(summary.Number("times.layers_s"), "%.1f") + " + render " +
                           Fmt(summary.Number("times.render_s"), "%.1f") + " s wall)";
            RemoveTree(runDir);
            s.width = mg.image.width;
            s.height = mg.image.height;
            std::fprintf(stderr, "cycles: %s mg-run %dx%d: %.1f CPU-s\n", s.name.c_str(), s.width,
                         s.height, mg.cpu);
            rows.push_back(std::move(mg));

            // Cycles: one Blender process, every spp timed on its own.
            const std::string prefix = scratch + "/" + s.name + "-cycles",
                              log = prefix + ".log";
            std::vector<std::string> cmd = {blenderPath, "-b", "--factory-startup",
                                            "--python-exit-code", "1", "--python", script, "--",
                                            "--scene", s.path, "--width",
                                            std::to_string(s.width), "--height",
                                            std::to_string(s.height), "--spp", sppText,
                                            "--out-prefix", prefix, "--threads",
                                            std::to_string(threads), "--seed",
                                            std::to_string(seed)};
            cpu0 = ChildrenCpuSeconds();
            const double blenderWall = RunLogged(cmd, log, verbose);
            const double blenderCpu = ChildrenCpuSeconds() - cpu0;
            const JsonValue info = ReadJsonFile(prefix + ".json");
            const JsonValue *found = info.Find("renders");
            if (!found || found->kind != JsonValue::kArray || found->array.empty())
                throw std::runtime_error(prefix + ".json: no renders");
            const std::vector<JsonValue> &renders = found->array;
            double renderWall = 0, renderCpu = 0;
            for (size_t i = 0; i < renders.size(); ++i) {
                renderWall += renders[i].Number("render_s");
                renderCpu += renders[i].Number("render_cpu_s");
            }
            for (size_t i = 0; i < renders.size(); ++i) {
                const JsonValue &r = renders[i];
                Row c;
                c.renderer = "cycles";
                c.settings = Fmt(r.Number("spp"), "%.0f") + " spp";
                c.cpu = r.Number("render_cpu_s");
                c.wall = r.Number("render_s");
                // Start-up, import and writing: once per process, shared out per render.
                c.excluded = (blenderCpu - renderCpu) / double(renders.size());
                c.image = ReadExr(r.String("exr"));
                rows.push_back(std::move(c));
            }
            std::fprintf(stderr, "cycles: %s Blender: %.1f s wall, %.1f CPU-s (renders %.1f s, %.1f CPU-s)\n",
                         s.name.c_str(), blenderWall, blenderCpu, renderWall, renderCpu);

            // The reference.
            Image reference;
            double refShareEps = -1;  // < 0: no two halves, no share to remove
            TwoHalfReference halves;
            std::string refName = "path " + std::to_string(refSpp) + "x" +
                                  std::to_string(refSamples) + " x2";
            const size_t slash = s.path.rfind('/');
            const std::string tungsten = s.path.substr(0, slash + 1) + "reference-tungsten.exr";
            bool useTungsten = false;
            Image tungstenImage;  // box-filtered to the test size, when it divides
            // Tungsten's references are of the Cornell box and the hall (the spot variant has
            // none: the file beside it is the area light's).
            if ((s.name == "cornell-box" || s.name == "modern-hall") && FileExists(tungsten)) {
                Image full = ReadExr(tungsten);
                if (full.height % s.height == 0 && full.width % (full.height / s.height) == 0 &&
                    full.width / (full.height / s.height) == s.width)
                    tungstenImage = full.height == s.height
                                        ? std::move(full)
                                        : BoxDownsample(full, full.height / s.height);
            }
            if (referenceMode == "tungsten" && tungstenImage.width > 0) {
                reference = tungstenImage;
                useTungsten = true;
                refName = "Tungsten";
            }
            if (!useTungsten) {
                halves = PathReference(runner, s, refSpp, refSamples, refCache);
                reference = halves.mean;
                refShareEps = 0;
            }
            for (Row &r : rows) {
                const CompareResult c = CompareImages(r.image, reference);
                r.relMse = refShareEps >= 0 ? RelMseBeyondReference(r.image, halves, c.epsilon)
                                            : c.combined.relMse;
                r.bias = 100 * (c.combined.biasRatio - 1);
                const std::string size = std::to_string(s.width) + "x" + std::to_string(s.height);
                t.AddRow({s.name, size, r.renderer, r.settings, Fmt(r.cpu, "%.1f"),
                          Fmt(r.wall, "%.1f"), r.renderer == "cycles" ? Fmt(r.excluded, "%.1f") : "0",
                          Fmt(r.relMse, "%.3g"), Fmt(r.bias, "%+.2f"),
                          Fmt(r.relMse * r.cpu, "%.3g")});
            }
            const Row &m = rows.front();
            const std::vector<Row> cyc(rows.begin() + 1, rows.end());
            const double atEqual = CyclesRelMseAt(cyc, m.cpu);
            const Row *best = &cyc.front(), *nearest = &cyc.front(), *top = &cyc.front();
            for (const Row &c : cyc) {
                if (c.relMse * c.cpu < best->relMse * best->cpu) best = &c;
                if (std::abs(std::log(c.cpu / m.cpu)) < std::abs(std::log(nearest->cpu / m.cpu)))
                    nearest = &c;
                if (c.cpu > top->cpu) top = &c;
            }
            ratios.AddRow({s.name, refName, Fmt(m.cpu, "%.1f"), Fmt(m.relMse, "%.3g"),
                           Fmt(atEqual, "%.3g"), Fmt(atEqual / m.relMse, "%.2f"), best->settings,
                           Fmt(best->relMse * best->cpu / (m.relMse * m.cpu), "%.2f"),
                           Fmt(top->bias, "%+.2f")});
            if (tungstenImage.width > 0) {
                // An independent renderer's mean: the units check of both.
                const CompareResult cm = CompareImages(m.image, tungstenImage),
                                    ct = CompareImages(top->image, tungstenImage);
                std::printf("%s: mean against Tungsten's reference: mg-run %+.2f %%, Cycles %s "
                            "%+.2f %%\n", s.name.c_str(), 100 * (cm.combined.biasRatio - 1),
                            top->settings.c_str(), 100 * (ct.combined.biasRatio - 1));
            }
            if (std::abs(top->bias) > 2)
                std::printf("%s: Cycles at %s differs from the reference's mean by %+.2f %%: "
                            "check the conventions (tools/bench/cycles/README.md) before trusting "
                            "its row\n", s.name.c_str(), top->settings.c_str(), top->bias);
            if (maxMeanDiff > 0 && std::abs(top->bias) > maxMeanDiff) disagrees = true;
            WriteSideBySide(out + "/cycles-" + s.name + ".png",
                            {&m.image, &nearest->image, &reference});
            std::printf("%s: %s | Cycles %s | %s reference -> %s/cycles-%s.png\n", s.name.c_str(),
                        "mg-run", nearest->settings.c_str(), refName.c_str(), out.c_str(),
                        s.name.c_str());
        }
    } catch (...) {
        RemoveTree(scratch);
        throw;
    }
    RemoveTree(scratch);
    t.WriteCsv(out + "/cycles.csv");
    ratios.WriteCsv(out + "/cycles-ratios.csv");
    std::printf("\n== mg-run's defaults against Cycles (CPU-s: mg-run whole, Cycles its render "
                "alone; excluded_s: Blender's start-up and import per render, not counted; "
                "relMSE with a path reference's own share removed) ==\n%s",
                t.Format().c_str());
    std::printf("\n== Cycles' relMSE x CPU-s over mg-run's: at mg-run's CPU time (log-log "
                "interpolation, 1/time beyond Cycles' rows) and for Cycles' best row ==\n%s",
                ratios.Format().c_str());
    std::printf("-> %s/cycles.csv, %s/cycles-ratios.csv, %s/cycles-<scene>.png\n", out.c_str(),
                out.c_str(), out.c_str());
    if (disagrees) {
        std::printf("mg-bench cycles: Cycles' mean is more than %g %% from the reference's\n",
                    maxMeanDiff);
        return 1;
    }
    return 0;
}

}  // namespace mg::bench
