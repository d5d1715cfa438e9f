#pragma once
// Emitters seen by the camera, sampled apart from the light they reflect (RenderOptions::
// emissionSamples). A pixel is ∫ L_e + ∫ L_r over its area; both integrals can be estimated
// with their own camera samples. L_e costs one ray a sample and, at a bright emitter's edge,
// its noise (the share of the pixel it covers) is most of an image's error: Cornell box, 256²,
// 16 spp, the rows of the ceiling light held 5x the squared error of the rest of the image
// (docs/RESULTS.md). So pixels near a visible emitter take many cheap emission samples, and
// their spp shaded samples add only what they reflect.
#include <cstdint>
#include <vector>

#include "stages/render/gather_directions.h"
#include "stages/scene/scene.h"
#include "stages/scene/ray_tracer.h"

namespace mg {

// mg-render's --emission-samples default: a pixel at an emitter's edge takes 1024 camera rays
// of emission (64x the default spp). Measured on the Cornell box at 256² (seed 3): relMSE
// 2.6e-4 / 1.9e-4 / 1.8e-4 with 256 / 1024 / 4096, render CPU +0.1 s for 1024 (the modern
// hall +1 %): emission-only rays cost one intersection each (docs/RESULTS.md).
constexpr int kDefaultEmissionSamples = 1024;

// Per pixel of the w × h image: 1 at an emitter's edge, where the rays through the centres of
// the pixel and its 8 neighbours see different emitted radiance (a fixed, sample-free choice,
// so either estimate of a pixel's emission stays unbiased: an emitter too small to be seen by
// a centre, or an emitter's uniform inside, keeps the shaded samples' estimate). Pixels outside [x0, x1) × [y0, y1) stay 0; their neighbours are traced so a crop
// flags the pixels an uncropped render flags. Empty when the scene has no emissive material.
std::vector<uint8_t> EmitterPixels(const Scene &scene, const RayTracer &tracer, int w, int h,
                                   int x0, int y0, int x1, int y1, int threads);

// The mean emitted radiance seen through `samples` stratified jittered positions of pixel
// (x, y) (PixelSamplePosition's strata), positions drawn from rng; a miss counts zero.
Rgb PixelEmission(const Scene &scene, const RayTracer &tracer, const CameraRays &camera,
                  const std::vector<int> &strata, int samples, int x, int y, Rng &rng);

}  // namespace mg
