#pragma once
// A progress bar with rate and ETA on stderr, only when stderr is a terminal and not --quiet.
// Add() is thread-safe and cheap; drawing is throttled to ~10 Hz by whichever thread passes.
#include <atomic>
#include <chrono>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>

namespace mg {

class Progress {
  public:
    Progress(std::string label, uint64_t total, bool quiet);
    ~Progress();
    void Add(uint64_t n);
    void Finish();

  private:
    void Draw(uint64_t done, bool final);
    std::string label_;
    uint64_t total_;
    bool enabled_;
    std::atomic<uint64_t> done_{0};
    std::atomic<int64_t> nextDrawNs_{0};
    std::chrono::steady_clock::time_point start_;
    std::mutex drawMutex_;
    bool finished_ = false;
};

// A stage of several passes whose speeds differ (mg-layer's layer 0 reads, sorts, prunes,
// sums, writes): one bar per pass, "<stage>: <pass>", each with its own ETA, since one pass's
// rate says nothing of the next one's. Begin() finishes the previous pass's bar and draws the
// new one at once (so a pass is named before its first unit is done). Add() is Progress::Add;
// Begin() must not race it (passes run one after another).
class PassProgress {
  public:
    PassProgress(std::string stage, bool quiet);
    void Begin(const std::string &pass, uint64_t total);
    void Add(uint64_t n) {
        if (bar_) bar_->Add(n);
    }
    void Finish();

  private:
    std::string stage_;
    bool quiet_;
    std::unique_ptr<Progress> bar_;
};

}  // namespace mg
