#pragma once
// Fatal signals end every program cleanly. SIGINT, SIGTERM and SIGHUP remove the temporaries
// registered by formats/common/atomic_file.h (outputs being written, scratch copies), print
// "<program>: interrupted by SIG..." and exit with status 128 + the signal number; SIGPIPE (the
// reader of our stdout went away) does the same without the message. A signal that was ignored
// when the program started (nohup, a background job of a non-interactive shell) stays ignored.
//
// A program that runs others (mg-run) names its running child: the signal is then passed on
// to the child, and the program goes on waiting for it; ForwardedSignal() says which came.
#include <sys/types.h>

#include <stdexcept>
#include <string>

namespace mg {

// Installs the handlers; RunMain (cli.h) calls it first thing. `program` is kept for the message.
void InstallSignalCleanup(const char *program);

// While child > 0, SIGINT, SIGTERM and SIGHUP are passed on to it instead (0: handle them here).
void ForwardSignalsTo(pid_t child);
// The first signal passed on to a child, or 0.
int ForwardedSignal();

// While deferring (mg-render's progressive passes), the first SIGINT, SIGTERM or SIGHUP is only
// recorded (an atomic store: nothing else runs in the handler), so that the program can finish
// what it holds and exit by itself; a second one ends the program as above. DeferredSignal()
// is the recorded signal, or 0. Deferring off again keeps the record.
void DeferInterrupts(bool on);
int DeferredSignal();

// "SIGINT", "SIGTERM", ... ("signal N" for others).
std::string SignalName(int sig);

// Thrown to end the program with a given status after an interrupt, once the destructors have
// run (RunMain prints what() and returns status()).
class Interrupted : public std::runtime_error {
  public:
    Interrupted(const std::string &what, int status) : std::runtime_error(what), status_(status) {}
    int status() const { return status_; }

  private:
    int status_;
};

}  // namespace mg
