#pragma once
// mg-bench plumbing: the stages' --stats files read as JSON, a stage runner that
// spawns the executables beside mg-bench (stages/run/pipeline.h), text tables that also write
// CSV, count lists ("1e5,1e6"), scratch directories and gnuplot.
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "stages/core/json_reader.h"

namespace mg::bench {

// JSON: the reader lives beside the writer (stages/core/json_reader.h).
using mg::JsonValue;
using mg::ParseJson;
using mg::ReadJsonFile;

// Stages -------------------------------------------------------------------------------------

struct StageRun {
    double wallSeconds = 0;  // the whole process, start to exit
    JsonValue stats;         // its --stats file
};

class StageRunner {
   public:
    // binDir holds mg-emit, mg-layer, mg-render; threads 0 = all cores.
    StageRunner(std::string binDir, int threads, bool verbose);
    // Runs binDir/stage with args plus --threads, --quiet and --stats statsPath.
    StageRun Run(const std::string &stage, std::vector<std::string> args,
                 const std::string &statsPath) const;
    const std::string &binDir() const { return binDir_; }
    int threads() const { return threads_; }

   private:
    std::string binDir_;
    int threads_;
    bool verbose_;
};

// mg-emit SCENE -o photonFile --photons N --seed S.
StageRun EmitPhotonFile(const StageRunner &runner, const std::string &scene, uint64_t photons,
                        const std::string &photonFile, uint64_t seed = 1);

// The layer chain as mg-run builds it: level 0 from the photons, then each level from the
// previous one until its radius exceeds the scene diagonal (or maxLevels).
struct LayerChain {
    std::vector<std::string> files;
    std::vector<StageRun> runs;
    double wallSeconds = 0;  // all mg-layer calls
    uint64_t totalBytes = 0;
};
// level0Args: more mg-layer options for layer 0 (e.g. {"--estimate", "paper"}).
LayerChain BuildLayerChain(const StageRunner &runner, const std::string &photonFile,
                           const std::string &dir, double radius0 = 0, int maxLevels = 16,
                           const std::vector<std::string> &level0Args = {});

// Tables -------------------------------------------------------------------------------------

class Table {
   public:
    explicit Table(std::vector<std::string> columns) : columns_(std::move(columns)) {}
    void AddRow(std::vector<std::string> cells);
    std::string Format() const;  // aligned columns, right-justified numbers
    void WriteCsv(const std::string &path) const;
    size_t rows() const { return rows_.size(); }

   private:
    std::vector<std::string> columns_;
    std::vector<std::vector<std::string>> rows_;
};

// printf-style number formatting ("%.3g" by default); NaN prints as "nan".
std::string Fmt(double v, const char *format = "%.3g");
std::string Mb(uint64_t bytes);  // "12.3"

// Options and files --------------------------------------------------------------------------

// "1e5,1e6,1e7" -> {100000, 1000000, 10000000}; throws UsageError.
std::vector<uint64_t> ParseCounts(const std::string &text, const std::string &option);
std::vector<double> ParseNumbers(const std::string &text, const std::string &option);
// "1e6" -> "1e6", 500000 -> "5e5": short labels for file names and tables.
std::string CountLabel(uint64_t n);

void MakeDirs(const std::string &path);  // mkdir -p
// A fresh directory under $TMPDIR (or /tmp); removed with RemoveTree.
std::string MakeScratchDir(const std::string &prefix);
void RemoveTree(const std::string &path);
std::string ReadTextFile(const std::string &path);
void WriteTextFile(const std::string &path, const std::string &text);  // atomically
bool FileExists(const std::string &path);

// The bundled default scene next to the build tree (as mg-run finds it).
std::string DefaultScene(const std::string &binDir);

// gnuplot ------------------------------------------------------------------------------------

// "pngcairo" when this gnuplot has it, else "png"; empty when gnuplot is not installed.
std::string GnuplotPngTerminal();
// Writes the script beside the plot and runs gnuplot on it; false (with a note on stderr)
// when gnuplot is missing or fails. The script should not set the terminal or output.
bool RunGnuplot(const std::string &scriptPath, const std::string &pngPath, const std::string &body,
                int width = 900, int height = 600);

}  // namespace mg::bench
