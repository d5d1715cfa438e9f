// mg-bench sweep: speed against error (ALGORITHM.md §5). A cached path-traced reference, then
// gather mode x M x photon count x initial radius, each image compared with the reference
// (mg_compare), a CSV, gnuplot plots, and equal-time / equal-error ratios of footprint against
// the other modes.
#include <cmath>
#include <cstdio>
#include <map>

#include "formats/common/content_hash.h"
#include "formats/image/image.h"
#include "stages/core/cli.h"
#include "stages/core/stats.h"
#include "stages/run/pipeline.h"
#include "stages/scene/scene.h"
#include "tools/bench/bench_util.h"
#include "tools/bench/benches.h"
#include "tools/bench/curve_compare.h"
#include "tools/bench/maps.h"
#include "tools/bench/reference.h"
#include "tools/compare/image_metrics.h"

namespace mg::bench {

namespace {

const char kHelp[] =
    "usage: mg-bench sweep [options]\n"
    "  --scene S           scene (default: the bundled scenes/room-spot.gltf)\n"
    "  --photons LIST      photon counts (default 2e5,1e6)\n"
    "  --radii LIST        initial radius r0 as a fraction of the scene diagonal (default\n"
    "                      0.03,0.06: about the paper's 0.05 and 0.1 in a unit room)\n"
    "  --radii-scene LIST  r0 in scene units instead (the bundled rooms are 1 unit wide:\n"
    "                      0.05,0.1 are the paper's radii)\n"
    "  --samples LIST      gather samples M (default 50,100,200,400,800,1800)\n"
    "  --modes LIST        of footprint, atlas, nearest, photons (default all four)\n"
    "  --formulas LIST     footprint formulas for footprint mode (default solid-angle,paper)\n"
    "  --height H          image height (default 48)\n"
    "  --ref-samples M     reference: --gather path with M gather samples (default 8192)\n"
    "  --ref-cache DIR     where the reference and its JSON key live (default OUT/reference)\n"
    "  --seed S            render seed, the reference's too (default 1)\n"
    "  --quick             CI smoke run: 2e4 photons, r0 0.03, M 50,200, height 12,\n"
    "                      reference M 256\n"
    "  --threads T         threads per stage (default: all cores)\n"
    "  --out DIR           sweep.csv, sweep_ratios.csv, *.png (default mg-bench-out)\n"
    "  --verbose           echo each stage's command line\n";

// total_s = emit_s + layers_s + render_wall_s (layers_s is 0 for photons mode, which reads the
// photon file); render_s is the renderer's own render time, without scene load and file I/O.
const char *const kSweepColumns[] = {"mode",     "photons",       "radius", "M",        "footprint",
                                     "render_s", "render_wall_s", "emit_s", "layers_s", "total_s",
                                     "rmse",     "relmse",        "bias"};

struct Variant {
    std::string mode, formula;  // formula "none" where the mode has no footprint
    std::string Name() const { return formula == "none" ? mode : mode + "/" + formula; }
};

struct Sample {
    uint64_t photons;
    double radius;
    Variant variant;
    int samples;
    double renderS, totalS, rmse, relMse, bias;
};

// r0 of one sweep configuration: a fraction of the diagonal or scene units.
double RadiusOf(double value, bool sceneUnits, double diagonal) {
    return sceneUnits ? value : value * diagonal;
}

std::vector<std::string> SplitList(const std::string &text) {
    std::vector<std::string> out;
    size_t s = 0;
    while (s <= text.size()) {
        size_t c = text.find(',', s);
        out.push_back(text.substr(s, c == std::string::npos ? std::string::npos : c - s));
        if (c == std::string::npos) break;
        s = c + 1;
    }
    return out;
}

std::string DatName(const std::string &s) {
    std::string o;
    for (char c : s) o += std::isalnum((unsigned char)c) ? c : '_';
    return o;
}

}  // namespace

int SweepBench(int argc, char **argv) {
    std::string scene, out = "mg-bench-out", photonsList = "2e5,1e6", radiiList = "0.03,0.06",
                       samplesList = "50,100,200,400,800,1800",
                       modesList = "footprint,atlas,nearest,photons",
                       formulasList = "solid-angle,paper", refCache, radiiScene;
    int height = 48, refSamples = 8192, threads = 0;
    uint64_t seed = 1;
    bool quick = false, verbose = false;
    ArgParser args("mg-bench sweep", kHelp);
    args.AddOption("--scene", &scene);
    args.AddOption("--photons", &photonsList);
    args.AddOption("--radii", &radiiList);
    args.AddOption("--radii-scene", &radiiScene);
    args.AddOption("--samples", &samplesList);
    args.AddOption("--modes", &modesList);
    args.AddOption("--formulas", &formulasList);
    args.AddOption("--height", &height);
    args.AddOption("--ref-samples", &refSamples);
    args.AddOption("--ref-cache", &refCache);
    args.AddOption("--seed", &seed);
    args.AddFlag("--quick", &quick);
    args.AddOption("--threads", &threads);
    args.AddOption("--out", &out);
    args.AddFlag("--verbose", &verbose);
    if (!args.Parse(argc, argv)) return 0;
    if (quick) {
        for (const char *o :
             {"--photons", "--radii", "--radii-scene", "--samples", "--height", "--ref-samples"})
            if (args.Given(o))
                throw UsageError(std::string(o) + " cannot be combined with --quick");
        photonsList = "2e4", radiiList = "0.03", samplesList = "50,200";
        height = 12, refSamples = 256;
    }
    if (height < 1 || refSamples < 1 || threads < 0)
        throw UsageError("a count option is out of range (see --help)");
    const std::vector<uint64_t> photonCounts = ParseCounts(photonsList, "--photons"),
                                ms = ParseCounts(samplesList, "--samples");
    if (args.Given("--radii") && args.Given("--radii-scene"))
        throw UsageError("give --radii or --radii-scene, not both");
    const bool sceneUnits = !radiiScene.empty();
    const std::vector<double> radii =
        sceneUnits ? ParseNumbers(radiiScene, "--radii-scene") : ParseNumbers(radiiList, "--radii");
    std::vector<Variant> variants;
    for (const std::string &m : SplitList(modesList)) {
        if (m == "footprint") {
            for (const std::string &f : SplitList(formulasList)) {
                if (f != "solid-angle" && f != "paper")
                    throw UsageError("--formulas takes solid-angle, paper");
                variants.push_back({m, f});
            }
        } else if (m == "atlas") {
            variants.push_back({m, "solid-angle"});
        } else if (m == "nearest" || m == "photons") {
            variants.push_back({m, "none"});
        } else {
            throw UsageError("--modes takes footprint, atlas, nearest, photons");
        }
    }
    StageRunner runner(ExecutableDir(), threads, verbose);
    if (scene.empty()) scene = DefaultScene(runner.binDir());
    if (refCache.empty()) refCache = out + "/reference";
    MakeDirs(out);

    LoadOptions loadQuiet;
    loadQuiet.quiet = true;
    const Scene sc = LoadScene(scene, loadQuiet);
    const std::string sceneHash = HashToHex(sc.contentHash);
    const double diagonal = sc.Diagonal();
    std::printf("mg-bench sweep: %s (hash %s, diagonal %.4g), height %d, threads %d\n",
                scene.c_str(), sceneHash.c_str(), diagonal, height, threads);
    const std::string refPath =
        CachedReference(runner, scene, sceneHash, refSamples, height, seed, refCache);
    const Image reference = ReadExr(refPath);

    const std::string scratch = MakeScratchDir("mg-bench-sweep");
    MapCache maps(runner, scene, scratch);
    std::vector<Sample> samples;
    Table csv(std::vector<std::string>(std::begin(kSweepColumns), std::end(kSweepColumns)));
    try {
        for (uint64_t n : photonCounts)
            for (double fraction : radii) {
                const double r0 = RadiusOf(fraction, sceneUnits, diagonal);
                const PreparedMaps &m = maps.Get(n, r0);
                for (const Variant &v : variants)
                    for (uint64_t M : ms) {
                        std::vector<std::string> extra = {"--seed", std::to_string(seed)};
                        if (v.formula != "none")
                            extra.insert(extra.end(), {"--footprint", v.formula});
                        char rbuf[32];
                        std::snprintf(rbuf, sizeof rbuf, "%.9g", r0);
                        if (v.mode == "photons") extra.insert(extra.end(), {"--knn-radius", rbuf});
                        const std::string exr = scratch + "/" + DatName(v.Name()) + ".exr";
                        StageRun r =
                            RenderWith(runner, scene, v.mode, int(M), height, &m, exr, extra);
                        CompareResult c = CompareImages(ReadExr(exr), reference);
                        const double layersS = v.mode == "photons" ? 0 : m.chain.wallSeconds;
                        double total = m.emit.wallSeconds + r.wallSeconds + layersS;
                        Sample s{n,
                                 r0,
                                 v,
                                 int(M),
                                 r.stats.Number("times.render_s"),
                                 total,
                                 c.combined.rmse,
                                 c.combined.relMse,
                                 c.combined.biasRatio - 1};
                        samples.push_back(s);
                        csv.AddRow({v.mode, std::to_string(n), Fmt(r0, "%.6g"), std::to_string(M),
                                    v.formula, Fmt(s.renderS, "%.4f"), Fmt(r.wallSeconds, "%.4f"),
                                    Fmt(m.emit.wallSeconds, "%.4f"), Fmt(layersS, "%.4f"),
                                    Fmt(s.totalS, "%.4f"), Fmt(s.rmse, "%.6g"),
                                    Fmt(s.relMse, "%.6g"), Fmt(s.bias, "%.6g")});
                        std::fprintf(
                            stderr, "sweep: %-22s N=%s r0=%.4g M=%-5llu render %.3fs relMSE %.4g\n",
                            v.Name().c_str(), CountLabel(n).c_str(), r0, (unsigned long long)M,
                            s.renderS, s.relMse);
                    }
            }
    } catch (...) {
        RemoveTree(scratch);
        throw;
    }
    RemoveTree(scratch);
    csv.WriteCsv(out + "/sweep.csv");
    std::printf("\n== sweep (error against the reference) ==\n%s", csv.Format().c_str());

    // Equal-time and equal-error ratios of footprint/solid-angle against every other variant.
    auto curve = [&](uint64_t n, double r0, const std::string &name, bool total) {
        Curve c;
        for (const Sample &s : samples)
            if (s.photons == n && s.radius == r0 && s.variant.Name() == name)
                c.push_back({total ? s.totalS : s.renderS, s.relMse});
        return c;
    };
    Table ratios({"photons", "radius", "time", "footprint vs", "equal_time_relmse_ratio", "at_s",
                  "equal_error_time_ratio", "at_relmse"});
    const std::string base = "footprint/solid-angle";
    for (uint64_t n : photonCounts)
        for (double fraction : radii)
            for (bool total : {true, false})
                for (const Variant &v : variants) {
                    if (v.Name() == base) continue;
                    const double r0 = RadiusOf(fraction, sceneUnits, diagonal);
                    Curve a = curve(n, r0, base, total), b = curve(n, r0, v.Name(), total);
                    if (a.empty()) continue;
                    auto et = EqualTimeErrorRatio(a, b);
                    auto ee = EqualErrorTimeRatio(a, b);
                    ratios.AddRow({CountLabel(n), Fmt(r0, "%.4g"), total ? "total" : "render",
                                   v.Name(), et ? Fmt(et->ratio, "%.3f") : "no overlap",
                                   et ? Fmt(et->at, "%.3g") : "-",
                                   ee ? Fmt(ee->ratio, "%.3f") : "no overlap",
                                   ee ? Fmt(ee->at, "%.3g") : "-"});
                }
    ratios.WriteCsv(out + "/sweep_ratios.csv");
    std::printf(
        "\n== footprint/solid-angle against each variant (ratio > 1: footprint better; "
        "log-log interpolation at the middle of the overlap) ==\n%s",
        ratios.Format().c_str());

    // The two initial-differential formulas side by side at equal M (same rays, same layers:
    // only the footprint size differs, so the render times are nearly equal too).
    Table formulas({"photons", "radius", "M", "relmse_solid_angle", "relmse_paper",
                    "paper/solid-angle", "render_s_solid_angle", "render_s_paper"});
    for (const Sample &a : samples) {
        if (a.variant.Name() != base) continue;
        for (const Sample &b : samples)
            if (b.variant.Name() == "footprint/paper" && b.photons == a.photons &&
                b.radius == a.radius && b.samples == a.samples)
                formulas.AddRow({CountLabel(a.photons), Fmt(a.radius, "%.4g"),
                                 std::to_string(a.samples), Fmt(a.relMse, "%.4g"),
                                 Fmt(b.relMse, "%.4g"), Fmt(b.relMse / a.relMse, "%.3f"),
                                 Fmt(a.renderS, "%.3f"), Fmt(b.renderS, "%.3f")});
    }
    if (formulas.rows()) {
        formulas.WriteCsv(out + "/sweep_formulas.csv");
        std::printf(
            "\n== --footprint paper against solid-angle (ratio > 1: solid-angle has the lower "
            "error) ==\n%s",
            formulas.Format().c_str());
    }

    // Plots for the largest photon count and the first radius: one curve per variant.
    const uint64_t plotN = *std::max_element(photonCounts.begin(), photonCounts.end());
    const double plotR = RadiusOf(radii[0], sceneUnits, diagonal);
    std::string dat, byTime, byRender, byM;
    int index = 0;
    for (const Variant &v : variants) {
        for (const Sample &s : samples)
            if (s.photons == plotN && s.radius == plotR && s.variant.Name() == v.Name())
                dat += std::to_string(s.samples) + " " + Fmt(s.totalS, "%.6g") + " " +
                       Fmt(s.renderS, "%.6g") + " " + Fmt(s.relMse, "%.6g") + "\n";
        dat += "\n\n";
        const std::string item = "'" + out + "/sweep_curves.dat' index " + std::to_string(index++);
        byTime += std::string(byTime.empty() ? "plot " : ", ") + item +
                  " using 2:4 with linespoints title '" + v.Name() + "'";
        byRender += std::string(byRender.empty() ? "plot " : ", ") + item +
                    " using 3:4 with linespoints title '" + v.Name() + "'";
        byM += std::string(byM.empty() ? "plot " : ", ") + item +
               " using 1:4 with linespoints title '" + v.Name() + "'";
    }
    WriteTextFile(out + "/sweep_curves.dat", dat);
    const std::string title =
        "set title '" + CountLabel(plotN) + " photons, r0 = " + Fmt(plotR, "%.3g") + ", height " +
        std::to_string(height) + " (one noisy run)'\nset logscale xy\nset grid\nset key outside\n";
    RunGnuplot(out + "/sweep_error_vs_time.gp", out + "/sweep_error_vs_time.png",
               title +
                   "set xlabel 'total time (emit + layers + render), s'\n"
                   "set ylabel 'relative MSE'\n" +
                   byTime + "\n");
    RunGnuplot(out + "/sweep_error_vs_render_time.gp", out + "/sweep_error_vs_render_time.png",
               title +
                   "set xlabel 'render time (the renderer loop, without load and I/O), s'\n"
                   "set ylabel 'relative MSE'\n" +
                   byRender + "\n");
    RunGnuplot(out + "/sweep_error_vs_M.gp", out + "/sweep_error_vs_M.png",
               title + "set xlabel 'gather samples M'\nset ylabel 'relative MSE'\n" + byM + "\n");
    std::printf(
        "-> %s/sweep.csv, sweep_ratios.csv, sweep_formulas.csv, sweep_error_vs_time.png, "
        "sweep_error_vs_render_time.png, sweep_error_vs_M.png\n",
        out.c_str());
    return 0;
}

}  // namespace mg::bench
