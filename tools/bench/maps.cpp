#include "tools/bench/maps.h"

#include <algorithm>
#include <cstdio>

#include "stages/run/pipeline.h"

namespace mg::bench {

const PreparedMaps &MapCache::Get(uint64_t photons, double radius0) {
    auto key = std::make_pair(photons, radius0);
    auto it = maps_.find(key);
    if (it != maps_.end()) return it->second;
    // One photon file per count, shared by every radius.
    auto ph = photons_.find(photons);
    if (ph == photons_.end()) {
        std::string file = dir_ + "/photons-" + CountLabel(photons) + ".mgph";
        ph = photons_
                 .emplace(photons,
                          std::make_pair(file, EmitPhotonFile(runner_, scene_, photons, file)))
                 .first;
    }
    PreparedMaps m;
    m.photonFile = ph->second.first;
    m.emit = ph->second.second;
    std::string chainDir = dir_ + "/chain-" + CountLabel(photons) + "-" + Fmt(radius0, "%.6g");
    MakeDirs(chainDir);
    m.chain = BuildLayerChain(runner_, m.photonFile, chainDir, radius0, 16, level0Args_);
    return maps_.emplace(key, std::move(m)).first->second;
}

void MapCache::Drop(uint64_t photons, double radius0) {
    auto it = maps_.find({photons, radius0});
    if (it != maps_.end()) {
        for (const std::string &f : it->second.chain.files) std::remove(f.c_str());
        maps_.erase(it);
    }
    auto ph = photons_.find(photons);
    if (ph != photons_.end()) {
        std::remove(ph->second.first.c_str());
        photons_.erase(ph);
    }
}

StageRun RenderWith(const StageRunner &runner, const std::string &scene, const std::string &mode,
                    int samples, int height, const PreparedMaps *maps, const std::string &exr,
                    const std::vector<std::string> &extra) {
    std::vector<std::string> args = {scene,
                                     "-o",
                                     exr,
                                     "--gather",
                                     mode,
                                     "--fg-samples",
                                     std::to_string(samples),
                                     "--height",
                                     std::to_string(height)};
    // The paper's benchmark and the sweep are per-pixel gather counts at one camera sample;
    // mg-render's own default is 16 spp (README "Defaults"), so say it unless the caller does.
    if (std::find(extra.begin(), extra.end(), "--spp") == extra.end())
        args.insert(args.end(), {"--spp", "1"});
    args.insert(args.end(), extra.begin(), extra.end());
    if (mode == "photons" && maps) {
        args.insert(args.end(), {"--photons", maps->photonFile});
    } else if ((mode == "footprint" || mode == "atlas" || mode == "nearest") && maps) {
        args.push_back("--layers");
        args.insert(args.end(), maps->chain.files.begin(), maps->chain.files.end());
    }
    return runner.Run("mg-render", args, exr + ".json");
}

}  // namespace mg::bench
