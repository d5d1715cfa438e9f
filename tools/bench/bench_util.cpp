#include "tools/bench/bench_util.h"

#include <dirent.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "formats/common/atomic_file.h"
#include "formats/layer/layer_file.h"
#include "stages/core/cli.h"
#include "stages/run/pipeline.h"

namespace mg::bench {

// Stages -------------------------------------------------------------------------------------

StageRunner::StageRunner(std::string binDir, int threads, bool verbose)
    : binDir_(std::move(binDir)), threads_(threads), verbose_(verbose) {}

StageRun StageRunner::Run(const std::string &stage, std::vector<std::string> args,
                          const std::string &statsPath) const {
    std::vector<std::string> argv = {binDir_ + "/" + stage};
    argv.insert(argv.end(), args.begin(), args.end());
    argv.insert(argv.end(),
                {"--threads", std::to_string(threads_), "--quiet", "--stats", statsPath});
    StageRun run;
    run.wallSeconds = RunStage(argv, verbose_);
    run.stats = ReadJsonFile(statsPath);
    return run;
}

StageRun EmitPhotonFile(const StageRunner &runner, const std::string &scene, uint64_t photons,
                        const std::string &photonFile, uint64_t seed) {
    return runner.Run("mg-emit",
                      {scene, "-o", photonFile, "--photons", std::to_string(photons), "--seed",
                       std::to_string(seed)},
                      photonFile + ".json");
}

LayerChain BuildLayerChain(const StageRunner &runner, const std::string &photonFile,
                           const std::string &dir, double radius0, int maxLevels,
                           const std::vector<std::string> &level0Args) {
    LayerChain chain;
    for (int level = 0; level < maxLevels; ++level) {
        std::string out = dir + "/layer" + std::to_string(level) + ".mglayer";
        std::vector<std::string> args = {level == 0 ? photonFile : chain.files.back(), "-o", out};
        if (level == 0 && radius0 > 0) {
            char buf[32];
            std::snprintf(buf, sizeof buf, "%.9g", radius0);
            args.insert(args.end(), {"--radius", buf});
        }
        if (level == 0) args.insert(args.end(), level0Args.begin(), level0Args.end());
        chain.runs.push_back(runner.Run("mg-layer", args, out + ".json"));
        chain.wallSeconds += chain.runs.back().wallSeconds;
        chain.files.push_back(out);
        chain.totalBytes += FileBytes(out);
        IrradianceLayer made(out);
        if (made.header().radius >= made.header().sceneDiagonal) break;
    }
    return chain;
}

// Tables -------------------------------------------------------------------------------------

void Table::AddRow(std::vector<std::string> cells) {
    cells.resize(columns_.size());
    rows_.push_back(std::move(cells));
}

std::string Table::Format() const {
    std::vector<size_t> width(columns_.size());
    for (size_t c = 0; c < columns_.size(); ++c) {
        width[c] = columns_[c].size();
        for (const auto &r : rows_) width[c] = std::max(width[c], r[c].size());
    }
    std::string out;
    auto line = [&](const std::vector<std::string> &cells) {
        for (size_t c = 0; c < cells.size(); ++c) {
            std::string pad(width[c] - cells[c].size(), ' ');
            out += (c ? "  " : "") + (c == 0 ? cells[c] + pad : pad + cells[c]);
        }
        out += "\n";
    };
    line(columns_);
    size_t total = 0;
    for (size_t w : width) total += w + 2;
    out += std::string(total > 2 ? total - 2 : 0, '-') + "\n";
    for (const auto &r : rows_) line(r);
    return out;
}

void Table::WriteCsv(const std::string &path) const {
    auto cell = [](const std::string &s) {
        if (s.find_first_of(",\"\n") == std::string::npos) return s;
        std::string q = "\"";
        for (char c : s) q += c == '"' ? std::string("\"\"") : std::string(1, c);
        return q + "\"";
    };
    std::string text;
    for (size_t c = 0; c < columns_.size(); ++c) text += (c ? "," : "") + cell(columns_[c]);
    text += "\n";
    for (const auto &r : rows_) {
        for (size_t c = 0; c < r.size(); ++c) text += (c ? "," : "") + cell(r[c]);
        text += "\n";
    }
    WriteTextFile(path, text);
}

std::string Fmt(double v, const char *format) {
    if (std::isnan(v)) return "nan";
    char buf[64];
    std::snprintf(buf, sizeof buf, format, v);
    return buf;
}

std::string Mb(uint64_t bytes) { return Fmt(bytes / 1e6, "%.1f"); }

// Options and files --------------------------------------------------------------------------

std::vector<double> ParseNumbers(const std::string &text, const std::string &option) {
    std::vector<double> out;
    std::stringstream ss(text);
    std::string item;
    while (std::getline(ss, item, ',')) {
        char *end = nullptr;
        double v = std::strtod(item.c_str(), &end);
        if (item.empty() || *end != '\0' || !(v > 0) || !std::isfinite(v))
            throw UsageError(option + ": not a positive number: '" + item + "'");
        out.push_back(v);
    }
    if (out.empty()) throw UsageError(option + " needs at least one value");
    return out;
}

std::vector<uint64_t> ParseCounts(const std::string &text, const std::string &option) {
    std::vector<uint64_t> out;
    for (double v : ParseNumbers(text, option)) {
        if (v != std::floor(v) || v > 1e12) throw UsageError(option + ": not a count: " + Fmt(v));
        out.push_back(uint64_t(v));
    }
    return out;
}

std::string CountLabel(uint64_t n) {
    if (n == 0) return "0";
    int e = 0;
    uint64_t m = n;
    while (m % 10 == 0) m /= 10, ++e;
    if (e < 3 || m >= 10) return std::to_string(n);
    return std::to_string(m) + "e" + std::to_string(e);
}

void MakeDirs(const std::string &path) {
    for (size_t i = 1; i <= path.size(); ++i) {
        if (i < path.size() && path[i] != '/') continue;
        std::string p = path.substr(0, i);
        if (mkdir(p.c_str(), 0777) != 0 && errno != EEXIST)
            throw std::runtime_error(p + ": cannot create the directory");
    }
}

std::string MakeScratchDir(const std::string &prefix) {
    const char *tmp = std::getenv("TMPDIR");
    std::string templ = std::string(tmp && *tmp ? tmp : "/tmp") + "/" + prefix + "-XXXXXX";
    std::vector<char> buf(templ.begin(), templ.end());
    buf.push_back(0);
    if (!mkdtemp(buf.data())) throw std::runtime_error(templ + ": cannot create");
    return buf.data();
}

void RemoveTree(const std::string &path) {
    if (DIR *d = opendir(path.c_str())) {
        while (dirent *e = readdir(d)) {
            std::string name = e->d_name;
            if (name == "." || name == "..") continue;
            std::string child = path + "/" + name;
            struct stat st {};
            if (lstat(child.c_str(), &st) == 0 && S_ISDIR(st.st_mode))
                RemoveTree(child);
            else
                std::remove(child.c_str());
        }
        closedir(d);
    }
    rmdir(path.c_str());
}

std::string ReadTextFile(const std::string &path) {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw std::runtime_error(path + ": cannot open");
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
}

void WriteTextFile(const std::string &path, const std::string &text) {
    AtomicOutputFile out(path);
    out.Write(text.data(), text.size());
    out.Commit();
}

bool FileExists(const std::string &path) {
    struct stat st {};
    return stat(path.c_str(), &st) == 0;
}

std::string DefaultScene(const std::string &binDir) {
    for (const std::string &p :
         {binDir + "/../../scenes/room-spot.gltf", std::string(MG_BENCH_DEFAULT_SCENE)})
        if (FileExists(p)) return p;
    throw UsageError("the bundled scene was not found; give --scene");
}

// gnuplot ------------------------------------------------------------------------------------

std::string GnuplotPngTerminal() {
    static const std::string terminal = [] {
        if (std::system("gnuplot -e 'set terminal pngcairo' >/dev/null 2>&1") == 0)
            return std::string("pngcairo");
        if (std::system("gnuplot -e 'set terminal png' >/dev/null 2>&1") == 0)
            return std::string("png");
        return std::string();
    }();
    return terminal;
}

bool RunGnuplot(const std::string &scriptPath, const std::string &pngPath, const std::string &body,
                int width, int height) {
    const std::string terminal = GnuplotPngTerminal();
    if (terminal.empty()) {
        std::fprintf(stderr, "mg-bench: gnuplot not found; no plot %s\n", pngPath.c_str());
        return false;
    }
    std::string script = "set terminal " + terminal + " size " + std::to_string(width) + "," +
                         std::to_string(height) + "\nset output '" + pngPath + "'\n" + body;
    WriteTextFile(scriptPath, script);
    std::string cmd = "gnuplot '" + scriptPath + "'";
    if (std::system(cmd.c_str()) != 0) {
        std::fprintf(stderr, "mg-bench: gnuplot failed on %s\n", scriptPath.c_str());
        return false;
    }
    return true;
}

}  // namespace mg::bench
