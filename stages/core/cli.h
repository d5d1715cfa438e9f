#pragma once
// Command-line handling shared by every executable: typed options, unknown options and
// missing values are errors (STYLE.md), --help prints the stage's option table, --version.
// RunMain() is the single top-level catch that prints "mg-<stage>: error: <what>".
#include <cstdint>
#include <functional>
#include <stdexcept>
#include <string>
#include <vector>

namespace mg {

class UsageError : public std::runtime_error {
  public:
    using std::runtime_error::runtime_error;
};

class ArgParser {
  public:
    ArgParser(std::string program, std::string helpText);

    void AddFlag(const std::string &name, bool *out);
    void AddOption(const std::string &name, std::string *out);
    void AddOption(const std::string &name, int *out);
    void AddOption(const std::string &name, uint64_t *out);
    void AddOption(const std::string &name, double *out);
    // Takes every following argument up to the next option ("--x" or "-o"; "-" is a value).
    void AddList(const std::string &name, std::vector<std::string> *out);
    // Positional arguments, between min and max of them; `names` ("SCENE", "A.exr B.exr")
    // is what a missing one is called in the error.
    void AddPositional(std::vector<std::string> *out, size_t min, size_t max,
                       std::string names = "");

    // Returns false after printing --help or --version (the caller exits 0).
    // Throws UsageError on anything it does not understand.
    bool Parse(int argc, const char *const *argv);
    // Whether an option appeared on the command line.
    bool Given(const std::string &name) const;

    const std::string &program() const { return program_; }

  private:
    struct Spec {
        std::string name;
        enum Kind { kFlag, kString, kInt, kU64, kDouble, kList } kind;
        void *out;
    };
    std::string program_, help_;
    std::vector<Spec> specs_;
    std::vector<std::string> given_;
    std::vector<std::string> *positional_ = nullptr;
    size_t posMin_ = 0, posMax_ = 0;
    std::string posNames_;
};

// Throws UsageError "<option> <value>: out of range (lo..hi)" unless lo <= value <= hi.
void RequireInRange(const std::string &option, double value, double lo, double hi);
// --threads T: 0 (all cores) up to 4096; names the option and its limit otherwise.
void RequireThreadCount(int threads);
// A byte count as a person reads it: "1 KiB", "3.5 MiB", "2 GiB", "100 bytes".
std::string SizeText(uint64_t bytes);

// Parses "512M", "2G", "1024" (bytes) into bytes.
uint64_t ParseSize(const std::string &text);
// Parses "I/N" (--shard, --tile): 0 <= I <= maxIndex(N), 1 <= N <= 65536; throws UsageError
// naming the option. maxIndex is N - 1, or N where a last extra part exists (the samples shard).
void ParsePartOf(const std::string &option, const std::string &text, bool allowIndexN,
                 uint32_t *index, uint32_t *count);
// Parses "a,b,c,d" into integers.
std::vector<int> ParseIntList(const std::string &text, size_t expected);

// Runs body(); prints "<program>: error: <what>" on any exception and returns 1 (2 for usage).
// First installs the signal cleanup (signals.h); an Interrupted exception prints
// "<program>: <what>" and returns its status.
int RunMain(const char *program, const std::function<int()> &body);

}  // namespace mg
