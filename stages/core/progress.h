#pragma once
// A progress bar with rate and ETA on stderr, only when stderr is a terminal and not --quiet.
// Add() is thread-safe and cheap; drawing is throttled to ~10 Hz by whichever thread passes.
#include <atomic>
#include <chrono>
#include <cstdint>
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

}  // namespace mg
