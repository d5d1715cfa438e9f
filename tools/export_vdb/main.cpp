// mg-export-vdb: a photon file or an irradiance layer as an OpenVDB file (Houdini, Blender, any
// OpenVDB tool).
//
// Reads   FILE: a photon file (.mgph) or a layer file (.mglayer), told apart by the magic, stdin
//         ("-") too. Photon files are streamed chunk by chunk; layers are mapped and verified.
// Writes  OUT.vdb atomically (OUT.vdb.tmp.<pid>, then a rename; a device or a FIFO is written
//         in place): a PointDataGrid "points" with WORLD positions (internal-frame position +
//         the header's origin) and attributes
//           photons: N (Vec3f normal), power (Vec3f, W), direction (Vec3f, travel direction)
//           layers:  N (Vec3f normal), irradiance (Vec3f, W/m^2), radius (float, r_k),
//                    area (float, what the estimate stands for)
//         and with --volume (layers only) a Vec3SGrid "irradiance" and a FloatGrid "density"
//         (Rec. 709 luminance of it, a fog volume), splatted from the estimates.
//         Metadata (grids and file): mg_kind, mg_source, mg_content_hash, mg_scene_hash,
//         mg_origin, mg_emitted, and for layers mg_level, mg_radius.
// Errors  "mg-export-vdb: error: FILE: offset N: what"; exit 1 (2 on bad usage).
static const char kHelp[] =
    "usage: mg-export-vdb FILE -o OUT.vdb [options]\n"
    "Writes a photon file (.mgph) or a layer (.mglayer; either \"-\" = stdin) as an OpenVDB\n"
    "PointDataGrid named \"points\". Positions are WORLD positions: the file's internal-frame\n"
    "positions plus its header's origin. Point attributes:\n"
    "  photons: N (vec3f normal), power (vec3f, W), direction (vec3f)\n"
    "  layers:  N (vec3f normal), irradiance (vec3f, W/m^2), radius, area (float)\n"
    "Metadata: mg_kind, mg_source, mg_content_hash, mg_scene_hash, mg_origin, mg_emitted,\n"
    "mg_level and mg_radius (layers).\n"
    "\n"
    "  -o OUT.vdb             output file (required; written atomically)\n"
    "  --volume               layers only: also write an irradiance volume, each estimate\n"
    "                         splatted into the voxels within its radius with the kernel\n"
    "                         (1 - d^2/r^2)^2 and normalised by the total weight:\n"
    "                           \"irradiance\"  Vec3SGrid, W/m^2 (RGB)\n"
    "                           \"density\"     FloatGrid, its Rec. 709 luminance (fog volume;\n"
    "                                         what Blender's volume shader reads as density)\n"
    "  --voxel-size V         volume voxel size, world units    (default: layer radius / 2)\n"
    "  --point-voxel-size V   voxel size of the points grid     (default: the layer radius;\n"
    "                         photons: about 8 points per voxel)\n"
    "  --stats FILE.json      write a JSON summary: counts, timings, peak RSS\n"
    "  --quiet                no summary line on stderr\n"
    "  --help, --version\n";

#include <cstdio>

#include "formats/common/content_hash.h"
#include "stages/core/cli.h"
#include "stages/core/stats.h"
#include "tools/export_vdb/vdb_export.h"

int main(int argc, char **argv) {
    return mg::RunMain("mg-export-vdb", [&] {
        std::vector<std::string> positional;
        std::string statsPath;
        bool quiet = false;
        mg::VdbExportOptions opt;
        mg::ArgParser args("mg-export-vdb", kHelp);
        args.AddPositional(&positional, 1, 1, "FILE (a photon or layer file)");
        args.AddOption("-o", &opt.output);
        args.AddFlag("--volume", &opt.volume);
        args.AddOption("--voxel-size", &opt.voxelSize);
        args.AddOption("--point-voxel-size", &opt.pointVoxelSize);
        args.AddOption("--stats", &statsPath);
        args.AddFlag("--quiet", &quiet);
        if (!args.Parse(argc, argv)) return 0;
        if (opt.output.empty()) throw mg::UsageError("-o OUT.vdb is required");
        if (args.Given("--voxel-size") && !(opt.voxelSize > 0))
            throw mg::UsageError("--voxel-size must be > 0");
        if (args.Given("--voxel-size") && !opt.volume)
            throw mg::UsageError("--voxel-size applies to --volume only");
        if (args.Given("--point-voxel-size") && !(opt.pointVoxelSize > 0))
            throw mg::UsageError("--point-voxel-size must be > 0");
        opt.input = positional[0];

        const double t0 = mg::NowSeconds();
        mg::VdbExportResult r = mg::ExportVdb(opt);
        const double total = mg::NowSeconds() - t0;

        if (!statsPath.empty()) {
            mg::StageStats summary("mg-export-vdb");
            mg::JsonObject &params = summary.parameters, &counts = summary.counts,
                           &times = summary.times;
            params.Set("input", opt.input)
                .Set("output", opt.output)
                .Set("volume", opt.volume)
                .Set("point_voxel_size", r.pointVoxelSize);
            if (opt.volume) params.Set("voxel_size", r.volumeVoxelSize);
            counts.Set("points", r.points);
            if (opt.volume) counts.Set("volume_voxels", r.volumeVoxels);
            times.Set("read_s", r.readSeconds)
                .Set("points_s", r.pointsSeconds)
                .Set("volume_s", r.volumeSeconds)
                .Set("write_s", r.writeSeconds)
                .Set("total_s", total);
            summary.identity.Set("format", r.format)
                .Set("scene_hash", mg::HashToHex(r.sceneHash))
                .Set("content_hash", mg::HashToHex(r.contentHash));
            summary.Write(statsPath);
        }
        if (!quiet) {
            std::fprintf(stderr, "mg-export-vdb: %llu %s -> %s (point voxel %.6g",
                         (unsigned long long)r.points,
                         r.format == "photons" ? "photons" : "estimates", opt.output.c_str(),
                         r.pointVoxelSize);
            if (opt.volume)
                std::fprintf(stderr, "; volume %llu voxels of %.6g",
                             (unsigned long long)r.volumeVoxels, r.volumeVoxelSize);
            std::fprintf(stderr, ") in %.2fs\n", total);
        }
        return 0;
    });
}
