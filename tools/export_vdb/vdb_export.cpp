#include "tools/export_vdb/vdb_export.h"

#include <openvdb/openvdb.h>
#include <openvdb/points/PointConversion.h>
#include <openvdb/points/PointDataGrid.h>
#include <openvdb/tools/Composite.h>
#include <openvdb/tools/PointIndexGrid.h>
#include <tbb/parallel_for.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <memory>
#include <vector>

#include "formats/common/atomic_file.h"
#include "formats/common/content_hash.h"
#include "formats/common/binary_io.h"
#include "formats/common/format_error.h"
#include "formats/layer/layer_file.h"
#include "formats/photons/photon_file.h"
#include "stages/core/cli.h"
#include "stages/core/stats.h"

namespace mg {
namespace {

namespace vdb = openvdb;
namespace vp = openvdb::points;

// Index coordinates are int32 (openvdb::Coord): stay well inside them.
constexpr double kMaxIndexCoord = double(1 << 30);
// PointDataGrid voxel size from point density: about this many points per active voxel.
constexpr uint32_t kPointsPerVoxel = 8;
// Estimates per splatting task (each task splats into its own grids; merged in a fixed order,
// so the volume does not depend on the thread count).
constexpr size_t kSplatBlock = 1 << 16;

// Everything the PointDataGrid is built from; world positions in double.
struct PointSet {
    std::vector<vdb::Vec3d> position;
    std::vector<vdb::Vec3f> normal;
    std::vector<vdb::Vec3f> value;      // power (photons) or irradiance (layers)
    std::vector<vdb::Vec3f> direction;  // photons only
    std::vector<float> radius;          // layers only: the layer's radius r_k
    std::vector<float> area;            // layers only: the area each estimate stands for
};

vdb::Vec3d World(const Vec3 &p, const Vec3d &origin) {
    return {double(p.x) + origin.x, double(p.y) + origin.y, double(p.z) + origin.z};
}
vdb::Vec3f ToVdb(const Vec3 &v) { return {v.x, v.y, v.z}; }

enum class InputKind { kPhotons, kLayer };

InputKind SniffInput(const std::string &path) {
    unsigned char magic[8] = {};
    size_t got = 0;
    if (path == "-") {
        got = PeekStdin(magic, sizeof magic);  // given back to the reader of stdin
    } else {
        std::unique_ptr<FILE, int (*)(FILE *)> file(std::fopen(path.c_str(), "rb"), &std::fclose);
        if (!file)
            throw FormatError(path, FormatError::kNoOffset,
                              "cannot open: " + std::string(std::strerror(errno)));
        got = std::fread(magic, 1, 8, file.get());
    }
    if (got == 0) throw FormatError(path, 0, "empty file");
    // A short prefix of a magic goes to that reader, which reports the truncation.
    if (std::memcmp(magic, kPhotonMagic, got) == 0) return InputKind::kPhotons;
    if (std::memcmp(magic, kLayerMagic, got) == 0) return InputKind::kLayer;
    throw FormatError(path, 0,
                      "unknown magic " + PrintableBytes(magic, got) + " (not a photon or layer file)");
}

// Grid and file metadata shared by every grid written.
struct SourceMeta {
    std::string kind;  // "photons" / "layer"
    std::string source;
    uint64_t contentHash = 0, sceneHash = 0;
    Vec3d origin;
    bool isLayer = false;
    uint32_t level = 0;
    float radius = 0;
    uint64_t emitted = 0;  // photon paths (photons) / root photon file's N (layers)
};

void AddMeta(vdb::MetaMap &m, const SourceMeta &s) {
    m.insertMeta("mg_kind", vdb::StringMetadata(s.kind));
    m.insertMeta("mg_source", vdb::StringMetadata(s.source));
    m.insertMeta("mg_content_hash", vdb::StringMetadata(HashToHex(s.contentHash)));
    m.insertMeta("mg_scene_hash", vdb::StringMetadata(HashToHex(s.sceneHash)));
    m.insertMeta("mg_origin", vdb::Vec3DMetadata(vdb::Vec3d(s.origin.x, s.origin.y, s.origin.z)));
    m.insertMeta("mg_emitted", vdb::Int64Metadata(int64_t(s.emitted)));
    if (s.isLayer) {
        m.insertMeta("mg_level", vdb::Int32Metadata(int32_t(s.level)));
        m.insertMeta("mg_radius", vdb::FloatMetadata(s.radius));
    }
}

void ReadPhotons(const std::string &path, PointSet *pts, SourceMeta *meta) {
    PhotonReader reader(path);
    const PhotonHeader &h = reader.header();
    std::vector<Photon> chunk;
    while (reader.NextChunk(&chunk)) {
        for (const Photon &p : chunk) {
            pts->position.push_back(World(p.position, h.origin));
            pts->normal.push_back(ToVdb(p.normal));
            pts->value.push_back(ToVdb(p.power));
            pts->direction.push_back(ToVdb(p.direction));
        }
    }
    meta->kind = "photons";
    meta->contentHash = reader.trailer().contentHash;
    meta->sceneHash = h.sceneHash;
    meta->origin = h.origin;
    meta->emitted = h.emittedCount;
}

void ReadLayer(const IrradianceLayer &layer, PointSet *pts, SourceMeta *meta) {
    const LayerHeader &h = layer.header();
    const size_t n = size_t(layer.size());
    pts->position.resize(n);
    pts->normal.resize(n);
    pts->value.resize(n);
    pts->radius.resize(n);
    pts->area.resize(n);
    tbb::parallel_for(tbb::blocked_range<size_t>(0, n), [&](const tbb::blocked_range<size_t> &r) {
        for (size_t i = r.begin(); i != r.end(); ++i) {
            const LayerEstimate &e = layer[i];
            pts->position[i] = World(e.Position(), h.origin);
            pts->normal[i] = ToVdb(e.Normal());
            pts->value[i] = ToVdb(e.Irradiance());
            pts->radius[i] = h.radius;
            pts->area[i] = e.area;
        }
    });
    meta->kind = "layer";
    meta->contentHash = h.contentHash;
    meta->sceneHash = h.sceneHash;
    meta->origin = h.origin;
    meta->isLayer = true;
    meta->level = h.level;
    meta->radius = h.radius;
    meta->emitted = h.emittedPhotons;
}

void CheckIndexRange(const std::string &path, const std::vector<vdb::Vec3d> &pos, double voxel,
                     const char *what) {
    double extent = 0;
    for (const vdb::Vec3d &p : pos)
        extent = std::max({extent, std::fabs(p.x()), std::fabs(p.y()), std::fabs(p.z())});
    if (!(extent / voxel < kMaxIndexCoord))
        throw FormatError(path, FormatError::kNoOffset,
                          std::string(what) + " voxel size " + std::to_string(voxel) +
                              " is too small for world coordinates up to " +
                              std::to_string(extent) + " (index coordinates overflow)");
}

template <typename T>
void AddAttribute(vp::PointDataGrid &grid, const vdb::tools::PointIndexGrid &index,
                  const char *name, const std::vector<T> &values) {
    vp::appendAttribute<T>(grid.tree(), name);
    vp::PointAttributeVector<T> wrapper(values);
    vp::populateAttribute<vp::PointDataTree, vdb::tools::PointIndexTree,
                          vp::PointAttributeVector<T>>(grid.tree(), index.tree(), name, wrapper);
}

vp::PointDataGrid::Ptr BuildPoints(const PointSet &pts, double voxelSize) {
    vp::PointAttributeVector<vdb::Vec3d> positions(pts.position);
    vdb::math::Transform::Ptr xform = vdb::math::Transform::createLinearTransform(voxelSize);
    auto index = vdb::tools::createPointIndexGrid<vdb::tools::PointIndexGrid>(positions, *xform);
    // NullCodec: voxel-local offsets as full floats, so positions survive to float precision.
    auto grid =
        vp::createPointDataGrid<vp::NullCodec, vp::PointDataGrid>(*index, positions, *xform);
    AddAttribute(*grid, *index, "N", pts.normal);
    if (!pts.direction.empty()) {
        AddAttribute(*grid, *index, "power", pts.value);
        AddAttribute(*grid, *index, "direction", pts.direction);
    } else {
        AddAttribute(*grid, *index, "irradiance", pts.value);
        AddAttribute(*grid, *index, "radius", pts.radius);
        AddAttribute(*grid, *index, "area", pts.area);
    }
    grid->setName(kVdbPointsGrid);
    return grid;
}

// Splats every estimate's irradiance into the voxels whose centres lie within its radius,
// weighted by VdbSplatWeight, and divides by the total weight.
void BuildVolume(const IrradianceLayer &layer, double voxelSize, vdb::Vec3SGrid::Ptr *irradiance,
                 vdb::FloatGrid::Ptr *density) {
    const LayerHeader &h = layer.header();
    const size_t n = size_t(layer.size());
    const size_t blocks = (n + kSplatBlock - 1) / kSplatBlock;
    std::vector<vdb::Vec3DGrid::Ptr> sums(blocks);
    std::vector<vdb::DoubleGrid::Ptr> weights(blocks);
    const double inv = 1 / voxelSize;
    tbb::parallel_for(size_t(0), blocks, [&](size_t b) {
        auto sum = vdb::Vec3DGrid::create(vdb::Vec3d(0));
        auto weight = vdb::DoubleGrid::create(0.0);
        auto sumAcc = sum->getAccessor();
        auto weightAcc = weight->getAccessor();
        const size_t end = std::min(n, (b + 1) * kSplatBlock);
        for (size_t i = b * kSplatBlock; i < end; ++i) {
            const LayerEstimate &e = layer[i];
            const double r = h.radius;
            if (!(r > 0)) continue;
            const vdb::Vec3d c = World(e.Position(), h.origin) * inv;  // index space
            const double rg = r * inv, rg2 = rg * rg;
            const vdb::Vec3d value(e.irradiance[0], e.irradiance[1], e.irradiance[2]);
            const vdb::Coord lo(int(std::ceil(c.x() - rg)), int(std::ceil(c.y() - rg)),
                                int(std::ceil(c.z() - rg)));
            const vdb::Coord hi(int(std::floor(c.x() + rg)), int(std::floor(c.y() + rg)),
                                int(std::floor(c.z() + rg)));
            vdb::Coord ijk;
            for (ijk[2] = lo[2]; ijk[2] <= hi[2]; ++ijk[2]) {
                const double dz = ijk[2] - c.z();
                for (ijk[1] = lo[1]; ijk[1] <= hi[1]; ++ijk[1]) {
                    const double dy = ijk[1] - c.y(), dyz2 = dy * dy + dz * dz;
                    if (dyz2 >= rg2) continue;
                    for (ijk[0] = lo[0]; ijk[0] <= hi[0]; ++ijk[0]) {
                        const double dx = ijk[0] - c.x();
                        const double w = VdbSplatWeight(dx * dx + dyz2, rg2);
                        if (w <= 0) continue;
                        sumAcc.setValue(ijk, sumAcc.getValue(ijk) + value * w);
                        weightAcc.setValue(ijk, weightAcc.getValue(ijk) + w);
                    }
                }
            }
        }
        sums[b] = sum;
        weights[b] = weight;
    });
    // Fixed-order merge: the result does not depend on scheduling.
    auto sum = blocks ? sums[0] : vdb::Vec3DGrid::create(vdb::Vec3d(0));
    auto weight = blocks ? weights[0] : vdb::DoubleGrid::create(0.0);
    for (size_t b = 1; b < blocks; ++b) {
        vdb::tools::compSum(*sum, *sums[b]);
        vdb::tools::compSum(*weight, *weights[b]);
        sums[b].reset();
        weights[b].reset();
    }
    vdb::math::Transform::Ptr xform = vdb::math::Transform::createLinearTransform(voxelSize);
    *irradiance = vdb::Vec3SGrid::create(vdb::Vec3f(0));
    *density = vdb::FloatGrid::create(0.0f);
    auto irrAcc = (*irradiance)->getAccessor();
    auto denAcc = (*density)->getAccessor();
    auto sumAcc = sum->getConstAccessor();
    for (auto it = weight->cbeginValueOn(); it; ++it) {
        const double w = *it;
        if (!(w > 0)) continue;
        const vdb::Coord ijk = it.getCoord();
        const vdb::Vec3d e = sumAcc.getValue(ijk) / w;
        irrAcc.setValue(ijk, vdb::Vec3f(float(e.x()), float(e.y()), float(e.z())));
        // Rec. 709 luminance.
        denAcc.setValue(ijk, float(0.2126 * e.x() + 0.7152 * e.y() + 0.0722 * e.z()));
    }
    (*irradiance)->setTransform(xform);
    (*irradiance)->setName(kVdbIrradianceGrid);
    (*irradiance)->setGridClass(vdb::GRID_UNKNOWN);
    (*density)->setTransform(xform->copy());
    (*density)->setName(kVdbDensityGrid);
    (*density)->setGridClass(vdb::GRID_FOG_VOLUME);
}

// A regular file (or a new one) is written to its registered "<out>.tmp.<pid>" and renamed into
// place; a device or a FIFO (/dev/null) is written in place (formats/common/atomic_file.h).
void WriteVdbAtomically(const std::string &output, const vdb::GridPtrVec &grids,
                        const vdb::MetaMap &meta) {
    std::string finalPath;
    const bool inPlace = ClassifyOutput(output, &finalPath) != OutputKind::kReplace;
    std::unique_ptr<TemporaryFile> tmp;
    if (!inPlace) tmp = std::make_unique<TemporaryFile>(finalPath);
    try {
        vdb::io::File file(inPlace ? output : tmp->path());
        file.write(grids, meta);
        file.close();
    } catch (const vdb::Exception &e) {
        throw FormatError(output, FormatError::kNoOffset, std::string("cannot write: ") + e.what());
    } catch (const std::ios_base::failure &e) {
        throw FormatError(output, FormatError::kNoOffset, std::string("cannot write: ") + e.what());
    }
    if (tmp) tmp->RenameIntoPlace(FormatError::kNoOffset);
}

}  // namespace

VdbExportResult ExportVdb(const VdbExportOptions &opt) {
    vdb::initialize();
    if (opt.output.empty()) throw UsageError("-o OUT.vdb is required");
    if (opt.output == "-") throw UsageError("-o -: a VDB file cannot be written to stdout");
    if (opt.voxelSize < 0 || !std::isfinite(opt.voxelSize))
        throw UsageError("--voxel-size must be > 0");
    if (opt.pointVoxelSize < 0 || !std::isfinite(opt.pointVoxelSize))
        throw UsageError("--point-voxel-size must be > 0");

    VdbExportResult result;
    const InputKind kind = SniffInput(opt.input);
    if (opt.volume && kind != InputKind::kLayer)
        throw UsageError("--volume needs a layer file; " + opt.input + " is a photon file");

    double t0 = NowSeconds();
    PointSet pts;
    SourceMeta meta;
    meta.source = opt.input;
    std::unique_ptr<IrradianceLayer> layer;
    if (kind == InputKind::kPhotons) {
        ReadPhotons(opt.input, &pts, &meta);
    } else {
        layer = std::make_unique<IrradianceLayer>(opt.input);
        layer->Verify();
        ReadLayer(*layer, &pts, &meta);
    }
    result.format = meta.kind;
    result.points = pts.position.size();
    result.contentHash = meta.contentHash;
    result.sceneHash = meta.sceneHash;
    double t1 = NowSeconds();
    result.readSeconds = t1 - t0;

    double voxel = opt.pointVoxelSize;
    if (voxel == 0) {
        if (kind == InputKind::kLayer && meta.radius > 0) {
            voxel = meta.radius;  // ~ (1 / spacing)^2 estimates per voxel on a surface
        } else {
            vp::PointAttributeVector<vdb::Vec3d> positions(pts.position);
            voxel = vp::computeVoxelSize(positions, kPointsPerVoxel);
        }
    }
    CheckIndexRange(opt.input, pts.position, voxel, "point");
    result.pointVoxelSize = voxel;
    vdb::GridPtrVec grids;
    vp::PointDataGrid::Ptr points = BuildPoints(pts, voxel);
    AddMeta(*points, meta);
    grids.push_back(points);
    pts = PointSet();  // the grid holds its own copy
    double t2 = NowSeconds();
    result.pointsSeconds = t2 - t1;

    if (opt.volume) {
        const double v = opt.voxelSize > 0 ? opt.voxelSize : meta.radius / 2;
        if (!(v > 0))
            throw FormatError(opt.input, FormatError::kNoOffset,
                              "layer radius is not > 0; give --voxel-size");
        double extent = 0;
        for (int a = 0; a < 3; ++a) {
            const Bounds3 &b = layer->header().bounds;
            if (layer->size() == 0) break;
            extent = std::max({extent, std::fabs(b.lower[a] + meta.origin[a]),
                               std::fabs(b.upper[a] + meta.origin[a])});
        }
        if (!((extent + 2 * double(meta.radius)) / v < kMaxIndexCoord))
            throw FormatError(opt.input, FormatError::kNoOffset,
                              "volume voxel size " + std::to_string(v) +
                                  " is too small for world coordinates up to " +
                                  std::to_string(extent) + " (index coordinates overflow)");
        vdb::Vec3SGrid::Ptr irradiance;
        vdb::FloatGrid::Ptr density;
        BuildVolume(*layer, v, &irradiance, &density);
        AddMeta(*irradiance, meta);
        AddMeta(*density, meta);
        result.volumeVoxelSize = v;
        result.volumeVoxels = irradiance->activeVoxelCount();
        grids.push_back(irradiance);
        grids.push_back(density);
    }
    double t3 = NowSeconds();
    result.volumeSeconds = t3 - t2;

    vdb::MetaMap fileMeta;
    AddMeta(fileMeta, meta);
    fileMeta.insertMeta("mg_creator", vdb::StringMetadata("mg-export-vdb"));
    WriteVdbAtomically(opt.output, grids, fileMeta);
    result.writeSeconds = NowSeconds() - t3;
    return result;
}

}  // namespace mg
