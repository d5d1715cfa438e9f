#include "stages/core/signals.h"

#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <csignal>
#include <cstring>

#include "formats/common/atomic_file.h"

namespace mg {

namespace {

char gProgram[64] = "mipgather";
std::atomic<pid_t> gChild{0};
std::atomic<int> gForwarded{0};
std::atomic<bool> gDefer{false};
std::atomic<int> gDeferred{0};
static_assert(std::atomic<bool>::is_always_lock_free && std::atomic<int>::is_always_lock_free,
              "the handler's flags must be lock-free to be async-signal-safe");

// Appends s to buf (of capacity cap) with nothing but async-signal-safe code.
void Append(char *buf, size_t cap, const char *s) {
    size_t n = std::strlen(buf);
    while (*s && n + 1 < cap) buf[n++] = *s++;
    buf[n] = '\0';
}

const char *ShortName(int sig) {
    switch (sig) {
        case SIGINT: return "SIGINT";
        case SIGTERM: return "SIGTERM";
        case SIGHUP: return "SIGHUP";
        case SIGPIPE: return "SIGPIPE";
        default: return nullptr;
    }
}

void OnSignal(int sig) {
    const int savedErrno = errno;
    const pid_t child = gChild.load();
    if (child > 0 && sig != SIGPIPE) {
        kill(child, sig);
        int none = 0;
        gForwarded.compare_exchange_strong(none, sig);
        errno = savedErrno;
        return;
    }
    if (gDefer.load() && sig != SIGPIPE) {
        int none = 0;
        if (gDeferred.compare_exchange_strong(none, sig)) {
            errno = savedErrno;
            return;
        }
    }
    RemoveTemporariesForSignal();
    if (sig != SIGPIPE) {
        char line[128] = "";
        Append(line, sizeof line, gProgram);
        Append(line, sizeof line, ": interrupted by ");
        Append(line, sizeof line, ShortName(sig) ? ShortName(sig) : "a signal");
        Append(line, sizeof line, "\n");
        ssize_t ignored = write(2, line, std::strlen(line));
        (void)ignored;
    }
    _exit(128 + sig);
}

}  // namespace

void InstallSignalCleanup(const char *program) {
    gProgram[0] = '\0';
    Append(gProgram, sizeof gProgram, program);
    struct sigaction action {};
    action.sa_handler = OnSignal;
    sigemptyset(&action.sa_mask);
    AddCleanupSignals(&action.sa_mask);  // one handler at a time
    action.sa_flags = SA_RESTART;
    for (int sig : {SIGINT, SIGTERM, SIGHUP, SIGPIPE}) {
        struct sigaction old {};
        if (sigaction(sig, nullptr, &old) == 0 && old.sa_handler == SIG_IGN) continue;
        sigaction(sig, &action, nullptr);
    }
}

void ForwardSignalsTo(pid_t child) { gChild.store(child); }

int ForwardedSignal() { return gForwarded.load(); }

void DeferInterrupts(bool on) { gDefer.store(on); }

int DeferredSignal() { return gDeferred.load(); }

std::string SignalName(int sig) {
    const char *name = ShortName(sig);
    return name ? name : "signal " + std::to_string(sig);
}

}  // namespace mg
