// mg-bench equal-time: error against CPU time, the pipeline (mg-run: emit + layers + render)
// against plain path tracing (mg-render --gather path, one path per camera sample), on one
// scene against its cached two-half path reference (seeds 1 and 2; these renders use seed 3).
// CPU time is the user + system time of each run's processes (children of mg-bench), so the
// other load of a shared machine does not count. relMSE has the reference's own share
// removed. At each --budgets time, each series' relMSE is interpolated on a log-log scale
// (path beyond its last point extrapolated as 1/time) and the ratio printed.
#include <algorithm>
#include <cmath>
#include <cstdio>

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
    "usage: mg-bench equal-time [options]\n"
    "  --scene NAME       one of mg-bench bias's scenes (default living-room)\n"
    "  --path-spp LIST    path mode's samples per pixel (default 16,64,256,1024)\n"
    "  --configs LIST     mg-run configurations PHOTONS:SPP:M (default\n"
    "                     1e5:4:16,3e5:8:16,1e6:16:16,3e6:16:32)\n"
    "  --run-args \"...\"   extra mg-run options\n"
    "  --budgets LIST     CPU seconds to compare at (default 30,120)\n"
    "  --ref-spp S, --ref-samples M, --ref-cache DIR, --shared DIR: as mg-bench bias\n"
    "  --threads T, --out DIR (equal-time-<scene>.csv and .png), --verbose\n";

struct Point {
    std::string series, label;
    double cpu = 0, relMse = 0, bias = 0;
};

// relMSE at `t` on the log-log line through the series' points (sorted by time); beyond the
// last point, extrapolated as 1/time when `inverseTime` (unbiased noise), else held.
double At(std::vector<Point> pts, double t, bool inverseTime) {
    std::sort(pts.begin(), pts.end(), [](auto &a, auto &b) { return a.cpu < b.cpu; });
    if (pts.empty()) return NAN;
    if (t <= pts.front().cpu) return pts.front().relMse * (inverseTime ? pts.front().cpu / t : 1);
    if (t >= pts.back().cpu) return pts.back().relMse * (inverseTime ? pts.back().cpu / t : 1);
    for (size_t i = 1; i < pts.size(); ++i)
        if (t <= pts[i].cpu) {
            const double u = std::log(t / pts[i - 1].cpu) / std::log(pts[i].cpu / pts[i - 1].cpu);
            return std::exp((1 - u) * std::log(pts[i - 1].relMse) + u * std::log(pts[i].relMse));
        }
    return NAN;
}

}  // namespace

int EqualTimeBench(int argc, char **argv) {
    std::string sceneName = "living-room", pathText = "16,64,256,1024",
                configsText = "1e5:4:16,3e5:8:16,1e6:16:16,3e6:16:32", runArgs,
                budgetsText = "30,120",
                refCache = std::string(MG_BENCH_SOURCE_DIR) + "/docs/bench/reference",
                shared = std::string(MG_BENCH_SOURCE_DIR) + "/../shared/scenes",
                out = "mg-bench-out";
    int refSpp = 64, refSamples = 128, threads = 0;
    bool verbose = false;
    ArgParser args("mg-bench equal-time", kHelp);
    args.AddOption("--scene", &sceneName);
    args.AddOption("--path-spp", &pathText);
    args.AddOption("--configs", &configsText);
    args.AddOption("--run-args", &runArgs);
    args.AddOption("--budgets", &budgetsText);
    args.AddOption("--ref-spp", &refSpp);
    args.AddOption("--ref-samples", &refSamples);
    args.AddOption("--ref-cache", &refCache);
    args.AddOption("--shared", &shared);
    args.AddOption("--threads", &threads);
    args.AddOption("--out", &out);
    args.AddFlag("--verbose", &verbose);
    if (!args.Parse(argc, argv)) return 0;
    if (refSpp < 1 || refSamples < 1) throw UsageError("--ref-spp and --ref-samples must be >= 1");
    if (threads < 0) throw UsageError("--threads must be 0 (all cores) or more");
    const std::vector<BiasScene> found = SelectScenes(shared, {sceneName});
    if (found.empty()) return 0;  // absent: said so
    const BiasScene &s = found.front();
    const std::vector<double> budgets = ParseNumbers(budgetsText, "--budgets");
    const std::vector<std::string> extra = SplitWords(runArgs);
    StageRunner runner(ExecutableDir(), threads, verbose);
    const TwoHalfReference ref = PathReference(runner, s, refSpp, refSamples, refCache);
    const std::vector<std::string> size = {"--width", std::to_string(s.width), "--height",
                                           std::to_string(s.height), "--seed", "3"};
    std::vector<std::string> threadArgs;
    if (threads > 0) threadArgs = {"--threads", std::to_string(threads)};
    MakeDirs(out);
    const std::string scratch = MakeScratchDir("mg-bench-equal-time");
    std::vector<Point> points;
    auto measure = [&](const std::string &series, const std::string &label,
                       std::vector<std::string> cmd, const std::string &exr) {
        cmd.insert(cmd.end(), size.begin(), size.end());
        cmd.insert(cmd.end(), threadArgs.begin(), threadArgs.end());
        const double cpu0 = ChildrenCpuSeconds();
        RunStage(cmd, verbose);
        Point p{series, label, ChildrenCpuSeconds() - cpu0};
        const Image image = ReadExr(exr);
        const CompareResult c = CompareImages(image, ref.mean);
        p.relMse = RelMseBeyondReference(image, ref, c.epsilon);
        p.bias = 100 * (c.combined.biasRatio - 1);
        std::fprintf(stderr, "equal-time: %s %s: %.1f CPU-s, relMSE %.3g\n", series.c_str(),
                     label.c_str(), p.cpu, p.relMse);
        points.push_back(p);
    };
    try {
        for (const std::string &spp : SplitList(pathText)) {
            const std::string exr = scratch + "/path-" + spp + ".exr";
            measure("path", "spp " + spp,
                    {runner.binDir() + "/mg-render", s.path, "-o", exr, "--gather", "path",
                     "--spp", spp, "--fg-samples", "1", "--quiet"},
                    exr);
        }
        for (const std::string &config : SplitList(configsText)) {
            const size_t a = config.find(':'), b = config.find(':', a + 1);
            if (a == std::string::npos || b == std::string::npos)
                throw UsageError("--configs takes PHOTONS:SPP:M, not '" + config + "'");
            const std::string dir = scratch + "/run-" + std::to_string(points.size());
            std::vector<std::string> cmd = {runner.binDir() + "/mg-run", s.path, "-o", dir,
                                            "--photons", config.substr(0, a), "--spp",
                                            config.substr(a + 1, b - a - 1), "--fg-samples",
                                            config.substr(b + 1), "--quiet"};
            cmd.insert(cmd.end(), extra.begin(), extra.end());
            measure("mg-run", config, cmd, dir + "/image.exr");
            RemoveTree(dir);
        }
    } catch (...) {
        RemoveTree(scratch);
        throw;
    }
    RemoveTree(scratch);
    Table t({"series", "config", "cpu_s", "relmse", "mean/ref_-1_%"});
    for (const Point &p : points)
        t.AddRow({p.series, p.label, Fmt(p.cpu, "%.1f"), Fmt(p.relMse, "%.3g"),
                  Fmt(p.bias, "%+.2f")});
    const std::string stem = out + "/equal-time-" + s.name;
    t.WriteCsv(stem + ".csv");
    std::printf("\n== %s %dx%d: relMSE against CPU time (reference share removed) ==\n%s",
                s.name.c_str(), s.width, s.height, t.Format().c_str());
    std::vector<Point> path, run;
    for (const Point &p : points) (p.series == "path" ? path : run).push_back(p);
    Table eq({"cpu_s", "path_relmse", "mg-run_relmse", "path/mg-run"});
    for (double b : budgets) {
        const double pr = At(path, b, true), rr = At(run, b, false);
        eq.AddRow({Fmt(b, "%.0f"), Fmt(pr, "%.3g"), Fmt(rr, "%.3g"), Fmt(pr / rr, "%.2f")});
    }
    std::printf("\n== at equal CPU time (log-log interpolation) ==\n%s", eq.Format().c_str());
    std::string data;
    for (const std::vector<Point> *series : {&path, &run}) {
        for (const Point &p : *series) data += Fmt(p.cpu, "%.3f") + " " + Fmt(p.relMse, "%.5g") + "\n";
        data += "e\n";
    }
    RunGnuplot(stem + ".gp", stem + ".png",
               "set title '" + s.name + ": error against CPU time'\nset logscale xy\n"
               "set xlabel 'CPU seconds (emit + layers + render)'\nset ylabel 'relative MSE'\n"
               "set key top right\n"
               "plot '-' using 1:2 with linespoints title 'path mode', "
               "'-' using 1:2 with linespoints title 'mg-run (photons:spp:M)'\n" + data);
    std::printf("-> %s.csv, %s.png\n", stem.c_str(), stem.c_str());
    return 0;
}

}  // namespace mg::bench
