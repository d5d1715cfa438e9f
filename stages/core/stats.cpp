#include "stages/core/stats.h"

#include <fcntl.h>
#include <malloc.h>
#include <sys/resource.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>

#include "formats/common/atomic_file.h"

namespace mg {

std::string JsonQuote(const std::string &s) {
    std::string out = "\"";
    for (unsigned char c : s) {
        if (c == '"' || c == '\\') {
            out += '\\';
            out += char(c);
        } else if (c < 0x20) {
            char buf[8];
            std::snprintf(buf, sizeof buf, "\\u%04x", c);
            out += buf;
        } else {
            out += char(c);
        }
    }
    return out + "\"";
}

namespace {
std::string Number(double v) {
    if (!std::isfinite(v)) return "null";
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.9g", v);
    return buf;
}
}  // namespace

void JsonObject::SetRaw(const std::string &key, std::string raw) {
    for (auto &f : fields_)
        if (f.first == key) {
            f.second = std::move(raw);
            return;
        }
    fields_.emplace_back(key, std::move(raw));
}

JsonObject &JsonObject::Set(const std::string &k, double v) { SetRaw(k, Number(v)); return *this; }
JsonObject &JsonObject::Set(const std::string &k, int64_t v) { SetRaw(k, std::to_string(v)); return *this; }
JsonObject &JsonObject::Set(const std::string &k, uint64_t v) { SetRaw(k, std::to_string(v)); return *this; }
JsonObject &JsonObject::Set(const std::string &k, bool v) { SetRaw(k, v ? "true" : "false"); return *this; }
JsonObject &JsonObject::Set(const std::string &k, const std::string &v) { SetRaw(k, JsonQuote(v)); return *this; }
JsonObject &JsonObject::Set(const std::string &k, const JsonObject &v) { SetRaw(k, "\x01" + v.ToString(1)); return *this; }
JsonObject &JsonObject::Set(const std::string &k, const std::vector<std::string> &v) {
    std::string s = "[";
    for (size_t i = 0; i < v.size(); ++i) s += (i ? ", " : "") + JsonQuote(v[i]);
    SetRaw(k, s + "]");
    return *this;
}
JsonObject &JsonObject::Set(const std::string &k, const std::vector<double> &v) {
    std::string s = "[";
    for (size_t i = 0; i < v.size(); ++i) s += (i ? ", " : "") + Number(v[i]);
    SetRaw(k, s + "]");
    return *this;
}

JsonObject &JsonObject::Set(const std::string &k, const std::vector<JsonObject> &v) {
    std::string s = "[";
    for (size_t i = 0; i < v.size(); ++i) s += (i ? ", " : "") + v[i].ToString(1);
    SetRaw(k, "\x01" + s + "]");
    return *this;
}

JsonObject &JsonObject::Append(const JsonObject &other) {
    for (const auto &f : other.fields_) SetRaw(f.first, f.second);
    return *this;
}

std::string JsonObject::ToString(int indent) const {
    std::string pad(2 * (indent + 1), ' '), end(2 * indent, ' ');
    std::string s = "{\n";
    for (size_t i = 0; i < fields_.size(); ++i) {
        std::string value = fields_[i].second;
        if (!value.empty() && value[0] == '\x01') value = value.substr(1);
        s += pad + JsonQuote(fields_[i].first) + ": " + value + (i + 1 < fields_.size() ? ",\n" : "\n");
    }
    return s + end + "}";
}

void JsonObject::WriteFile(const std::string &path) const {
    // Nested objects were rendered at indent 1; re-render so nesting depth is right at top.
    std::string text = ToString(0) + "\n";
    AtomicOutputFile out(path);
    out.Write(text.data(), text.size());
    out.Commit();
}

void StageStats::Write(const std::string &path) const {
    JsonObject root;
    root.Set("stage", stage)
        .Set("parameters", parameters)
        .Set("counts", counts)
        .Set("times", times);
    root.Append(sections);
    if (memoryBudget) root.Set("memory_budget_bytes", memoryBudget);
    root.Set("peak_rss_bytes", PeakRssBytes());
    root.Append(identity);
    root.WriteFile(path);
}

namespace {
uint64_t StatusField(const char *name) {
    FILE *f = std::fopen("/proc/self/status", "r");
    if (!f) return 0;
    char line[256];
    uint64_t kb = 0;
    size_t n = std::strlen(name);
    while (std::fgets(line, sizeof line, f))
        if (std::strncmp(line, name, n) == 0) {
            kb = std::strtoull(line + n, nullptr, 10);
            break;
        }
    std::fclose(f);
    return kb * 1024;
}
}  // namespace

uint64_t PeakRssBytes() { return StatusField("VmHWM:"); }
uint64_t CurrentRssBytes() {
    // /proc/self/statm's second field (resident pages), read with pread on a descriptor kept
    // open: a few microseconds, cheap enough for mg-render's layer-page guard to call per pixel.
    static const int fd = open("/proc/self/statm", O_RDONLY | O_CLOEXEC);
    char buf[128];
    const ssize_t n = fd >= 0 ? pread(fd, buf, sizeof buf - 1, 0) : -1;
    if (n <= 0) return StatusField("VmRSS:");
    buf[n] = '\0';
    char *end = nullptr;
    std::strtoull(buf, &end, 10);  // total program size
    return std::strtoull(end, nullptr, 10) * uint64_t(sysconf(_SC_PAGESIZE));
}
uint64_t PhysicalMemoryBytes() { return uint64_t(sysconf(_SC_PHYS_PAGES)) * uint64_t(sysconf(_SC_PAGESIZE)); }

void ReturnFreedMemoryPromptly() {
    mallopt(M_MMAP_THRESHOLD, 1 << 20);  // fixed: also stops the dynamic adjustment
    mallopt(M_TRIM_THRESHOLD, 4 << 20);
}

double NowSeconds() {
    return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

double ProcessCpuSeconds() {
    rusage u{};
    getrusage(RUSAGE_SELF, &u);
    return double(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
           1e-6 * double(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

}  // namespace mg
