#pragma once
// Scenes built in code for closed-form tests: boxes whose answers are known exactly.
#include <string>

#include "stages/scene/scene.h"

namespace mg::testing {

// An axis-aligned closed box [-h, h]^3 (12 triangles, facing inward), all walls one
// material with the given albedo and emitted radiance (emitting inward only, the
// counter-clockwise side). The scene bounds, material table and emissive list are filled in.
Scene MakeClosedBox(float halfSize, const Rgb &albedo, const Rgb &emission = Rgb(0, 0, 0));

// Adds a quad (two triangles, counter-clockwise when seen from `normal`'s side) with a new
// material; returns the material index.
uint32_t AddQuad(Scene *scene, const Vec3 &center, const Vec3 &u, const Vec3 &v,
                 const Rgb &albedo, const Rgb &emission, bool emissiveDoubleSided = false);

// The inside of a sphere of the given radius about the origin: an icosahedron subdivided
// `subdivisions` times (20·4^s triangles, vertices on the sphere, flat shading), every triangle
// counter-clockwise seen from the centre, one material of the given albedo, no emission.
Scene MakeSphereInterior(float radius, int subdivisions, const Rgb &albedo);
// Adds a closed axis-aligned box (12 triangles, facing outward) centred at c with half extents
// h, with a new material; returns the material index. Call FinishScene after.
uint32_t AddBox(Scene *scene, const Vec3 &c, const Vec3 &h, const Rgb &albedo);

// Recomputes bounds and the emissive-triangle list after edits.
void FinishScene(Scene *scene);

// Writes a small temporary file path under the test temp dir.
std::string TempPath(const std::string &name);

}  // namespace mg::testing
