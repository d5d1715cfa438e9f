#pragma once
// Where unit tests put their files: one directory per test process, "$TMPDIR/mg-test-<pid>"
// (gtest's TempDir()), created on first use and removed with everything in it when the process
// exits. CTest runs every test case in its own process (gtest_discover_tests), so every case
// has its own directory, and the suite leaves nothing in $TMPDIR (the leftovers test checks).
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <string>

namespace mg::test {

inline void RemoveScratchDir();

inline const std::string &ScratchDir() {
    static const std::string dir = [] {
        std::string d = ::testing::TempDir();
        if (d.empty() || d.back() != '/') d += '/';
        d += "mg-test-" + std::to_string(getpid());
        std::filesystem::remove_all(d);
        std::filesystem::create_directories(d);
        return d;
    }();
    // Registered once dir is constructed, so it runs before dir is destroyed.
    static const bool removedAtExit = (std::atexit(RemoveScratchDir), true);
    (void)removedAtExit;
    return dir;
}

inline void RemoveScratchDir() {
    std::error_code ignored;
    std::filesystem::remove_all(ScratchDir(), ignored);
}

// A path for a test file: ScratchDir()/name.
inline std::string ScratchPath(const std::string &name) { return ScratchDir() + "/" + name; }

}  // namespace mg::test
