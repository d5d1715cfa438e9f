#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <climits>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include "formats/common/atomic_file.h"
#include "formats/common/binary_io.h"
#include "formats/common/content_hash.h"
#include "formats/common/crc32c.h"
#include "formats/common/format_error.h"
#include "formats/common/math.h"
#include "tests/support/scratch_dir.h"

namespace mg {
namespace {

TEST(Crc32c, KnownVectors) {
    // RFC 3720 test vectors.
    EXPECT_EQ(Crc32c("123456789", 9), 0xE3069283u);
    unsigned char zeros[32] = {};
    EXPECT_EQ(Crc32c(zeros, 32), 0x8A9136AAu);
    unsigned char ones[32];
    for (auto &b : ones) b = 0xFF;
    EXPECT_EQ(Crc32c(ones, 32), 0x62A8AB43u);
}

TEST(Crc32c, IncrementalEqualsWhole) {
    std::string s = "The quick brown fox jumps over the lazy dog, twice over.";
    uint32_t whole = Crc32c(s.data(), s.size());
    uint32_t part = Crc32c(s.data(), 13);
    part = Crc32c(s.data() + 13, s.size() - 13, part);
    EXPECT_EQ(whole, part);
}

TEST(ContentHash, DiffersOnOneBit) {
    std::string a(1000, 'x'), b = a;
    b[500] ^= 1;
    EXPECT_NE(HashBytes(a.data(), a.size()), HashBytes(b.data(), b.size()));
    EXPECT_EQ(HashBytes(a.data(), a.size()), HashBytes(a.data(), a.size()));
}

TEST(ContentHash, SplitAnywhereHashesTheSame) {
    std::string s(1001, 'a');
    for (size_t i = 0; i < s.size(); ++i) s[i] = char(i * 7 + 3);
    uint64_t whole = HashBytes(s.data(), s.size());
    for (size_t cut : {size_t(0), size_t(1), size_t(7), size_t(8), size_t(13), size_t(1000)}) {
        ContentHasher h;
        h.Update(s.data(), cut);
        h.Update(s.data() + cut, s.size() - cut);
        EXPECT_EQ(h.Digest(), whole) << cut;
    }
    // Trailing bytes matter, and so does length (zero padding is not a no-op).
    EXPECT_NE(HashBytes(s.data(), 1000), whole);
    std::string z1(5, '\0'), z2(6, '\0');
    EXPECT_NE(HashBytes(z1.data(), z1.size()), HashBytes(z2.data(), z2.size()));
}

TEST(AtomicOutputFile, NothingUnderFinalNameUntilCommit) {
    std::string path = test::ScratchPath("atomic_test.bin");
    std::remove(path.c_str());
    {
        AtomicOutputFile out(path);
        out.Write("abc", 3);
        EXPECT_FALSE(std::ifstream(path).good());
        out.Commit();
    }
    EXPECT_TRUE(std::ifstream(path).good());
    std::remove(path.c_str());
    {
        AtomicOutputFile out(path);
        out.Write("abc", 3);
        // destroyed without Commit(): an error path
    }
    EXPECT_FALSE(std::ifstream(path).good());
}

// Regular files and new names are replaced through a temporary; what is not a regular file is
// written in place; a symbolic link to a regular file is replaced through (its target).
TEST(ClassifyOutput, RegularReplacedOthersInPlace) {
    const std::string dir = test::ScratchDir();
    std::string final;
    EXPECT_EQ(ClassifyOutput("-", &final), OutputKind::kStdout);
    EXPECT_EQ(ClassifyOutput(dir + "/new.bin", &final), OutputKind::kReplace);
    EXPECT_EQ(final, dir + "/new.bin");
    std::ofstream(dir + "/old.bin") << "old";
    EXPECT_EQ(ClassifyOutput(dir + "/old.bin", &final), OutputKind::kReplace);
    EXPECT_EQ(ClassifyOutput("/dev/null", &final), OutputKind::kInPlace);  // classified only
    ASSERT_EQ(mkfifo((dir + "/fifo").c_str(), 0600), 0);
    EXPECT_EQ(ClassifyOutput(dir + "/fifo", &final), OutputKind::kInPlace);
    ASSERT_EQ(symlink((dir + "/old.bin").c_str(), (dir + "/link.bin").c_str()), 0);
    EXPECT_EQ(ClassifyOutput(dir + "/link.bin", &final), OutputKind::kReplace);
    char real[PATH_MAX];
    ASSERT_TRUE(realpath((dir + "/old.bin").c_str(), real));
    EXPECT_EQ(final, real);
    EXPECT_THROW(ClassifyOutput(dir, &final), FormatError);
}

// A FIFO stays a FIFO and its reader gets the bytes; nothing else appears beside it.
TEST(AtomicOutputFile, WritesAFifoInPlace) {
    const std::string dir = test::ScratchDir(), fifo = dir + "/out.fifo";
    ASSERT_EQ(mkfifo(fifo.c_str(), 0600), 0);
    std::string got;
    std::thread reader([&] {
        std::ifstream in(fifo, std::ios::binary);
        got.assign(std::istreambuf_iterator<char>(in), {});
    });
    {
        AtomicOutputFile out(fifo);
        EXPECT_TRUE(out.InPlace());
        out.Write("through the pipe", 16);
        out.Commit();
    }
    reader.join();
    EXPECT_EQ(got, "through the pipe");
    struct stat st {};
    ASSERT_EQ(lstat(fifo.c_str(), &st), 0);
    EXPECT_TRUE(S_ISFIFO(st.st_mode));
    size_t entries = 0;
    for (const auto &e : std::filesystem::directory_iterator(dir)) entries += !e.path().empty();
    EXPECT_EQ(entries, 1u);
}

// Replacing through a symbolic link writes its target and keeps the link.
TEST(AtomicOutputFile, ReplacesThroughASymlink) {
    const std::string dir = test::ScratchDir();
    std::ofstream(dir + "/target.bin") << "old";
    ASSERT_EQ(symlink("target.bin", (dir + "/link.bin").c_str()), 0);
    AtomicOutputFile out(dir + "/link.bin");
    out.Write("new", 3);
    out.Commit();
    struct stat st {};
    ASSERT_EQ(lstat((dir + "/link.bin").c_str(), &st), 0);
    EXPECT_TRUE(S_ISLNK(st.st_mode));
    std::ifstream in(dir + "/target.bin");
    EXPECT_EQ(std::string(std::istreambuf_iterator<char>(in), {}), "new");
}

// Stale temporaries: "<out>.tmp.<pid>" of a pid that is not alive and that nobody has locked
// goes; one of a live pid, one locked by a live process, and other names stay.
TEST(RemoveStaleTemporaries, OnlyDeadAndUnlocked) {
    const std::string dir = test::ScratchDir(), out = dir + "/out.bin";
    const pid_t dead = fork();
    if (dead == 0) _exit(0);
    ASSERT_GT(dead, 0);
    ASSERT_EQ(waitpid(dead, nullptr, 0), dead);
    auto touch = [](const std::string &p) { std::ofstream(p) << "partial"; };
    const std::string stale = out + ".tmp." + std::to_string(dead),
                      alive = out + ".tmp." + std::to_string(getppid()),
                      locked = out + ".tmp.999999999", other = dir + "/other.bin.tmp." +
                                                              std::to_string(dead),
                      notPid = out + ".tmp.12x";
    for (const auto &p : {stale, alive, locked, other, notPid}) touch(p);
    // A writer on another host: its pid means nothing here, but it holds the lock.
    const int fd = open(locked.c_str(), O_RDONLY);
    ASSERT_GE(fd, 0);
    const pid_t holder = fork();
    if (holder == 0) {
        flock(fd, LOCK_EX);
        pause();
        _exit(0);
    }
    ASSERT_GT(holder, 0);
    close(fd);
    for (int i = 0; i < 200; ++i) {  // until the child holds it
        const int probe = open(locked.c_str(), O_RDONLY);
        const bool held = flock(probe, LOCK_EX | LOCK_NB) != 0;
        close(probe);
        if (held) break;
        usleep(5000);
    }
    EXPECT_EQ(RemoveStaleTemporaries(out), 1);
    kill(holder, SIGKILL);
    waitpid(holder, nullptr, 0);
    auto exists = [](const std::string &p) { return access(p.c_str(), F_OK) == 0; };
    EXPECT_FALSE(exists(stale));
    EXPECT_TRUE(exists(alive));
    EXPECT_TRUE(exists(locked));
    EXPECT_TRUE(exists(other));
    EXPECT_TRUE(exists(notPid));
    // The next writer of out clears the stale one itself.
    touch(stale);
    AtomicOutputFile next(out);
    EXPECT_FALSE(exists(stale));
}

// A registered temporary is removed by the signal-handler entry point.
TEST(TemporaryRegistry, RemovedForSignal) {
    const std::string path = test::ScratchPath("scratch.tmp");
    std::ofstream(path) << "x";
    const int slot = RegisterTemporary(path);
    ASSERT_GE(slot, 0);
    RemoveTemporariesForSignal();
    EXPECT_NE(access(path.c_str(), F_OK), 0);
    UnregisterTemporary(slot);
    std::ofstream(path) << "x";
    RemoveTemporariesForSignal();  // no longer registered: left alone
    EXPECT_EQ(access(path.c_str(), F_OK), 0);
}

// PeekStdin: the bytes it read come back first to the next reader of "-".
TEST(PeekStdin, GivenBackToTheReader) {
    const std::string path = test::ScratchPath("stdin.bin");
    std::ofstream(path) << "MAGIC123 and the rest";
    ASSERT_TRUE(std::freopen(path.c_str(), "rb", stdin));
    unsigned char magic[8];
    ASSERT_EQ(PeekStdin(magic, 8), 8u);
    EXPECT_EQ(std::string(reinterpret_cast<char *>(magic), 8), "MAGIC123");
    ASSERT_EQ(PeekStdin(magic, 5), 5u);  // peeking again sees the same bytes
    EXPECT_EQ(std::string(reinterpret_cast<char *>(magic), 5), "MAGIC");
    FileReader in("-");
    char all[64] = {};
    EXPECT_EQ(in.ReadSome(all, sizeof all), 21u);
    EXPECT_EQ(std::string(all), "MAGIC123 and the rest");
}

TEST(ByteReader, ShortReadNamesOffset) {
    unsigned char data[6] = {1, 2, 3, 4, 5, 6};
    ByteReader r(data, sizeof data, "x.bin");
    EXPECT_EQ(r.Read<uint32_t>(), 0x04030201u);
    try {
        r.Read<uint32_t>();
        FAIL() << "expected a FormatError";
    } catch (const FormatError &e) {
        EXPECT_EQ(e.offset(), 4u);
        EXPECT_EQ(e.path(), "x.bin");
        EXPECT_NE(std::string(e.what()).find("x.bin: offset 4:"), std::string::npos);
    }
}

// FloorToInt is std::floor wherever the layer queries use it (|x| < 2^62, clamped first):
// integers, halves, either side of zero, -0, doubles with no fraction bits, the clamp's ends.
TEST(FloorToInt, EqualsStdFloor) {
    std::vector<double> xs = {0.0, -0.0, 0.5, -0.5, 1.0, -1.0, 2.999999, -2.999999, 1e-300,
                              -1e-300, 4503599627370495.5, -4503599627370495.5, 9007199254740993.0,
                              -4.0, 4e18, -4e18, 2097152.0, 2097151.9999999998};
    for (double x = -5.0; x <= 5.0; x += 0.125) xs.push_back(x);
    for (double x : xs) EXPECT_EQ(FloorToInt(x), int64_t(std::floor(x))) << x;
}

}  // namespace
}  // namespace mg
