#pragma once
// A read-only view of a whole file: mmap for regular files (paged by the OS, nothing copied),
// a heap buffer for pipes and "-" (stdin), which cannot be mapped.
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace mg {

class MappedFile {
  public:
    explicit MappedFile(const std::string &path);
    ~MappedFile();
    MappedFile(const MappedFile &) = delete;
    MappedFile &operator=(const MappedFile &) = delete;

    const unsigned char *data() const { return data_; }
    size_t size() const { return size_; }
    const std::string &path() const { return path_; }
    bool IsMapped() const { return mapped_; }

    // Hints to the OS: madvise(WILLNEED/DONTNEED/RANDOM) on [offset, offset+size).
    void AdviseRandom() const;
    void Release(size_t offset, size_t size) const;

  private:
    std::string path_;
    const unsigned char *data_ = nullptr;
    size_t size_ = 0;
    bool mapped_ = false;
    std::vector<unsigned char> buffer_;
};

}  // namespace mg
