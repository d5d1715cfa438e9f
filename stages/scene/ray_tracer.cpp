// RayTracer: one Embree 3 scene with up to two triangle geometries, opaque and alpha-masked;
// only the masked one carries filter functions, so opaque hits cost nothing extra.
#include "stages/scene/ray_tracer.h"

#include <embree3/rtcore.h>
#include <pmmintrin.h>
#include <xmmintrin.h>

#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace mg {

namespace {

const char *ErrorName(RTCError code) {
    switch (code) {
        case RTC_ERROR_UNKNOWN:
            return "unknown error";
        case RTC_ERROR_INVALID_ARGUMENT:
            return "invalid argument";
        case RTC_ERROR_INVALID_OPERATION:
            return "invalid operation";
        case RTC_ERROR_OUT_OF_MEMORY:
            return "out of memory";
        case RTC_ERROR_UNSUPPORTED_CPU:
            return "unsupported CPU";
        case RTC_ERROR_CANCELLED:
            return "cancelled";
        default:
            return "error";
    }
}

// Embree calls this from C; it records the first error, which Check() then throws.
void OnDeviceError(void *user, RTCError code, const char *message) {
    auto *first = static_cast<std::string *>(user);
    if (first->empty())
        *first = std::string("embree: ") + ErrorName(code) + (message ? ": " : "") +
                 (message ? message : "");
}

// Per-geometry data for the filter functions.
struct MaskedGeometry {
    const Scene *scene = nullptr;
    const std::vector<uint32_t> *triangles = nullptr;  // primID -> Scene triangle
};

void AlphaFilter(const RTCFilterFunctionNArguments *args) {
    const auto *g = static_cast<const MaskedGeometry *>(args->geometryUserPtr);
    for (unsigned i = 0; i < args->N; ++i) {
        if (args->valid[i] != -1) continue;
        uint32_t prim = RTCHitN_primID(args->hit, args->N, i);
        float u = RTCHitN_u(args->hit, args->N, i), v = RTCHitN_v(args->hit, args->N, i);
        if (AlphaCutout(*g->scene, (*g->triangles)[prim], u, v)) args->valid[i] = 0;
    }
}

}  // namespace

struct RayTracer::Impl {
    RTCDevice device = nullptr;
    RTCScene rtcScene = nullptr;
    std::string error;
    std::vector<uint32_t> triangles[2];  // per geometry ID: primID -> Scene triangle
    MaskedGeometry masked;

    void Check(const char *what) {
        RTCError code = rtcGetDeviceError(device);
        if (!error.empty() || code != RTC_ERROR_NONE) {
            std::string msg = error.empty() ? std::string("embree: ") + ErrorName(code) : error;
            throw std::runtime_error(msg + " (" + what + ")");
        }
    }
    ~Impl() {
        if (rtcScene) rtcReleaseScene(rtcScene);
        if (device) rtcReleaseDevice(device);
    }
};

RayTracer::RayTracer(const Scene &scene) : scene_(scene), impl_(new Impl) {
    Impl &m = *impl_;
    m.device = rtcNewDevice(nullptr);
    if (!m.device)
        throw std::runtime_error(std::string("embree: cannot create device: ") +
                                 ErrorName(rtcGetDeviceError(nullptr)));
    rtcSetDeviceErrorFunction(m.device, OnDeviceError, &m.error);
    m.rtcScene = rtcNewScene(m.device);
    rtcSetSceneFlags(m.rtcScene, RTC_SCENE_FLAG_ROBUST);
    rtcSetSceneBuildQuality(m.rtcScene, RTC_BUILD_QUALITY_HIGH);

    for (uint32_t t = 0; t < scene.TriangleCount(); ++t) {
        bool isMasked = scene.materials[scene.triangleMaterial[t]].alphaMode == AlphaMode::kMask;
        m.triangles[isMasked ? 1 : 0].push_back(t);
    }
    // Geometry 0 is always the opaque set (possibly empty, then not attached), 1 the masked.
    for (unsigned gid = 0; gid < 2; ++gid) {
        const std::vector<uint32_t> &tris = m.triangles[gid];
        if (tris.empty()) continue;
        RTCGeometry geom = rtcNewGeometry(m.device, RTC_GEOMETRY_TYPE_TRIANGLE);
        rtcSetGeometryBuildQuality(geom, RTC_BUILD_QUALITY_HIGH);
        // Embree reads vertices as 16-byte loads; its own buffers are padded for that.
        auto *v = static_cast<float *>(rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX, 0,
                                                               RTC_FORMAT_FLOAT3, 3 * sizeof(float),
                                                               scene.positions.size()));
        auto *idx = static_cast<uint32_t *>(rtcSetNewGeometryBuffer(
            geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(uint32_t), tris.size()));
        m.Check("allocating geometry buffers");
        for (size_t i = 0; i < scene.positions.size(); ++i) {
            v[3 * i] = scene.positions[i].x;
            v[3 * i + 1] = scene.positions[i].y;
            v[3 * i + 2] = scene.positions[i].z;
        }
        for (size_t i = 0; i < tris.size(); ++i)
            for (int k = 0; k < 3; ++k) idx[3 * i + k] = scene.indices[3 * tris[i] + k];
        if (gid == 1) {
            m.masked.scene = &scene;
            m.masked.triangles = &m.triangles[1];
            rtcSetGeometryUserData(geom, &m.masked);
            rtcSetGeometryIntersectFilterFunction(geom, AlphaFilter);
            rtcSetGeometryOccludedFilterFunction(geom, AlphaFilter);
        }
        rtcCommitGeometry(geom);
        rtcAttachGeometryByID(m.rtcScene, geom, gid);
        rtcReleaseGeometry(geom);
        m.Check("building geometry");
    }
    rtcCommitScene(m.rtcScene);
    m.Check("building the BVH");
}

RayTracer::~RayTracer() = default;

namespace {

// Embree asserts that a ray is valid (RayK::valid(): every origin and direction component
// within +-1.844e18, tnear and tfar not NaN), and Debian's build keeps the assertion, so one
// such ray aborts the process (fuzz_scene: a fuzzed scene whose geometry reaches past 1e18).
// Such a ray is not traced: it hits nothing and is blocked.
constexpr float kMaxRayComponent = 1.8e18f;

bool TraceableRay(const Vec3 &org, const Vec3 &dir, float tmin, float tmax) {
    for (int a = 0; a < 3; ++a)
        if (!(std::fabs(org[a]) <= kMaxRayComponent && std::fabs(dir[a]) <= kMaxRayComponent))
            return false;
    return tmin == tmin && tmax == tmax;
}

}  // namespace

bool RayTracer::Intersect(const Vec3 &org, const Vec3 &dir, float tmin, float tmax,
                          RayHit *hit) const {
    if (!TraceableRay(org, dir, tmin, tmax)) return false;
    RTCIntersectContext context;
    rtcInitIntersectContext(&context);
    RTCRayHit rh;
    rh.ray.org_x = org.x;
    rh.ray.org_y = org.y;
    rh.ray.org_z = org.z;
    rh.ray.dir_x = dir.x;
    rh.ray.dir_y = dir.y;
    rh.ray.dir_z = dir.z;
    rh.ray.tnear = tmin;
    rh.ray.tfar = tmax;
    rh.ray.time = 0;
    rh.ray.mask = 0xFFFFFFFFu;  // Debian builds Embree with ray masks on
    rh.ray.id = 0;
    rh.ray.flags = 0;
    rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
    rh.hit.primID = RTC_INVALID_GEOMETRY_ID;
    rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
    rtcIntersect1(impl_->rtcScene, &context, &rh);
    if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) return false;
    // Embree can report a hit at t = inf when tfar is inf (a triangle with coordinates near
    // 1e16 seen from one of its vertices, found by fuzz_scene): no point to shade, so a miss.
    if (!(rh.ray.tfar < INFINITY)) return false;
    hit->t = rh.ray.tfar;
    hit->triangle = impl_->triangles[rh.hit.geomID][rh.hit.primID];
    hit->u = rh.hit.u;
    hit->v = rh.hit.v;
    return true;
}

bool RayTracer::Occluded(const Vec3 &org, const Vec3 &dir, float tmin, float tmax) const {
    if (!TraceableRay(org, dir, tmin, tmax)) return true;
    RTCIntersectContext context;
    rtcInitIntersectContext(&context);
    RTCRay ray;
    ray.org_x = org.x;
    ray.org_y = org.y;
    ray.org_z = org.z;
    ray.dir_x = dir.x;
    ray.dir_y = dir.y;
    ray.dir_z = dir.z;
    ray.tnear = tmin;
    ray.tfar = tmax;
    ray.time = 0;
    ray.mask = 0xFFFFFFFFu;
    ray.id = 0;
    ray.flags = 0;
    rtcOccluded1(impl_->rtcScene, &context, &ray);
    return ray.tfar == -std::numeric_limits<float>::infinity();
}

void EnableFlushToZero() {
    _MM_SET_FLUSH_ZERO_MODE(_MM_FLUSH_ZERO_ON);
    _MM_SET_DENORMALS_ZERO_MODE(_MM_DENORMALS_ZERO_ON);
}

}  // namespace mg
