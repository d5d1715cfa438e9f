#include "formats/common/mapped_file.h"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <algorithm>
#include <cstring>

#include "formats/common/binary_io.h"
#include "formats/common/format_error.h"

namespace mg {

MappedFile::MappedFile(const std::string &path) : path_(path) {
    int fd = path == "-" ? 0 : open(path.c_str(), O_RDONLY);
    if (fd < 0)
        throw FormatError(path, FormatError::kNoOffset,
                          "cannot open: " + std::string(std::strerror(errno)));
    struct stat st {};
    if (fstat(fd, &st) == 0 && S_ISREG(st.st_mode) && path != "-") {
        size_ = static_cast<size_t>(st.st_size);
        if (size_ > 0) {
            void *p = mmap(nullptr, size_, PROT_READ, MAP_PRIVATE, fd, 0);
            if (p == MAP_FAILED) {
                int e = errno;
                close(fd);
                throw FormatError(path, FormatError::kNoOffset,
                                  "cannot map: " + std::string(std::strerror(e)));
            }
            data_ = static_cast<const unsigned char *>(p);
            mapped_ = true;
        }
        close(fd);
        return;
    }
    // Not mappable (pipe, stdin): read it all, starting with what PeekStdin took.
    unsigned char chunk[1 << 16];
    if (fd == 0)
        for (size_t n; (n = TakePeekedStdin(chunk, sizeof chunk)) > 0;)
            buffer_.insert(buffer_.end(), chunk, chunk + n);
    for (;;) {
        ssize_t n = read(fd, chunk, sizeof chunk);
        if (n < 0 && errno == EINTR) continue;
        if (n < 0) {
            int e = errno;
            if (fd != 0) close(fd);
            throw FormatError(path, buffer_.size(), "read error: " + std::string(std::strerror(e)));
        }
        if (n == 0) break;
        buffer_.insert(buffer_.end(), chunk, chunk + n);
    }
    if (fd != 0) close(fd);
    data_ = buffer_.data();
    size_ = buffer_.size();
}

MappedFile::~MappedFile() {
    if (mapped_) munmap(const_cast<unsigned char *>(data_), size_);
}

void MappedFile::AdviseRandom() const {
    if (!mapped_) return;
    madvise(const_cast<unsigned char *>(data_), size_, MADV_RANDOM);
    // No huge-page mappings: a random touch would make a whole 2 MiB folio resident.
    madvise(const_cast<unsigned char *>(data_), size_, MADV_NOHUGEPAGE);
}

void MappedFile::Release(size_t offset, size_t size) const {
    if (!mapped_ || offset >= size_) return;
    long page = sysconf(_SC_PAGESIZE);
    size_t begin = offset / page * page;
    size_t end = std::min(size_, offset + size);
    madvise(const_cast<unsigned char *>(data_) + begin, end - begin, MADV_DONTNEED);
}

}  // namespace mg
