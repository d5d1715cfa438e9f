#include "stages/core/cli.h"
#include "stages/core/signals.h"
#include "stages/core/stats.h"

#include <cerrno>
#include <climits>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <new>

#include "formats/common/format_error.h"

namespace mg {

ArgParser::ArgParser(std::string program, std::string helpText)
    : program_(std::move(program)), help_(std::move(helpText)) {}

void ArgParser::AddFlag(const std::string &n, bool *o) { specs_.push_back({n, Spec::kFlag, o}); }
void ArgParser::AddOption(const std::string &n, std::string *o) { specs_.push_back({n, Spec::kString, o}); }
void ArgParser::AddOption(const std::string &n, int *o) { specs_.push_back({n, Spec::kInt, o}); }
void ArgParser::AddOption(const std::string &n, uint64_t *o) { specs_.push_back({n, Spec::kU64, o}); }
void ArgParser::AddOption(const std::string &n, double *o) { specs_.push_back({n, Spec::kDouble, o}); }
void ArgParser::AddList(const std::string &n, std::vector<std::string> *o) {
    specs_.push_back({n, Spec::kList, o});
}
void ArgParser::AddPositional(std::vector<std::string> *out, size_t min, size_t max,
                              std::string names) {
    positional_ = out;
    posNames_ = std::move(names);
    posMin_ = min;
    posMax_ = max;
}

bool ArgParser::Given(const std::string &name) const {
    for (const auto &g : given_)
        if (g == name) return true;
    return false;
}

namespace {

double ParseNumber(const std::string &opt, const std::string &v) {
    char *end = nullptr;
    double d = std::strtod(v.c_str(), &end);
    if (v.empty() || *end != '\0' || d != d) throw UsageError(opt + ": not a number: '" + v + "'");
    return d;
}

}  // namespace

bool ArgParser::Parse(int argc, const char *const *argv) {
    std::vector<std::string> pos;
    for (int i = 1; i < argc; ++i) {
        std::string a = argv[i];
        if (a == "--help" || a == "-h") {
            std::fputs(help_.c_str(), stdout);
            return false;
        }
        if (a == "--version") {
            std::printf("%s (mipgather) 0.1.0\n", program_.c_str());
            return false;
        }
        bool isOption = a.size() > 1 && a[0] == '-' && !(a[1] >= '0' && a[1] <= '9') && a != "-";
        if (!isOption) {
            pos.push_back(a);
            continue;
        }
        std::string value;
        bool inlineValue = false;
        if (auto eq = a.find('='); eq != std::string::npos && a.rfind("--", 0) == 0) {
            value = a.substr(eq + 1);
            a = a.substr(0, eq);
            inlineValue = true;
        }
        const Spec *spec = nullptr;
        for (const auto &s : specs_)
            if (s.name == a) spec = &s;
        if (!spec) throw UsageError("unknown option " + a + " (see --help)");
        given_.push_back(a);
        if (spec->kind == Spec::kFlag) {
            if (inlineValue) throw UsageError(a + " takes no value");
            *static_cast<bool *>(spec->out) = true;
            continue;
        }
        if (spec->kind == Spec::kList) {
            auto *out = static_cast<std::vector<std::string> *>(spec->out);
            out->clear();
            if (inlineValue) out->push_back(value);
            // Up to the next option: "--x", or a short one such as "-o" ("-" alone is stdin).
            auto isOptionArg = [](const std::string &v) {
                return v.size() > 1 && v[0] == '-' && !(v[1] >= '0' && v[1] <= '9');
            };
            while (i + 1 < argc && !isOptionArg(argv[i + 1])) out->push_back(argv[++i]);
            if (out->empty()) throw UsageError(a + " needs at least one value");
            continue;
        }
        if (!inlineValue) {
            if (i + 1 >= argc) throw UsageError(a + " needs a value");
            value = argv[++i];
        }
        switch (spec->kind) {
            case Spec::kString: *static_cast<std::string *>(spec->out) = value; break;
            case Spec::kInt: {
                double d = ParseNumber(a, value);
                // Range first: converting an out-of-range double to int is undefined.
                if (!(d >= INT_MIN && d <= INT_MAX) || d != std::trunc(d))
                    throw UsageError(a + ": not an integer: '" + value + "'");
                *static_cast<int *>(spec->out) = int(d);
                break;
            }
            case Spec::kU64: {
                double d = ParseNumber(a, value);  // accepts 1e6
                if (d < 0 || d > 1.8e19 || d != double(uint64_t(d)))
                    throw UsageError(a + ": not a non-negative integer: '" + value + "'");
                *static_cast<uint64_t *>(spec->out) = uint64_t(d);
                break;
            }
            case Spec::kDouble: *static_cast<double *>(spec->out) = ParseNumber(a, value); break;
            default: break;
        }
    }
    if (!positional_ && !pos.empty()) throw UsageError("unexpected argument '" + pos[0] + "'");
    if (positional_) {
        if (pos.size() < posMin_)
            throw UsageError(posNames_.empty() ? "missing argument (see --help)"
                                               : "missing argument: " + program_ + " needs " +
                                                     posNames_ + " (see --help)");
        if (pos.size() > posMax_) throw UsageError("unexpected argument '" + pos[posMax_] + "'");
        *positional_ = pos;
    }
    return true;
}

namespace {

std::string NumberText(double v) {
    char s[32];
    std::snprintf(s, sizeof s, v == std::trunc(v) && std::fabs(v) < 1e15 ? "%.0f" : "%.6g", v);
    return s;
}

}  // namespace

void RequireInRange(const std::string &option, double value, double lo, double hi) {
    if (!(value >= lo && value <= hi))
        throw UsageError(option + " " + NumberText(value) + ": out of range (" + NumberText(lo) +
                         ".." + NumberText(hi) + ")");
}

void RequireThreadCount(int threads) {
    if (threads < 0 || threads > 4096)
        throw UsageError("--threads " + std::to_string(threads) +
                         ": out of range (0..4096; 0 = all cores)");
}

std::string SizeText(uint64_t bytes) {
    const char *units[] = {"KiB", "MiB", "GiB", "TiB"};
    if (bytes < 1024) return std::to_string(bytes) + (bytes == 1 ? " byte" : " bytes");
    double v = double(bytes);
    int u = -1;
    while (v >= 1024 && u < 3) {
        v /= 1024;
        ++u;
    }
    char s[32];
    std::snprintf(s, sizeof s, v < 10 && v != std::floor(v) ? "%.1f %s" : "%.0f %s", v, units[u]);
    return s;
}

void ParsePartOf(const std::string &option, const std::string &text, bool allowIndexN,
                 uint32_t *index, uint32_t *count) {
    unsigned long long i = 0, n = 0;
    int used = 0;
    if (std::sscanf(text.c_str(), "%llu/%llu%n", &i, &n, &used) != 2 || used != int(text.size()) ||
        text[0] == '-' || n < 1 || n > 65536 || i > (allowIndexN ? n : n - 1))
        throw UsageError(option + " " + text + ": expected I/N with 0 <= I < N" +
                         (allowIndexN ? " (or I = N)" : "") + ", 1 <= N <= 65536");
    *index = uint32_t(i);
    *count = uint32_t(n);
}

uint64_t ParseSize(const std::string &text) {
    if (text.empty()) throw UsageError("empty size");
    char *end = nullptr;
    double v = std::strtod(text.c_str(), &end);
    std::string unit = end;
    double mul = 1;
    if (unit == "" || unit == "B") mul = 1;
    else if (unit == "K" || unit == "KiB" || unit == "k") mul = 1024.0;
    else if (unit == "M" || unit == "MiB") mul = 1024.0 * 1024;
    else if (unit == "G" || unit == "GiB") mul = 1024.0 * 1024 * 1024;
    else throw UsageError("bad size '" + text + "' (use e.g. 512M or 2G)");
    // 2^64 and above (inf too) would be an undefined conversion.
    if (!(v >= 0) || !(v * mul < 0x1p64)) throw UsageError("bad size '" + text + "'");
    return uint64_t(v * mul);
}

std::vector<int> ParseIntList(const std::string &text, size_t expected) {
    std::vector<int> out;
    size_t start = 0;
    while (start <= text.size()) {
        size_t comma = text.find(',', start);
        std::string item = text.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
        char *end = nullptr;
        errno = 0;
        long v = std::strtol(item.c_str(), &end, 10);
        if (item.empty() || *end != '\0' || errno == ERANGE || v < INT_MIN || v > INT_MAX)
            throw UsageError("bad integer list '" + text + "'");
        out.push_back(int(v));
        if (comma == std::string::npos) break;
        start = comma + 1;
    }
    if (expected && out.size() != expected)
        throw UsageError("expected " + std::to_string(expected) + " integers in '" + text + "'");
    return out;
}

int RunMain(const char *program, const std::function<int()> &body) {
    ReturnFreedMemoryPromptly();  // every stage keeps to a memory budget
    InstallSignalCleanup(program);
    try {
        return body();
    } catch (const Interrupted &e) {
        std::fprintf(stderr, "%s: %s\n", program, e.what());
        return e.status();
    } catch (const UsageError &e) {
        std::fprintf(stderr, "%s: error: %s\n", program, e.what());
        return 2;
    } catch (const std::bad_alloc &) {
        std::fprintf(stderr, "%s: error: out of memory\n", program);
        return 1;
    } catch (const std::exception &e) {
        std::fprintf(stderr, "%s: error: %s\n", program, e.what());
        return 1;
    }
}

}  // namespace mg
