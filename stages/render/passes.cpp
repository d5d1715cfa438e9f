#include "stages/render/passes.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>

#include "stages/core/stats.h"

namespace mg {

const char *PassStopName(PassStop stop) {
    switch (stop) {
        case PassStop::kPasses: return "passes";
        case PassStop::kTime: return "time";
        case PassStop::kNoise: return "noise";
        case PassStop::kInterrupt: return "interrupt";
    }
    return "?";
}

double RelativeStandardError(uint32_t n, double mean, double m2) {
    if (n < 2 || !(m2 > 0)) return 0;
    const double se = std::sqrt(m2 / double(n - 1) / double(n));
    return mean > 0 ? se / mean : std::numeric_limits<double>::infinity();
}

namespace {

// PassAccumulator Definitions
// Per-pixel sums of the passes in pass order (so the same passes give the same bytes), and
// Welford's running mean and M2 of the luminance for the noise estimate.
class PassAccumulator {
   public:
    PassAccumulator(int width, int height, const int window[4])
        : w_(width), h_(height), x0_(window[0]), y0_(window[1]), x1_(window[2]), y1_(window[3]) {
        const size_t n = size_t(width) * height;
        colour_.assign(9 * n, 0.0);
        layer_.assign(n, 0.0);
        estimates_.assign(n, 0.0);
        fallbacks_.assign(n, 0.0);
        meanY_.assign(n, 0.0);
        m2Y_.assign(n, 0.0);
        count_.assign(n, 0);
    }

    template <typename F>
    void ForWindow(F &&f) const {
        for (int y = y0_; y < y1_; ++y)
            for (int x = x0_; x < x1_; ++x) f(size_t(y) * w_ + x);
    }

    void Add(const RenderResult &pass, const std::vector<uint8_t> *active) {
        ForWindow([&](size_t p) {
            if (active && !(*active)[p]) return;
            const std::vector<float> *parts[3] = {&pass.rgb, &pass.direct, &pass.indirect};
            for (int k = 0; k < 3; ++k)
                for (int c = 0; c < 3; ++c) colour_[9 * p + 3 * k + c] += (*parts[k])[3 * p + c];
            layer_[p] += pass.layer[p];
            estimates_[p] += pass.estimates[p];
            fallbacks_[p] += pass.fallbacks[p];
            const double y = Luminance(&pass.rgb[3 * p]);
            const uint32_t n = ++count_[p];
            const double delta = y - meanY_[p];
            meanY_[p] += delta / n;
            m2Y_[p] += delta * (y - meanY_[p]);
        });
    }

    double RelativeError(size_t p) const {
        return RelativeStandardError(count_[p], meanY_[p], m2Y_[p]);
    }
    uint32_t Count(size_t p) const { return count_[p]; }

    // The mean over the window's pixels of their relative errors (those of mean 0 and no
    // spread left out: black pixels have none to measure); < 0 when nothing can be measured.
    double MeanRelativeError() const {
        double sum = 0;
        uint64_t n = 0;
        ForWindow([&](size_t p) {
            if (count_[p] < 2 || (!(meanY_[p] > 0) && !(m2Y_[p] > 0))) return;
            sum += RelativeError(p);
            ++n;
        });
        return n ? sum / double(n) : -1;
    }

    // The means into out's per-pixel channels (out is a pass's result: sized, zero outside).
    void Write(RenderResult *out) const {
        ForWindow([&](size_t p) {
            const uint32_t n = count_[p];
            if (n == 0) return;
            std::vector<float> *parts[3] = {&out->rgb, &out->direct, &out->indirect};
            for (int k = 0; k < 3; ++k)
                for (int c = 0; c < 3; ++c)
                    (*parts[k])[3 * p + c] = float(colour_[9 * p + 3 * k + c] / n);
            out->layer[p] = float(layer_[p] / n);
            out->estimates[p] = float(estimates_[p] / n);
            out->fallbacks[p] = float(fallbacks_[p]);
        });
    }

   private:
    static double Luminance(const float *rgb) {
        return 0.2126 * rgb[0] + 0.7152 * rgb[1] + 0.0722 * rgb[2];
    }
    int w_, h_, x0_, y0_, x1_, y1_;
    std::vector<double> colour_, layer_, estimates_, fallbacks_, meanY_, m2Y_;
    std::vector<uint32_t> count_;
};

void AddTotals(const RenderResult &pass, RenderResult *sum) {
    sum->counters.Add(pass.counters);
    sum->cameraRays += pass.cameraRays;
    sum->gatherRays += pass.gatherRays;
    sum->shadowRays += pass.shadowRays;
    sum->pathRays += pass.pathRays;
    sum->nonFinite += pass.nonFinite;
    sum->guidedPoints += pass.guidedPoints;
    sum->unguidedPoints += pass.unguidedPoints;
    sum->seconds += pass.seconds;
}

}  // namespace

PassesResult RenderPasses(const Scene &scene, const RayTracer &tracer,
                          const LightDistribution &lights, const IrradianceLookup *lookup,
                          const RenderOptions &options, const PassPlan &plan,
                          const std::function<void(int)> &passStarted,
                          const std::function<void(uint64_t)> &progressRows,
                          const std::function<void(const PassReport &)> &passDone) {
    const int w = options.width, h = options.height;
    int window[4] = {0, 0, w, h};
    if (options.crop[2] > options.crop[0] && options.crop[3] > options.crop[1]) {
        window[0] = std::max(0, options.crop[0]);
        window[1] = std::max(0, options.crop[1]);
        window[2] = std::min(w, options.crop[2]);
        window[3] = std::min(h, options.crop[3]);
    }
    const uint64_t windowPixels = uint64_t(window[2] - window[0]) * (window[3] - window[1]);
    const bool adaptive = plan.noiseTarget > 0;
    std::vector<uint8_t> active(adaptive ? size_t(w) * h : 0, 1);
    RenderOptions o = options;
    o.stopRequested = plan.interrupted;
    o.activePixels = adaptive ? &active : nullptr;

    PassesResult result;
    // The first pass is kept as it is (a one-pass render is exactly Render's result); the
    // accumulator exists from the second on.
    std::unique_ptr<PassAccumulator> sums;
    result.stop = PassStop::kPasses;
    for (int pass = 0; pass < plan.maxPasses; ++pass) {
        if (plan.interrupted && plan.interrupted()) {
            result.stop = PassStop::kInterrupt;
            break;
        }
        if (passStarted) passStarted(pass);
        o.pass = pass;
        RenderResult image = Render(scene, tracer, lights, lookup, o, progressRows);
        if (!image.complete) {
            result.stop = PassStop::kInterrupt;
            break;
        }
        if (pass == 1) {
            sums = std::make_unique<PassAccumulator>(w, h, window);
            sums->Add(result.image, nullptr);
        }
        if (sums) sums->Add(image, o.activePixels);
        if (pass == 0) {
            result.image = std::move(image);
        } else {
            AddTotals(image, &result.image);
        }
        result.passes = pass + 1;
        result.passSeconds.push_back(image.seconds);

        PassReport report;
        report.passes = result.passes;
        report.seconds = result.passSeconds.back();
        report.elapsed = NowSeconds() - plan.clockStart;
        report.windowPixels = windowPixels;
        if (sums) report.meanRelativeError = sums->MeanRelativeError();
        // Adaptive sampling: a pixel stops once judged under the target (from its own passes
        // only: the decision is the same whatever the thread count).
        if (adaptive && sums && result.passes >= kNoiseMinPasses)
            sums->ForWindow([&](size_t p) {
                if (active[p] && sums->RelativeError(p) < plan.noiseTarget) active[p] = 0;
            });
        if (adaptive && sums)
            sums->ForWindow([&](size_t p) { report.stoppedPixels += !active[p]; });
        result.last = report;
        if (passDone) passDone(report);

        if (result.passes >= plan.maxPasses) break;
        if (adaptive && report.stoppedPixels == windowPixels) {
            result.stop = PassStop::kNoise;
            break;
        }
        // Another pass as long as the last (the latest is the best guess under --noise, where
        // passes shrink) must fit in what is left of the budget.
        if (plan.timeBudget > 0 && report.elapsed + report.seconds > plan.timeBudget) {
            result.stop = PassStop::kTime;
            break;
        }
    }
    if (sums) sums->Write(&result.image);
    result.pixelPasses.assign(size_t(w) * h, 0.0f);
    double passSum = 0;
    for (int y = window[1]; y < window[3]; ++y)
        for (int x = window[0]; x < window[2]; ++x) {
            const size_t p = size_t(y) * w + x;
            result.pixelPasses[p] = float(sums ? sums->Count(p) : uint32_t(result.passes));
            passSum += result.pixelPasses[p];
        }
    result.meanPixelPasses = windowPixels ? passSum / double(windowPixels) : 0;
    return result;
}

}  // namespace mg
