#include "formats/common/binary_io.h"

#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>

namespace mg {

FileReader::FileReader(const std::string &path) : path_(path) {
    file_ = path == "-" ? stdin : std::fopen(path.c_str(), "rb");
    if (!file_)
        throw FormatError(path, FormatError::kNoOffset,
                          "cannot open: " + std::string(std::strerror(errno)));
    struct stat st {};
    if (fstat(fileno(file_), &st) == 0 && S_ISREG(st.st_mode)) fileSize_ = st.st_size;
}

FileReader::~FileReader() {
    if (file_ && file_ != stdin) std::fclose(file_);
}

namespace {
// What PeekStdin read from descriptor 0 and no reader has taken yet.
std::vector<unsigned char> gPeeked;
size_t gPeekedTaken = 0;
}  // namespace

size_t PeekStdin(unsigned char *dst, size_t n) {
    // Read with read(2), not stdio: MappedFile reads descriptor 0 directly, and stdio's buffer
    // would hide what it read ahead.
    while (gPeeked.size() - gPeekedTaken < n) {
        unsigned char buf[64];
        const size_t want = std::min(sizeof buf, n - (gPeeked.size() - gPeekedTaken));
        const ssize_t got = read(0, buf, want);
        if (got < 0 && errno == EINTR) continue;
        if (got < 0)
            throw FormatError("-", gPeeked.size(), "read error: " + std::string(std::strerror(errno)));
        if (got == 0) break;
        gPeeked.insert(gPeeked.end(), buf, buf + got);
    }
    const size_t have = std::min(n, gPeeked.size() - gPeekedTaken);
    std::memcpy(dst, gPeeked.data() + gPeekedTaken, have);
    return have;
}

size_t TakePeekedStdin(void *dst, size_t n) {
    const size_t have = std::min(n, gPeeked.size() - gPeekedTaken);
    std::memcpy(dst, gPeeked.data() + gPeekedTaken, have);
    gPeekedTaken += have;
    return have;
}

size_t FileReader::ReadSome(void *dst, size_t n) {
    size_t peeked = file_ == stdin ? TakePeekedStdin(dst, n) : 0;
    size_t got = peeked + std::fread(static_cast<unsigned char *>(dst) + peeked, 1, n - peeked, file_);
    if (got < n && std::ferror(file_))
        throw FormatError(path_, offset_ + got, "read error: " + std::string(std::strerror(errno)));
    offset_ += got;
    return got;
}

void FileReader::ReadBytes(void *dst, size_t n) {
    uint64_t start = offset_;
    size_t got = ReadSome(dst, n);
    if (got != n)
        throw FormatError(path_, start + got,
                          "truncated: needs " + std::to_string(n) + " bytes at offset " +
                              std::to_string(start) + ", file ends after " + std::to_string(got));
}

std::string PrintableBytes(const unsigned char *bytes, size_t n) {
    std::string s;
    for (size_t i = 0; i < n; ++i) {
        if (bytes[i] >= 0x20 && bytes[i] < 0x7f && bytes[i] != '\\') {
            s += char(bytes[i]);
        } else {
            char buf[8];
            std::snprintf(buf, sizeof buf, "\\x%02x", bytes[i]);
            s += buf;
        }
    }
    return "'" + s + "'";
}

}  // namespace mg
