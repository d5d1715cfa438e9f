#pragma once
// Output files that never appear partially written: bytes go to "<path>.tmp.<pid>", and only
// Commit() flushes, fsyncs and renames them into place. A destructor without Commit() (an
// exception, an error) removes the temporary. "-" writes straight to stdout.
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <string>

namespace mg {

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
    bool IsStdout() const { return path_ == "-"; }

  private:
    std::string path_;
    std::string tmpPath_;
    FILE *file_ = nullptr;
    uint64_t offset_ = 0;
    bool committed_ = false;
};

// Removes stale temporaries of a path left by a killed process is NOT done automatically:
// they carry the dead pid in their name and never shadow the final name.

}  // namespace mg
