// mg-emit's output-size check: the size formula against files actually written, the first-chunk
// estimate against the closed-form stored photons per path, and the refusal.
#include "stages/emit/output_size.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <cmath>

#include "stages/emit/photon_emitter.h"
#include "tests/support/test_scenes.h"

namespace mg {
namespace {

using ::testing::HasSubstr;

Scene LitBox(float rho) {
    Scene box = testing::MakeClosedBox(1, {rho, rho, rho});
    PunctualLight l;
    l.type = LightType::kPoint;
    l.position = {0.1f, 0.2f, 0.3f};
    l.intensity = {1, 1, 1};
    box.lights.push_back(l);
    return box;
}

uint64_t FileSize(const std::string &path) {
    struct stat st {};
    return stat(path.c_str(), &st) == 0 ? uint64_t(st.st_size) : 0;
}

TEST(OutputSize, FormulaGivesTheBytesOfWrittenFiles) {
    // Chunk counts that divide N and that do not, one chunk, and N = 0.
    const Scene box = LitBox(0.6f);
    for (auto [n, chunk] : {std::pair<uint64_t, uint32_t>{6000, 500}, {6001, 500}, {700, 4096},
                            {0, 100}}) {
        EmitOptions opt;
        opt.photons = n;
        opt.chunkPaths = chunk;
        opt.surfaceSamples = 0;  // the photons' formula; samples: SurfaceSampleBytes
        const std::string path = testing::TempPath("size.mgph");
        PhotonWriter writer(path, MakePhotonHeader(box, opt));
        EmitPhotons(box, opt, &writer);
        const PhotonTrailer t = writer.Close();
        EXPECT_EQ(PhotonFileBytes(t.chunkCount, double(t.storedCount)), double(FileSize(path)))
            << n << " paths, chunks of " << chunk;
    }
}

TEST(OutputSize, FirstChunkEstimateMatchesTheClosedForm) {
    // A closed box of albedo rho stores a geometric number of photons per path, mean
    // 1/(1 - rho), variance rho/(1 - rho)^2: the 4096-path sample lies within 4 sigma.
    const float rho = 0.5f;
    EmitOptions opt;
    opt.photons = 1000000000000ull;  // 1e12: nothing of this size is traced
    opt.chunkPaths = 4096;
    const PhotonFileEstimate e = EstimatePhotonFile(LitBox(rho), opt);
    EXPECT_EQ(e.sampledPaths, 4096u);
    EXPECT_EQ(e.chunks, 244140625u);  // 1e12 / 4096 exactly
    const double sigma = std::sqrt(rho) / (1 - rho) / std::sqrt(4096.0);
    EXPECT_NEAR(e.storedPerPath, 1 / (1 - rho), 4 * sigma);
    EXPECT_DOUBLE_EQ(e.bytes, PhotonFileBytes(e.chunks, e.storedPerPath * 1e12) +
                                  SurfaceSampleBytes(2.0 * double(SurfaceSamplePoints(LitBox(rho), opt))));
    EXPECT_GT(e.bytes, 4.8e13);  // 1e12 x 2 x 24 bytes at least, give or take 4 sigma
}

TEST(OutputSize, RefusesWhatTheFreeSpaceCannotHold) {
    PhotonFileEstimate e;
    e.paths = 1000000000000ull;
    e.sampledPaths = 16384;
    e.storedPerPath = 2.9;
    e.bytes = 7e13;
    try {
        CheckPhotonFileFits("out.mgph", e, 8e10);
        ADD_FAILURE() << "accepted";
    } catch (const std::runtime_error &err) {
        EXPECT_THAT(err.what(), HasSubstr("out.mgph: the photon file would take about 70.0 TB"));
        EXPECT_THAT(err.what(), HasSubstr("1000000000000 paths x 2.9 stored photons per path"));
        EXPECT_THAT(err.what(), HasSubstr("first 16384 paths"));
        EXPECT_THAT(err.what(), HasSubstr("80.0 GB free"));
    }
    EXPECT_NO_THROW(CheckPhotonFileFits("out.mgph", e, 7e13));   // exactly fits
    EXPECT_NO_THROW(CheckPhotonFileFits("out.mgph", e, -1));     // free space unknown
    // The free space is that of the directory the file goes to.
    EXPECT_GT(FreeBytesFor(testing::TempPath("x.mgph")), 0);
    EXPECT_GT(FreeBytesFor("relative.mgph"), 0);
    EXPECT_LT(FreeBytesFor("/no/such/directory/x.mgph"), 0);
}

}  // namespace
}  // namespace mg
