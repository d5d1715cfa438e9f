// mg-bench paper: the paper's benchmark (section 5) on a bundled room, with the error column
// the paper did not have. Total time excluding photon emission, as the paper counts it:
// footprint = every mg-layer call + the render process, photon final gathering = the render
// process (its kd-tree build included); error of each image against a cached path-traced
// reference. Either renders the table itself or picks its rows out of an existing sweep.csv
// (--from-sweep), so the full benchmark does not render them twice.
#include <cmath>
#include <cstdio>
#include <memory>
#include <sstream>

#include "formats/common/content_hash.h"
#include "formats/image/image.h"
#include "stages/core/cli.h"
#include "stages/run/pipeline.h"
#include "stages/scene/scene.h"
#include "tools/bench/bench_util.h"
#include "tools/bench/benches.h"
#include "tools/bench/maps.h"
#include "tools/bench/reference.h"
#include "tools/compare/image_metrics.h"

namespace mg::bench {

namespace {

const char kHelp[] =
    "usage: mg-bench paper [options]\n"
    "  --scene S          scene (default: the bundled scenes/room-area.gltf, one large light\n"
    "                     as in the paper's benchmark; the room is 1 unit wide)\n"
    "  --configs LIST     photons:r0 pairs, r0 in scene units (default the paper's tables:\n"
    "                     1e6:0.05,5e5:0.05,5e5:0.1)\n"
    "  --samples LIST     gather samples M (default 200,800,1800)\n"
    "  --height H         image height (default 48)\n"
    "  --ref-samples M    reference: --gather path with M gather samples (default 8192)\n"
    "  --ref-cache DIR    reference cache (default OUT/reference)\n"
    "  --seed S           render seed (default 1)\n"
    "  --estimate E       mg-layer's estimate for layer 0: area or paper (default: mg-layer's,\n"
    "                     area); the table is given for both in docs/RESULTS.md\n"
    "  --from-sweep CSV   take times and errors from a sweep.csv made with the same scene\n"
    "                     (mg-bench sweep --radii-scene ...) instead of rendering\n"
    "  --threads T        threads per stage (default: all cores)\n"
    "  --out DIR          paper.csv (default mg-bench-out)\n"
    "  --verbose          echo each stage's command line\n";

// The paper's three tables (section 5): normal final gathering, ray differentials, and its
// "difference" column as printed (only the first table's follows from its own times).
struct PaperRow {
    uint64_t photons;
    double radius;
    int samples;
    double normalS, differentialsS, differencePercent;
};
const PaperRow kPaper[] = {
    {1000000, 0.05, 200, 124.7, 113.9, 8.7},   {1000000, 0.05, 800, 476.3, 361.5, 24.1},
    {1000000, 0.05, 1800, 970.8, 759.4, 21.8}, {500000, 0.05, 200, 133.8, 107.0, 27.7},
    {500000, 0.05, 800, 488.6, 347.1, 31.1},   {500000, 0.05, 1800, 1056.6, 730.6, 31.6},
    {500000, 0.1, 200, 117.9, 103.3, 17.2},    {500000, 0.1, 800, 420.4, 353.2, 17.3},
    {500000, 0.1, 1800, 904.6, 775.4, 14.9},
};

const PaperRow *FindPaper(uint64_t n, double r0, int m) {
    for (const PaperRow &p : kPaper)
        if (p.photons == n && std::fabs(p.radius - r0) < 1e-9 && p.samples == m) return &p;
    return nullptr;
}

// One measured image: process wall times (s) and its error against the reference.
struct Measured {
    bool found = false;
    double emitS = 0, layersS = 0, renderWallS = 0, relMse = 0, bias = 0;
};

struct Config {
    uint64_t photons;
    double radius;
};

std::vector<Config> ParseConfigs(const std::string &text) {
    std::vector<Config> out;
    std::stringstream ss(text);
    std::string item;
    while (std::getline(ss, item, ',')) {
        size_t colon = item.find(':');
        if (colon == std::string::npos)
            throw UsageError("--configs: '" + item + "' is not PHOTONS:R0");
        out.push_back({ParseCounts(item.substr(0, colon), "--configs")[0],
                       ParseNumbers(item.substr(colon + 1), "--configs")[0]});
    }
    if (out.empty()) throw UsageError("--configs needs at least one PHOTONS:R0");
    return out;
}

// Rows of a sweep.csv (its header names the columns) as maps column -> text.
std::vector<std::vector<std::pair<std::string, std::string>>> ReadCsv(const std::string &path) {
    std::stringstream ss(ReadTextFile(path));
    std::string line;
    std::vector<std::string> header;
    std::vector<std::vector<std::pair<std::string, std::string>>> rows;
    auto split = [](const std::string &l) {
        std::vector<std::string> f;
        std::stringstream ls(l);
        std::string c;
        while (std::getline(ls, c, ',')) f.push_back(c);
        return f;
    };
    while (std::getline(ss, line)) {
        if (line.empty()) continue;
        std::vector<std::string> f = split(line);
        if (header.empty()) {
            header = f;
            continue;
        }
        if (f.size() != header.size())
            throw std::runtime_error(path + ": a row has " + std::to_string(f.size()) +
                                     " fields, the header " + std::to_string(header.size()));
        rows.emplace_back();
        for (size_t i = 0; i < f.size(); ++i) rows.back().emplace_back(header[i], f[i]);
    }
    return rows;
}

std::string Field(const std::vector<std::pair<std::string, std::string>> &row,
                  const std::string &name, const std::string &path) {
    for (const auto &kv : row)
        if (kv.first == name) return kv.second;
    throw std::runtime_error(path + ": no column '" + name + "' (a sweep.csv from an older " +
                             "mg-bench?)");
}

Measured FromSweep(const std::string &path, const std::string &mode, uint64_t n, double r0, int m) {
    Measured out;
    for (const auto &row : ReadCsv(path)) {
        const std::string rowMode = Field(row, "mode", path),
                          formula = Field(row, "footprint", path);
        if (rowMode != mode || (mode == "footprint" && formula != "solid-angle")) continue;
        if (std::stoull(Field(row, "photons", path)) != n ||
            std::fabs(std::stod(Field(row, "radius", path)) - r0) > 1e-6 * r0 ||
            std::stoi(Field(row, "M", path)) != m)
            continue;
        out.found = true;
        out.emitS = std::stod(Field(row, "emit_s", path));
        out.layersS = std::stod(Field(row, "layers_s", path));
        out.renderWallS = std::stod(Field(row, "render_wall_s", path));
        out.relMse = std::stod(Field(row, "relmse", path));
        out.bias = std::stod(Field(row, "bias", path));
    }
    return out;
}

}  // namespace

int PaperBench(int argc, char **argv) {
    std::string scene, out = "mg-bench-out", configsText = "1e6:0.05,5e5:0.05,5e5:0.1",
                       samplesText = "200,800,1800", refCache, fromSweep;
    int height = 48, refSamples = 8192, threads = 0;
    uint64_t seed = 1;
    bool verbose = false;
    ArgParser args("mg-bench paper", kHelp);
    args.AddOption("--scene", &scene);
    args.AddOption("--configs", &configsText);
    args.AddOption("--samples", &samplesText);
    args.AddOption("--height", &height);
    args.AddOption("--ref-samples", &refSamples);
    args.AddOption("--ref-cache", &refCache);
    args.AddOption("--seed", &seed);
    std::string estimate;
    args.AddOption("--estimate", &estimate);
    args.AddOption("--from-sweep", &fromSweep);
    args.AddOption("--threads", &threads);
    args.AddOption("--out", &out);
    args.AddFlag("--verbose", &verbose);
    if (!args.Parse(argc, argv)) return 0;
    if (height < 1 || refSamples < 1 || threads < 0)
        throw UsageError("a count option is out of range (see --help)");
    const std::vector<Config> configs = ParseConfigs(configsText);
    if (!estimate.empty() && estimate != "area" && estimate != "paper")
        throw UsageError("--estimate must be area or paper");
    if (!estimate.empty() && !fromSweep.empty())
        throw UsageError("--estimate builds its own layers; --from-sweep reads the sweep's");
    const std::vector<uint64_t> ms = ParseCounts(samplesText, "--samples");
    StageRunner runner(ExecutableDir(), threads, verbose);
    if (scene.empty()) scene = runner.binDir() + "/../../scenes/room-area.gltf";
    if (!FileExists(scene)) scene = std::string(MG_BENCH_SCENES_DIR) + "/room-area.gltf";
    if (refCache.empty()) refCache = out + "/reference";
    MakeDirs(out);

    // measure(mode, n, r0, M) from the sweep, or by rendering it now.
    std::string scratch;
    Image reference;
    MapCache *maps = nullptr;
    std::unique_ptr<MapCache> mapsOwner;
    if (fromSweep.empty()) {
        LoadOptions quiet;
        quiet.quiet = true;
        const std::string sceneHash = HashToHex(LoadScene(scene, quiet).contentHash);
        reference =
            ReadExr(CachedReference(runner, scene, sceneHash, refSamples, height, seed, refCache));
        scratch = MakeScratchDir("mg-bench-paper");
        std::vector<std::string> level0;
        if (!estimate.empty()) level0 = {"--estimate", estimate};
        mapsOwner = std::make_unique<MapCache>(runner, scene, scratch, level0);
        maps = mapsOwner.get();
    }
    auto measure = [&](const std::string &mode, uint64_t n, double r0, int m) {
        if (!fromSweep.empty()) return FromSweep(fromSweep, mode, n, r0, m);
        const PreparedMaps &pm = maps->Get(n, r0);
        char rbuf[32];
        std::snprintf(rbuf, sizeof rbuf, "%.9g", r0);
        std::vector<std::string> extra = {"--seed", std::to_string(seed)};
        if (mode == "photons") extra.insert(extra.end(), {"--knn-radius", rbuf});
        const std::string exr = scratch + "/paper-" + mode + ".exr";
        StageRun r = RenderWith(runner, scene, mode, m, height, &pm, exr, extra);
        CompareResult c = CompareImages(ReadExr(exr), reference);
        Measured s;
        s.found = true;
        s.emitS = pm.emit.wallSeconds;
        s.layersS = mode == "photons" ? 0 : pm.chain.wallSeconds;
        s.renderWallS = r.wallSeconds;
        s.relMse = c.combined.relMse;
        s.bias = c.combined.biasRatio - 1;
        return s;
    };

    Table t({"photons", "r0", "M", "paper_normal_s", "paper_differentials_s", "paper_difference_%",
             "emit_s", "layers_s", "footprint_s", "photons_s", "difference_%", "photons/footprint",
             "footprint_relmse", "photons_relmse", "footprint_bias_%", "photons_bias_%"});
    try {
        for (const Config &c : configs)
            for (uint64_t m : ms) {
                const Measured fp = measure("footprint", c.photons, c.radius, int(m)),
                               ph = measure("photons", c.photons, c.radius, int(m));
                if (!fp.found || !ph.found)
                    throw std::runtime_error(fromSweep + ": no footprint/solid-angle and photons " +
                                             "rows for " + CountLabel(c.photons) + " photons, r0 " +
                                             Fmt(c.radius) + ", M " + std::to_string(m));
                // As the paper counts it: everything but photon emission.
                const double fpS = fp.layersS + fp.renderWallS, phS = ph.renderWallS;
                const PaperRow *p = FindPaper(c.photons, c.radius, int(m));
                t.AddRow({CountLabel(c.photons), Fmt(c.radius, "%.4g"), std::to_string(m),
                          p ? Fmt(p->normalS, "%.1f") : "-",
                          p ? Fmt(p->differentialsS, "%.1f") : "-",
                          p ? Fmt(p->differencePercent, "%.1f") : "-", Fmt(fp.emitS, "%.3f"),
                          Fmt(fp.layersS, "%.3f"), Fmt(fpS, "%.3f"), Fmt(phS, "%.3f"),
                          Fmt(100 * (phS - fpS) / phS, "%.1f"), Fmt(phS / fpS, "%.2f"),
                          Fmt(fp.relMse, "%.4g"), Fmt(ph.relMse, "%.4g"),
                          Fmt(100 * fp.bias, "%.2f"), Fmt(100 * ph.bias, "%.2f")});
            }
    } catch (...) {
        if (!scratch.empty()) RemoveTree(scratch);
        throw;
    }
    if (!scratch.empty()) RemoveTree(scratch);
    t.WriteCsv(out + "/paper.csv");
    std::printf(
        "\n== the paper's benchmark on %s (%s estimate, %s): time without photon emission; "
        "difference = (photons - footprint) / photons, the paper's 9-32%% ==\n%s",
        scene.c_str(), estimate.empty() ? "mg-layer's default" : estimate.c_str(),
        fromSweep.empty() ? ("rendered now, height " + std::to_string(height)).c_str()
                          : ("from " + fromSweep).c_str(),
        t.Format().c_str());
    std::printf("-> %s/paper.csv\n", out.c_str());
    return 0;
}

}  // namespace mg::bench
