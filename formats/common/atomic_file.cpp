#include "formats/common/atomic_file.h"

#include <unistd.h>

#include <cerrno>
#include <cstring>

#include "formats/common/format_error.h"

namespace mg {

AtomicOutputFile::AtomicOutputFile(std::string path) : path_(std::move(path)) {
    if (IsStdout()) {
        file_ = stdout;
        return;
    }
    tmpPath_ = path_ + ".tmp." + std::to_string(getpid());
    file_ = std::fopen(tmpPath_.c_str(), "wb");
    if (!file_)
        throw FormatError(path_, FormatError::kNoOffset,
                          "cannot create: " + std::string(std::strerror(errno)));
    std::setvbuf(file_, nullptr, _IOFBF, 1 << 20);
}

AtomicOutputFile::~AtomicOutputFile() {
    if (IsStdout() || committed_) return;
    if (file_) std::fclose(file_);
    std::remove(tmpPath_.c_str());
}

void AtomicOutputFile::Write(const void *data, size_t size) {
    if (size == 0) return;
    // The offset is the first byte that did not go out (not the start of this call): on a
    // full disk it says how far the file got.
    const size_t written = std::fwrite(data, 1, size, file_);
    if (written != size)
        throw FormatError(path_, offset_ + written,
                          "write failed: " + std::string(std::strerror(errno)));
    offset_ += size;
}

void AtomicOutputFile::Commit() {
    if (committed_) return;
    if (std::fflush(file_) != 0)
        throw FormatError(path_, offset_, "write failed: " + std::string(std::strerror(errno)));
    if (IsStdout()) {
        committed_ = true;
        return;
    }
    if (fsync(fileno(file_)) != 0 && errno != EINVAL)
        throw FormatError(path_, offset_, "fsync failed: " + std::string(std::strerror(errno)));
    int closeResult = std::fclose(file_);
    file_ = nullptr;
    if (closeResult != 0)
        throw FormatError(path_, offset_, "close failed: " + std::string(std::strerror(errno)));
    if (std::rename(tmpPath_.c_str(), path_.c_str()) != 0)
        throw FormatError(path_, FormatError::kNoOffset,
                          "rename failed: " + std::string(std::strerror(errno)));
    committed_ = true;
}

}  // namespace mg
