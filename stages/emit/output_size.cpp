#include "stages/emit/output_size.h"

#include <sys/statvfs.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <vector>

#include "formats/photons/photon_layout.h"
#include "formats/photons/photon_file.h"
#include "stages/emit/photon_emitter.h"
#include "stages/lights/light_distribution.h"
#include "stages/scene/ray_tracer.h"

namespace mg {

namespace {

std::string Bytes(double b) {
    static const char *kUnits[] = {"bytes", "kB", "MB", "GB", "TB", "PB", "EB"};
    int u = 0;
    while (b >= 1000 && u < 6) b /= 1000, ++u;
    char buf[48];
    std::snprintf(buf, sizeof buf, u == 0 ? "%.0f %s" : "%.1f %s", b, kUnits[u]);
    return buf;
}

}  // namespace

double PhotonFileBytes(uint64_t chunks, double stored) {
    namespace pl = photon_layout;
    return double(pl::kFirstChunkOffsetV2) + double(chunks) * double(pl::kChunkHeaderBytes) +
           stored * double(pl::kRecordBytes) + double(pl::kTrailerBytesV2);
}

double SurfaceSampleBytes(double samples) {
    const double chunks = std::ceil(samples / double(kMaxSampleChunk));
    return samples * double(photon_layout::kSampleRecordBytes) +
           chunks * double(photon_layout::kSampleChunkHeaderBytes);
}

PhotonFileEstimate EstimatePhotonFile(const Scene &scene, const EmitOptions &options) {
    PhotonFileEstimate e;
    e.paths = options.photons;
    const uint64_t chunk = std::max<uint32_t>(1, options.chunkPaths);
    e.chunks = (e.paths + chunk - 1) / chunk;
    e.sampledPaths = std::min(e.paths, chunk);
    if (e.sampledPaths > 0) {
        LightDistribution lights(scene);
        if (!lights.Empty()) {
            RayTracer tracer(scene);
            std::vector<Photon> photons;
            TracePhotonPaths(scene, tracer, lights, options, 0, e.sampledPaths, &photons);
            e.storedPerPath = double(photons.size()) / double(e.sampledPaths);
        }
    }
    e.bytes = PhotonFileBytes(e.chunks, e.storedPerPath * double(e.paths));
    // The surface samples after the photons (photon format 2.0): at most one record per side
    // of each point.
    e.bytes += SurfaceSampleBytes(2.0 * double(SurfaceSamplePoints(scene, options)));
    return e;
}

double FreeBytesFor(const std::string &path) {
    const size_t slash = path.find_last_of('/');
    const std::string dir = slash == std::string::npos ? "." : path.substr(0, slash + 1);
    struct statvfs st {};
    if (statvfs(dir.c_str(), &st) != 0) return -1;
    return double(st.f_bavail) * double(st.f_frsize);
}

void CheckPhotonFileFits(const std::string &path, const PhotonFileEstimate &e, double freeBytes) {
    if (freeBytes < 0 || e.bytes <= freeBytes) return;
    char per[32];
    std::snprintf(per, sizeof per, "%.3g", e.storedPerPath);
    throw std::runtime_error(path + ": the photon file would take about " + Bytes(e.bytes) + " (" +
                             std::to_string(e.paths) + " paths x " + per +
                             " stored photons per path, measured on the first " +
                             std::to_string(e.sampledPaths) + " paths), more than the " +
                             Bytes(freeBytes) + " free on its file system");
}

}  // namespace mg
