#pragma once
// mg-run's plumbing: find the sibling stage executables and run them as separate processes,
// as a shell pipeline would (each stage reads one file and writes one file).
#include <string>
#include <vector>

namespace mg {

// Directory holding this executable (from /proc/self/exe).
std::string ExecutableDir();

// Runs argv[0] with the arguments, waits, and throws std::runtime_error naming the command
// when it cannot start or exits non-zero. Returns the wall time in seconds.
//
// Signals: while the stage runs, SIGINT, SIGTERM and SIGHUP sent to this process are passed on
// to it (stages/core/signals.h); once it has ended, RunStage throws Interrupted with the
// stage's exit status (128 + signal when it ended by one, or 128 + the signal received when it
// finished anyway). The stage also gets SIGTERM should this process die first, even by
// SIGKILL (PR_SET_PDEATHSIG), so no stage outlives mg-run.
double RunStage(const std::vector<std::string> &argv, bool echo);

// Removes dir/layerN.mglayer and dir/layerN.json (any number of digits) except those of the
// chain mg-run just made, layer00 ... layer(count-1): an earlier run's deeper layers, or its
// one-digit names, would otherwise sit beside this chain.
void RemoveStaleLayerFiles(const std::string &dir, int count);

// Size of a file in bytes, 0 when it does not exist.
unsigned long long FileBytes(const std::string &path);

}  // namespace mg
