#pragma once
// A scratch file for the out-of-core build that exists only as an open descriptor: created in a
// directory and unlinked at once, so nothing is left on disk however the process ends (error,
// signal, crash). Appends and positioned reads; every short read or write is an error.
#include <cstddef>
#include <cstdint>
#include <string>

namespace mg {

class SpillFile {
   public:
    explicit SpillFile(const std::string &dir);
    ~SpillFile();
    SpillFile(const SpillFile &) = delete;
    SpillFile &operator=(const SpillFile &) = delete;

    void Append(const void *data, size_t bytes);
    void ReadAt(uint64_t offset, void *data, size_t bytes) const;
    uint64_t size() const { return size_; }
    const std::string &name() const { return name_; }  // as created (already unlinked)

   private:
    int fd_ = -1;
    uint64_t size_ = 0;
    std::string name_;
};

// Where the out-of-core build puts its scratch files: `dir` when given, else the output's
// directory (a disk, not tmpfs whose pages would count against memory), else $TMPDIR or /tmp.
std::string SpillDirectoryFor(const std::string &dir, const std::string &outputPath);

}  // namespace mg
