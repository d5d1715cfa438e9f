#pragma once
// Photon files and layer chains prepared once per photon count and shared by the renders of
// one subcommand (mg-bench render, mg-bench sweep).
#include <map>
#include <string>
#include <vector>

#include "tools/bench/bench_util.h"

namespace mg::bench {

struct PreparedMaps {
    std::string photonFile;  // kept for --gather photons
    StageRun emit;
    LayerChain chain;
};

class MapCache {
   public:
    // level0Args: more mg-layer options for every chain's layer 0 (e.g. --estimate paper).
    MapCache(const StageRunner &runner, std::string scene, std::string dir,
             std::vector<std::string> level0Args = {})
        : runner_(runner), scene_(std::move(scene)), dir_(std::move(dir)),
          level0Args_(std::move(level0Args)) {}
    // Emits `photons` and builds the chain from r0 = radius0 (0: mg-layer's default), once.
    const PreparedMaps &Get(uint64_t photons, double radius0 = 0);
    // Deletes the files of one entry (large photon files).
    void Drop(uint64_t photons, double radius0 = 0);

   private:
    const StageRunner &runner_;
    std::string scene_, dir_;
    std::vector<std::string> level0Args_;
    std::map<std::pair<uint64_t, double>, PreparedMaps> maps_;
    std::map<uint64_t, std::pair<std::string, StageRun>> photons_;
};

// mg-render SCENE -o exr --gather mode --fg-samples M --height H --spp 1 (unless `extra` sets
// --spp), with the maps the mode needs, and `extra` arguments.
StageRun RenderWith(const StageRunner &runner, const std::string &scene, const std::string &mode,
                    int samples, int height, const PreparedMaps *maps, const std::string &exr,
                    const std::vector<std::string> &extra = {});

}  // namespace mg::bench
