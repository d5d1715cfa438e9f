#include <unistd.h>
#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <string>

#include "formats/common/atomic_file.h"
#include "formats/common/binary_io.h"
#include "formats/common/content_hash.h"
#include "formats/common/crc32c.h"
#include "formats/common/format_error.h"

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
    std::string path = ::testing::TempDir() + "/atomic_test_" + std::to_string(getpid()) + ".bin";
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

}  // namespace
}  // namespace mg
