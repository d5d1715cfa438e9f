#pragma once
// The one error type every reader and writer throws: it carries the file and the byte
// offset, so that main() can print "mg-<stage>: error: <file>: offset N: <what>".
#include <cstdint>
#include <stdexcept>
#include <string>

namespace mg {

class FormatError : public std::runtime_error {
  public:
    static constexpr uint64_t kNoOffset = ~uint64_t(0);

    FormatError(std::string path, uint64_t offset, const std::string &what)
        : std::runtime_error(Compose(path, offset, what)), path_(std::move(path)),
          offset_(offset), detail_(what) {}

    const std::string &path() const { return path_; }
    uint64_t offset() const { return offset_; }
    const std::string &detail() const { return detail_; }

  private:
    static std::string Compose(const std::string &path, uint64_t offset, const std::string &w) {
        if (offset == kNoOffset) return path + ": " + w;
        return path + ": offset " + std::to_string(offset) + ": " + w;
    }
    std::string path_;
    uint64_t offset_;
    std::string detail_;
};

}  // namespace mg
