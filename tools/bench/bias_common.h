#pragma once
// What mg-bench bias and mg-bench equal-time share: the scenes and their sizes, the two-half
// path references and the reference's own share of an error, and the CPU time of children.
#include <string>
#include <vector>

#include "formats/image/image.h"
#include "tools/bench/bench_util.h"

namespace mg::bench {

struct BiasScene {
    std::string name, path;
    int width, height;
};
// The bundled scenes and, under `shared`, the living room and the modern hall.
std::vector<BiasScene> KnownScenes(const std::string &shared);
// The scenes named in `names` (all when empty) whose files exist; the absent ones are named on
// stdout; an unknown name throws UsageError.
std::vector<BiasScene> SelectScenes(const std::string &shared, const std::vector<std::string> &names);

std::vector<std::string> SplitList(const std::string &text);   // "a,b" -> {a, b}
std::vector<std::string> SplitWords(const std::string &text);  // "a b" -> {a, b}

// User + system CPU seconds of the waited-for children (and theirs) so far.
double ChildrenCpuSeconds();

// The two halves (seeds 1 and 2) of the cached path reference of `scene` at its size.
struct TwoHalfReference {
    Image half[2];
    Image mean;  // R, G, B of (half[0] + half[1]) / 2
};
TwoHalfReference PathReference(const StageRunner &runner, const BiasScene &scene, int spp,
                               int samples, const std::string &cacheDir);

// mean(((a-b)/2)^2 / (r^2 + eps)) over R, G, B: the reference's own share of a relMSE.
double ReferenceRelMse(const Image &halfA, const Image &halfB, double eps);

// The relMSE of `test` beyond the reference's noise: against half[1] alone, less that half's
// own share (2 ReferenceRelMse: each half has twice the mean's variance). Not against the
// mean: half[0] is rendered at seed 1, as the renders it judges are, and shares their camera
// samples' streams, so at a bright edge their errors cancel (Cornell box, 256², 16 spp: the
// light's rows read 2.3e-3 against half[0] and 1.2e-2 against half[1]).
double RelMseBeyondReference(const Image &test, const TwoHalfReference &ref, double eps);

// R+G+B per pixel.
std::vector<double> PixelSums(const Image &image);

}  // namespace mg::bench
