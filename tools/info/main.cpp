// mg-info: prints the header of each of our files and optionally verifies it.
//
// Reads   FILE... : photon files (.mgph, magic "MGPHOT\r\n"), layer files (.mglayer, magic
//         "MGLAYER\n"), EXR images and glTF scenes (.gltf, .glb), told apart by their magic; "-"
//         reads stdin, told apart the same way (a glTF is refused there: it names other files).
//         Photon files: version, flags, scene hash, emitted paths, total power, bounds,
//         origin, seed, max bounces, chunk paths, power scale, and from the trailer: stored
//         photons, chunks, stored power, content hash, file size. A regular file's trailer is
//         read by seeking to the end (its CRC and size are checked, not the chunks); a pipe is
//         read through. Layer files: every LayerHeader field. EXR images: size, channels, and the
//         "mipgather.*" attributes mg-render writes: the render's parameters, then the hashes of
//         its inputs (scene, layers, photons); all pixels are read. glTF scenes, loaded as the
//         stages load them: scene hash, triangles, world bounds, total power, each punctual
//         light (position, direction, cone, intensity, power), emissive triangles' power, the
//         camera, each material as modelled (diffuse albedo, texture size, alpha, emission),
//         and what the loader dropped.
// Writes  the fields to stdout, one block per file (or one JSON array with --json).
// Errors  "mg-info: error: FILE: offset N: what" on stderr; mg-info goes on to the next file.
// Exit    0 when every file was read (and verified), 1 when any failed, 2 on bad usage.
static const char kHelp[] =
    "usage: mg-info FILE... [options]\n"
    "Describes photon files, layer files, EXR images (render parameters and input hashes)\n"
    "and glTF scenes (lights, camera, materials, what was dropped); \"-\" reads stdin.\n"
    "\n"
    "  --verify   read every chunk/section and check every checksum, count and the content\n"
    "             hash; prints 'FILE: OK' for each file that passes          (header only)\n"
    "  --json     print a JSON array with one object per file (errors in an \"error\"\n"
    "             field, and still on stderr)                                 (text)\n"
    "  --help, --version\n";

#include <cstdio>

#include "formats/common/format_error.h"
#include "stages/core/cli.h"
#include "tools/info/file_info.h"

int main(int argc, char **argv) {
    return mg::RunMain("mg-info", [&] {
        std::vector<std::string> files;
        bool verify = false, json = false;
        mg::ArgParser args("mg-info", kHelp);
        args.AddPositional(&files, 1, size_t(-1), "FILE...");
        args.AddFlag("--verify", &verify);
        args.AddFlag("--json", &json);
        if (!args.Parse(argc, argv)) return 0;

        int failures = 0;
        std::vector<std::string> objects;
        for (const std::string &file : files) {
            mg::FileInfo info;
            std::string error;
            try {
                info = mg::DescribeFile(file, verify);
            } catch (const std::exception &e) {  // FormatError and any other: next file
                error = e.what();
                std::fprintf(stderr, "mg-info: error: %s\n", error.c_str());
                ++failures;
            }
            if (json) {
                mg::JsonObject o = info.json;
                if (error.empty()) {
                    if (verify) o.Set("verified", true);
                } else {
                    o = mg::JsonObject().Set("file", file).Set("error", error);
                }
                objects.push_back(o.ToString(1));
            } else if (error.empty()) {
                std::printf("%s: %s\n%s", file.c_str(), info.title.c_str(), info.Text().c_str());
                if (verify) std::printf("%s: OK\n", file.c_str());
            }
            std::fflush(stdout);
        }
        if (json) {
            std::printf("[\n");
            for (size_t i = 0; i < objects.size(); ++i)
                std::printf("  %s%s\n", objects[i].c_str(), i + 1 < objects.size() ? "," : "");
            std::printf("]\n");
        }
        return failures ? 1 : 0;
    });
}
