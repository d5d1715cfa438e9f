#pragma once
// The machine-readable summary every stage writes with --stats FILE.json: an ordered JSON
// object of parameters, counts, timings and peak memory. Also: peak RSS and physical memory.
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace mg {

class JsonObject {
  public:
    JsonObject &Set(const std::string &key, double v);
    JsonObject &Set(const std::string &key, int64_t v);
    JsonObject &Set(const std::string &key, uint64_t v);
    JsonObject &Set(const std::string &key, int v) { return Set(key, int64_t(v)); }
    JsonObject &Set(const std::string &key, bool v);
    JsonObject &Set(const std::string &key, const std::string &v);
    JsonObject &Set(const std::string &key, const char *v) { return Set(key, std::string(v)); }
    JsonObject &Set(const std::string &key, const JsonObject &v);
    JsonObject &Set(const std::string &key, const std::vector<std::string> &v);
    JsonObject &Set(const std::string &key, const std::vector<double> &v);
    JsonObject &Set(const std::string &key, const std::vector<JsonObject> &v);
    // Appends other's fields (replacing those with the same key, in place).
    JsonObject &Append(const JsonObject &other);
    std::string ToString(int indent = 0) const;
    // Writes atomically (temporary + rename); "-" is stdout.
    void WriteFile(const std::string &path) const;

  private:
    void SetRaw(const std::string &key, std::string raw);
    std::vector<std::pair<std::string, std::string>> fields_;
};

// A stage's --stats summary, written in the same frame by every stage: "stage", "parameters"
// (every one used), "counts", "times", the stage's own sections, "memory_budget_bytes" (when
// it has a budget), "peak_rss_bytes" (read when written), then what identifies its inputs and
// outputs (hashes).
struct StageStats {
    explicit StageStats(std::string stageName) : stage(std::move(stageName)) {}
    std::string stage;
    JsonObject parameters, counts, times;
    JsonObject sections;        // e.g. mg-render's "passes", mg-layer's "partition"
    uint64_t memoryBudget = 0;  // 0: none recorded
    JsonObject identity;        // e.g. "scene_hash", "content_hash"
    // Atomically, as JsonObject::WriteFile; "-" is stdout.
    void Write(const std::string &path) const;
};

std::string JsonQuote(const std::string &s);
// Peak resident set size of this process so far (VmHWM), in bytes.
uint64_t PeakRssBytes();
// Current resident set size (VmRSS), in bytes.
uint64_t CurrentRssBytes();
uint64_t PhysicalMemoryBytes();
// Makes freed large blocks go back to the system at once: glibc otherwise raises its mmap
// threshold after the first large free and keeps later large blocks in the heap, so a stage
// that frees one phase's arrays before the next still holds their pages (measured: 17 MB of a
// 40 MB budget after layer 0's pruning pass). Blocks of 1 MiB and more are mapped and unmapped.
void ReturnFreedMemoryPromptly();

// Seconds since an arbitrary start, monotonic.
double NowSeconds();
// User plus system CPU time of the whole process (every thread) so far, in seconds.
double ProcessCpuSeconds();

}  // namespace mg
