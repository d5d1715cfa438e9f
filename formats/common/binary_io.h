#pragma once
// Little-endian fixed-width reading with bounds checks: every short read is a FormatError at
// the byte offset where it happened. ByteReader reads a span in memory (a mapped file);
// FileReader streams from a FILE* (pipes, files larger than memory).
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <string>
#include <type_traits>
#include <vector>

#include "formats/common/format_error.h"

namespace mg {

static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__, "formats assume a little-endian host");

class ByteReader {
  public:
    ByteReader(const unsigned char *data, size_t size, std::string path, uint64_t base = 0)
        : data_(data), size_(size), path_(std::move(path)), base_(base) {}

    template <typename T>
    T Read() {
        static_assert(std::is_trivially_copyable_v<T>);
        T v;
        ReadBytes(&v, sizeof v);
        return v;
    }
    void ReadBytes(void *dst, size_t n) {
        Need(n);
        std::memcpy(dst, data_ + pos_, n);
        pos_ += n;
    }
    const unsigned char *Take(size_t n) {
        Need(n);
        const unsigned char *p = data_ + pos_;
        pos_ += n;
        return p;
    }
    void Need(size_t n) const {
        if (n > size_ - pos_)
            throw FormatError(path_, Offset(), "truncated: needs " + std::to_string(n) +
                                                   " more bytes, " + std::to_string(size_ - pos_) +
                                                   " left");
    }
    uint64_t Offset() const { return base_ + pos_; }
    size_t Position() const { return pos_; }
    size_t Remaining() const { return size_ - pos_; }
    void Seek(size_t pos) { pos_ = pos; }
    const std::string &path() const { return path_; }
    [[noreturn]] void Fail(const std::string &what) const { throw FormatError(path_, Offset(), what); }
    [[noreturn]] void FailAt(uint64_t offset, const std::string &what) const {
        throw FormatError(path_, offset, what);
    }

  private:
    const unsigned char *data_;
    size_t size_;
    size_t pos_ = 0;
    std::string path_;
    uint64_t base_;
};

class FileReader {
  public:
    // path "-" reads stdin. Throws FormatError when the file cannot be opened.
    explicit FileReader(const std::string &path);
    ~FileReader();
    FileReader(const FileReader &) = delete;
    FileReader &operator=(const FileReader &) = delete;

    // Reads exactly n bytes or throws "truncated" at the current offset.
    void ReadBytes(void *dst, size_t n);
    // Reads up to n bytes; returns how many (0 at end of file).
    size_t ReadSome(void *dst, size_t n);
    template <typename T>
    T Read() {
        T v;
        ReadBytes(&v, sizeof v);
        return v;
    }
    uint64_t Offset() const { return offset_; }
    const std::string &path() const { return path_; }
    // Size of a regular file, or -1 for a pipe.
    int64_t FileSize() const { return fileSize_; }
    [[noreturn]] void Fail(const std::string &what) const { throw FormatError(path_, offset_, what); }

  private:
    std::string path_;
    FILE *file_ = nullptr;
    uint64_t offset_ = 0;
    int64_t fileSize_ = -1;
};

// The first n bytes of stdin (fewer when it ends sooner), read so that they are not lost: the
// next FileReader or MappedFile of "-" starts with them again. This is how a stream is told
// apart by its magic before a reader takes it. Throws FormatError("-", ...) on a read error.
size_t PeekStdin(unsigned char *dst, size_t n);
// Hands out (and forgets) up to n bytes that PeekStdin read: for the readers of "-".
size_t TakePeekedStdin(void *dst, size_t n);

// Bytes as a quoted string for error messages: printable ASCII as is, the rest as \xNN
// (what a wrong magic number looked like).
std::string PrintableBytes(const unsigned char *bytes, size_t n);

// Appends fixed-width values to a byte vector (headers are assembled in memory, then written).
class ByteWriter {
  public:
    template <typename T>
    void Write(const T &v) {
        static_assert(std::is_trivially_copyable_v<T>);
        WriteBytes(&v, sizeof v);
    }
    void WriteBytes(const void *src, size_t n) {
        const auto *p = static_cast<const unsigned char *>(src);
        bytes_.insert(bytes_.end(), p, p + n);
    }
    void PadTo(size_t alignment) {
        while (bytes_.size() % alignment) bytes_.push_back(0);
    }
    std::vector<unsigned char> &bytes() { return bytes_; }
    size_t size() const { return bytes_.size(); }

  private:
    std::vector<unsigned char> bytes_;
};

}  // namespace mg
