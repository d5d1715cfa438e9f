// mg-render: final gathering with ray differentials over memory-mapped layers
// (ALGORITHM.md §0, §3, §4).
//
// Reads:  SCENE (.gltf/.glb, not stdin); --layers L0 L1 ... (layer files v1, mapped in place;
//         one of them may be "-", read from stdin) or --layers DIR (its *.mglayer files, in
//         the order of their levels); --photons PHOTONS (photon file v1, only
//         for --gather photons; not stdin: it is read twice)
// Writes: OUT.exr (float RGB plus direct.*, indirect.*, layer, estimates, fallbacks channels,
//         and every parameter and input hash as header attributes); --png a preview. The
//         format follows the extension: -o OUT.png writes only the preview, another extension
//         is refused, none (-o - for stdout, a device, a FIFO) is EXR
// Options:
//   --gather MODE        footprint | atlas | nearest | photons | path | rays-only (default
//   footprint)
//   --fg-samples M       final-gather rays per camera hit (default 16)
//   --spp S              camera samples per pixel (default 16)
//   --width W, --height H  image size, 1..16384 (default 256 high, width from the camera's
//                        aspect)
//   --light-units U      punctual intensities: W/sr (default), candela (/ 683), watts (/ 4 pi);
//                        as given to mg-emit (the scene hash covers the intensities)
//   --camera N|NAME      the glTF camera: its index among the scene's camera nodes (0 = the
//                        first, the default) or its node's (else its camera's) name
//   --footprint F        paper | solid-angle initial differentials (default solid-angle)
//   --gather-sampling S  cosine | guided gather directions (default guided when --layers are
//                        given, else cosine); --guide-mix A|auto, --guide-level K,
//                        --guide-probe-share F, --guide-min-cut F
//   --light-samples N    emissive-area shadow rays per shading point (default 16)
//   --emission-samples K camera rays of emission alone in pixels at a visible emitter's edge,
//                        whose shaded samples then add only reflected light (default 1024; 0: off)
//   --no-direct-mis      emissive-area direct light by the light samples alone (default: MIS of
//                        the light samples with the gather rays, power heuristic; --direct-mis
//                        says so explicitly)
//   --knn K              photons mode: photons per estimate (default 50)
//   --knn-radius R       photons mode: radius cap (default 0.03 x scene diagonal)
//   --max-depth D        path mode: path length cap (default 64)
//   --max-anisotropy A   area layers: the footprint's level comes from its minor axis, widened
//                        to major / A when the ellipse is longer (default 8; 0 = the paper's
//                        rule, the larger differential); stages/render/README.md
//   --footprint-thinning F  footprint mode: a layer built denser than F r_k (layer 0: 0.25 r_0)
//                        is averaged over one estimate in s of each cell, s = floor((F / its
//                        spacing)^2) (default 0.75, the coarser layers' spacing: layer 0 read
//                        at one in 9; 0 = every estimate); stages/render/README.md
//   --tile I/N           tile I of N (0 <= I < N <= height): the band of rows
//                        [H I/N, H (I+1)/N) as --crop renders it, the guide planned over the
//                        whole image, so each pixel is the untiled render's (tiles.h)
//   --assemble TILE...   no rendering: join the N tiles' EXRs (any order) into -o OUT.exr, the
//                        bytes of the untiled render (--png, --exposure, --quiet apply)
//   --passes N           progressive passes, each a whole --spp x M render from its own
//                        seeds (pass 0 = the plain render); the pixels are their means; the cap
//                        under --time / --noise (default 1; with --noise 16, with --time none)
//   --time SECONDS       passes while another as long as the last fits in SECONDS since start
//                        (at least one); --stats records how many ran: --passes N reproduces it
//   --noise T            adaptive: a pixel whose relative standard error (from the pass-to-pass
//                        variance, after 8 passes at the least) is under T gets no more passes
//   Passes and interrupts: SIGINT/SIGTERM/SIGHUP end the pass under way at its next row; the
//   passes finished are written, marked partial (mipgather.partial, stats), exit 128 + signal;
//   none finished: nothing written, the same status (stages/render/README.md "Passes")
//   --seed S, --threads T, --crop X0,Y0,X1,Y1, --png OUT.png, --exposure E (0 = auto),
//   --no-verify-layers (skip estimate checksums at open), --memory SIZE (default half of
//   physical memory; photons mode refuses a map that does not fit; layer pages are dropped
//   when the mapped layers could push the RSS over it; decoded textures must fit it),
//   --stats FILE.json, --quiet, --allow-missing-textures (a texture file that cannot be read
//   renders as its factor alone, with a note; default: an error), --no-scene-notes (skip the
//   list of unmodelled features on stderr; mg-run passes it, mg-emit printed them)
#include <algorithm>
#include <cctype>
#include <cstdio>
#include <cstdlib>

#include "formats/common/content_hash.h"
#include "formats/image/image.h"
#include "formats/layer/layer_chain.h"
#include "formats/photons/photon_file.h"
#include "stages/core/cli.h"
#include "stages/core/defaults.h"
#include "stages/core/progress.h"
#include "stages/core/signals.h"
#include "stages/core/stats.h"
#include "stages/core/stdio_args.h"
#include "stages/render/emission_samples.h"
#include "stages/render/integrator.h"
#include "stages/render/passes.h"
#include "stages/render/render_image.h"
#include "stages/render/tiles.h"

namespace {

const char kHelp[] =
    "usage: mg-render SCENE -o OUT.exr --gather MODE [options]\n"
    "       mg-render --assemble TILE.exr... -o OUT.exr [--png OUT.png]  join --tile renders\n"
    "  -o OUT               .exr (every channel and parameter) or .png (the preview only);\n"
    "                       \"-\" = EXR on stdout\n"
    "  --gather MODE        footprint|atlas|nearest|photons|path|rays-only (default footprint)\n"
    "  --layers L0 L1 ...   the layer chain (footprint, atlas, nearest), or one directory\n"
    "                       holding it (its *.mglayer files, ordered by their levels)\n"
    "  --light-units U      punctual intensities: W/sr (default), candela (Blender's\n"
    "                       exporter: W/sr = cd / 683), watts (Blender power: / 4 pi)\n"
    "  --camera N|NAME      the glTF camera: N-th camera node (0 = the first, the default)\n"
    "                       or its node's or camera's name\n"
    "  --photons FILE       the photon file (photons mode only)\n"
    "  --fg-samples M       final-gather rays per camera hit (default 16)\n"
    "  --spp S              camera samples per pixel (default 16)\n"
    "  --width W            image width, 1..16384 (default: height x camera aspect)\n"
    "  --height H           image height, 1..16384 (default 256)\n"
    "  --passes N           render N passes of --spp x M each (pass 0 = the plain render,\n"
    "                       later ones from further seeds; pixels are the passes' means); the\n"
    "                       cap under --time or --noise (default 1; 16 with --noise)\n"
    "  --time SECONDS       passes while another as long as the last fits in SECONDS since\n"
    "                       mg-render started (at least one); --stats records the count\n"
    "  --noise T            adaptive sampling: a pixel stops once its relative standard error\n"
    "                       (pass-to-pass, from 8 passes on) is under T, e.g. 0.02\n"
    "  --footprint F        paper|solid-angle initial differentials (default solid-angle)\n"
    "  --footprint-rays R   pixel|hit: footprints sized by the pixel's spp x M gather rays\n"
    "                       (default) or by the hit's M (the paper's, for 1 spp)\n"
    "  --guided-footprint G pdf|cosine: a guided ray's footprint from the density it was\n"
    "                       drawn with, or as if drawn by cosine sampling (default cosine)\n"
    "  --gather-sampling S  cosine|guided gather directions (default: guided when --layers\n"
    "                       are given, else cosine); guided in photons or path mode needs\n"
    "                       --layers too (the guide is built from them)\n"
    "  --guide-mix A|auto   share of guided gather rays, 0 <= A < 1, or auto (the default):\n"
    "                       each guide anchor's own, fitted to its probes, at most 0.75\n"
    "  --guide-level K      the layer whose estimates anchor the guide (default: the finest\n"
    "                       with at most 512 estimates)\n"
    "  --guide-probe-share F  probe rays per guide anchor as a share of the gather rays\n"
    "                       its pixels send, within 256..4096 (default 0.25)\n"
    "  --guide-min-cut F    with --guide-mix auto, drop the guide (sample cosine) when a\n"
    "                       sample of its anchors promises to cut the gather variance by\n"
    "                       less than F (default 0.1; 0: always guide)\n"
    "  --light-samples N    emissive-area shadow rays per shading point (default 16)\n"
    "  --emission-samples K camera rays of emission alone in each pixel at the edge of a\n"
    "                       visible emitter; its shaded samples add only reflected light\n"
    "                       (default 1024; 0: emission from the shaded samples)\n"
    "  --no-direct-mis      emitters' direct light by the light samples alone (default:\n"
    "                       MIS of the light samples with the gather rays, which then count\n"
    "                       the emission they hit; --direct-mis: the default, explicitly)\n"
    "  --knn K              photons mode: photons per estimate (default 50)\n"
    "  --knn-radius R       photons mode: radius cap (default 0.03 x scene diagonal)\n"
    "  --max-depth D        path mode: path length cap (default 64)\n"
    "  --max-anisotropy A   area layers: level from the minor axis, anisotropy at most A\n"
    "                       (default 8; 0 = the paper's rule, the larger differential)\n"
    "  --footprint-thinning F  footprint mode: a layer built denser than F r_k (layer 0:\n"
    "                       0.25 r_0) is averaged over one estimate in s, s =\n"
    "                       floor((F / its spacing)^2) (default 0.75, the coarser layers'\n"
    "                       spacing: layer 0 at one in 9; 0 = every estimate)\n"
    "  --seed S             random seed (default 1)\n"
    "  --camera-seed C      seed of the camera samples' positions in the pixels (default: S);\n"
    "                       renders sharing it share them whatever M, mode or sampling\n"
    "  --threads T          worker threads (default: all cores)\n"
    "  --crop X0,Y0,X1,Y1   render only this window (the rest stays black)\n"
    "  --tile I/N           render band I of N of the rows (0 <= I < N <= height); its\n"
    "                       pixels are the untiled render's; join them with --assemble\n"
    "  --assemble TILE...   join the N tiles' EXRs into -o OUT.exr (the untiled bytes)\n"
    "  --png OUT.png        tone-mapped sRGB preview\n"
    "  --exposure E         preview exposure, 0 = auto (default 0)\n"
    "  --no-verify-layers   skip the layers' estimate checksums at open\n"
    "  --memory SIZE        memory budget (default half of physical memory): photons mode\n"
    "                       refuses a photon map that does not fit; layer pages are\n"
    "                       dropped as the RSS nears it; recorded in --stats\n"
    "  --stats FILE         write a JSON summary\n"
    "  --allow-missing-textures  render a texture that cannot be read as its factor alone\n"
    "  --no-scene-notes     do not list the scene's unmodelled features (mg-run: mg-emit did)\n"
    "  --quiet              no progress output\n";

// The extension of a file name, lower case; "" when it has none ("-", /dev/null, a FIFO).
std::string ExtensionOf(const std::string &path) {
    const size_t slash = path.rfind('/'), dot = path.rfind('.');
    if (dot == std::string::npos || (slash != std::string::npos && dot < slash)) return "";
    std::string ext = path.substr(dot + 1);
    for (char &c : ext) c = char(std::tolower(static_cast<unsigned char>(c)));
    return ext;
}

// The line after each finished pass of a progressive render.
void PrintPassLine(const mg::PassReport &r, const mg::PassPlan &plan) {
    std::string of = plan.maxPasses < mg::kMaxPasses ? " of " + std::to_string(plan.maxPasses) : "";
    char text[256];
    int n = std::snprintf(text, sizeof text, "mg-render: pass %d%s done, %.2f s", r.passes,
                          of.c_str(), r.seconds);
    if (plan.timeBudget > 0)
        n += std::snprintf(text + n, sizeof text - n, " (%.1f of %.1f s used)", r.elapsed,
                           plan.timeBudget);
    if (r.meanRelativeError >= 0)
        n += std::snprintf(text + n, sizeof text - n, ": noise %.2f %% (mean relative std. error)",
                           100 * r.meanRelativeError);
    if (plan.noiseTarget > 0)
        n += std::snprintf(text + n, sizeof text - n, ", %llu of %llu pixels stopped",
                           (unsigned long long)r.stoppedPixels, (unsigned long long)r.windowPixels);
    std::fprintf(stderr, "%s\n", text);
}

// --assemble: the tiles joined, written as the untiled render would be.
int Assemble(const mg::ArgParser &args, const std::vector<std::string> &positional,
             const std::vector<std::string> &tiles, const std::string &output,
             const std::string &png, double exposure, const std::string &statsPath, bool quiet) {
    if (!positional.empty())
        throw mg::UsageError("--assemble joins tiles: no SCENE (" + positional[0] + ")");
    if (tiles.empty()) throw mg::UsageError("--assemble needs the tiles' EXRs");
    for (const char *option :
         {"--gather", "--layers", "--photons", "--fg-samples", "--spp", "--camera",
          "--light-units", "--width", "--height", "--footprint", "--guided-footprint",
          "--footprint-rays", "--gather-sampling", "--guide-mix", "--guide-level",
          "--guide-probe-share", "--guide-min-cut", "--light-samples", "--emission-samples", "--direct-mis", "--no-direct-mis", "--knn", "--knn-radius", "--max-depth",
          "--max-anisotropy", "--footprint-thinning", "--seed", "--camera-seed", "--threads",
          "--crop", "--tile", "--memory", "--no-verify-layers", "--allow-missing-textures",
          "--no-scene-notes", "--passes", "--time", "--noise"})
        if (args.Given(option))
            throw mg::UsageError(std::string(option) + " does not apply to --assemble (the "
                                 "tiles carry their parameters)");
    if (ExtensionOf(output) != "" && ExtensionOf(output) != "exr")
        throw mg::UsageError("--assemble writes an EXR: -o " + output);
    const double t0 = mg::NowSeconds();
    const mg::Image image = mg::AssembleTiles(tiles);
    mg::WriteExr(output, image);
    if (!png.empty()) {
        const float e = exposure > 0 ? float(exposure) : mg::AutoExposure(image);
        mg::WritePng(png, image.width, image.height, mg::ToneMapSrgb(image, e));
    }
    if (!statsPath.empty()) {
        mg::StageStats summary("mg-render --assemble");
        summary.parameters.Set("tiles", tiles).Set("output", output);
        summary.counts.Set("tiles", uint64_t(tiles.size()));
        summary.times.Set("total_s", mg::NowSeconds() - t0);
        summary.Write(statsPath);
    }
    if (!quiet)
        std::fprintf(stderr, "mg-render: %zu tiles joined -> %s\n", tiles.size(), output.c_str());
    return 0;
}

}  // namespace

int main(int argc, char **argv) {
    return mg::RunMain("mg-render", [&] {
        std::vector<std::string> positional, layerPaths, tilePaths;
        std::string tileText;
        std::string guidedFootprint = "cosine", footprintRays = "pixel";
        std::string output, gather = "footprint", photonPath, footprint = "solid-angle", crop, png,
                            statsPath;
        mg::RenderOptions opt;
        opt.emissionSamples = mg::kDefaultEmissionSamples;
        // The CLI's allocation, measured (README "Defaults"): 16 camera samples x 16 gathers.
        opt.spp = 16;
        opt.gatherSamples = 16;
        int height = 0, width = 0, knn = 50;
        double knnRadius = 0, exposure = 0, maxAnisotropy = mg::kDefaultMaxAnisotropy,
               thinning = mg::kDefaultThinningSpacing;
        bool quiet = false, noVerify = false, allowMissingTextures = false, noSceneNotes = false;
        std::string memoryText, sampling, cameraName, lightUnits = "W/sr";
        uint64_t cameraSeed = ~0ull;  // not given: --seed
        std::string guideMixText = "auto";
        double guideMix = 0.5;
        bool guideAutoMix = false;
        int guideLevel = -1;
        double guideShare = mg::GuideOptions().probeShare;
        double guideMinCut = mg::GuideOptions().minPredictedCut;
        int passCount = 1;
        double timeBudget = 0, noiseTarget = 0;
        mg::ArgParser args("mg-render", kHelp);
        args.AddFlag("--no-verify-layers", &noVerify);
        args.AddOption("--memory", &memoryText);
        args.AddPositional(&positional, 0, 1, "SCENE");
        args.AddOption("-o", &output);
        args.AddOption("--gather", &gather);
        args.AddList("--layers", &layerPaths);
        args.AddOption("--photons", &photonPath);
        args.AddOption("--fg-samples", &opt.gatherSamples);
        args.AddOption("--spp", &opt.spp);
        args.AddOption("--camera", &cameraName);
        args.AddOption("--light-units", &lightUnits);
        args.AddOption("--width", &width);
        args.AddOption("--height", &height);
        args.AddOption("--passes", &passCount);
        args.AddOption("--time", &timeBudget);
        args.AddOption("--noise", &noiseTarget);
        args.AddOption("--footprint", &footprint);
        args.AddOption("--guided-footprint", &guidedFootprint);
        args.AddOption("--footprint-rays", &footprintRays);
        args.AddOption("--gather-sampling", &sampling);
        args.AddOption("--guide-mix", &guideMixText);
        args.AddOption("--guide-level", &guideLevel);
        args.AddOption("--guide-probe-share", &guideShare);
        args.AddOption("--guide-min-cut", &guideMinCut);
        args.AddOption("--light-samples", &opt.lightSamples);
        args.AddOption("--emission-samples", &opt.emissionSamples);
        bool directMisFlag = false, noDirectMis = false;
        args.AddFlag("--direct-mis", &directMisFlag);
        args.AddFlag("--no-direct-mis", &noDirectMis);
        args.AddOption("--knn", &knn);
        args.AddOption("--knn-radius", &knnRadius);
        args.AddOption("--max-depth", &opt.maxDepth);
        args.AddOption("--max-anisotropy", &maxAnisotropy);
        args.AddOption("--footprint-thinning", &thinning);
        args.AddOption("--seed", &opt.seed);
        args.AddOption("--camera-seed", &cameraSeed);
        args.AddOption("--threads", &opt.threads);
        args.AddOption("--crop", &crop);
        args.AddOption("--tile", &tileText);
        args.AddList("--assemble", &tilePaths);
        args.AddOption("--png", &png);
        args.AddOption("--exposure", &exposure);
        args.AddOption("--stats", &statsPath);
        args.AddFlag("--quiet", &quiet);
        args.AddFlag("--allow-missing-textures", &allowMissingTextures);
        args.AddFlag("--no-scene-notes", &noSceneNotes);
        if (!args.Parse(argc, argv)) return 0;
        if (output.empty()) throw mg::UsageError("-o OUT.exr is required");
        if (args.Given("--assemble")) return Assemble(args, positional, tilePaths, output, png,
                                                      exposure, statsPath, quiet);
        if (positional.empty()) throw mg::UsageError("missing argument: mg-render needs SCENE");
        if (!tileText.empty() && !crop.empty())
            throw mg::UsageError("--tile and --crop: a tile is its own crop window");
        mg::RefuseStdin(positional[0], "the scene", "a glTF names its buffers and images by path");
        mg::RefuseStdin(photonPath, "--photons", "the photon file is read twice");
        mg::AtMostOneStdout({{"-o", output}, {"--png", png}, {"--stats", statsPath}});
        if (std::count(layerPaths.begin(), layerPaths.end(), "-") > 1)
            throw mg::UsageError("--layers: at most one layer can come from stdin");
        // -o: EXR (also without an extension) or PNG by the extension; --png: a PNG.
        const std::string outputExt = ExtensionOf(output), pngExt = ExtensionOf(png);
        if (outputExt != "" && outputExt != "exr" && outputExt != "png")
            throw mg::UsageError("-o " + output + ": unknown image extension '." + outputExt +
                                 "' (.exr or .png)");
        const bool outputPng = outputExt == "png";
        if (pngExt != "" && pngExt != "png")
            throw mg::UsageError("--png " + png + ": the preview is a PNG, not '." + pngExt + "'");
        if (!mg::ParseGatherMode(gather, &opt.mode))
            throw mg::UsageError("unknown --gather mode '" + gather + "'");
        mg::FootprintFormula formula;
        if (guidedFootprint != "pdf" && guidedFootprint != "cosine")
            throw mg::UsageError("--guided-footprint must be pdf or cosine");
        opt.footprintFollowsPdf = guidedFootprint == "pdf";
        if (footprintRays != "pixel" && footprintRays != "hit")
            throw mg::UsageError("--footprint-rays must be pixel or hit");
        opt.footprintPerPixel = footprintRays == "pixel";
        if (!mg::ParseFootprintFormula(footprint, &formula))
            throw mg::UsageError("--footprint must be paper or solid-angle");
        // Each count names itself and its limits; a given size of 0 is an error, not the default.
        mg::RequireInRange("--fg-samples", opt.gatherSamples, 1, 1e6);
        mg::RequireInRange("--spp", opt.spp, 1, 1e6);
        mg::RequireInRange("--light-samples", opt.lightSamples, 0, 1e6);
        mg::RequireInRange("--emission-samples", opt.emissionSamples, 0, 1e6);
        if (directMisFlag && noDirectMis)
            throw mg::UsageError("--direct-mis and --no-direct-mis contradict each other");
        opt.directMis = !noDirectMis;
        mg::RequireInRange("--knn", knn, 1, 256);
        mg::RequireInRange("--max-depth", opt.maxDepth, 1, 1e6);
        if (args.Given("--width")) mg::RequireInRange("--width", width, 1, 16384);
        if (args.Given("--height")) mg::RequireInRange("--height", height, 1, 16384);
        mg::RequireThreadCount(opt.threads);
        mg::RequireInRange("--passes", passCount, 1, mg::kMaxPasses);
        if (args.Given("--time") && !(timeBudget > 0 && timeBudget <= 1e9))
            throw mg::UsageError("--time must be in (0, 1e9] seconds");
        if (args.Given("--noise") && !(noiseTarget > 0 && noiseTarget <= 1e3))
            throw mg::UsageError("--noise must be in (0, 1000] (a relative standard error)");
        // Passes are recorded in the image only when asked for: the plain render's bytes stay.
        const bool progressive =
            args.Given("--passes") || args.Given("--time") || args.Given("--noise");
        if (!(knnRadius >= 0) || !(exposure >= 0))
            throw mg::UsageError("--knn-radius and --exposure must be >= 0");
        if (!(maxAnisotropy == 0 || (maxAnisotropy >= 1 && maxAnisotropy <= 1e4)))
            throw mg::UsageError("--max-anisotropy must be 0 or in [1, 10000]");
        if (!(thinning >= 0 && thinning <= 100))
            throw mg::UsageError("--footprint-thinning must be in [0, 100]");
        bool needLayers = opt.mode == mg::GatherMode::kFootprint ||
                          opt.mode == mg::GatherMode::kAtlas ||
                          opt.mode == mg::GatherMode::kNearest;
        if (needLayers && layerPaths.empty())
            throw mg::UsageError("--gather " + gather + " needs --layers");
        if (opt.mode == mg::GatherMode::kPhotons && photonPath.empty())
            throw mg::UsageError("--gather photons needs --photons");
        // Guided gathering: every mode draws the same directions from a guide built from the
        // layers, so photons, path and rays-only take --layers for the guide alone.
        if (sampling.empty()) sampling = layerPaths.empty() ? "cosine" : "guided";
        if (sampling != "cosine" && sampling != "guided")
            throw mg::UsageError("--gather-sampling must be cosine or guided");
        const bool guided = sampling == "guided";
        if (guided && layerPaths.empty())
            throw mg::UsageError("--gather-sampling guided needs --layers (the guide is built "
                                 "from them)");
        if (!needLayers && !guided && !layerPaths.empty())
            throw mg::UsageError("--layers is unused in --gather " + gather +
                                 " with --gather-sampling cosine");
        opt.cameraSeed = cameraSeed != ~0ull ? cameraSeed : opt.seed;
        if (guideMixText == "auto") {
            guideAutoMix = true;
            guideMix = mg::kAutoMixMax;
        } else {
            char *end = nullptr;
            guideMix = std::strtod(guideMixText.c_str(), &end);
            if (guideMixText.empty() || *end != '\0' || !(guideMix >= 0 && guideMix < 1))
                throw mg::UsageError("--guide-mix must be >= 0 and < 1, or auto");
        }
        if (guideLevel < -1) throw mg::UsageError("--guide-level must be >= 0");
        if (!(guideShare >= 0 && guideShare <= 100))
            throw mg::UsageError("--guide-probe-share must be in [0, 100]");
        if (!(guideMinCut >= 0 && guideMinCut <= 1))
            throw mg::UsageError("--guide-min-cut must be in [0, 1]");
        if (opt.mode != mg::GatherMode::kPhotons && !photonPath.empty())
            throw mg::UsageError("--photons is used only by --gather photons");

        const uint64_t budget =
            memoryText.empty() ? mg::PhysicalMemoryBytes() / 2 : mg::ParseSize(memoryText);
        double t0 = mg::NowSeconds();
        mg::LoadOptions loadOptions;
        loadOptions.quiet = quiet || noSceneNotes;
        loadOptions.allowMissingTextures = allowMissingTextures;
        loadOptions.memoryBudget = budget;
        loadOptions.program = "mg-render";
        if (!mg::ParseLightUnits(lightUnits, &loadOptions.lightUnits))
            throw mg::UsageError("--light-units must be W/sr, candela or watts");
        mg::Scene scene = mg::LoadScene(positional[0], loadOptions);
        if (const std::string why = mg::SelectCamera(&scene, cameraName); !why.empty())
            throw mg::UsageError(scene.path + ": " + why);
        float aspect = scene.camera.aspect > 0 ? scene.camera.aspect : 1.0f;
        if (height == 0 && width == 0) height = mg::kDefaultImageHeight;
        if (height == 0) height = std::max(1, int(std::lround(width / aspect)));
        if (width == 0) width = std::max(1, int(std::lround(height * aspect)));
        opt.width = width;
        opt.height = height;
        if (!crop.empty()) {
            std::vector<int> c = mg::ParseIntList(crop, 4);
            if (c[0] < 0 || c[1] < 0 || c[2] > width || c[3] > height || c[0] >= c[2] ||
                c[1] >= c[3])
                throw mg::UsageError(
                    "--crop must be X0,Y0,X1,Y1 inside the image with X0<X1, Y0<Y1");
            for (int i = 0; i < 4; ++i) opt.crop[i] = c[i];
        }
        if (!tileText.empty()) {
            uint32_t tileIndex, tileCount;
            mg::ParsePartOf("--tile", tileText, false, &tileIndex, &tileCount);
            if (int64_t(tileCount) > height)
                throw mg::UsageError("--tile " + tileText + ": more tiles than the " +
                                     std::to_string(height) + " rows");
            const mg::TileWindow w = mg::TileOf(width, height, tileIndex, tileCount);
            crop = mg::CropText(w);
            opt.crop[0] = w.x0, opt.crop[1] = w.y0, opt.crop[2] = w.x1, opt.crop[3] = w.y1;
        }

        mg::RayTracer tracer(scene);
        // No camera: the default framing looks from outside the bounds, from where an enclosed
        // room is black. When the bounds' centre is enclosed, frame from inside instead; say
        // which every time (not a scene note: mg-run passes --no-scene-notes).
        if (!scene.camera.fromFile) {
            const bool inside = mg::FrameFromInsideWhenEnclosed(&scene, tracer);
            if (!quiet)
                std::fprintf(stderr, "mg-render: note: %s: no perspective camera: %s\n",
                             scene.path.c_str(),
                             inside ? "the scene encloses its centre, so it is seen from inside, "
                                      "from near its +Z side toward the centre"
                                    : "seen from outside its bounds toward their centre");
        }
        mg::LightDistribution lights(scene);
        std::unique_ptr<mg::LayerStack> layers;
        std::unique_ptr<mg::PhotonKnn> photons;
        uint64_t photonHash = 0;
        mg::LookupOptions lookupOptions;
        lookupOptions.formula = formula;
        lookupOptions.gatherSamples = mg::FootprintRayCount(opt);
        lookupOptions.maxFootprint = std::max(scene.Diagonal(), 1e-30f);
        lookupOptions.knn = knn;
        lookupOptions.maxAnisotropy = float(maxAnisotropy);
        lookupOptions.thinningSpacing = float(thinning);
        lookupOptions.knnRadius =
            knnRadius > 0 ? float(knnRadius) : mg::kDefaultRadiusFraction * scene.Diagonal();
        if (layerPaths.size() == 1 && mg::IsDirectory(layerPaths[0]))
            layerPaths = mg::LayerChainFiles(layerPaths[0]);
        if (!layerPaths.empty())
            layers = std::make_unique<mg::LayerStack>(layerPaths, scene, !noVerify);
        if (opt.mode == mg::GatherMode::kPhotons)
            photons = mg::LoadPhotonKnn(photonPath, scene, budget, lookupOptions.normalThreshold,
                                        &photonHash);
        // The guide's records (built on first use during the render) get a quarter of the
        // budget at most; the anchor layer is chosen to fit it.
        std::unique_ptr<mg::GatherGuide> guide;
        if (guided) {
            mg::GuideOptions go;
            go.mix = float(guideMix);
            go.autoMix = guideAutoMix;
            go.emission = opt.directMis && lights.HasEmissiveTriangles();
            go.lights = &lights;
            go.lightSamples = opt.lightSamples;
            go.gatherRays = opt.gatherSamples;
            go.level = guideLevel;
            go.probeShare = float(guideShare);
            go.minPredictedCut = float(guideMinCut);
            go.threads = opt.threads;
            go.maxBytes = budget / 4;
            go.seed = opt.seed;
            guide = std::make_unique<mg::GatherGuide>(scene, tracer, *layers, go);
            opt.guide = guide.get();
        }

        double setupSeconds = mg::NowSeconds() - t0;
        auto lookup = mg::MakeLookup(opt.mode, lookupOptions, layers.get(), photons.get());

        const double cpuBeforeRender = mg::ProcessCpuSeconds();
        // The guide's camera pre-pass and the records of the anchors it found (the others are
        // built on first use): counted in render_cpu_s, timed alone in guide_plan_s. Planned
        // before the RSS is read, so that the page guard's headroom leaves their room.
        double guidePlanSeconds = 0;
        uint64_t guidePlanned = 0;
        if (guide) {
            const double tp = mg::NowSeconds();
            // A tile plans over the whole image: an anchor's probes follow every pixel's use
            // of it, as in the untiled render, so the tile's pixels are that render's.
            mg::RenderOptions planOptions = opt;
            if (!tileText.empty()) std::fill(planOptions.crop, planOptions.crop + 4, 0);
            guidePlanned = mg::PlanGuide(scene, tracer, guide.get(), planOptions);
            guidePlanSeconds = mg::NowSeconds() - tp;
            if (guide->dropped()) opt.guide = nullptr;  // it promised too little: cosine
        }
        // What the lazily built anchors may still add (within the guide's share).
        const uint64_t guideReserve = guide ? guide->maxBytes() - guide->bytes() : 0;
        const uint64_t rssBeforeRender = mg::CurrentRssBytes() + guideReserve;
        if (rssBeforeRender > budget)
            throw mg::UsageError("--memory: the scene and the renderer hold " +
                                 mg::SizeText(rssBeforeRender) +
                                 " before rendering, over the budget of " +
                                 mg::SizeText(budget));
        // Layer pages (LayerPageGuard): kept under the midpoint between the RSS now and the
        // budget.
        const uint64_t pageLimit = rssBeforeRender + (budget - rssBeforeRender) / 2;
        std::unique_ptr<mg::LayerPageGuard> pageGuard;
        if (layers)
            pageGuard = std::make_unique<mg::LayerPageGuard>(*layers, rssBeforeRender, pageLimit);
        const bool guardPages = pageGuard && pageGuard->active();
        if (guardPages) opt.afterLookup = [&] { pageGuard->AfterLookup(); };
        // Passes (passes.h). A signal from here on is deferred: the pass under way stops at
        // its next row and the finished passes are written (a second signal ends at once).
        mg::PassPlan plan;
        plan.maxPasses = args.Given("--passes") ? passCount
                         : noiseTarget > 0      ? mg::kDefaultNoisePassCap
                         : timeBudget > 0       ? mg::kMaxPasses
                                                : 1;
        plan.timeBudget = timeBudget;
        plan.clockStart = t0;
        plan.noiseTarget = noiseTarget;
        plan.interrupted = [] { return mg::DeferredSignal() != 0; };
        const uint64_t windowRows = uint64_t(opt.crop[3] > 0 ? opt.crop[3] - opt.crop[1] : height);
        std::unique_ptr<mg::Progress> progress;
        mg::DeferInterrupts(true);
        mg::PassesResult passes = mg::RenderPasses(
            scene, tracer, lights, lookup.get(), opt, plan,
            [&](int pass) {
                progress = std::make_unique<mg::Progress>(
                    progressive ? "pass " + std::to_string(pass + 1) : "render", windowRows, quiet);
            },
            [&](uint64_t rows) { progress->Add(rows); },
            [&](const mg::PassReport &report) {
                progress->Finish();
                if (progressive && !quiet) PrintPassLine(report, plan);
            });
        if (progress) progress->Finish();
        const int caughtSignal = mg::DeferredSignal();
        const bool partial = passes.stop == mg::PassStop::kInterrupt;
        if (partial && passes.passes == 0)
            throw mg::Interrupted("interrupted by " + mg::SignalName(caughtSignal) +
                                      " before the first pass finished: nothing written",
                                  128 + caughtSignal);
        const mg::RenderResult &result = passes.image;
        const double renderCpuSeconds = mg::ProcessCpuSeconds() - cpuBeforeRender;

        // Output image: its channels (adaptive sampling: which pixels stopped, and when), then
        // what the pixels are.
        mg::Image image = mg::RenderImage(result, noiseTarget > 0 ? &passes.pixelPasses : nullptr);
        auto attr = [&](const std::string &k, const std::string &v) {
            image.SetAttribute("mipgather." + k, v);
        };
        attr("gather", gather);
        attr("footprint", footprint);
        attr("gather_sampling", sampling);
        attr("guide_mix", !guided ? "none" : guideAutoMix ? "auto" : std::to_string(guideMix));
        attr("guide_level", guided ? std::to_string(guide->anchorLevel()) : "none");
        attr("fg_samples", std::to_string(opt.gatherSamples));
        attr("spp", std::to_string(opt.spp));
        attr("light_samples", std::to_string(opt.lightSamples));
        attr("emission_samples", std::to_string(opt.emissionSamples));
        if (!opt.directMis) attr("direct_mis", "off");
        attr("seed", std::to_string(opt.seed));
        attr("camera_seed", std::to_string(opt.cameraSeed));
        attr("knn", std::to_string(knn));
        attr("knn_radius", std::to_string(lookupOptions.knnRadius));
        attr("max_depth", std::to_string(opt.maxDepth));
        attr("max_anisotropy", std::to_string(maxAnisotropy));
        attr("footprint_thinning", std::to_string(thinning));
        attr("crop", crop.empty() ? "none" : crop);
        // What the pixels are (not how long they took: --passes N gives a --time run's bytes).
        if (progressive) attr("passes", std::to_string(passes.passes));
        if (noiseTarget > 0) attr("noise_target", std::to_string(noiseTarget));
        const std::string partialText =
            partial ? "interrupted by " + mg::SignalName(caughtSignal) + " after " +
                          std::to_string(passes.passes) + " passes"
                    : "";
        if (partial) attr("partial", partialText);
        if (!tileText.empty()) image.SetAttribute(mg::kTileAttribute, tileText);
        attr("scene", positional[0]);
        attr("scene_hash", mg::HashToHex(scene.contentHash));
        attr("camera", scene.camera.name);
        std::string layerHashes;
        for (size_t k = 0; layers && k < layers->size(); ++k)
            layerHashes += (k ? " " : "") + mg::HashToHex((*layers)[k].header().contentHash);
        attr("layer_hashes", layerHashes.empty() ? "none" : layerHashes);
        attr("photon_hash", photonHash ? mg::HashToHex(photonHash) : "none");
        // No timings here (they are in --stats): the same inputs give the same bytes.
        const float previewExposure = exposure > 0 ? float(exposure) : mg::AutoExposure(image);
        if (outputPng)
            mg::WritePng(output, width, height, mg::ToneMapSrgb(image, previewExposure));
        else
            mg::WriteExr(output, image);
        if (!png.empty()) mg::WritePng(png, width, height, mg::ToneMapSrgb(image, previewExposure));
        double total = mg::NowSeconds() - t0;
        const auto &c = result.counters;
        if (!statsPath.empty()) {
            mg::StageStats summary("mg-render");
            mg::JsonObject &params = summary.parameters, &counts = summary.counts,
                           &times = summary.times;
            params.Set("scene", positional[0])
                .Set("gather", gather)
                .Set("footprint", footprint)
                .Set("gather_sampling", sampling)
                .Set("guide_mix", guided ? guide->MeanMix() : 0.0)
                .Set("guide_mix_mode", !guided ? "none" : guideAutoMix ? "auto" : "fixed")
                .Set("guide_level", guided ? guide->anchorLevel() : -1)
                .Set("guide_probe_level", guided ? guide->probeLevel() : -1)
                .Set("guide_probe_share", guided ? guideShare : 0.0)
                .Set("guide_min_cut", guided ? guideMinCut : 0.0)
                .Set("guide_predicted_cut", guided ? guide->predictedCut() : 0.0)
                .Set("guide_dropped", guided && guide->dropped())
                .Set("fg_samples", opt.gatherSamples)
                .Set("spp", opt.spp)
                .Set("width", width)
                .Set("height", height)
                .Set("light_samples", opt.lightSamples)
                .Set("emission_samples", opt.emissionSamples)
                .Set("direct_mis", opt.directMis)
                .Set("seed", opt.seed)
                .Set("camera_seed", opt.cameraSeed)
                .Set("threads", opt.threads)
                .Set("knn", knn)
                .Set("knn_radius", double(lookupOptions.knnRadius))
                .Set("max_anisotropy", maxAnisotropy)
                .Set("footprint_thinning", thinning)
                .Set("footprint_kernel", mg::FootprintKernelName(mg::ActiveFootprintKernel()))
                .Set("layer_estimate",
                     layers ? mg::LayerEstimateKindName(layers->estimate()) : "none")
                .Set("layers", layerPaths)
                .Set("photons", photonPath)
                .Set("crop", crop)
                .Set("tile", tileText.empty() ? std::string("none") : tileText)
                .Set("camera", scene.camera.name)
                .Set("camera_index", scene.cameraIndex)
                .Set("light_units", mg::LightUnitsName(loadOptions.lightUnits))
                .Set("max_passes", plan.maxPasses)
                .Set("time_budget_s", timeBudget)
                .Set("noise_target", noiseTarget);
            mg::JsonObject passStats;
            passStats.Set("done", passes.passes)
                .Set("stopped_by", mg::PassStopName(passes.stop))
                .Set("budget_stopped", passes.stop == mg::PassStop::kTime)
                .Set("partial", partial)
                .Set("signal", caughtSignal ? mg::SignalName(caughtSignal) : std::string("none"))
                .Set("pass_seconds", passes.passSeconds)
                .Set("mean_relative_error", passes.last.meanRelativeError)
                .Set("window_pixels", passes.last.windowPixels)
                .Set("stopped_pixels", passes.last.stoppedPixels)
                .Set("mean_pixel_passes", passes.meanPixelPasses)
                .Set("noise_min_passes", mg::kNoiseMinPasses);
            counts.Set("camera_rays", result.cameraRays)
                .Set("gather_rays", result.gatherRays)
                .Set("shadow_rays", result.shadowRays)
                .Set("path_rays", result.pathRays)
                .Set("lookups", c.lookups)
                .Set("estimates_averaged", c.estimatesAveraged)
                .Set("estimates_scanned", c.estimatesScanned)
                .Set("cells_visited", c.cellsVisited)
                .Set("fallbacks", c.fallbacks)
                .Set("empty", c.empty)
                .Set("nearest_only", c.nearestOnly)
                .Set("unweighted", c.unweighted)
                .Set("mean_layer", c.lookups ? c.layerSum / c.lookups : 0.0)
                .Set("non_finite", result.nonFinite)
                .Set("layer_estimates", layers ? layers->TotalEstimates() : uint64_t(0))
                .Set("layer_bytes", layers ? layers->TotalBytes() : uint64_t(0))
                .Set("rss_before_render_bytes", rssBeforeRender)
                .Set("layer_page_guard", guardPages)
                .Set("layer_page_releases", pageGuard ? pageGuard->releases() : uint64_t(0))
                .Set("guide_anchors", guided ? guide->anchors() : uint64_t(0))
                .Set("guide_anchors_planned", guidePlanned)
                .Set("guide_anchors_built", guided ? guide->built() : uint64_t(0))
                .Set("guide_records", guided ? guide->records() : uint64_t(0))
                .Set("guide_probe_rays", guided ? guide->probeRays() : uint64_t(0))
                .Set("guide_bytes", guided ? guide->bytes() : uint64_t(0))
                .Set("guide_max_bytes", guided ? guide->maxBytes() : uint64_t(0))
                .Set("guided_points", result.guidedPoints)
                .Set("unguided_points", result.unguidedPoints);
            times.Set("setup_s", setupSeconds)
                .Set("render_s", result.seconds)
                .Set("render_cpu_s", renderCpuSeconds)
                .Set("guide_plan_s", guidePlanSeconds)
                .Set("guide_build_thread_s", guided ? guide->buildSeconds() : 0.0)
                .Set("total_s", total)
                .Set("gather_rays_per_s", result.gatherRays / std::max(result.seconds, 1e-9));
            summary.sections.Set("passes", passStats);
            summary.memoryBudget = budget;
            summary.identity.Set("scene_hash", mg::HashToHex(scene.contentHash));
            summary.Write(statsPath);
        }
        if (!quiet)
            std::fprintf(stderr,
                         "mg-render: %s, camera %s, %dx%d, M=%d%s: %.2fs render, %llu gather "
                         "rays, %llu fallbacks -> %s\n",
                         gather.c_str(), scene.camera.name.c_str(), width, height,
                         opt.gatherSamples,
                         progressive ? (", " + std::to_string(passes.passes) + " passes (" +
                                        mg::PassStopName(passes.stop) + ")")
                                           .c_str()
                                     : "",
                         result.seconds,
                         (unsigned long long)result.gatherRays, (unsigned long long)c.fallbacks,
                         output.c_str());
        // A signal while the outputs were written (or after the last pass) still ends with
        // its status; the image is then complete.
        if (const int sig = mg::DeferredSignal())
            throw mg::Interrupted("interrupted by " + mg::SignalName(sig) + ": " + output +
                                      (partial ? " holds the " + std::to_string(passes.passes) +
                                                     " passes finished, marked partial"
                                               : " is complete"),
                                  128 + sig);
        return 0;
    });
}
