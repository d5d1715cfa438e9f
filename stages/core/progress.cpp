#include "stages/core/progress.h"

#include <unistd.h>

#include <algorithm>
#include <cstdio>

namespace mg {

Progress::Progress(std::string label, uint64_t total, bool quiet)
    : label_(std::move(label)), total_(total), enabled_(!quiet && isatty(2)),
      start_(std::chrono::steady_clock::now()) {}

Progress::~Progress() { Finish(); }

void Progress::Add(uint64_t n) {
    uint64_t done = done_.fetch_add(n, std::memory_order_relaxed) + n;
    if (!enabled_) return;
    int64_t now = std::chrono::duration_cast<std::chrono::nanoseconds>(
                      std::chrono::steady_clock::now() - start_).count();
    int64_t next = nextDrawNs_.load(std::memory_order_relaxed);
    if (now < next || !nextDrawNs_.compare_exchange_strong(next, now + 100000000)) return;
    std::unique_lock<std::mutex> lock(drawMutex_, std::try_to_lock);
    if (lock.owns_lock()) Draw(done, false);
}

void Progress::Finish() {
    if (finished_) return;
    finished_ = true;
    if (!enabled_) return;
    std::lock_guard<std::mutex> lock(drawMutex_);
    Draw(done_.load(), true);
}

void Progress::Draw(uint64_t done, bool final) {
    double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
    double frac = total_ ? std::min(1.0, double(done) / double(total_)) : 1.0;
    // Longer labels take from the bar: the line stays at 74 columns (wrapping would turn each
    // redraw into a new line on an 80-column terminal).
    constexpr int kMaxWidth = 30;
    const int width = std::clamp(kMaxWidth + 12 - int(label_.size()), 10, kMaxWidth);
    int filled = int(frac * width);
    char bar[kMaxWidth + 1];
    for (int i = 0; i < width; ++i) bar[i] = i < filled ? '#' : '.';
    bar[width] = 0;
    // Nothing done yet: no rate, so no ETA ("?"), rather than a 0.0 s that would be a promise.
    char eta[24] = "      ?";
    if (final || frac > 0)
        std::snprintf(eta, sizeof eta, "%6.1fs", final ? 0.0 : elapsed * (1 - frac) / frac);
    std::fprintf(stderr, "\r%-12s [%s] %5.1f%%  %6.1fs  ETA %s", label_.c_str(), bar, 100 * frac,
                 elapsed, eta);
    if (final) std::fputc('\n', stderr);
    std::fflush(stderr);
}

PassProgress::PassProgress(std::string stage, bool quiet) : stage_(std::move(stage)), quiet_(quiet) {}

void PassProgress::Begin(const std::string &pass, uint64_t total) {
    Finish();
    bar_ = std::make_unique<Progress>(stage_ + ": " + pass, total, quiet_);
    bar_->Add(0);  // the first Add draws: the pass is named at once
}

void PassProgress::Finish() {
    if (bar_) bar_->Finish();
}

}  // namespace mg
