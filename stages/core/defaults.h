#pragma once
// Defaults that more than one stage follows.
#include <cmath>
#include <cstdint>

namespace mg {

// The image height of mg-render and mg-run when neither --height nor --width is given (the
// width follows the camera's aspect): 256 keeps the README's first command near 20 s.
constexpr int kDefaultImageHeight = 256;

// r_0 defaults to this fraction of the scene's bounding-box diagonal, so a scene at any scale
// behaves the same (about the paper's 0.05 in a unit room: 0.03 * sqrt(3) = 0.052). mg-layer
// uses it for r_0 (DefaultRadius0), mg-render for the photons mode's radius cap, mg-emit for the
// density of the surface samples (a fixed count per default-r_0 disc).
constexpr float kDefaultRadiusFraction = 0.03f;

// Above this many emitted photon paths the default r_0 shrinks as 1 / sqrt(N), keeping the
// photons per disc of this count: the map's blur then falls as photons are added, where a fixed
// r_0 left a floor (living room, 1e7 photons, 64 x 32: relMSE 0.00164 at r_0, 0.00078 at
// r_0 / sqrt(10); docs/RESULTS.md). Below it r_0 stays at kDefaultRadiusFraction: fewer photons
// per disc would be noise.
constexpr double kRadiusReferencePaths = 1e6;
inline float DefaultRadius0(float diagonal, uint64_t emittedPaths) {
    const double shrink = double(emittedPaths) > kRadiusReferencePaths
                              ? std::sqrt(kRadiusReferencePaths / double(emittedPaths))
                              : 1.0;
    return float(double(kDefaultRadiusFraction) * double(diagonal) * shrink);
}

}  // namespace mg
