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
double RunStage(const std::vector<std::string> &argv, bool echo);

// Size of a file in bytes, 0 when it does not exist.
unsigned long long FileBytes(const std::string &path);

}  // namespace mg
