#include "tools/bench/reference.h"

#include <cstdio>
#include <vector>

#include "formats/common/content_hash.h"
#include "stages/core/stats.h"

namespace mg::bench {

namespace {

// The render behind `command`, cached as reference-<key>.exr beside reference-<key>.json.
std::string Cached(const StageRunner &runner, const std::string &scene,
                   const std::vector<std::string> &args, const std::string &keyPrefix,
                   const std::string &cacheDir) {
    std::string command = "mg-render";
    for (const std::string &a : args) command += " " + a;  // path-free: keyed by the scene
    const std::string keyText = keyPrefix + "\n" + command;
    const std::string key = HashToHex(HashBytes(keyText.data(), keyText.size()));
    const std::string exr = cacheDir + "/reference-" + key + ".exr",
                      json = cacheDir + "/reference-" + key + ".json";
    if (FileExists(exr) && FileExists(json)) {
        JsonValue j = ReadJsonFile(json);
        if (j.String("command") == command && j.String("scene_hash") == keyPrefix) {
            std::printf("reference: reused %s (%s)\n", exr.c_str(), command.c_str());
            return exr;
        }
    }
    MakeDirs(cacheDir);
    std::vector<std::string> full = {scene, "-o", exr};
    full.insert(full.end(), args.begin(), args.end());
    // The stage's own stats stay in the scratch-free cache too: the reference's render time.
    StageRun r = runner.Run("mg-render", full, exr + ".stats.json");
    std::remove((exr + ".stats.json").c_str());
    JsonObject meta;
    meta.Set("key", key)
        .Set("command", command)
        .Set("scene_hash", keyPrefix)
        .Set("render_s", r.stats.Number("times.render_s"))
        .Set("wall_s", r.wallSeconds)
        .Set("threads", runner.threads());
    meta.WriteFile(json);
    std::printf("reference: rendered %s in %.1f s (%s)\n", exr.c_str(), r.wallSeconds,
                command.c_str());
    return exr;
}

}  // namespace

std::string CachedRender(const StageRunner &runner, const std::string &scene,
                         const std::vector<std::string> &args, const std::string &cacheDir) {
    return Cached(runner, scene, args, "file:" + HashToHex(HashFile(scene)), cacheDir);
}

std::string CachedReference(const StageRunner &runner, const std::string &scene,
                            const std::string &sceneHash, int samples, int height, uint64_t seed,
                            const std::string &cacheDir) {
    // One camera sample a pixel at the renders' camera seed, as RenderWith renders what it is
    // compared with: the same camera sample positions, so edges do not differ by where a pixel
    // was sampled (at mg-render's 16 spp the reference averaged the pixel and every 1-spp
    // image had a relMSE floor of 0.01 at 48²). Its own seed differs, so that its light
    // samples and paths are not the renders' (with the same seed they shared the direct light's
    // noise, which then cancelled out of the relMSE).
    return Cached(runner, scene,
                  {"--gather", "path", "--spp", "1", "--fg-samples", std::to_string(samples),
                   "--height", std::to_string(height), "--seed", std::to_string(seed + 1000003),
                   "--camera-seed", std::to_string(seed)},
                  sceneHash, cacheDir);
}

}  // namespace mg::bench
