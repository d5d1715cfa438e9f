#include "stages/run/pipeline.h"

#include <dirent.h>
#include <fcntl.h>
#include <sys/prctl.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cctype>
#include <cerrno>
#include <climits>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <stdexcept>

#include "formats/common/atomic_file.h"
#include "stages/core/signals.h"
#include "stages/core/stats.h"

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

namespace {

// Starts argv in a child that gets SIGTERM when this process dies. The fatal signals are held
// off from before the fork until the child is named as their forwarding target, so that none
// arrives in between and leaves the child orphaned; the child restores the mask before exec.
// A failed exec is reported through a close-on-exec pipe.
pid_t Spawn(const std::vector<std::string> &argv) {
    std::vector<char *> cargv;
    for (const auto &a : argv) cargv.push_back(const_cast<char *>(a.c_str()));
    cargv.push_back(nullptr);
    int report[2];
    if (pipe2(report, O_CLOEXEC) != 0)
        throw std::runtime_error("cannot start " + argv[0] + ": " + std::strerror(errno));
    sigset_t fatal, old;
    sigemptyset(&fatal);
    AddCleanupSignals(&fatal);
    sigprocmask(SIG_BLOCK, &fatal, &old);
    const pid_t parent = getpid();
    const pid_t pid = fork();
    if (pid == 0) {
        close(report[0]);
        prctl(PR_SET_PDEATHSIG, SIGTERM);
        if (getppid() != parent) _exit(128 + SIGTERM);  // the parent died before prctl
        sigprocmask(SIG_SETMASK, &old, nullptr);
        execv(cargv[0], cargv.data());
        const int e = errno;
        ssize_t ignored = write(report[1], &e, sizeof e);
        (void)ignored;
        _exit(127);
    }
    const int forkErrno = errno;
    if (pid > 0) ForwardSignalsTo(pid);
    sigprocmask(SIG_SETMASK, &old, nullptr);
    close(report[1]);
    if (pid < 0) {
        close(report[0]);
        throw std::runtime_error("cannot start " + argv[0] + ": " + std::strerror(forkErrno));
    }
    int execErrno = 0;
    ssize_t got;
    while ((got = read(report[0], &execErrno, sizeof execErrno)) < 0 && errno == EINTR) {
    }
    close(report[0]);
    if (got == sizeof execErrno) {
        ForwardSignalsTo(0);
        waitpid(pid, nullptr, 0);
        throw std::runtime_error("cannot start " + argv[0] + ": " + std::strerror(execErrno));
    }
    return pid;
}

}  // namespace

double RunStage(const std::vector<std::string> &argv, bool echo) {
    std::string line;
    for (const auto &a : argv) line += (line.empty() ? "" : " ") + a;
    if (echo) std::fprintf(stderr, "mg-run: %s\n", line.c_str());
    double start = NowSeconds();
    const pid_t pid = Spawn(argv);
    // Wait without reaping first (WNOWAIT): the pid stays the stage's until the signals are no
    // longer forwarded to it.
    siginfo_t info{};
    while (waitid(P_PID, id_t(pid), &info, WEXITED | WNOWAIT) != 0)
        if (errno != EINTR) throw std::runtime_error("waitid failed for " + argv[0]);
    ForwardSignalsTo(0);
    int status = 0;
    while (waitpid(pid, &status, 0) < 0)
        if (errno != EINTR) throw std::runtime_error("waitpid failed for " + argv[0]);
    const int stageStatus = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    if (const int sig = ForwardedSignal()) {
        const size_t slash = argv[0].rfind('/');
        throw Interrupted("interrupted by " + SignalName(sig) + " while " +
                              argv[0].substr(slash == std::string::npos ? 0 : slash + 1) +
                              " ran (it exited with status " + std::to_string(stageStatus) +
                              "); finished steps are kept: run again to resume",
                          stageStatus != 0 ? stageStatus : 128 + sig);
    }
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

void RemoveStaleLayerFiles(const std::string &dir, int count) {
    DIR *d = opendir(dir.c_str());
    if (!d) return;
    std::vector<std::string> stale;
    for (dirent *e; (e = readdir(d)) != nullptr;) {
        const std::string name = e->d_name;
        size_t digits = 0;
        while (5 + digits < name.size() && std::isdigit(static_cast<unsigned char>(name[5 + digits])))
            ++digits;
        if (name.rfind("layer", 0) != 0 || digits == 0) continue;
        const std::string rest = name.substr(5 + digits);
        if (rest != ".mglayer" && rest != ".json") continue;
        const int level = digits <= 6 ? std::stoi(name.substr(5, digits)) : -1;
        char current[16];
        std::snprintf(current, sizeof current, "layer%02d", level);
        if (level >= 0 && level < count && name.substr(0, 5 + digits) == current) continue;
        stale.push_back(dir + "/" + name);
    }
    closedir(d);
    for (const std::string &path : stale) std::remove(path.c_str());
}

}  // namespace mg
