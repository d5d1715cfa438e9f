#pragma once
// Defaults that more than one stage follows.

namespace mg {

// r_0 defaults to this fraction of the scene's bounding-box diagonal, so a scene at any scale
// behaves the same (about the paper's 0.05 in a unit room: 0.03 * sqrt(3) = 0.052). mg-layer
// uses it for r_0, mg-render for the photons mode's radius cap, mg-emit for the density of the
// surface samples (a fixed count per default-r_0 disc).
constexpr float kDefaultRadiusFraction = 0.03f;

}  // namespace mg
