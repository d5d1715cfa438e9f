#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <csignal>
#include <filesystem>
#include <fstream>

#include "formats/common/atomic_file.h"
#include "stages/core/cli.h"
#include "stages/core/json_reader.h"
#include "stages/core/math.h"
#include "stages/core/rng.h"
#include "stages/core/sampling.h"
#include "stages/core/signals.h"
#include "stages/core/stats.h"
#include "tests/support/scratch_dir.h"

namespace mg {
namespace {

// A fatal signal in the middle of writing: the temporary goes, nothing appears under the final
// name, one line on stderr, and the status is 128 + the signal (in a forked child: a death test).
void InterruptMidWrite(const std::string &out, int sig) {
    RunMain("mg-test", [&] {
        AtomicOutputFile file(out);
        file.Write("partial", 7);
        raise(sig);
        return 0;  // not reached
    });
    std::_Exit(3);
}

TEST(SignalCleanup, RemovesTemporariesAndExits128PlusSignal) {
    const std::string out = test::ScratchPath("interrupted.bin");
    const std::string tmpPrefix = out + ".tmp.";
    for (int sig : {SIGINT, SIGTERM, SIGHUP}) {
        signal(sig, SIG_DFL);  // not ignored: the handler is installed
        EXPECT_EXIT(InterruptMidWrite(out, sig), ::testing::ExitedWithCode(128 + sig),
                    "^mg-test: interrupted by " + SignalName(sig) + "\n$");
        EXPECT_NE(access(out.c_str(), F_OK), 0) << SignalName(sig);
        for (const auto &e : std::filesystem::directory_iterator(test::ScratchDir()))
            EXPECT_NE(e.path().string().rfind(tmpPrefix, 0), 0u) << e.path();
    }
}

// A signal ignored when the program starts (nohup) stays ignored.
TEST(SignalCleanup, IgnoredSignalStaysIgnored) {
    EXPECT_EXIT(
        {
            signal(SIGHUP, SIG_IGN);
            RunMain("mg-test", [] {
                raise(SIGHUP);
                return 0;
            });
            std::_Exit(7);
        },
        ::testing::ExitedWithCode(7), "");
}

TEST(Oct16, RoundTripWithinStatedPrecision) {
    Rng rng(1, 2);
    double worst = 0;
    for (int i = 0; i < 100000; ++i) {
        Vec3 v = UniformSphere(rng.Uniform(), rng.Uniform());
        int16_t e[2];
        EncodeOct16(v, e);
        Vec3 d = DecodeOct16(e);
        Vec3d c = Cross(Vec3d(v), Vec3d(d));  // sin of the angle, in double
        worst = std::max(worst, std::asin(std::min(1.0, Length(c))));
    }
    EXPECT_LT(worst * 180 / kPiD, 0.01);  // stated: about 0.006 degrees
}

TEST(Oct16, UnnormalizedDecodeKeepsDirectionAndRelatedMatchesDot) {
    Rng rng(5, 6);
    for (int i = 0; i < 20000; ++i) {
        Vec3 v = UniformSphere(rng.Uniform(), rng.Uniform());
        Vec3 n = UniformSphere(rng.Uniform(), rng.Uniform());
        int16_t e[2];
        EncodeOct16(v, e);
        Vec3 exact = DecodeOct16(e), fast = Normalize(DecodeOct16Unnormalized(e));
        ASSERT_NEAR(Dot(exact, fast), 1.0f, 1e-6f);
        float d = Dot(exact, n);
        if (std::fabs(d - 0.9f) > 1e-4f) {
            ASSERT_EQ(RelatedOct16(e, n, 0.9f), d >= 0.9f) << d;
        }
    }
}

TEST(Rng, StreamsAreIndependentOfDrawOrder) {
    Rng a(7, 100), b(7, 100), c(7, 101);
    EXPECT_EQ(a.NextU32(), b.NextU32());
    Rng d(7, 100);
    EXPECT_NE(d.NextU32(), c.NextU32());
}

TEST(Sampling, CosineHemisphereMeanCosine) {
    // E[cos] under pdf cos/pi is 2/3.
    Rng rng(3, 0);
    double sum = 0;
    const int n = 200000;
    for (int i = 0; i < n; ++i) sum += CosineHemisphere(rng.Uniform(), rng.Uniform()).z;
    EXPECT_NEAR(sum / n, 2.0 / 3.0, 4 * std::sqrt(1.0 / 18 / n));
}

// Every stage's --stats: the same frame, in the same order, whatever the stage adds.
TEST(StageStats, WritesTheCommonFrameInOrder) {
    StageStats s("mg-test");
    s.parameters.Set("seed", 7);
    s.counts.Set("rays", uint64_t(3));
    s.times.Set("total_s", 0.5);
    s.sections.Set("passes", JsonObject().Set("done", 2));
    s.memoryBudget = 1024;
    s.identity.Set("scene_hash", "ab").Set("content_hash", "cd");
    const std::string path = test::ScratchDir() + "/stats.json";
    s.Write(path);
    const JsonValue v = ReadJsonFile(path);
    std::vector<std::string> keys;
    for (const auto &field : v.object) keys.push_back(field.first);
    EXPECT_EQ(keys, (std::vector<std::string>{"stage", "parameters", "counts", "times", "passes",
                                              "memory_budget_bytes", "peak_rss_bytes", "scene_hash",
                                              "content_hash"}));
    EXPECT_EQ(v.String("stage"), "mg-test");
    EXPECT_EQ(v.Number("parameters.seed"), 7);
    EXPECT_EQ(v.Number("counts.rays"), 3);
    EXPECT_EQ(v.Number("passes.done"), 2);
    EXPECT_EQ(v.Number("memory_budget_bytes"), 1024);
    EXPECT_GT(v.Number("peak_rss_bytes"), 0);
    EXPECT_EQ(v.String("content_hash"), "cd");
    // No budget: no field.
    StageStats plain("mg-plain");
    plain.Write(path);
    EXPECT_EQ(ReadJsonFile(path).Find("memory_budget_bytes"), nullptr);
}

TEST(JsonObject, AppendAddsFieldsAndReplacesThoseWithTheSameKey) {
    JsonObject a, b;
    a.Set("x", 1).Set("y", 2);
    b.Set("y", 3).Set("z", 4);
    a.Append(b);
    EXPECT_EQ(a.ToString(), "{\n  \"x\": 1,\n  \"y\": 3,\n  \"z\": 4\n}");
}

TEST(ArgParser, UnknownOptionIsAnError) {
    ArgParser p("mg-test", "help\n");
    uint64_t n = 5;
    p.AddOption("--photons", &n);
    const char *argv[] = {"mg-test", "--photonz", "3"};
    EXPECT_THROW(p.Parse(3, argv), UsageError);
}

TEST(ArgParser, ParsesTypedValuesAndPositionals) {
    ArgParser p("mg-test", "help\n");
    uint64_t n = 5;
    double r = 0;
    bool quiet = false;
    std::vector<std::string> pos, list;
    p.AddOption("--photons", &n);
    p.AddOption("--radius", &r);
    p.AddFlag("--quiet", &quiet);
    p.AddList("--layers", &list);
    p.AddPositional(&pos, 1, 1);
    const char *argv[] = {"mg-test", "scene.gltf", "--photons", "1e6", "--radius=0.5",
                          "--quiet", "--layers", "a", "b"};
    ASSERT_TRUE(p.Parse(9, argv));
    EXPECT_EQ(n, 1000000u);
    EXPECT_DOUBLE_EQ(r, 0.5);
    EXPECT_TRUE(quiet);
    EXPECT_EQ(pos, std::vector<std::string>{"scene.gltf"});
    EXPECT_EQ(list, (std::vector<std::string>{"a", "b"}));
    EXPECT_TRUE(p.Given("--radius"));
    EXPECT_FALSE(p.Given("--seed"));
}

TEST(ArgParser, RejectsNonIntegers) {
    ArgParser p("mg-test", "help\n");
    uint64_t n = 5;
    p.AddOption("--photons", &n);
    const char *argv[] = {"mg-test", "--photons", "1.5"};
    EXPECT_THROW(p.Parse(3, argv), UsageError);
}

TEST(ParseSize, Units) {
    EXPECT_EQ(ParseSize("512M"), 512ull << 20);
    EXPECT_EQ(ParseSize("2G"), 2ull << 30);
    EXPECT_THROW(ParseSize("2X"), UsageError);
}

}  // namespace
}  // namespace mg
