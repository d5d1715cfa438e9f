#include "stages/core/stdio_args.h"

#include "stages/core/cli.h"

namespace mg {

void RefuseStdin(const std::string &path, const std::string &what, const std::string &why) {
    if (path == "-") throw UsageError("-: " + what + " cannot come from stdin (" + why + ")");
}

void AtMostOneStdout(const std::vector<std::pair<std::string, std::string>> &outputs) {
    std::string first;
    for (const auto &[option, path] : outputs) {
        if (path != "-") continue;
        if (!first.empty())
            throw UsageError(first + " - and " + option + " - would both write to stdout");
        first = option;
    }
}

}  // namespace mg
