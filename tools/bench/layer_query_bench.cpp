// mg-layer-query-bench: measures fixed-radius and nearest queries on mapped layer files
// against in-memory alternatives over the same points (tools/bench/point_index.h, which
// mg-bench layers also measures against), in one run.
//
// Reads nothing; writes temporary layer files under --dir and removes them.
// Options (defaults):
//   --estimates N   fine layer size (1000000); the coarse layer has N/100
//   --queries Q     queries per measurement (200000)
//   --repeats K     repetitions; the table shows medians (5)
//   --dir D         where the temporary layers go ($TMPDIR or /tmp)
//   --quick         N=20000, Q=20000, K=1 (a smoke test for CTest)
// Layout: estimates on the six walls of the unit room, spaced so that a query of radius
// r (the layer radius) finds about 50 of them; query points random on the walls.
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <random>
#include <string>
#include <vector>

#include "formats/common/format_error.h"
#include "formats/layer/layer_file.h"
#include "formats/layer/layer_file_detail.h"
#include "tools/bench/point_index.h"

namespace mg {
namespace {

using bench::HashGrid;
using bench::ImplicitKdTree;

using Clock = std::chrono::steady_clock;
double Seconds(Clock::time_point a, Clock::time_point b) {
    return std::chrono::duration<double>(b - a).count();
}

Vec3 RandomOnWalls(std::mt19937_64 &rng) {
    std::uniform_real_distribution<float> u(0, 1);
    Vec3 p(u(rng), u(rng), u(rng));
    int wall = int(rng() % 6);
    p[wall / 2] = float(wall % 2);
    return p;
}

std::vector<LayerEstimate> WallEstimates(size_t n, float radius, uint64_t seed) {
    std::mt19937_64 rng(seed);
    std::vector<LayerEstimate> v(n);
    for (size_t i = 0; i < n; ++i) {
        Vec3 p = RandomOnWalls(rng);
        LayerEstimate &e = v[i];
        for (int a = 0; a < 3; ++a) e.position[a] = p[a];
        EncodeOct16(Vec3(0, 0, 1), e.normal);
        e.irradiance[0] = e.irradiance[1] = e.irradiance[2] = float(i % 97);
        e.area = radius * radius;
    }
    return v;
}

double Median(std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v.empty() ? 0 : v[v.size() / 2];
}

struct Options {
    size_t estimates = 1000000, queries = 200000;
    int repeats = 5;
    std::string dir;
};

struct Row {
    std::string name;
    double ns[3];             // per query at radius r, 2r, 3r
    double hits[3];           // per query
    bool fixedRadius = true;  // hit counts must agree with every other fixed-radius row
};

// Runs `query(p, radius)` (which returns the hit count) over every point; median ns/query.
Row Measure(const std::string &name, const Options &o, const std::vector<Vec3> &qs, float r,
            const std::function<size_t(const Vec3 &, float)> &query) {
    Row row{name, {0, 0, 0}, {0, 0, 0}};
    for (int k = 0; k < 3; ++k) {
        float radius = r * float(k + 1);
        std::vector<double> t;
        size_t hits = 0;
        for (int rep = 0; rep < o.repeats; ++rep) {
            hits = 0;
            auto a = Clock::now();
            for (const Vec3 &q : qs) hits += query(q, radius);
            t.push_back(Seconds(a, Clock::now()) * 1e9 / double(qs.size()));
        }
        row.ns[k] = Median(t);
        row.hits[k] = double(hits) / double(qs.size());
    }
    return row;
}

// Returns false when the methods disagree on the hits.
bool RunLayer(const Options &o, const char *label, size_t n, uint64_t seed) {
    // Spacing for ~50 hits within r: pi r^2 * n / area = 50, area = 6.
    const float r = std::sqrt(50.0f * 6.0f / (float(n) * kPi));
    std::vector<LayerEstimate> est = WallEstimates(n, r, seed);
    std::vector<Vec3> pts(n);
    Bounds3 bounds;
    for (size_t i = 0; i < n; ++i) bounds.Extend(pts[i] = est[i].Position());
    std::mt19937_64 rng(seed + 1);
    std::vector<Vec3> qs(o.queries);
    for (Vec3 &q : qs) q = RandomOnWalls(rng);
    std::printf("\n== %s layer: %zu estimates, r = %.5f, %zu queries, median of %d ==\n", label, n,
                double(r), o.queries, o.repeats);

    std::vector<Row> rows;
    size_t refIndex = 0;  // the default layout
    std::vector<std::string> paths;
    struct Variant {
        float factor;
        double load;
    };
    for (Variant v : {Variant{1, 0.5}, Variant{2, 0.5}, Variant{1.5, 0.5}, Variant{2, 0.25},
                      Variant{3, 0.5}, Variant{4, 0.5}}) {
        char name[64], file[64];
        std::snprintf(name, sizeof name, "layer file, cell %.1fr, load %.2f", double(v.factor),
                      v.load);
        std::snprintf(file, sizeof file, "/mg-bench-%d-%s-%.1f-%.2f.mglayer", int(getpid()), label,
                      double(v.factor), v.load);
        std::string path = o.dir + file;
        paths.push_back(path);
        auto w0 = Clock::now();
        LayerHeader header;
        header.radius = r;
        layer_detail::WriteLayerFileWithGrid(path, header, est, v.factor, v.load);
        double writeS = Seconds(w0, Clock::now());
        std::vector<double> openT;
        for (int i = 0; i < 20; ++i) {
            auto a = Clock::now();
            IrradianceLayer probe(path);
            openT.push_back(Seconds(a, Clock::now()));
        }
        IrradianceLayer layer(path);
        auto v0 = Clock::now();
        layer.Verify();
        double verifyS = Seconds(v0, Clock::now());
        std::printf("  %-36s write %7.1f ms  open %7.1f us  verify %6.1f ms  cells %llu/%llu\n",
                    name, writeS * 1e3, Median(openT) * 1e6, verifyS * 1e3,
                    (unsigned long long)layer.occupiedCells(),
                    (unsigned long long)layer.cellSlots());
        rows.push_back(Measure(name, o, qs, r, [&](const Vec3 &q, float radius) {
            size_t h = 0;
            layer.ForEachWithin(q, radius, [&](const LayerEstimate &, uint64_t) { ++h; });
            return h;
        }));
        if (v.factor == kLayerCellSizeFactor && v.load == 0.5) {
            refIndex = rows.size() - 1;
            Row nr = Measure(
                "  Nearest (maxRadius = r, 2r, 3r)", o, qs, r, [&](const Vec3 &q, float radius) {
                    return size_t(
                        layer.Nearest(q, radius, [](const LayerEstimate &) { return true; }) >= 0);
                });
            nr.fixedRadius = false;
            rows.push_back(nr);
        }
    }
    auto b0 = Clock::now();
    ImplicitKdTree kd(pts);
    double kdBuild = Seconds(b0, Clock::now());
    rows.push_back(
        Measure("implicit kd-tree (in memory)", o, qs, r, [&](const Vec3 &q, float radius) {
            return kd.ForEachWithin(q, radius, [](const Vec3 &) {});
        }));
    for (float factor : {1.0f, 2.0f}) {
        b0 = Clock::now();
        HashGrid grid(pts, factor * r, bounds);
        double gridBuild = Seconds(b0, Clock::now());
        char name[64];
        std::snprintf(name, sizeof name, "unordered_map grid, cell %.0fr", double(factor));
        rows.push_back(Measure(name, o, qs, r, [&](const Vec3 &q, float radius) {
            return grid.ForEachWithin(q, radius, [](const Vec3 &) {});
        }));
        std::printf("  %-36s build %7.1f ms\n", name, gridBuild * 1e3);
    }
    std::printf("  %-36s build %7.1f ms\n", "implicit kd-tree", kdBuild * 1e3);
    for (const std::string &p : paths) std::remove(p.c_str());

    const Row &ref = rows[refIndex];
    std::printf("\n  %-36s %9s %9s %9s %7s %7s %7s %7s %7s %7s\n", "method", "ns/q r", "ns/q 2r",
                "ns/q 3r", "hits r", "hits 2r", "hits 3r", "x r", "x 2r", "x 3r");
    for (const Row &row : rows)
        std::printf("  %-36s %9.0f %9.0f %9.0f %7.1f %7.1f %7.1f %6.2fx %6.2fx %6.2fx\n",
                    row.name.c_str(), row.ns[0], row.ns[1], row.ns[2], row.hits[0], row.hits[1],
                    row.hits[2], row.ns[0] / ref.ns[0], row.ns[1] / ref.ns[1],
                    row.ns[2] / ref.ns[2]);
    std::printf("  (x = time relative to the default layout, cell %.1fr load 0.50)\n",
                double(kLayerCellSizeFactor));
    bool agree = true;
    for (const Row &row : rows)
        for (int k = 0; k < 3; ++k)
            if (row.fixedRadius && row.hits[k] != ref.hits[k]) {
                std::fprintf(stderr, "%s: %s finds %.3f hits/query, the layer file %.3f\n", label,
                             row.name.c_str(), row.hits[k], ref.hits[k]);
                agree = false;
            }
    return agree;
}

int Main(int argc, char **argv) {
    Options o;
    const char *tmp = std::getenv("TMPDIR");
    o.dir = tmp && *tmp ? tmp : "/tmp";
    for (int i = 1; i < argc; ++i) {
        std::string a = argv[i];
        auto next = [&]() -> std::string {
            if (i + 1 >= argc) throw std::runtime_error("missing value for " + a);
            return argv[++i];
        };
        if (a == "--estimates")
            o.estimates = std::stoull(next());
        else if (a == "--queries")
            o.queries = std::stoull(next());
        else if (a == "--repeats")
            o.repeats = std::max(1, std::stoi(next()));
        else if (a == "--dir")
            o.dir = next();
        else if (a == "--quick")
            o.estimates = 20000, o.queries = 20000, o.repeats = 1;
        else if (a == "--help") {
            std::printf(
                "usage: mg-layer-query-bench [--estimates N] [--queries Q] [--repeats K] "
                "[--dir D] [--quick]\n");
            return 0;
        } else
            throw std::runtime_error("unknown option " + a);
    }
    bool ok = RunLayer(o, "fine", o.estimates, 1);
    ok = RunLayer(o, "coarse", std::max<size_t>(1, o.estimates / 100), 2) && ok;
    return ok ? 0 : 1;
}

}  // namespace
}  // namespace mg

int main(int argc, char **argv) {
    try {
        return mg::Main(argc, argv);
    } catch (const std::exception &e) {
        std::fprintf(stderr, "%s: error: %s\n", argv[0], e.what());
        return 1;
    }
}
