#pragma once
// mg-export-vdb: writes a photon file or an irradiance layer as an OpenVDB PointDataGrid named
// "points" (world positions; attributes "N", "power" + "direction" for photons, "irradiance" +
// "radius" for layers), and for layers optionally a splatted irradiance volume: a Vec3SGrid
// "irradiance" and a FloatGrid "density" (its luminance). OpenVDB types stay out of this header.
#include <cstdint>
#include <string>

namespace mg {

struct VdbExportOptions {
    std::string input;          // photon file (.mgph, "-" = stdin) or layer file (.mglayer)
    std::string output;         // .vdb, written atomically
    bool volume = false;        // layers only: also write "irradiance" and "density" grids
    double voxelSize = 0;       // volume voxel size (world units); 0 = layer radius / 2
    double pointVoxelSize = 0;  // PointDataGrid voxel size; 0 = chosen from point density
};

struct VdbExportResult {
    std::string format;  // "photons" or "layer"
    uint64_t points = 0;
    double pointVoxelSize = 0;
    uint64_t contentHash = 0;  // of the input (photon trailer / layer header)
    uint64_t sceneHash = 0;
    // --volume only.
    double volumeVoxelSize = 0;
    uint64_t volumeVoxels = 0;  // active voxels of "irradiance" (= of "density")
    // Seconds.
    double readSeconds = 0, pointsSeconds = 0, volumeSeconds = 0, writeSeconds = 0;
};

// Reads options.input (told apart by its magic), builds the grids and writes options.output.
// Throws FormatError ("FILE: offset N: what") for unreadable or corrupt input and for a
// failed write (the temporary is removed), UsageError for options that do not apply.
VdbExportResult ExportVdb(const VdbExportOptions &options);

// Grid and attribute names (documented in --help, used by the tests).
constexpr const char *kVdbPointsGrid = "points";
constexpr const char *kVdbIrradianceGrid = "irradiance";
constexpr const char *kVdbDensityGrid = "density";

// The smooth splatting kernel of the volume: (1 - d^2/r^2)^2 for d < r, else 0.
inline double VdbSplatWeight(double d2, double r2) {
    if (!(d2 < r2)) return 0;
    double t = 1 - d2 / r2;
    return t * t;
}

}  // namespace mg
