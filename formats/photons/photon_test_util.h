#pragma once
// Helpers shared by the photon-file tests: temporary files, random photons, byte patching.
#include <unistd.h>
#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <functional>
#include <iterator>
#include <string>
#include <vector>

#include "formats/common/format_error.h"
#include "formats/photons/photon_file.h"
#include "formats/common/rng.h"
#include "formats/common/sampling.h"
#include "tests/support/scratch_dir.h"

namespace mg {
namespace testing_util {

inline std::string TempPath(const std::string &name) {
    return mg::test::ScratchPath(name);
}

inline std::vector<unsigned char> ReadFileBytes(const std::string &path) {
    std::ifstream in(path, std::ios::binary);
    return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

inline void WriteFileBytes(const std::string &path, const std::vector<unsigned char> &bytes) {
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char *>(bytes.data()), std::streamsize(bytes.size()));
}

inline bool FileExists(const std::string &path) { return std::ifstream(path).good(); }

inline PhotonHeader TestHeader(uint64_t emitted, uint32_t chunkPhotons) {
    PhotonHeader h;
    h.sceneHash = 0x1122334455667788ull;
    h.emittedCount = emitted;
    h.totalPower = Rgb(30, 20, 10);
    h.sceneBounds.lower = Vec3(-10, -10, -10);
    h.sceneBounds.upper = Vec3(10, 10, 10);
    h.origin = Vec3d(1e5, -2.5, 0.125);
    h.seed = 7;
    h.maxBounces = 5;
    h.chunkPhotons = chunkPhotons;
    h.surfaceArea = 2400;  // the box's six faces
    h.sampleArea = 0.25;
    return h;
}

// Photons as an emitter would make them: powers at most totalPower / emittedCount per channel.
inline std::vector<Photon> RandomPhotons(size_t n, const PhotonHeader &h, uint64_t stream) {
    Rng rng(99, stream);
    std::vector<Photon> out(n);
    const Rgb nominal = h.totalPower / float(h.emittedCount ? h.emittedCount : 1);
    for (auto &p : out) {
        p.position =
            Vec3(rng.Uniform() * 20 - 10, rng.Uniform() * 20 - 10, rng.Uniform() * 20 - 10);
        p.normal = UniformSphere(rng.Uniform(), rng.Uniform());
        p.direction = UniformSphere(rng.Uniform(), rng.Uniform());
        if (Dot(p.direction, p.normal) > 0) p.direction = -p.direction;
        float scale = rng.Uniform();
        p.power = nominal * (scale * scale);
    }
    return out;
}

inline std::vector<SurfaceSample> RandomSamples(size_t n, uint64_t stream) {
    Rng rng(98, stream);
    std::vector<SurfaceSample> out(n);
    for (auto &s : out) {
        s.position =
            Vec3(rng.Uniform() * 20 - 10, rng.Uniform() * 20 - 10, rng.Uniform() * 20 - 10);
        s.normal = UniformSphere(rng.Uniform(), rng.Uniform());
    }
    return out;
}

// Writes `chunks` with the default path ranges, then the sample chunks; returns the trailer.
inline PhotonTrailer WritePhotonFile(const std::string &path, const PhotonHeader &h,
                                     const std::vector<std::vector<Photon>> &chunks,
                                     const std::vector<std::vector<SurfaceSample>> &samples = {}) {
    PhotonWriter writer(path, h);
    for (const auto &c : chunks) writer.WriteChunk(c.data(), c.size());
    for (const auto &c : samples) writer.WriteSampleChunk(c.data(), c.size());
    return writer.Close();
}

// Runs f, which must throw FormatError; returns it (or a sentinel after a test failure).
inline FormatError ExpectFormatError(const std::function<void()> &f, const std::string &context) {
    try {
        f();
    } catch (const FormatError &e) {
        return e;
    } catch (const std::exception &e) {
        ADD_FAILURE() << context << ": expected FormatError, got " << e.what();
        return FormatError("", 0, "wrong exception");
    }
    ADD_FAILURE() << context << ": expected FormatError, nothing was thrown";
    return FormatError("", 0, "nothing thrown");
}

// Reads the whole file the way mg-layer does.
inline void ReadThrough(const std::string &path) { ReadAllPhotons(path); }

}  // namespace testing_util
}  // namespace mg
