#include "stages/run/pipeline.h"

#include <spawn.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <climits>
#include <cstdio>
#include <cstring>
#include <stdexcept>

#include "stages/core/stats.h"

extern char **environ;

namespace mg {

std::string ExecutableDir() {
    char buf[PATH_MAX];
    ssize_t n = readlink("/proc/self/exe", buf, sizeof buf - 1);
    if (n <= 0) return ".";
    buf[n] = 0;
    std::string path(buf);
    size_t slash = path.rfind('/');
    return slash == std::string::npos ? "." : path.substr(0, slash);
}

double RunStage(const std::vector<std::string> &argv, bool echo) {
    std::string line;
    for (const auto &a : argv) line += (line.empty() ? "" : " ") + a;
    if (echo) std::fprintf(stderr, "mg-run: %s\n", line.c_str());
    std::vector<char *> cargv;
    for (const auto &a : argv) cargv.push_back(const_cast<char *>(a.c_str()));
    cargv.push_back(nullptr);
    double start = NowSeconds();
    pid_t pid;
    int rc = posix_spawn(&pid, cargv[0], nullptr, nullptr, cargv.data(), environ);
    if (rc != 0) throw std::runtime_error("cannot start " + argv[0] + ": " + std::strerror(rc));
    int status = 0;
    while (waitpid(pid, &status, 0) < 0)
        if (errno != EINTR) throw std::runtime_error("waitpid failed for " + argv[0]);
    if (!WIFEXITED(status) || WEXITSTATUS(status) != 0)
        throw std::runtime_error("stage failed (" +
                                 (WIFEXITED(status) ? "exit status " + std::to_string(WEXITSTATUS(status))
                                                    : std::string("killed by a signal")) +
                                 "): " + line);
    return NowSeconds() - start;
}

unsigned long long FileBytes(const std::string &path) {
    struct stat st {};
    return stat(path.c_str(), &st) == 0 ? (unsigned long long)st.st_size : 0ull;
}

}  // namespace mg
