#include "tools/bench/reference.h"

#include <cstdio>
#include <vector>

#include "formats/common/content_hash.h"
#include "stages/core/stats.h"

namespace mg::bench {

std::string CachedReference(const StageRunner &runner, const std::string &scene,
                            const std::string &sceneHash, int samples, int height, uint64_t seed,
                            const std::string &cacheDir) {
    std::vector<std::string> args = {scene,
                                     "--gather",
                                     "path",
                                     "--fg-samples",
                                     std::to_string(samples),
                                     "--height",
                                     std::to_string(height),
                                     "--seed",
                                     std::to_string(seed)};
    std::string command = "mg-render";
    for (size_t i = 1; i < args.size(); ++i) command += " " + args[i];  // path-free: keyed by hash
    const std::string keyText = sceneHash + "\n" + command;
    const std::string key = HashToHex(HashBytes(keyText.data(), keyText.size()));
    const std::string exr = cacheDir + "/reference-" + key + ".exr",
                      json = cacheDir + "/reference-" + key + ".json";
    if (FileExists(exr) && FileExists(json)) {
        JsonValue j = ReadJsonFile(json);
        if (j.String("command") == command && j.String("scene_hash") == sceneHash) {
            std::printf("reference: reused %s (%s)\n", exr.c_str(), command.c_str());
            return exr;
        }
    }
    MakeDirs(cacheDir);
    std::vector<std::string> full = args;
    full.insert(full.begin() + 1, {"-o", exr});
    // The stage's own stats stay in the scratch-free cache too: the reference's render time.
    StageRun r = runner.Run("mg-render", full, exr + ".stats.json");
    std::remove((exr + ".stats.json").c_str());
    JsonObject meta;
    meta.Set("key", key)
        .Set("command", command)
        .Set("scene_hash", sceneHash)
        .Set("seed", seed)
        .Set("render_s", r.stats.Number("times.render_s"))
        .Set("wall_s", r.wallSeconds)
        .Set("threads", runner.threads());
    meta.WriteFile(json);
    std::printf("reference: rendered %s in %.1f s (%s)\n", exr.c_str(), r.wallSeconds,
                command.c_str());
    return exr;
}

}  // namespace mg::bench
