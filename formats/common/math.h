#pragma once
// Small vector maths shared by every stage and format. Geometry is float (Embree's
// precision); sums of many terms are accumulated in double by the callers.
#include <algorithm>
#include <cmath>
#include <cstdint>

namespace mg {

constexpr float kPi = 3.14159265358979323846f;
constexpr double kPiD = 3.14159265358979323846;

template <typename T>
struct Vec3T {
    T x = 0, y = 0, z = 0;
    constexpr Vec3T() = default;
    constexpr Vec3T(T x_, T y_, T z_) : x(x_), y(y_), z(z_) {}
    template <typename U>
    explicit constexpr Vec3T(const Vec3T<U> &o) : x(T(o.x)), y(T(o.y)), z(T(o.z)) {}
    T operator[](int i) const { return i == 0 ? x : (i == 1 ? y : z); }
    T &operator[](int i) { return i == 0 ? x : (i == 1 ? y : z); }
    Vec3T operator+(const Vec3T &o) const { return {x + o.x, y + o.y, z + o.z}; }
    Vec3T operator-(const Vec3T &o) const { return {x - o.x, y - o.y, z - o.z}; }
    Vec3T operator*(const Vec3T &o) const { return {x * o.x, y * o.y, z * o.z}; }
    Vec3T operator/(const Vec3T &o) const { return {x / o.x, y / o.y, z / o.z}; }
    Vec3T operator*(T s) const { return {x * s, y * s, z * s}; }
    Vec3T operator/(T s) const { return {x / s, y / s, z / s}; }
    Vec3T operator-() const { return {-x, -y, -z}; }
    Vec3T &operator+=(const Vec3T &o) { x += o.x; y += o.y; z += o.z; return *this; }
    Vec3T &operator-=(const Vec3T &o) { x -= o.x; y -= o.y; z -= o.z; return *this; }
    Vec3T &operator*=(const Vec3T &o) { x *= o.x; y *= o.y; z *= o.z; return *this; }
    Vec3T &operator*=(T s) { x *= s; y *= s; z *= s; return *this; }
    Vec3T &operator/=(T s) { x /= s; y /= s; z /= s; return *this; }
    bool operator==(const Vec3T &o) const { return x == o.x && y == o.y && z == o.z; }
    bool operator!=(const Vec3T &o) const { return !(*this == o); }
};

using Vec3 = Vec3T<float>;
using Vec3d = Vec3T<double>;
using Rgb = Vec3T<float>;

template <typename T> inline Vec3T<T> operator*(T s, const Vec3T<T> &v) { return v * s; }
template <typename T> inline T Dot(const Vec3T<T> &a, const Vec3T<T> &b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
template <typename T> inline Vec3T<T> Cross(const Vec3T<T> &a, const Vec3T<T> &b) {
    return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
template <typename T> inline T LengthSquared(const Vec3T<T> &v) { return Dot(v, v); }
template <typename T> inline T Length(const Vec3T<T> &v) { return std::sqrt(Dot(v, v)); }
template <typename T> inline Vec3T<T> Normalize(const Vec3T<T> &v) {
    T l = Length(v);
    return l > 0 ? v / l : Vec3T<T>(0, 0, 1);
}
template <typename T> inline Vec3T<T> Min(const Vec3T<T> &a, const Vec3T<T> &b) {
    return {std::min(a.x, b.x), std::min(a.y, b.y), std::min(a.z, b.z)};
}
template <typename T> inline Vec3T<T> Max(const Vec3T<T> &a, const Vec3T<T> &b) {
    return {std::max(a.x, b.x), std::max(a.y, b.y), std::max(a.z, b.z)};
}
template <typename T> inline T MaxComponent(const Vec3T<T> &v) { return std::max(v.x, std::max(v.y, v.z)); }
template <typename T> inline T Average(const Vec3T<T> &v) { return (v.x + v.y + v.z) / T(3); }
template <typename T> inline bool IsFinite(const Vec3T<T> &v) {
    return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z);
}

// floor(x) for |x| < 2^62 (callers clamp first), inline: std::floor is a libm call unless the
// build targets SSE4.1, and the layer queries take several a lookup.
inline int64_t FloorToInt(double x) {
    const int64_t i = int64_t(x);  // toward zero
    return i - int64_t(double(i) > x);
}

// Two unit vectors completing n to a right-handed orthonormal basis (Duff et al. 2017).
inline void OrthonormalBasis(const Vec3 &n, Vec3 *t1, Vec3 *t2) {
    float sign = std::copysign(1.0f, n.z);
    float a = -1.0f / (sign + n.z);
    float b = n.x * n.y * a;
    *t1 = Vec3(1.0f + sign * n.x * n.x * a, sign * b, -sign * n.x);
    *t2 = Vec3(b, sign + n.y * n.y * a, -n.y);
}

struct Bounds3 {
    Vec3 lower{INFINITY, INFINITY, INFINITY};
    Vec3 upper{-INFINITY, -INFINITY, -INFINITY};
    void Extend(const Vec3 &p) { lower = Min(lower, p); upper = Max(upper, p); }
    void Extend(const Bounds3 &b) { lower = Min(lower, b.lower); upper = Max(upper, b.upper); }
    bool Empty() const { return !(lower.x <= upper.x); }
    Vec3 Diagonal() const { return Empty() ? Vec3() : upper - lower; }
    Vec3 Center() const { return (lower + upper) * 0.5f; }
};

// Octahedral unit-vector encoding into two int16 (Cigolle et al. 2014): worst-case angular
// error about 0.006 degrees. Used by the photon and layer formats.
inline void EncodeOct16(const Vec3 &v, int16_t out[2]) {
    float l1 = std::fabs(v.x) + std::fabs(v.y) + std::fabs(v.z);
    float px = l1 > 0 ? v.x / l1 : 0, py = l1 > 0 ? v.y / l1 : 0;
    if (v.z < 0) {
        float ox = (1 - std::fabs(py)) * (px >= 0 ? 1.0f : -1.0f);
        float oy = (1 - std::fabs(px)) * (py >= 0 ? 1.0f : -1.0f);
        px = ox;
        py = oy;
    }
    out[0] = int16_t(std::lround(std::clamp(px, -1.0f, 1.0f) * 32767.0f));
    out[1] = int16_t(std::lround(std::clamp(py, -1.0f, 1.0f) * 32767.0f));
}
inline Vec3 DecodeOct16(const int16_t in[2]) {
    float x = std::max(in[0] / 32767.0f, -1.0f), y = std::max(in[1] / 32767.0f, -1.0f);
    float z = 1 - std::fabs(x) - std::fabs(y);
    if (z < 0) {
        float ox = (1 - std::fabs(y)) * (x >= 0 ? 1.0f : -1.0f);
        float oy = (1 - std::fabs(x)) * (y >= 0 ? 1.0f : -1.0f);
        x = ox;
        y = oy;
    }
    return Normalize(Vec3(x, y, z));
}

// The octahedral decode without the final normalisation, in integer steps: the direction is
// right, the length is not (between 1 and sqrt(3) times 32767). Enough for sign tests, and for
// normal-compatibility tests that compare against the length (RelatedOct16).
inline Vec3 DecodeOct16Unnormalized(const int16_t in[2]) {
    int x = in[0], y = in[1];
    int z = 32767 - std::abs(x) - std::abs(y);
    if (z < 0) {
        int ox = (32767 - std::abs(y)) * (x >= 0 ? 1 : -1);
        int oy = (32767 - std::abs(x)) * (y >= 0 ? 1 : -1);
        x = ox;
        y = oy;
    }
    return {float(x), float(y), float(z)};
}

// Dot(DecodeOct16(in), n) >= threshold (threshold >= 0, n unit) with no square root.
inline bool RelatedOct16(const int16_t in[2], const Vec3 &n, float threshold) {
    Vec3 v = DecodeOct16Unnormalized(in);
    float d = Dot(v, n);
    return d >= 0 && d * d >= threshold * threshold * Dot(v, v);
}

}  // namespace mg
