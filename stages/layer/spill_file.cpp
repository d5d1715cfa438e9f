#include "stages/layer/spill_file.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <vector>

#include "formats/common/format_error.h"

namespace mg {

SpillFile::SpillFile(const std::string &dir) {
    std::string pattern = (dir.empty() ? std::string(".") : dir) + "/mg-layer-spill.XXXXXX";
    std::vector<char> buf(pattern.begin(), pattern.end());
    buf.push_back('\0');
    fd_ = mkstemp(buf.data());
    name_ = buf.data();
    if (fd_ < 0)
        throw FormatError(pattern, FormatError::kNoOffset,
                          std::string("cannot create a scratch file: ") + std::strerror(errno));
    if (unlink(name_.c_str()) != 0) {
        int e = errno;
        close(fd_);
        throw FormatError(name_, FormatError::kNoOffset,
                          std::string("cannot unlink the scratch file: ") + std::strerror(e));
    }
}

SpillFile::~SpillFile() {
    if (fd_ >= 0) close(fd_);
}

void SpillFile::Append(const void *data, size_t bytes) {
    const char *p = static_cast<const char *>(data);
    while (bytes > 0) {
        ssize_t n = pwrite(fd_, p, bytes, off_t(size_));
        if (n < 0 && errno == EINTR) continue;
        if (n <= 0)
            throw FormatError(name_, size_,
                              std::string("scratch write failed: ") +
                                  (n < 0 ? std::strerror(errno) : "no progress"));
        p += n;
        bytes -= size_t(n);
        size_ += uint64_t(n);
    }
}

void SpillFile::ReadAt(uint64_t offset, void *data, size_t bytes) const {
    char *p = static_cast<char *>(data);
    while (bytes > 0) {
        ssize_t n = pread(fd_, p, bytes, off_t(offset));
        if (n < 0 && errno == EINTR) continue;
        if (n <= 0)
            throw FormatError(name_, offset,
                              std::string("scratch read failed: ") +
                                  (n < 0 ? std::strerror(errno) : "short read"));
        p += n;
        bytes -= size_t(n);
        offset += uint64_t(n);
    }
}

std::string SpillDirectoryFor(const std::string &dir, const std::string &outputPath) {
    if (!dir.empty()) return dir;
    if (!outputPath.empty() && outputPath != "-") {
        size_t slash = outputPath.find_last_of('/');
        if (slash == std::string::npos) return ".";
        return slash == 0 ? "/" : outputPath.substr(0, slash);
    }
    const char *tmp = std::getenv("TMPDIR");
    return tmp && *tmp ? tmp : "/tmp";
}

}  // namespace mg
