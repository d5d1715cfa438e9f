// mg-export-vdb: photon files and layers written as VDB, read back with OpenVDB and compared
// point by point (world positions and every attribute), plus the splatted volume.
#include <gtest/gtest.h>
#include <openvdb/openvdb.h>
#include <openvdb/points/PointCount.h>
#include <openvdb/points/PointDataGrid.h>
#include <unistd.h>

#include <cmath>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include "formats/common/content_hash.h"
#include "formats/common/format_error.h"
#include "formats/layer/layer_file.h"
#include "formats/photons/photon_file.h"
#include "formats/photons/photon_test_util.h"
#include "stages/core/cli.h"
#include "tools/export_vdb/vdb_export.h"
#include "tests/support/scratch_dir.h"

namespace mg {
namespace {

namespace vdb = openvdb;
namespace vp = openvdb::points;

std::string Temp(const std::string &name) {
    return mg::test::ScratchPath(name);
}
bool Exists(const std::string &path) { return std::ifstream(path).good(); }
std::string TempOf(const std::string &out) { return out + ".tmp." + std::to_string(getpid()); }

struct ReadPoint {
    vdb::Vec3d p;
    vdb::Vec3f n, value, direction;
    float radius = 0;
};

struct ReadBack {
    vdb::MetaMap::Ptr fileMeta;
    vdb::GridPtrVecPtr grids;
    vp::PointDataGrid::Ptr points;
    std::vector<ReadPoint> list;
};

ReadBack Read(const std::string &path, const char *valueName, bool layer) {
    vdb::initialize();
    ReadBack rb;
    vdb::io::File file(path);
    file.open();
    rb.fileMeta = file.getMetadata();
    rb.grids = file.getGrids();
    file.close();
    for (auto &g : *rb.grids)
        if (g->getName() == kVdbPointsGrid) rb.points = vdb::gridPtrCast<vp::PointDataGrid>(g);
    if (!rb.points) {
        ADD_FAILURE() << "no PointDataGrid named points";
        return rb;
    }
    const vdb::math::Transform &xf = rb.points->transform();
    for (auto leaf = rb.points->tree().cbeginLeaf(); leaf; ++leaf) {
        vp::AttributeHandle<vdb::Vec3f> P(leaf->constAttributeArray("P"));
        vp::AttributeHandle<vdb::Vec3f> N(leaf->constAttributeArray("N"));
        vp::AttributeHandle<vdb::Vec3f> V(leaf->constAttributeArray(valueName));
        std::unique_ptr<vp::AttributeHandle<vdb::Vec3f>> D;
        std::unique_ptr<vp::AttributeHandle<float>> R;
        if (layer) {
            R = std::make_unique<vp::AttributeHandle<float>>(leaf->constAttributeArray("radius"));
            EXPECT_FALSE(leaf->hasAttribute("direction"));
            EXPECT_FALSE(leaf->hasAttribute("power"));
        } else {
            D = std::make_unique<vp::AttributeHandle<vdb::Vec3f>>(
                leaf->constAttributeArray("direction"));
            EXPECT_FALSE(leaf->hasAttribute("radius"));
            EXPECT_FALSE(leaf->hasAttribute("irradiance"));
        }
        for (auto idx = leaf->beginIndexOn(); idx; ++idx) {
            ReadPoint p;
            p.p = xf.indexToWorld(idx.getCoord().asVec3d() + vdb::Vec3d(P.get(*idx)));
            p.n = N.get(*idx);
            p.value = V.get(*idx);
            if (D) p.direction = D->get(*idx);
            if (R) p.radius = R->get(*idx);
            rb.list.push_back(p);
        }
    }
    return rb;
}

std::string MetaString(const vdb::MetaMap &m, const char *key) {
    auto v = m.getMetadata<vdb::StringMetadata>(key);
    return v ? v->value() : "<missing " + std::string(key) + ">";
}

// For each expected world position, the index of the nearest read point (brute force; the
// inputs are small). Every read point must be matched exactly once.
std::vector<size_t> Match(const std::vector<vdb::Vec3d> &expected, const ReadBack &rb,
                          double tolerance) {
    std::vector<size_t> match(expected.size(), 0);
    std::vector<int> used(rb.list.size(), 0);
    for (size_t i = 0; i < expected.size(); ++i) {
        double best = INFINITY;
        for (size_t j = 0; j < rb.list.size(); ++j) {
            double d = (rb.list[j].p - expected[i]).length();
            if (d < best) {
                best = d;
                match[i] = j;
            }
        }
        EXPECT_LE(best, tolerance) << "point " << i;
        if (!rb.list.empty()) ++used[match[i]];
    }
    for (size_t j = 0; j < used.size(); ++j) EXPECT_EQ(used[j], 1) << "read point " << j;
    return match;
}

void ExpectNear(const vdb::Vec3f &got, const Vec3 &want, float tol, const std::string &what) {
    for (int a = 0; a < 3; ++a) EXPECT_NEAR(got[a], want[a], tol) << what << " axis " << a;
}

vdb::Vec3d World(const Vec3 &p, const Vec3d &o) {
    return {double(p.x) + o.x, double(p.y) + o.y, double(p.z) + o.z};
}

TEST(ExportVdb, PhotonFileRoundTrip) {
    PhotonHeader h = testing_util::TestHeader(1200, 400);  // origin (1e5, -2.5, 0.125)
    std::vector<std::vector<Photon>> chunks = {testing_util::RandomPhotons(350, h, 1),
                                               testing_util::RandomPhotons(0, h, 2),
                                               testing_util::RandomPhotons(650, h, 3)};
    const std::string in = Temp("photons.mgph"), out = Temp("photons.vdb");
    PhotonTrailer trailer = testing_util::WritePhotonFile(in, h, chunks);
    PhotonHeader readHeader;
    std::vector<Photon> decoded = ReadAllPhotons(in, &readHeader);
    ASSERT_EQ(decoded.size(), 1000u);

    VdbExportOptions opt;
    opt.input = in;
    opt.output = out;
    VdbExportResult r = ExportVdb(opt);
    EXPECT_EQ(r.format, "photons");
    EXPECT_EQ(r.points, 1000u);
    EXPECT_EQ(r.contentHash, trailer.contentHash);
    EXPECT_GT(r.pointVoxelSize, 0);
    EXPECT_FALSE(Exists(TempOf(out)));

    ReadBack rb = Read(out, "power", false);
    ASSERT_TRUE(rb.points);
    EXPECT_EQ(rb.grids->size(), 1u);
    EXPECT_EQ(vp::pointCount(rb.points->tree()), 1000u);
    ASSERT_EQ(rb.list.size(), 1000u);
    EXPECT_EQ(MetaString(*rb.fileMeta, "mg_content_hash"), HashToHex(trailer.contentHash));
    EXPECT_EQ(MetaString(*rb.points, "mg_content_hash"), HashToHex(trailer.contentHash));
    EXPECT_EQ(MetaString(*rb.points, "mg_scene_hash"), HashToHex(h.sceneHash));
    EXPECT_EQ(MetaString(*rb.points, "mg_source"), in);
    EXPECT_EQ(MetaString(*rb.points, "mg_kind"), "photons");
    EXPECT_FALSE(rb.points->getMetadata<vdb::Int32Metadata>("mg_level"));

    std::vector<vdb::Vec3d> expected;
    for (const Photon &p : decoded) expected.push_back(World(p.position, h.origin));
    // World x is about 1e5: float spacing there is ~0.008, but positions are stored as a voxel
    // plus a float offset, so they come back to far better than that.
    std::vector<size_t> m = Match(expected, rb, 1e-5);
    const std::vector<Photon> original = [&] {
        std::vector<Photon> all;
        for (auto &c : chunks) all.insert(all.end(), c.begin(), c.end());
        return all;
    }();
    for (size_t i = 0; i < decoded.size(); ++i) {
        const ReadPoint &p = rb.list[m[i]];
        ExpectNear(p.n, decoded[i].normal, 1e-6f, "normal");
        ExpectNear(p.direction, decoded[i].direction, 1e-6f, "direction");
        ExpectNear(p.value, decoded[i].power, 1e-6f * MaxComponent(decoded[i].power), "power");
        // And against what was written, within the formats' precision (README.md).
        EXPECT_NEAR(original[i].position.x + h.origin.x, p.p.x(), 1e-5);
        ExpectNear(p.n, original[i].normal, 2e-4f, "normal vs input");
        ExpectNear(p.value, original[i].power, 4e-3f * MaxComponent(original[i].power) + 1e-12f,
                   "power vs input");
    }
}

TEST(ExportVdb, EmptyPhotonFile) {
    PhotonHeader h = testing_util::TestHeader(10, 0);
    const std::string in = Temp("empty.mgph"), out = Temp("empty.vdb");
    testing_util::WritePhotonFile(in, h, {{}});
    VdbExportOptions opt;
    opt.input = in;
    opt.output = out;
    EXPECT_EQ(ExportVdb(opt).points, 0u);
    ReadBack rb = Read(out, "power", false);
    ASSERT_TRUE(rb.points);
    EXPECT_EQ(vp::pointCount(rb.points->tree()), 0u);
}

LayerHeader TestLayerHeader(float radius) {
    LayerHeader h;
    h.level = 2;
    h.radius = radius;
    h.sceneHash = 0xabcdef0123456789ull;
    h.parentHash = 0x42;
    h.origin = Vec3d(-3.5, 1000.25, 7);
    h.sceneDiagonal = 10;
    h.radius0 = radius / 4;
    h.emittedPhotons = 123456;
    return h;
}

TEST(ExportVdb, LayerRoundTrip) {
    const float r = 0.2f;
    std::mt19937 rng(5);
    std::uniform_real_distribution<float> u(-1, 1), pos(-3, 3), irr(0, 50);
    std::vector<LayerEstimate> in(1000);
    for (auto &e : in) {
        for (int a = 0; a < 3; ++a) e.position[a] = pos(rng);
        EncodeOct16(Normalize(Vec3(u(rng), u(rng), u(rng) + 0.01f)), e.normal);
        for (int a = 0; a < 3; ++a) e.irradiance[a] = irr(rng);
        e.area = r * r * (1 + 0.1f * u(rng));
    }
    const std::string path = Temp("layer.mglayer"), out = Temp("layer.vdb");
    LayerHeader h = TestLayerHeader(r);
    uint64_t hash = WriteLayerFile(path, h, in);

    VdbExportOptions opt;
    opt.input = path;
    opt.output = out;
    VdbExportResult res = ExportVdb(opt);
    EXPECT_EQ(res.format, "layer");
    EXPECT_EQ(res.points, 1000u);
    EXPECT_EQ(res.contentHash, hash);
    EXPECT_FLOAT_EQ(float(res.pointVoxelSize), r);

    ReadBack rb = Read(out, "irradiance", true);
    ASSERT_TRUE(rb.points);
    EXPECT_EQ(rb.grids->size(), 1u);  // no volume without --volume
    EXPECT_EQ(vp::pointCount(rb.points->tree()), 1000u);
    ASSERT_EQ(rb.list.size(), 1000u);
    EXPECT_EQ(MetaString(*rb.points, "mg_content_hash"), HashToHex(hash));
    EXPECT_EQ(MetaString(*rb.fileMeta, "mg_scene_hash"), HashToHex(h.sceneHash));
    EXPECT_EQ(MetaString(*rb.points, "mg_kind"), "layer");
    auto level = rb.points->getMetadata<vdb::Int32Metadata>("mg_level");
    auto radius = rb.points->getMetadata<vdb::FloatMetadata>("mg_radius");
    ASSERT_TRUE(level && radius);
    EXPECT_EQ(level->value(), 2);
    EXPECT_EQ(radius->value(), r);
    auto origin = rb.fileMeta->getMetadata<vdb::Vec3DMetadata>("mg_origin");
    ASSERT_TRUE(origin);
    EXPECT_EQ(origin->value(), vdb::Vec3d(h.origin.x, h.origin.y, h.origin.z));

    std::vector<vdb::Vec3d> expected;
    for (const LayerEstimate &e : in) expected.push_back(World(e.Position(), h.origin));
    std::vector<size_t> m = Match(expected, rb, 1e-5);
    for (size_t i = 0; i < in.size(); ++i) {
        const ReadPoint &p = rb.list[m[i]];
        ExpectNear(p.n, in[i].Normal(), 1e-6f, "normal");
        ExpectNear(p.value, in[i].Irradiance(), 1e-5f, "irradiance");
        EXPECT_EQ(p.radius, r);
    }
}

// A plane of estimates with one irradiance: inside it (and within r of it) the volume is that
// irradiance exactly, whatever the weights.
TEST(ExportVdb, UniformLayerVolume) {
    const float r = 0.2f;
    const Vec3 e0(1.5f, 2.0f, 0.5f);
    std::vector<LayerEstimate> in;
    for (int i = -40; i <= 40; ++i)
        for (int j = -40; j <= 40; ++j) {
            LayerEstimate e{};
            e.position[0] = i * 0.05f;
            e.position[1] = j * 0.05f;
            e.position[2] = 0;
            EncodeOct16(Vec3(0, 0, 1), e.normal);
            e.irradiance[0] = e0.x;
            e.irradiance[1] = e0.y;
            e.irradiance[2] = e0.z;
            e.area = 0.05f * 0.05f;
            in.push_back(e);
        }
    LayerHeader h = TestLayerHeader(r);
    h.origin = Vec3d(10, 20, 30);
    const std::string path = Temp("uniform.mglayer"), out = Temp("uniform.vdb");
    WriteLayerFile(path, h, in);
    VdbExportOptions opt;
    opt.input = path;
    opt.output = out;
    opt.volume = true;
    VdbExportResult res = ExportVdb(opt);
    EXPECT_DOUBLE_EQ(res.volumeVoxelSize, r / 2.0);
    EXPECT_GT(res.volumeVoxels, 0u);

    ReadBack rb = Read(out, "irradiance", true);
    EXPECT_EQ(rb.list.size(), in.size());
    vdb::Vec3SGrid::Ptr irr;
    vdb::FloatGrid::Ptr den;
    for (auto &g : *rb.grids) {
        if (g->getName() == kVdbIrradianceGrid) irr = vdb::gridPtrCast<vdb::Vec3SGrid>(g);
        if (g->getName() == kVdbDensityGrid) den = vdb::gridPtrCast<vdb::FloatGrid>(g);
    }
    ASSERT_TRUE(irr && den);
    EXPECT_EQ(irr->activeVoxelCount(), res.volumeVoxels);
    EXPECT_EQ(den->activeVoxelCount(), res.volumeVoxels);
    EXPECT_EQ(den->getGridClass(), vdb::GRID_FOG_VOLUME);
    EXPECT_EQ(MetaString(*irr, "mg_content_hash"), MetaString(*rb.points, "mg_content_hash"));
    const float lum = 0.2126f * e0.x + 0.7152f * e0.y + 0.0722f * e0.z;
    auto irrAcc = irr->getConstAccessor();
    auto denAcc = den->getConstAccessor();
    // The middle of the plane (world (10, 20, 30)) and voxels up to 0.1 above and below it.
    for (const vdb::Vec3d &w :
         {vdb::Vec3d(10, 20, 30), vdb::Vec3d(10.3, 19.8, 30.1), vdb::Vec3d(9.5, 20.5, 29.9)}) {
        vdb::Coord c = irr->transform().worldToIndexCellCentered(w);
        EXPECT_TRUE(irrAcc.isValueOn(c)) << w;
        vdb::Vec3f v = irrAcc.getValue(c);
        ExpectNear(v, e0, 1e-5f, "uniform irradiance");
        EXPECT_NEAR(denAcc.getValue(c), lum, 1e-5f);
    }
    // Farther than r from every estimate: empty.
    for (const vdb::Vec3d &w : {vdb::Vec3d(10, 20, 30.3), vdb::Vec3d(12.5, 20, 30)}) {
        vdb::Coord c = irr->transform().worldToIndexCellCentered(w);
        EXPECT_FALSE(irrAcc.isValueOn(c)) << w;
        EXPECT_EQ(denAcc.getValue(c), 0.0f);
    }
}

// One estimate: exactly the voxel centres strictly within its radius are active, all with
// its irradiance; and --voxel-size is honoured.
TEST(ExportVdb, SingleEstimateVolume) {
    LayerEstimate e{};
    e.position[0] = 0.013f;
    e.position[1] = -0.021f;
    e.position[2] = 0.3f;
    EncodeOct16(Vec3(0, 1, 0), e.normal);
    e.irradiance[0] = 4;
    e.irradiance[1] = 0;
    e.irradiance[2] = 1;
    e.area = 0.1f;
    LayerHeader h = TestLayerHeader(0.25f);
    const std::string path = Temp("single.mglayer"), out = Temp("single.vdb");
    WriteLayerFile(path, h, {e});
    VdbExportOptions opt;
    opt.input = path;
    opt.output = out;
    opt.volume = true;
    opt.voxelSize = 0.05;
    VdbExportResult res = ExportVdb(opt);
    EXPECT_EQ(res.volumeVoxelSize, 0.05);
    const vdb::Vec3d c = World(e.Position(), h.origin) / 0.05;
    const double rg = 0.25 / 0.05;
    uint64_t inside = 0;
    for (int z = -10; z <= 10; ++z)
        for (int y = -10; y <= 10; ++y)
            for (int x = -10; x <= 10; ++x) {
                vdb::Vec3d p(std::round(c.x()) + x, std::round(c.y()) + y, std::round(c.z()) + z);
                if ((p - c).lengthSqr() < rg * rg) ++inside;
            }
    EXPECT_EQ(res.volumeVoxels, inside);
    ReadBack rb = Read(out, "irradiance", true);
    for (auto &g : *rb.grids) {
        if (g->getName() != kVdbIrradianceGrid) continue;
        auto irr = vdb::gridPtrCast<vdb::Vec3SGrid>(g);
        EXPECT_DOUBLE_EQ(irr->voxelSize()[0], 0.05);
        for (auto it = irr->cbeginValueOn(); it; ++it) {
            EXPECT_LT((it.getCoord().asVec3d() - c).length(), rg);
            ExpectNear(*it, e.Irradiance(), 1e-6f, "single");
        }
    }
}

TEST(ExportVdb, Errors) {
    const std::string out = Temp("errors.vdb");
    std::remove(out.c_str());
    VdbExportOptions opt;
    opt.output = out;

    opt.input = Temp("no-such-file.mgph");
    EXPECT_THROW(ExportVdb(opt), FormatError);

    opt.input = Temp("text.txt");
    { std::ofstream(opt.input) << "not a photon file\n"; }
    try {
        ExportVdb(opt);
        ADD_FAILURE() << "no error";
    } catch (const FormatError &e) {
        EXPECT_EQ(e.offset(), 0u);
        EXPECT_NE(std::string(e.what()).find("unknown magic"), std::string::npos) << e.what();
    }

    // A corrupt photon file: the reader's error, and no output or temporary left behind.
    PhotonHeader h = testing_util::TestHeader(100, 0);
    opt.input = Temp("corrupt.mgph");
    testing_util::WritePhotonFile(opt.input, h, {testing_util::RandomPhotons(50, h, 4)});
    auto bytes = testing_util::ReadFileBytes(opt.input);
    bytes[bytes.size() / 2] ^= 0x10;
    testing_util::WriteFileBytes(opt.input, bytes);
    try {
        ExportVdb(opt);
        ADD_FAILURE() << "no error";
    } catch (const FormatError &e) {
        EXPECT_NE(e.offset(), FormatError::kNoOffset) << e.what();
    }
    EXPECT_FALSE(Exists(out));
    EXPECT_FALSE(Exists(TempOf(out)));

    // --volume on a photon file.
    opt.input = Temp("ok.mgph");
    testing_util::WritePhotonFile(opt.input, h, {testing_util::RandomPhotons(50, h, 5)});
    opt.volume = true;
    EXPECT_THROW(ExportVdb(opt), UsageError);
    opt.volume = false;

    // An output that cannot be created: FormatError naming it, no temporary.
    opt.output = Temp("no-such-dir/out.vdb");
    try {
        ExportVdb(opt);
        ADD_FAILURE() << "no error";
    } catch (const FormatError &e) {
        EXPECT_NE(std::string(e.what()).find("out.vdb"), std::string::npos) << e.what();
    }
    EXPECT_FALSE(Exists(TempOf(opt.output)));
}

}  // namespace
}  // namespace mg
