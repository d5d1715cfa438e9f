#pragma once
// Output files that never appear partially written, and temporaries that do not outlive their
// writer.
//
// How an output path is written (ClassifyOutput):
//   "-"                         stdout, as the bytes come;
//   anything not a regular file a character or block device (/dev/null), a FIFO: opened and
//                               written in place, never replaced;
//   a regular file, or nothing  bytes go to "<path>.tmp.<pid>"; only Commit() flushes, fsyncs
//                               and renames them over the path. A symbolic link to a regular
//                               file is replaced through: the rename lands on its target.
// A directory is an error. An AtomicOutputFile destroyed without Commit() (an exception, an
// error) removes its temporary.
//
// Temporaries are registered while they exist, so that the handler of a fatal signal
// (stages/core/signals.h) removes them: RemoveTemporariesForSignal(). A writer killed by
// SIGKILL cannot clean up; its "<path>.tmp.<pid>" is removed by the next writer of the same
// path, once that pid is not alive and no process holds the file's lock (every writer holds an
// flock on its temporary, which also protects a live writer on another host of a shared
// directory, whose pid means nothing here).
#include <csignal>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <memory>
#include <string>

namespace mg {

enum class OutputKind { kStdout, kInPlace, kReplace };

// Classifies path (above). For kReplace, *finalPath is what the rename replaces (the path, or
// a symbolic link's target); otherwise the path itself. Throws FormatError for a directory.
OutputKind ClassifyOutput(const std::string &path, std::string *finalPath);

// "<finalPath>.tmp.<pid>", created (after removing the stale temporaries of finalPath),
// locked and registered; removed again by the destructor unless RenameIntoPlace() succeeded.
class TemporaryFile {
  public:
    // Throws FormatError(finalPath, ...) when the temporary cannot be created.
    explicit TemporaryFile(std::string finalPath);
    ~TemporaryFile();
    TemporaryFile(const TemporaryFile &) = delete;
    TemporaryFile &operator=(const TemporaryFile &) = delete;

    int fd() const { return fd_; }
    const std::string &path() const { return tmpPath_; }
    // fsyncs and closes the temporary, then renames it over finalPath. `offset` only goes into
    // error messages (how far the file got). Throws FormatError.
    void RenameIntoPlace(uint64_t offset);

  private:
    std::string finalPath_, tmpPath_;
    int fd_ = -1;
    int slot_ = -1;
};

// Removes "<finalPath>.tmp.<pid>" files whose pid is not alive and that no process has locked.
// Returns how many were removed. TemporaryFile calls it before creating its own.
int RemoveStaleTemporaries(const std::string &finalPath);

class AtomicOutputFile {
  public:
    explicit AtomicOutputFile(std::string path);
    ~AtomicOutputFile();
    AtomicOutputFile(const AtomicOutputFile &) = delete;
    AtomicOutputFile &operator=(const AtomicOutputFile &) = delete;

    // Throws FormatError (path, offset of the failed write) on a short write, e.g. a full disk.
    void Write(const void *data, size_t size);
    uint64_t Offset() const { return offset_; }
    void Commit();

    const std::string &path() const { return path_; }
    bool IsStdout() const { return kind_ == OutputKind::kStdout; }
    // Written straight to the path (stdout, a device, a FIFO): nothing is renamed.
    bool InPlace() const { return kind_ != OutputKind::kReplace; }

  private:
    std::string path_;
    OutputKind kind_;
    std::unique_ptr<TemporaryFile> temp_;  // kReplace only
    FILE *file_ = nullptr;
    uint64_t offset_ = 0;
    bool committed_ = false;
};

// The signals whose handler removes the registered temporaries (stages/core/signals.cpp
// installs it). Creating and registering a temporary holds them off in the calling thread.
void AddCleanupSignals(sigset_t *set);

// The registry behind TemporaryFile, for temporaries made otherwise (mkstemp): at most 64 at
// once; RegisterTemporary returns -1 when it is full or the path is too long.
int RegisterTemporary(const std::string &path);
void UnregisterTemporary(int slot);
// Unlinks every registered temporary. Async-signal-safe: for a signal handler. When another
// thread is creating a temporary, it waits for it (at most 0.2 s).
void RemoveTemporariesForSignal();

// Holds off the cleanup signals in this thread and makes RemoveTemporariesForSignal() wait,
// for the time of a create-and-register or rename-and-unregister step.
class TemporaryChange {
  public:
    TemporaryChange();
    ~TemporaryChange();
    TemporaryChange(const TemporaryChange &) = delete;
    TemporaryChange &operator=(const TemporaryChange &) = delete;

  private:
    sigset_t old_;
};

}  // namespace mg
