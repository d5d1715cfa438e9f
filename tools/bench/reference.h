#pragma once
// The path-traced reference image of mg-bench sweep and mg-bench paper, rendered once per
// (scene content hash, command) and reused while both match: reference-<key>.exr beside
// reference-<key>.json holding the command, seed and scene hash.
#include <cstdint>
#include <string>
#include <vector>

#include "tools/bench/bench_util.h"

namespace mg::bench {

// mg-render SCENE `args`, cached under cacheDir keyed by the glTF file's bytes and the
// command; returns the EXR's path. (A reference follows the file, camera included.)
std::string CachedRender(const StageRunner &runner, const std::string &scene,
                         const std::vector<std::string> &args, const std::string &cacheDir);

// mg-render SCENE --gather path --fg-samples samples --height height --seed seed, cached under
// cacheDir; returns the EXR's path.
std::string CachedReference(const StageRunner &runner, const std::string &scene,
                            const std::string &sceneHash, int samples, int height, uint64_t seed,
                            const std::string &cacheDir);

}  // namespace mg::bench
