#include "formats/common/binary_io.h"

#include <sys/stat.h>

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

size_t FileReader::ReadSome(void *dst, size_t n) {
    size_t got = std::fread(dst, 1, n, file_);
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
