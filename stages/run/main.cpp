// mg-run: the whole pipeline, each stage a separate process passing files:
//   mg-emit SCENE -> photons.mgph -> mg-layer (level 0, 1, ... until the radius exceeds the
//   scene diagonal, or a level would keep every estimate of the one below) -> layer00.mglayer,
//   layer01.mglayer ... (two digits: a shell glob sorts them) -> mg-render --gather footprint
//   -> image.exr, image.png
// The photon file is deleted as soon as the layers exist, unless --keep-photons. Layer files of
// an earlier run deeper than this chain are removed. Only what the render reads is made:
// --gather path and rays-only emit nothing and build no chain (unless guided sampling needs
// the layers); --layers-from DIR renders from an existing chain (checked against the scene).
//
// Resumable: OUTDIR/steps.json records each finished step (its options, the hashes of its inputs
// and outputs; stages/run/resume.h). Run again, mg-run reuses every step whose outputs verify
// and whose options and inputs are unchanged, and says which it skipped; --force redoes all.
// Signals: SIGINT, SIGTERM and SIGHUP are passed on to the running stage; mg-run waits for it
// and exits with its status (128 + signal), keeping the finished steps. A stage never outlives
// mg-run (it gets SIGTERM when mg-run dies, even by SIGKILL).
//
// Reads:  SCENE (default: the bundled scenes/room-spot.gltf; not stdin)
// Writes: OUTDIR/{image.exr, image.png, layerNN.mglayer, *.json, steps.json, summary.json}
// Options:
//   -o OUTDIR          output directory (required; created; not "-")
//   --photons N        photons to emit (default 1000000)
//   --radius R0        layer-0 radius (default: mg-layer's, 0.03 x scene diagonal, shrinking as
//                      1 / sqrt(photons) above 1e6)
//   --max-levels N     at most N layers, 1..100 (default 16)
//   --layers-from DIR  render from the chain in DIR (mg-render --layers DIR): no emission, no
//                      layers; refused when it was built for another scene
//   --camera N|NAME    the glTF camera (mg-render's; default the first)
//   --light-units U    W/sr (default) | candela | watts, passed to mg-emit and mg-render
//   --gather MODE      the render mode (default footprint)
//   --fg-samples M, --spp S, --width W, --height H (default 256, mg-render's: defaults.h),
//   --passes N, --time SECONDS, --noise T (mg-render's progressive passes), --footprint F,
//   --gather-sampling S (cosine | guided: passed to mg-render, with the layers for photons mode),
//   --light-samples N (mg-render), --memory SIZE (every stage), --estimate E and
//   --edge-correction and --adaptive-radius C (mg-layer level 0; the coarser layers follow it),
//   --seed S, --threads T, --keep-photons, --quiet, --allow-missing-textures (mg-emit and
//   mg-render). The scene's notes (unmodelled features) come from mg-emit only.
//   --force            redo every step, even those steps.json shows finished
#include <sys/stat.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "formats/common/content_hash.h"
#include "formats/common/format_error.h"
#include "formats/layer/layer_chain.h"
#include "formats/layer/layer_file.h"
#include "formats/photons/photon_file.h"
#include "stages/core/cli.h"
#include "stages/core/defaults.h"
#include "stages/core/json_reader.h"
#include "stages/core/stats.h"
#include "stages/core/stdio_args.h"
#include "stages/layer/layer_builder.h"
#include "stages/run/pipeline.h"
#include "stages/run/resume.h"
#include "stages/scene/scene.h"

namespace {

const char kHelp[] =
    "usage: mg-run [SCENE] -o OUTDIR [options]\n"
    "Runs mg-emit, mg-layer (the whole chain) and mg-render; without SCENE renders the\n"
    "bundled default scene (scenes/room-spot.gltf).\n"
    "  -o OUTDIR          output directory (created); finished steps in it are reused\n"
    "  --photons N        photons to emit (default 1000000)\n"
    "  --radius R0        layer-0 radius (default 0.03 x scene diagonal, x sqrt(1e6 / N)\n"
    "                     above N = 1e6 photons)\n"
    "  --max-levels N     at most N layers, 1..100 (default 16)\n"
    "  --layers-from DIR  render from the layer chain in DIR (e.g. an earlier OUTDIR): no\n"
    "                     emission, no layers; refused when built for another scene\n"
    "  --camera N|NAME    the glTF camera to render (default: the first)\n"
    "  --light-units U    punctual intensities: W/sr (default), candela (Blender's\n"
    "                     exporter: W/sr = cd / 683), watts (Blender power: / 4 pi)\n"
    "  --gather MODE      render mode (default footprint)\n"
    "  --fg-samples M     final-gather rays per camera hit (default 16)\n"
    "  --spp S            camera samples per pixel (default 16; 16 x 16 measured best,\n"
    "                     README \"Defaults\")\n"
    "  --width W          image width (default: height x camera aspect)\n"
    "  --height H         image height (default 256, as mg-render's)\n"
    "  --passes N         mg-render's progressive passes of --spp x M each (default 1)\n"
    "  --time SECONDS     mg-render: passes while they fit in SECONDS of its own run\n"
    "  --noise T          mg-render: adaptive passes, a pixel stops under relative error T\n"
    "  --footprint F      paper|solid-angle (default: mg-render's)\n"
    "  --guided-footprint G pdf|cosine (default: mg-render's)\n"
    "  --footprint-rays R pixel|hit (default: mg-render's)\n"
    "  --footprint-thinning F  mg-render's thinning of dense layers (default: mg-render's)\n"
    "  --max-anisotropy A mg-render's cap on a footprint's major / minor axes (default:\n"
    "                     mg-render's)\n"
    "  --gather-sampling S  cosine|guided (default: mg-render's: guided when it gets the\n"
    "                     layers, i.e. in the layer modes and photons mode)\n"
    "  --light-samples N  emissive-area shadow rays per shading point (default: mg-render's)\n"
    "  --emission-samples K  mg-render's camera rays of emission at a visible emitter's\n"
    "                     edge (default: mg-render's, 1024; 0 = off)\n"
    "  --no-direct-mis    mg-render's direct light by light samples alone (default: MIS\n"
    "                     of the light samples with the gather rays)\n"
    "  --memory SIZE      memory budget of each stage (default: each stage's)\n"
    "  --estimate E       mg-layer's estimate: area (default) or paper\n"
    "  --edge-correction  mg-layer's layer-0 edge correction of the paper estimate\n"
    "  --adaptive-radius C  mg-layer's adaptive radius of the area estimate (default:\n"
    "                     mg-layer's, 3; 0 = the fixed r0)\n"
    "  --seed S           random seed (default 1)\n"
    "  --threads T        worker threads per stage (default: all cores)\n"
    "  --keep-photons     keep OUTDIR/photons.mgph\n"
    "  --allow-missing-textures  render a texture that cannot be read as its factor alone\n"
    "  --force            redo every step (default: reuse the finished ones that verify)\n"
    "  --quiet            no progress output\n";

std::string DefaultScene(const std::string &binDir) {
    // build/bin/mg-run -> scenes/ in the source tree; the compile-time path as a fallback.
    for (const std::string &p : {binDir + "/../../scenes/room-spot.gltf", std::string(MG_DEFAULT_SCENE)}) {
        struct stat st {};
        if (stat(p.c_str(), &st) == 0) return p;
    }
    throw mg::UsageError("the bundled scene was not found; give SCENE");
}

}  // namespace

int main(int argc, char **argv) {
    return mg::RunMain("mg-run", [&] {
        std::vector<std::string> positional;
        std::string outDir, gather = "footprint", footprint, radius, width, spp = "16",
                            fgSamples = "16", height = std::to_string(mg::kDefaultImageHeight),
                            photons = "1000000", seed = "1",
                            threads = "0", lightSamples, memory, gatherSampling, estimate,
                            layersFrom, camera, lightUnits, guidedFootprint,
                            footprintRays, footprintThinning, maxAnisotropy, adaptiveRadius, passes, timeBudget,
                            noiseTarget, emissionSamples;
        uint64_t photonCount = 1000000;
        int maxLevels = 16;
        bool keepPhotons = false, quiet = false, edgeCorrection = false, force = false,
             allowMissingTextures = false;
        mg::ArgParser args("mg-run", kHelp);
        args.AddPositional(&positional, 0, 1);
        args.AddOption("-o", &outDir);
        args.AddOption("--photons", &photonCount);
        args.AddOption("--layers-from", &layersFrom);
        args.AddOption("--camera", &camera);
        args.AddOption("--light-units", &lightUnits);
        args.AddOption("--radius", &radius);
        args.AddOption("--max-levels", &maxLevels);
        args.AddOption("--gather", &gather);
        args.AddOption("--fg-samples", &fgSamples);
        args.AddOption("--spp", &spp);
        args.AddOption("--width", &width);
        args.AddOption("--height", &height);
        args.AddOption("--passes", &passes);
        args.AddOption("--time", &timeBudget);
        args.AddOption("--noise", &noiseTarget);
        args.AddOption("--footprint", &footprint);
        args.AddOption("--gather-sampling", &gatherSampling);
        args.AddOption("--guided-footprint", &guidedFootprint);
        args.AddOption("--footprint-rays", &footprintRays);
        args.AddOption("--footprint-thinning", &footprintThinning);
        args.AddOption("--max-anisotropy", &maxAnisotropy);
        args.AddOption("--light-samples", &lightSamples);
        args.AddOption("--emission-samples", &emissionSamples);
        bool noDirectMis = false;
        args.AddFlag("--no-direct-mis", &noDirectMis);
        args.AddOption("--memory", &memory);
        args.AddOption("--seed", &seed);
        args.AddOption("--threads", &threads);
        args.AddFlag("--keep-photons", &keepPhotons);
        args.AddFlag("--edge-correction", &edgeCorrection);
        args.AddFlag("--force", &force);
        args.AddOption("--estimate", &estimate);
        args.AddOption("--adaptive-radius", &adaptiveRadius);
        args.AddFlag("--quiet", &quiet);
        args.AddFlag("--allow-missing-textures", &allowMissingTextures);
        if (!args.Parse(argc, argv)) return 0;
        if (outDir.empty()) throw mg::UsageError("-o OUTDIR is required");
        if (outDir == "-") throw mg::UsageError("-o -: mg-run writes a directory, not a stream");
        // Layer files are named with two digits (layer00 ... layer99) so that globs sort.
        mg::RequireInRange("--max-levels", maxLevels, 1, 100);
        photons = std::to_string(photonCount);
        // The counts mg-render would refuse only after the photons and layers: checked first.
        auto count = [&](const char *name, const std::string &text, double lo, double hi) {
            char *end = nullptr;
            const double v = std::strtod(text.c_str(), &end);
            if (text.empty() || *end != '\0' || v != std::trunc(v))
                throw mg::UsageError(std::string(name) + ": not an integer: '" + text + "'");
            mg::RequireInRange(name, v, lo, hi);
        };
        count("--photons", photons, 1, 1e15);
        count("--spp", spp, 1, 1e6);
        count("--fg-samples", fgSamples, 1, 1e6);
        count("--height", height, 1, 16384);
        if (!width.empty()) count("--width", width, 1, 16384);
        if (!passes.empty()) count("--passes", passes, 1, 1e6);
        if (!lightSamples.empty()) count("--light-samples", lightSamples, 0, 1e6);
        if (!emissionSamples.empty()) count("--emission-samples", emissionSamples, 0, 1e6);
        count("--threads", threads, 0, 4096);
        mg::LoadOptions sceneOptions;
        sceneOptions.quiet = true;
        sceneOptions.allowMissingTextures = allowMissingTextures;
        if (!lightUnits.empty() && !mg::ParseLightUnits(lightUnits, &sceneOptions.lightUnits))
            throw mg::UsageError("--light-units must be W/sr, candela or watts");
        const bool fromChain = !layersFrom.empty();
        if (fromChain) {
            for (const char *o : {"--photons", "--radius", "--max-levels", "--estimate",
                                  "--edge-correction", "--adaptive-radius", "--keep-photons"})
                if (args.Given(o))
                    throw mg::UsageError(std::string(o) + " is unused with --layers-from (the "
                                         "chain is made already)");
            if (gather == "photons")
                throw mg::UsageError("--layers-from: --gather photons reads the photon file, "
                                     "which a chain does not keep");
            if (!mg::IsDirectory(layersFrom))
                throw mg::UsageError("--layers-from " + layersFrom + ": not a directory");
        }
        const std::string bin = mg::ExecutableDir();
        const std::string scene = positional.empty() ? DefaultScene(bin) : positional[0];
        mg::RefuseStdin(scene, "the scene", "a glTF names its buffers and images by path");
        const bool echo = !quiet;
        std::vector<std::string> common = {"--threads", threads};
        if (quiet) common.push_back("--quiet");
        // Every stage gets the common options and the memory budget.
        auto with = [&](std::vector<std::string> v, bool budgeted = false) {
            v.insert(v.end(), common.begin(), common.end());
            if (budgeted && !memory.empty()) v.insert(v.end(), {"--memory", memory});
            return v;
        };
        mg::JsonObject times, sizes;
        double t0 = mg::NowSeconds();

        // Resuming: a step is skipped when steps.json shows it finished with the same options
        // and inputs and its outputs verify (resume.h). The scene's hash is computed here only
        // to compare with records; a first run takes it from the photon file mg-emit writes.
        mg::StepLog log(outDir + "/steps.json", force);
        uint64_t sceneHash = 0;
        const bool rendersPhotons = gather == "photons";
        // The layer modes read the layers; photons mode takes them for the guide unless cosine
        // is asked for (so it draws the layer modes' directions), path and rays-only only when
        // guided is asked for (path stays the plain reference by default).
        const bool layerMode = !rendersPhotons && gather != "path" && gather != "rays-only";
        const bool forGuide = gatherSampling == "guided" ||
                              (rendersPhotons && gatherSampling.empty());
        const bool chainNeeded = layerMode || forGuide;
        const bool makesChain = chainNeeded && !fromChain;
        const bool emits = rendersPhotons || makesChain;
        // The render's input is the scene's content hash and the glTF's own bytes (its camera).
        const uint64_t sceneFileHash = mg::HashFile(scene);
        if (!log.empty() || !emits) {
            sceneHash = mg::LoadScene(scene, sceneOptions).contentHash;
        }
        std::vector<std::string> layers;
        if (fromChain) {
            layers = mg::LayerChainFiles(layersFrom);
            const mg::IrradianceLayer first(layers[0]);
            if (first.header().sceneHash != sceneHash)
                throw mg::FormatError(layers[0], mg::FormatError::kNoOffset,
                                      "built for another scene (scene hash " +
                                          mg::HashToHex(first.header().sceneHash) + ", " + scene +
                                          " has " + mg::HashToHex(sceneHash) + ")");
        }
        // Only now, so that a refused chain leaves no directory behind.
        if (mkdir(outDir.c_str(), 0777) != 0 && errno != EEXIST)
            throw std::runtime_error(outDir + ": cannot create the directory");
        std::vector<std::string> skipped;
        auto note = [&](const std::string &text) {
            if (!quiet) std::fprintf(stderr, "mg-run: %s\n", text.c_str());
        };
        // The stage's executable is an input too: an upgraded mg-layer (a changed estimate)
        // must not reuse the layers its predecessor built. Hashed once per program.
        std::vector<std::pair<std::string, uint64_t>> programHashes;
        auto programHash = [&](const std::string &path) {
            for (const auto &[p, h] : programHashes)
                if (p == path) return h;
            programHashes.emplace_back(path, mg::FileContentHash(path, false));
            return programHashes.back().second;
        };
        auto want = [&](const std::string &name, const std::vector<std::string> &cmd,
                        std::vector<std::pair<std::string, uint64_t>> inputs) {
            inputs.emplace_back("program", programHash(cmd[0]));
            return mg::StepRecord{name, mg::RecordedOptions(cmd, outDir, scene), std::move(inputs),
                                  {}};
        };
        // The record of a finished step that can be reused (outputs in mayBeMissing may be
        // gone), or nullptr, saying why a recorded step is redone.
        auto reusable = [&](const mg::StepRecord &w, const std::vector<std::string> &mayBeMissing)
            -> const mg::StepRecord * {
            std::string why;
            const mg::StepRecord *r = log.Match(w, &why);
            if (r) why = mg::CheckOutputs(*r, outDir, mayBeMissing);
            if (r && why.empty()) return r;
            if (!why.empty()) note("redoing " + w.name + ": " + why);
            return nullptr;
        };
        // Runs a step, then records it with its outputs' hashes.
        auto runStep = [&](mg::StepRecord *w, const std::vector<std::string> &cmd,
                           const std::vector<std::string> &outputs) {
            const double seconds = mg::RunStage(cmd, echo);
            w->outputs.clear();
            for (const std::string &o : outputs)
                w->outputs.emplace_back(o, mg::FileContentHash(outDir + "/" + o, false));
            log.Record(*w);
            return seconds;
        };
        auto hashOf = [](const mg::StepRecord &r, const std::string &output) {
            for (const auto &[name, hash] : r.outputs)
                if (name == output) return hash;
            return uint64_t(0);
        };
        auto skip = [&](const std::string &name, const std::string &why) {
            skipped.push_back(name);
            note("skipped " + name + ": " + why);
        };

        // 1. Photons. The photon file is deleted once the layers exist: a finished emission
        // whose file is gone counts as done when layer 0, made from it, is reused below.
        const std::string photonFile = outDir + "/photons.mgph";
        std::vector<std::string> emitArgs = {bin + "/mg-emit", scene, "-o", photonFile,
                                             "--photons", photons, "--seed", seed, "--stats",
                                             outDir + "/emit.json"};
        if (allowMissingTextures) emitArgs.push_back("--allow-missing-textures");
        if (!lightUnits.empty()) emitArgs.insert(emitArgs.end(), {"--light-units", lightUnits});
        const std::vector<std::string> emitCmd = with(emitArgs, true);
        mg::StepRecord emitStep = want("mg-emit", emitCmd, {{"scene", sceneHash}});
        double emitSeconds = 0;
        auto runEmit = [&] {
            emitSeconds = mg::RunStage(emitCmd, echo);
            mg::PhotonHeader h;
            mg::PeekPhotonTrailer(photonFile, &h);
            sceneHash = h.sceneHash;  // what mg-emit found; equal to ours when we computed it
            emitStep.inputs[0] = {"scene", sceneHash};  // [1] is the program
            emitStep.outputs.clear();
            for (const std::string o : {"photons.mgph", "emit.json"})
                emitStep.outputs.emplace_back(o, mg::FileContentHash(outDir + "/" + o, false));
            log.Record(emitStep);
        };
        const bool photonsThere = mg::FileBytes(photonFile) > 0;
        bool emitPending = false;  // finished before, its file deleted: decided at layer 0
        const bool photonsNeeded = keepPhotons || rendersPhotons;
        if (!emits) {
            // Nothing read from photons: none are emitted (path, rays-only, --layers-from).
        } else if (const mg::StepRecord *r =
                reusable(emitStep, photonsNeeded ? std::vector<std::string>{}
                                                 : std::vector<std::string>{"photons.mgph"})) {
            emitStep = *r;
            if (photonsThere)
                skip("mg-emit", "photons.mgph verified, same options and scene");
            else
                emitPending = true;
        } else {
            runEmit();
        }

        // 2. The layer chain, one file per level, each from the previous one only.
        double layerSeconds = 0;
        uint64_t layerBytes = 0;
        std::vector<std::pair<std::string, uint64_t>> layerHashes;
        std::string parentName = "photons.mgph";
        auto layerName = [](int level) {
            char s[16];
            std::snprintf(s, sizeof s, "layer%02d", level);
            return std::string(s);
        };
        for (int level = 0; makesChain && level < maxLevels; ++level) {
            const std::string name = layerName(level);
            const std::string out = outDir + "/" + name + ".mglayer";
            std::vector<std::string> cmd = {bin + "/mg-layer", level == 0 ? photonFile : layers.back(),
                                            "-o", out, "--stats", outDir + "/" + name + ".json"};
            if (level == 0 && !radius.empty()) cmd.insert(cmd.end(), {"--radius", radius});
            if (level == 0 && edgeCorrection) cmd.push_back("--edge-correction");
            if (level == 0 && !estimate.empty()) cmd.insert(cmd.end(), {"--estimate", estimate});
            if (level == 0 && !adaptiveRadius.empty())
                cmd.insert(cmd.end(), {"--adaptive-radius", adaptiveRadius});
            cmd = with(cmd, true);
            const uint64_t parentHash =
                level == 0 ? hashOf(emitStep, parentName) : layerHashes.back().second;
            mg::StepRecord step =
                want("mg-layer " + std::to_string(level), cmd, {{parentName, parentHash}});
            if (const mg::StepRecord *r = reusable(step, {})) {
                if (emitPending)
                    skip("mg-emit", "finished before; photons.mgph was deleted once " + name +
                                        ".mglayer, made from it, existed");
                emitPending = false;
                step = *r;
                skip(step.name, name + ".mglayer verified, same options and " + parentName);
            } else {
                if (emitPending) {
                    runEmit();  // the same options give the same bytes: the same hash
                    emitPending = false;
                    step.inputs[0] = {parentName, hashOf(emitStep, parentName)};
                }
                layerSeconds += runStep(&step, cmd, {name + ".mglayer", name + ".json"});
            }
            parentName = name + ".mglayer";
            layerHashes.emplace_back(parentName, hashOf(step, parentName));
            layers.push_back(out);
            layerBytes += mg::FileBytes(out);
            mg::IrradianceLayer made(out);
            if (made.header().radius >= made.header().sceneDiagonal) break;
            // The next level would be a copy of this one (mg-layer would exit 3: "the chain is
            // complete"): this one is the top.
            mg::LayerOptions next;
            next.normalThreshold = made.header().normalThreshold;
            if (mg::NextLayerIsCopy(made, next)) break;
        }
        if (fromChain) {
            for (const std::string &l : layers) {
                const mg::IrradianceLayer layer(l);
                layerHashes.emplace_back(l, layer.header().contentHash);
                layerBytes += mg::FileBytes(l);
            }
        }
        // An earlier run's deeper (or differently named) layers are not this chain: removed,
        // so that OUTDIR holds one chain (mg-render --layers OUTDIR, a glob).
        if (makesChain) mg::RemoveStaleLayerFiles(outDir, int(layers.size()));
        times.Set("emit_s", emitSeconds);
        sizes.Set("photon_file_bytes", uint64_t(mg::FileBytes(photonFile)));
        times.Set("layers_s", layerSeconds);
        sizes.Set("layer_files_bytes", layerBytes).Set("layers", uint64_t(layers.size()));
        if (!keepPhotons && !rendersPhotons) std::remove(photonFile.c_str());

        // 3. The image.
        std::vector<std::string> render = {bin + "/mg-render", scene, "-o", outDir + "/image.exr",
                                           "--gather", gather, "--fg-samples", fgSamples, "--spp",
                                           spp, "--height", height, "--seed", seed, "--png",
                                           outDir + "/image.png", "--stats",
                                           outDir + "/render.json", "--no-scene-notes"};
        if (allowMissingTextures) render.push_back("--allow-missing-textures");
        if (!camera.empty()) render.insert(render.end(), {"--camera", camera});
        if (!lightUnits.empty()) render.insert(render.end(), {"--light-units", lightUnits});
        if (!width.empty()) render.insert(render.end(), {"--width", width});
        if (!footprint.empty()) render.insert(render.end(), {"--footprint", footprint});
        // Render options like the others: steps.json records them, so a change redoes the render.
        if (!passes.empty()) render.insert(render.end(), {"--passes", passes});
        if (!timeBudget.empty()) render.insert(render.end(), {"--time", timeBudget});
        if (!noiseTarget.empty()) render.insert(render.end(), {"--noise", noiseTarget});
        if (!lightSamples.empty()) render.insert(render.end(), {"--light-samples", lightSamples});
        if (!emissionSamples.empty())
            render.insert(render.end(), {"--emission-samples", emissionSamples});
        if (noDirectMis) render.push_back("--no-direct-mis");
        if (!gatherSampling.empty())
            render.insert(render.end(), {"--gather-sampling", gatherSampling});
        if (!guidedFootprint.empty())
            render.insert(render.end(), {"--guided-footprint", guidedFootprint});
        if (!footprintRays.empty())
            render.insert(render.end(), {"--footprint-rays", footprintRays});
        if (!footprintThinning.empty())
            render.insert(render.end(), {"--footprint-thinning", footprintThinning});
        if (!maxAnisotropy.empty())
            render.insert(render.end(), {"--max-anisotropy", maxAnisotropy});
        if (rendersPhotons) render.insert(render.end(), {"--photons", photonFile});
        if (chainNeeded) {
            render.push_back("--layers");
            render.insert(render.end(), layers.begin(), layers.end());
        }
        render = with(render, true);
        std::vector<std::pair<std::string, uint64_t>> renderInputs = {
            {"scene", sceneHash}, {"scene file", sceneFileHash}};
        if (rendersPhotons)
            renderInputs.emplace_back("photons.mgph", hashOf(emitStep, "photons.mgph"));
        if (chainNeeded)
            renderInputs.insert(renderInputs.end(), layerHashes.begin(), layerHashes.end());
        mg::StepRecord renderStep = want("mg-render", render, renderInputs);
        double renderSeconds = 0;
        if (reusable(renderStep, {}))
            skip("mg-render", "image.exr, image.png verified, same options and inputs");
        else
            renderSeconds = runStep(&renderStep, render, {"image.exr", "image.png", "render.json"});
        times.Set("render_s", renderSeconds);
        if (rendersPhotons && !keepPhotons) std::remove(photonFile.c_str());
        times.Set("total_s", mg::NowSeconds() - t0);
        sizes.Set("image_exr_bytes", uint64_t(mg::FileBytes(outDir + "/image.exr")));

        // Each stage's peak RSS (and its budget), from its own --stats.
        mg::JsonObject peaks;
        uint64_t budgetBytes = 0;
        auto peakOf = [&](const std::string &name, const std::string &statsFile) {
            const mg::JsonValue stats = mg::ReadJsonFile(statsFile);
            peaks.Set(name, uint64_t(stats.Number("peak_rss_bytes")));
            budgetBytes = uint64_t(stats.Number("memory_budget_bytes"));
        };
        if (emits) peakOf("mg-emit", outDir + "/emit.json");
        for (size_t level = 0; makesChain && level < layers.size(); ++level)
            peakOf("mg-layer " + std::to_string(level), outDir + "/" + layerName(int(level)) + ".json");
        peakOf("mg-render", outDir + "/render.json");
        mg::JsonObject root;
        root.Set("scene", scene).Set("photons", emits ? photonCount : uint64_t(0))
            .Set("gather", gather).Set("times", times)
            .Set("sizes", sizes).Set("layer_files", layers).Set("peak_rss_bytes", peaks)
            .Set("memory_budget_bytes", budgetBytes).Set("skipped", skipped);
        root.WriteFile(outDir + "/summary.json");
        std::printf("mg-run: %s -> %s/image.exr, %s/image.png\n%s\n", scene.c_str(), outDir.c_str(),
                    outDir.c_str(), root.ToString().c_str());
        return 0;
    });
}
