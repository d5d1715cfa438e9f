#include "formats/common/atomic_file.h"

#include <dirent.h>
#include <fcntl.h>
#include <pthread.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <climits>
#include <cstdlib>
#include <cstring>

#include "formats/common/format_error.h"

namespace mg {

// Registry of temporaries -----------------------------------------------------------------------

namespace {

constexpr int kSlots = 64;
enum SlotState { kFree = 0, kClaimed = 1, kLive = 2 };

// Fixed storage, so that a signal handler reads it without allocating.
struct Slot {
    std::atomic<int> state{kFree};
    char path[PATH_MAX];
};
Slot gSlots[kSlots];
std::atomic<int> gChanging{0};  // threads inside a TemporaryChange

[[noreturn]] void Fail(const std::string &path, uint64_t offset, const std::string &what) {
    throw FormatError(path, offset, what + ": " + std::strerror(errno));
}

}  // namespace

void AddCleanupSignals(sigset_t *set) {
    for (int sig : {SIGINT, SIGTERM, SIGHUP, SIGPIPE}) sigaddset(set, sig);
}

TemporaryChange::TemporaryChange() {
    sigset_t set;
    sigemptyset(&set);
    AddCleanupSignals(&set);
    pthread_sigmask(SIG_BLOCK, &set, &old_);
    gChanging.fetch_add(1);
}

TemporaryChange::~TemporaryChange() {
    gChanging.fetch_sub(1);
    pthread_sigmask(SIG_SETMASK, &old_, nullptr);
}

int RegisterTemporary(const std::string &path) {
    if (path.size() >= PATH_MAX) return -1;
    for (int i = 0; i < kSlots; ++i) {
        int expected = kFree;
        if (!gSlots[i].state.compare_exchange_strong(expected, kClaimed)) continue;
        std::memcpy(gSlots[i].path, path.c_str(), path.size() + 1);
        gSlots[i].state.store(kLive);
        return i;
    }
    return -1;
}

void UnregisterTemporary(int slot) {
    if (slot >= 0 && slot < kSlots) gSlots[slot].state.store(kFree);
}

void RemoveTemporariesForSignal() {
    // A thread between creating a file and registering it (or renaming and unregistering) has
    // the signals held off, so this runs in another thread: wait for it, but not forever (it
    // could be waiting for a lock this thread's interrupted code holds).
    for (int i = 0; i < 200 && gChanging.load() > 0; ++i) {
        struct timespec ms = {0, 1000000};
        nanosleep(&ms, nullptr);
    }
    for (Slot &s : gSlots)
        if (s.state.load() == kLive) unlink(s.path);
}

// Where an output goes ---------------------------------------------------------------------------

OutputKind ClassifyOutput(const std::string &path, std::string *finalPath) {
    *finalPath = path;
    if (path == "-") return OutputKind::kStdout;
    struct stat st {};
    if (lstat(path.c_str(), &st) != 0) return OutputKind::kReplace;  // a new file
    if (S_ISLNK(st.st_mode)) {
        struct stat target {};
        if (stat(path.c_str(), &target) != 0) return OutputKind::kReplace;  // dangling: replaced
        if (S_ISREG(target.st_mode)) {
            char resolved[PATH_MAX];
            if (realpath(path.c_str(), resolved)) *finalPath = resolved;
            return OutputKind::kReplace;
        }
        st = target;
    }
    if (S_ISDIR(st.st_mode)) throw FormatError(path, FormatError::kNoOffset, "is a directory");
    return S_ISREG(st.st_mode) ? OutputKind::kReplace : OutputKind::kInPlace;
}

// Temporaries ------------------------------------------------------------------------------------

namespace {

std::string DirectoryOf(const std::string &path) {
    size_t slash = path.rfind('/');
    if (slash == std::string::npos) return ".";
    return slash == 0 ? "/" : path.substr(0, slash);
}

std::string BaseOf(const std::string &path) {
    size_t slash = path.rfind('/');
    return slash == std::string::npos ? path : path.substr(slash + 1);
}

bool ProcessAlive(long pid) { return kill(pid_t(pid), 0) == 0 || errno == EPERM; }

}  // namespace

int RemoveStaleTemporaries(const std::string &finalPath) {
    const std::string dir = DirectoryOf(finalPath), prefix = BaseOf(finalPath) + ".tmp.";
    DIR *d = opendir(dir.c_str());
    if (!d) return 0;
    int removed = 0;
    while (const dirent *e = readdir(d)) {
        const char *name = e->d_name;
        if (std::strncmp(name, prefix.c_str(), prefix.size()) != 0) continue;
        const char *digits = name + prefix.size();
        char *end = nullptr;
        const long pid = std::strtol(digits, &end, 10);
        if (*digits < '1' || *digits > '9' || *end != '\0' || pid <= 0 || pid > INT_MAX) continue;
        if (pid == getpid() || ProcessAlive(pid)) continue;
        const std::string stale = dir + "/" + name;
        const int fd = open(stale.c_str(), O_RDONLY | O_NOFOLLOW | O_CLOEXEC | O_NONBLOCK);
        if (fd < 0) continue;
        struct stat st {};
        // Its lock free: no writer anywhere holds it.
        if (fstat(fd, &st) == 0 && S_ISREG(st.st_mode) && flock(fd, LOCK_EX | LOCK_NB) == 0 &&
            unlink(stale.c_str()) == 0)
            ++removed;
        close(fd);
    }
    closedir(d);
    return removed;
}

TemporaryFile::TemporaryFile(std::string finalPath) : finalPath_(std::move(finalPath)) {
    RemoveStaleTemporaries(finalPath_);
    tmpPath_ = finalPath_ + ".tmp." + std::to_string(getpid());
    TemporaryChange change;
    slot_ = RegisterTemporary(tmpPath_);
    fd_ = open(tmpPath_.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0666);
    if (fd_ < 0) {
        UnregisterTemporary(slot_);
        Fail(finalPath_, FormatError::kNoOffset, "cannot create " + tmpPath_);
    }
    flock(fd_, LOCK_EX | LOCK_NB);  // where locks are not supported, the pid alone decides
}

TemporaryFile::~TemporaryFile() {
    if (fd_ >= 0) close(fd_);
    if (slot_ == -2) return;  // renamed
    std::remove(tmpPath_.c_str());
    UnregisterTemporary(slot_);
}

void TemporaryFile::RenameIntoPlace(uint64_t offset) {
    if (fsync(fd_) != 0 && errno != EINVAL) Fail(finalPath_, offset, "fsync failed");
    const int fd = fd_;
    fd_ = -1;
    if (close(fd) != 0) Fail(finalPath_, offset, "close failed");
    TemporaryChange change;
    if (std::rename(tmpPath_.c_str(), finalPath_.c_str()) != 0)
        Fail(finalPath_, FormatError::kNoOffset, "rename failed");
    UnregisterTemporary(slot_);
    slot_ = -2;
}

// AtomicOutputFile --------------------------------------------------------------------------------

AtomicOutputFile::AtomicOutputFile(std::string path) : path_(std::move(path)) {
    std::string finalPath;
    kind_ = ClassifyOutput(path_, &finalPath);
    if (kind_ == OutputKind::kStdout) {
        file_ = stdout;
        return;
    }
    if (kind_ == OutputKind::kInPlace) {
        file_ = std::fopen(path_.c_str(), "wb");
        if (!file_) Fail(path_, FormatError::kNoOffset, "cannot open");
    } else {
        temp_ = std::make_unique<TemporaryFile>(finalPath);
        file_ = fdopen(dup(temp_->fd()), "wb");
        if (!file_) Fail(path_, FormatError::kNoOffset, "cannot open " + temp_->path());
    }
    std::setvbuf(file_, nullptr, _IOFBF, 1 << 20);
}

AtomicOutputFile::~AtomicOutputFile() {
    if (file_ && !IsStdout()) std::fclose(file_);
    // temp_ removes the temporary unless Commit() renamed it.
}

void AtomicOutputFile::Write(const void *data, size_t size) {
    if (size == 0) return;
    // The offset is the first byte that did not go out (not the start of this call): on a
    // full disk it says how far the file got.
    const size_t written = std::fwrite(data, 1, size, file_);
    if (written != size) Fail(path_, offset_ + written, "write failed");
    offset_ += size;
}

void AtomicOutputFile::Commit() {
    if (committed_) return;
    if (std::fflush(file_) != 0) Fail(path_, offset_, "write failed");
    if (IsStdout()) {
        committed_ = true;
        return;
    }
    FILE *file = file_;
    file_ = nullptr;
    if (std::fclose(file) != 0) Fail(path_, offset_, "close failed");
    if (temp_) temp_->RenameIntoPlace(offset_);
    committed_ = true;
}

}  // namespace mg
