#pragma once
// mg-info's logic: sniffs a file's magic (stdin's too) and describes it: photon and layer files
// by their header (and trailer), optionally verifying every checksum; EXR images by the render
// parameters and input hashes mg-render stored in them; glTF scenes by what the stages load. Kept out of main.cpp so that it can be tested without a process.
#include <string>
#include <utility>
#include <vector>

#include "stages/core/stats.h"

namespace mg {

// One file's description, as aligned text lines and as a JSON object with the same fields.
struct FileInfo {
    std::string format;                                      // "photons", "layer", "exr", "gltf"
    std::string title;                                       // "photon file", ...
    std::vector<std::pair<std::string, std::string>> lines;  // label, value
    JsonObject json;                                         // "file", "format", then the fields
    std::string Text() const;                                // "  label   value\n" per line
};

// Throws FormatError (unknown magic at offset 0, and every error the format readers report).
// verify: read every chunk / section and check every checksum and total.
FileInfo DescribeFile(const std::string &path, bool verify);

// Whether this build of mg-info reads layer files (mg_format_layer was built).
bool InfoSupportsLayers();

}  // namespace mg
