#pragma once
// Shared by the fuzz targets: a private temporary directory per process (readers take paths,
// so each input is written to a file there), little-endian field access for the checksum
// repair helpers, and FUZZ_CHECK, which aborts so that libFuzzer and the replay both report it.
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#define FUZZ_CHECK(cond)                                                                       \
    do {                                                                                       \
        if (!(cond)) {                                                                         \
            std::fprintf(stderr, "%s:%d: FUZZ_CHECK failed: %s\n", __FILE__, __LINE__, #cond); \
            std::abort();                                                                      \
        }                                                                                      \
    } while (0)

namespace mg::fuzz {

using Bytes = std::vector<uint8_t>;

// A directory only this process writes to, so relative URIs in a fuzzed glTF can only reach
// the files the target wrote itself; removed at exit.
inline const std::string &TempDir() {
    static std::string dir = [] {
        const char *base = std::getenv("TMPDIR");
        std::string pattern = std::string(base && *base ? base : "/tmp") + "/mg-fuzz-XXXXXX";
        std::vector<char> buf(pattern.begin(), pattern.end());
        buf.push_back('\0');
        if (!mkdtemp(buf.data())) {
            std::perror("mkdtemp");
            std::abort();
        }
        return std::string(buf.data());
    }();
    return dir;
}

inline std::vector<std::string> &WrittenFiles() {
    static std::vector<std::string> files;
    return files;
}

inline void RemoveTempFiles() {
    for (const std::string &f : WrittenFiles()) std::remove(f.c_str());
    rmdir(TempDir().c_str());
}

// Writes bytes to TempDir()/name (replacing it) and returns the path.
inline std::string WriteTemp(const std::string &name, const void *data, size_t size) {
    // Construct both statics before registering, so they outlive the exit handler.
    static bool registered = (TempDir(), WrittenFiles(), std::atexit(RemoveTempFiles), true);
    (void)registered;
    std::string path = TempDir() + "/" + name;
    FILE *f = std::fopen(path.c_str(), "wb");
    if (!f || (size && std::fwrite(data, 1, size, f) != size) || std::fclose(f) != 0) {
        std::perror(path.c_str());
        std::abort();
    }
    bool known = false;
    for (const std::string &w : WrittenFiles()) known = known || w == path;
    if (!known) WrittenFiles().push_back(path);
    return path;
}
inline std::string WriteTemp(const std::string &name, const Bytes &b) {
    return WriteTemp(name, b.data(), b.size());
}

template <typename T>
T Get(const Bytes &b, size_t at) {
    T v;
    std::memcpy(&v, b.data() + at, sizeof v);
    return v;
}
template <typename T>
void Put(Bytes *b, size_t at, T v) {
    std::memcpy(b->data() + at, &v, sizeof v);
}

}  // namespace mg::fuzz
