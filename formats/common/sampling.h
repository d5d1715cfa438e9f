#pragma once
// Sampling routines shared by emission, gathering and path tracing.
#include <cmath>

#include "formats/common/math.h"

namespace mg {

// Cosine-weighted direction around +z from (u1,u2) in [0,1)^2 (Malley's method, concentric map).
inline Vec3 CosineHemisphere(float u1, float u2) {
    float a = 2 * u1 - 1, b = 2 * u2 - 1;
    float r, phi;
    if (a == 0 && b == 0) {
        r = 0;
        phi = 0;
    } else if (a * a > b * b) {
        r = a;
        phi = (kPi / 4) * (b / a);
    } else {
        r = b;
        phi = kPi / 2 - (kPi / 4) * (a / b);
    }
    float x = r * std::cos(phi), y = r * std::sin(phi);
    float z = std::sqrt(std::max(0.0f, 1 - x * x - y * y));
    return {x, y, z};
}

// Uniform direction on the unit sphere.
inline Vec3 UniformSphere(float u1, float u2) {
    float z = 1 - 2 * u1;
    float r = std::sqrt(std::max(0.0f, 1 - z * z));
    float phi = 2 * kPi * u2;
    return {r * std::cos(phi), r * std::sin(phi), z};
}

// Uniform barycentrics (b1, b2) on a triangle.
inline void UniformTriangle(float u1, float u2, float *b1, float *b2) {
    float su = std::sqrt(u1);
    *b1 = 1 - su;
    *b2 = u2 * su;
}

inline Vec3 ToWorld(const Vec3 &local, const Vec3 &t1, const Vec3 &t2, const Vec3 &n) {
    return t1 * local.x + t2 * local.y + n * local.z;
}

}  // namespace mg
