// Fuzz target: the command-line parser (ArgParser) with the option set of each executable,
// and the value parsers ParseSize and ParseIntList. Input: one byte choosing the option set
// (mg-emit, mg-layer, mg-render, mg-run, mg-info, mg-compare), then the arguments separated
// by NUL bytes. The option sets mirror each main.cpp (names and value types).
// Invariants beyond "no crash": Parse either succeeds, prints help/version, or throws
// UsageError; nothing else escapes.
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "stages/core/cli.h"
#include "tests/fuzz/fuzz_util.h"

namespace {

using namespace mg;

// Every value type a stage declares, with the stage's own variable types.
struct Values {
    std::vector<std::string> positional, list;
    std::string s[6];
    int i[8] = {};
    uint64_t u[4] = {};
    double d[6] = {};
    bool f[3] = {};
};

void Declare(int stage, ArgParser *a, Values *v) {
    switch (stage) {
        case 0:  // mg-emit
            a->AddPositional(&v->positional, 1, 1);
            a->AddOption("-o", &v->s[0]);
            a->AddOption("--photons", &v->u[0]);
            a->AddOption("--seed", &v->u[1]);
            a->AddOption("--max-bounces", &v->u[2]);
            a->AddOption("--chunk", &v->u[3]);
            a->AddOption("--threads", &v->i[0]);
            a->AddOption("--stats", &v->s[1]);
            a->AddFlag("--quiet", &v->f[0]);
            a->AddFlag("--allow-missing-textures", &v->f[1]);
            a->AddFlag("--no-scene-notes", &v->f[2]);
            break;
        case 1:  // mg-layer
            a->AddPositional(&v->positional, 1, 1);
            a->AddOption("-o", &v->s[0]);
            a->AddOption("--radius", &v->d[0]);
            a->AddOption("--spacing", &v->d[1]);
            a->AddOption("--factor", &v->d[2]);
            a->AddOption("--normal-threshold", &v->d[3]);
            a->AddOption("--max-levels", &v->i[0]);
            a->AddOption("--threads", &v->i[1]);
            a->AddOption("--stats", &v->s[1]);
            a->AddFlag("--quiet", &v->f[0]);
            break;
        case 2:  // mg-render
            a->AddPositional(&v->positional, 1, 1);
            a->AddOption("-o", &v->s[0]);
            a->AddOption("--gather", &v->s[1]);
            a->AddList("--layers", &v->list);
            a->AddOption("--photons", &v->s[2]);
            a->AddOption("--fg-samples", &v->i[0]);
            a->AddOption("--spp", &v->i[1]);
            a->AddOption("--width", &v->i[2]);
            a->AddOption("--height", &v->i[3]);
            a->AddOption("--footprint", &v->s[3]);
            a->AddOption("--light-samples", &v->i[4]);
            a->AddOption("--knn", &v->i[5]);
            a->AddOption("--knn-radius", &v->d[0]);
            a->AddOption("--max-depth", &v->i[6]);
            a->AddOption("--seed", &v->u[0]);
            a->AddOption("--threads", &v->i[7]);
            a->AddOption("--crop", &v->s[4]);
            a->AddOption("--png", &v->s[5]);
            a->AddOption("--exposure", &v->d[1]);
            a->AddOption("--stats", &v->s[5]);
            a->AddFlag("--quiet", &v->f[0]);
            a->AddFlag("--allow-missing-textures", &v->f[1]);
            a->AddFlag("--no-scene-notes", &v->f[2]);
            break;
        case 3:  // mg-run (numbers it forwards are strings)
            a->AddPositional(&v->positional, 0, 1);
            a->AddOption("-o", &v->s[0]);
            a->AddOption("--photons", &v->s[1]);
            a->AddOption("--radius", &v->s[2]);
            a->AddOption("--max-levels", &v->i[0]);
            a->AddOption("--gather", &v->s[3]);
            a->AddOption("--fg-samples", &v->s[4]);
            a->AddOption("--spp", &v->s[5]);
            a->AddOption("--width", &v->s[5]);
            a->AddOption("--height", &v->s[5]);
            a->AddOption("--footprint", &v->s[5]);
            a->AddOption("--seed", &v->s[5]);
            a->AddOption("--threads", &v->s[5]);
            a->AddFlag("--keep-photons", &v->f[0]);
            a->AddFlag("--quiet", &v->f[1]);
            a->AddFlag("--allow-missing-textures", &v->f[2]);
            break;
        case 4:  // mg-info
            a->AddPositional(&v->positional, 1, size_t(-1));
            a->AddFlag("--verify", &v->f[0]);
            a->AddFlag("--json", &v->f[1]);
            break;
        default:  // mg-compare
            a->AddPositional(&v->positional, 2, 2);
            a->AddOption("--region", &v->s[0]);
            a->AddFlag("--json", &v->f[0]);
            a->AddOption("--heatmap", &v->s[1]);
            a->AddOption("--epsilon", &v->d[0]);
            break;
    }
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int *, char ***) {
    // --help and --version print to stdout; keep the fuzzer's output readable.
    if (!std::freopen("/dev/null", "w", stdout)) return 0;
    return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
    if (size == 0) return 0;
    const int stage = data[0] % 6;
    std::vector<std::string> args = {"mg-fuzz"};
    std::string cur;
    for (size_t k = 1; k < size; ++k) {
        if (data[k] == 0) {
            args.push_back(cur);
            cur.clear();
        } else {
            cur += char(data[k]);
        }
    }
    if (size > 1) args.push_back(cur);
    std::vector<const char *> argv;
    for (const std::string &s : args) argv.push_back(s.c_str());
    argv.push_back(nullptr);

    Values v;
    ArgParser parser("mg-fuzz", "help text\n");
    Declare(stage, &parser, &v);
    try {
        if (parser.Parse(int(args.size()), argv.data())) parser.Given("--quiet");
    } catch (const UsageError &) {
    }
    // The value parsers the stages apply to option strings (--crop, --region, sizes).
    for (const std::string &s : args) {
        try {
            ParseSize(s);
        } catch (const UsageError &) {
        }
        try {
            // Each value is the integer its text spells (no silent wrap-around).
            std::vector<int> list = ParseIntList(s, 0);
            size_t at = 0;
            for (int value : list) {
                size_t comma = s.find(',', at);
                std::string item = s.substr(at, comma == std::string::npos ? comma : comma - at);
                FUZZ_CHECK(std::strtoll(item.c_str(), nullptr, 10) == value);
                at = comma + 1;
            }
            ParseIntList(s, 4);
        } catch (const UsageError &) {
        }
    }
    return 0;
}
