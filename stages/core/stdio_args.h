#pragma once
// "-" on a command line means stdin for an input and stdout for an output (STYLE.md). Where a
// stream cannot work, the program refuses it with one line instead of reading or writing a
// file named "-".
#include <string>
#include <utility>
#include <vector>

namespace mg {

// Throws UsageError("-: <what> cannot come from stdin (<why>)") when path is "-".
void RefuseStdin(const std::string &path, const std::string &what, const std::string &why);

// Throws UsageError when more than one of the (option, path) pairs is "-": they would share
// stdout.
void AtMostOneStdout(const std::vector<std::pair<std::string, std::string>> &outputs);

}  // namespace mg
