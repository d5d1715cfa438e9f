#include "tools/bench/bias_common.h"

#include <sys/resource.h>

#include <algorithm>
#include <cstdio>
#include <stdexcept>

#include "stages/core/cli.h"
#include "tools/bench/reference.h"
#include "tools/compare/image_metrics.h"

namespace mg::bench {

std::vector<BiasScene> KnownScenes(const std::string &shared) {
    const std::string own = MG_BENCH_SCENES_DIR;
    return {{"room-spot", own + "/room-spot.gltf", 128, 128},
            {"room-slab", own + "/room-slab.gltf", 128, 128},
            {"room-area", own + "/room-area.gltf", 128, 128},
            {"cornell-box", own + "/cornell-box/cornell-box.gltf", 128, 128},
            {"cornell-box-spot", own + "/cornell-box/cornell-box-spot.gltf", 128, 128},
            {"living-room", shared + "/living-room/living-room-spot.gltf", 160, 90},
            {"modern-hall", shared + "/modern-hall/modern-hall.gltf", 160, 90}};
}

std::vector<BiasScene> SelectScenes(const std::string &shared,
                                    const std::vector<std::string> &names) {
    const std::vector<BiasScene> known = KnownScenes(shared);
    for (const std::string &n : names)
        if (std::none_of(known.begin(), known.end(), [&](const BiasScene &s) { return s.name == n; }))
            throw UsageError("unknown scene '" + n + "' (see --help)");
    std::vector<BiasScene> out;
    for (const BiasScene &s : known) {
        if (!names.empty() && std::find(names.begin(), names.end(), s.name) == names.end())
            continue;
        if (!FileExists(s.path)) {
            std::printf("%s skipped: %s is absent\n", s.name.c_str(), s.path.c_str());
            continue;
        }
        out.push_back(s);
    }
    return out;
}

std::vector<std::string> SplitList(const std::string &text) {
    std::vector<std::string> out;
    for (size_t s = 0; s <= text.size();) {
        size_t c = text.find(',', s);
        if (c == std::string::npos) c = text.size();
        if (c > s) out.push_back(text.substr(s, c - s));
        s = c + 1;
    }
    return out;
}

std::vector<std::string> SplitWords(const std::string &text) {
    std::vector<std::string> out;
    size_t s = 0;
    while ((s = text.find_first_not_of(' ', s)) != std::string::npos) {
        size_t e = text.find(' ', s);
        out.push_back(text.substr(s, e == std::string::npos ? e : e - s));
        s = e;
    }
    return out;
}

double ChildrenCpuSeconds() {
    rusage u{};
    getrusage(RUSAGE_CHILDREN, &u);
    return double(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
           1e-6 * double(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

TwoHalfReference PathReference(const StageRunner &runner, const BiasScene &scene, int spp,
                               int samples, const std::string &cacheDir) {
    TwoHalfReference r;
    for (int k = 0; k < 2; ++k)
        r.half[k] = ReadExr(CachedRender(
            runner, scene.path,
            {"--gather", "path", "--spp", std::to_string(spp), "--fg-samples",
             std::to_string(samples), "--width", std::to_string(scene.width), "--height",
             std::to_string(scene.height), "--seed", std::to_string(k + 1)},
            cacheDir));
    r.mean = Image(r.half[0].width, r.half[0].height);
    for (const char *c : {"R", "G", "B"}) {
        std::vector<float> &o = r.mean.AddChannel(c);
        const std::vector<float> &x = *r.half[0].FindChannel(c), &y = *r.half[1].FindChannel(c);
        for (size_t i = 0; i < o.size(); ++i) o[i] = 0.5f * (x[i] + y[i]);
    }
    return r;
}

double ReferenceRelMse(const Image &halfA, const Image &halfB, double eps) {
    double sum = 0;
    size_t n = 0;
    for (const char *c : {"R", "G", "B"}) {
        const std::vector<float> &x = *halfA.FindChannel(c), &y = *halfB.FindChannel(c);
        for (size_t i = 0; i < x.size(); ++i) {
            const double r = 0.5 * (double(x[i]) + y[i]), d = 0.5 * (double(x[i]) - y[i]);
            sum += d * d / (r * r + eps);
            ++n;
        }
    }
    return n ? sum / double(n) : 0;
}

double RelMseBeyondReference(const Image &test, const TwoHalfReference &ref, double eps) {
    CompareOptions options;
    options.epsilon = eps;
    return CompareImages(test, ref.half[1], options).combined.relMse -
           2 * ReferenceRelMse(ref.half[0], ref.half[1], eps);
}

std::vector<double> PixelSums(const Image &image) {
    std::vector<double> s(image.PixelCount(), 0);
    for (const char *c : {"R", "G", "B"}) {
        const std::vector<float> *v = image.FindChannel(c);
        if (!v) throw std::runtime_error(std::string("an image has no channel ") + c);
        for (size_t i = 0; i < s.size(); ++i) s[i] += (*v)[i];
    }
    return s;
}

}  // namespace mg::bench
