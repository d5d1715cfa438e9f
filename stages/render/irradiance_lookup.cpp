#include "stages/render/irradiance_lookup.h"

namespace mg {

const char *GatherModeName(GatherMode mode) {
    switch (mode) {
        case GatherMode::kFootprint:
            return "footprint";
        case GatherMode::kAtlas:
            return "atlas";
        case GatherMode::kNearest:
            return "nearest";
        case GatherMode::kPhotons:
            return "photons";
        case GatherMode::kPath:
            return "path";
        case GatherMode::kRaysOnly:
            return "rays-only";
    }
    return "?";
}

bool ParseGatherMode(const std::string &name, GatherMode *out) {
    for (GatherMode m : {GatherMode::kFootprint, GatherMode::kAtlas, GatherMode::kNearest,
                         GatherMode::kPhotons, GatherMode::kPath, GatherMode::kRaysOnly})
        if (name == GatherModeName(m)) {
            *out = m;
            return true;
        }
    return false;
}

const LayerEstimate *NearestFacing(const LayerStack &layers, int first, const GatherHit &hit,
                                   float normalThreshold, bool related) {
    auto accept = [&](const LayerEstimate &e) {
        return Dot(hit.direction, DecodeOct16Unnormalized(e.normal)) < 0 &&
               (!related || RelatedOct16(e.normal, hit.n, normalThreshold));
    };
    const int count = int(layers.size());
    // Finer layers first (more local), then coarser ones.
    for (int step = 0; step < count; ++step) {
        int k = step <= first ? first - step : step;
        if (k >= count) break;
        const IrradianceLayer &layer = layers[k];
        int64_t i = layer.Nearest(hit.p, 2 * layers.radii()[k], accept);
        if (i >= 0) return &layer[uint64_t(i)];
    }
    return nullptr;
}

namespace {

Rgb FromEstimate(const LayerEstimate *e) { return e ? e->Irradiance() : Rgb(0, 0, 0); }

// Nearest related estimate of one layer (layer 0 for `nearest`, the closest layer for
// `atlas`), falling back along the chain.
class NearestLookup : public IrradianceLookup {
   public:
    NearestLookup(const LayerStack &layers, const LookupOptions &o, bool atlas)
        : layers_(layers), options_(o), atlas_(atlas) {}

    Rgb Irradiance(const GatherHit &hit, LookupCounters *c) const override {
        if (layers_.size() == 0) {
            ++c->lookups;
            ++c->empty;
            return Rgb(0, 0, 0);
        }
        int layer = 0;
        if (atlas_) {
            Footprint fp =
                GatherRayFootprint(options_.formula, options_.gatherSamples, hit.direction,
                                   hit.cosTheta, hit.t, hit.n, options_.maxFootprint);
            layer = ClosestLayer(fp.radius);
        }
        ++c->lookups;
        const IrradianceLayer &l = layers_[layer];
        auto related = [&](const LayerEstimate &e) {
            return RelatedOct16(e.normal, hit.n, options_.normalThreshold) &&
                   Dot(hit.direction, DecodeOct16Unnormalized(e.normal)) < 0;
        };
        int64_t i = l.Nearest(hit.p, 2 * layers_.radii()[layer], related);
        if (i >= 0) {
            ++c->estimatesAveraged;
            c->layerSum += layer;
            return l[uint64_t(i)].Irradiance();
        }
        ++c->fallbacks;
        const LayerEstimate *e =
            NearestFacing(layers_, layer, hit, options_.normalThreshold, false);
        if (!e)
            ++c->empty;
        else
            ++c->estimatesAveraged;
        return FromEstimate(e);
    }

   private:
    // The layer whose radius is closest to R in log scale (Christensen's atlas rule).
    int ClosestLayer(float R) const {
        const auto &r = layers_.radii();
        int best = 0;
        for (int k = 1; k < int(r.size()); ++k)
            if (std::fabs(std::log(R / r[k])) < std::fabs(std::log(R / r[best]))) best = k;
        return best;
    }
    const LayerStack &layers_;
    LookupOptions options_;
    bool atlas_;
};

// The paper's lookup: the mean of the estimates inside the footprint ellipse, in the layer
// one finer than the one closest to the footprint.
class FootprintLookup : public IrradianceLookup {
   public:
    FootprintLookup(const LayerStack &layers, const LookupOptions &o)
        : layers_(layers), options_(o) {}

    Rgb Irradiance(const GatherHit &hit, LookupCounters *c) const override {
        ++c->lookups;
        Footprint fp = GatherRayFootprint(options_.formula, options_.gatherSamples, hit.direction,
                                          hit.cosTheta, hit.t, hit.n, options_.maxFootprint);
        LayerChoice choice = ChooseLayer(fp.radius, layers_.radii());
        if (choice.nearestOnly) {
            ++c->nearestOnly;
            const LayerEstimate *e = NearestFacing(layers_, 0, hit, options_.normalThreshold, true);
            if (!e) {
                ++c->fallbacks;
                e = NearestFacing(layers_, 0, hit, options_.normalThreshold, false);
            }
            if (!e)
                ++c->empty;
            else
                ++c->estimatesAveraged;
            return FromEstimate(e);
        }
        const IrradianceLayer &layer = layers_[choice.layer];
        FootprintEllipse ellipse(fp);
        Vec3d sum;
        uint64_t count = 0;
        layer.ForEachWithin(hit.p, fp.radius, [&](const LayerEstimate &e, uint64_t) {
            Vec3 d = e.Position() - hit.p;
            if (!ellipse.Contains(d)) return;
            // Faces away from the ray? The sign needs no normalised normal.
            if (Dot(hit.direction, DecodeOct16Unnormalized(e.normal)) >= 0) return;
            sum += Vec3d(e.Irradiance());
            ++count;
        });
        c->layerSum += choice.layer;
        if (count > 0) {
            c->estimatesAveraged += count;
            return Rgb(sum / double(count));
        }
        ++c->fallbacks;
        const LayerEstimate *e =
            NearestFacing(layers_, choice.layer, hit, options_.normalThreshold, false);
        if (!e)
            ++c->empty;
        else
            ++c->estimatesAveraged;
        return FromEstimate(e);
    }

   private:
    const LayerStack &layers_;
    LookupOptions options_;
};

class PhotonLookup : public IrradianceLookup {
   public:
    PhotonLookup(const PhotonKnn &photons, const LookupOptions &o)
        : photons_(photons), options_(o) {}
    Rgb Irradiance(const GatherHit &hit, LookupCounters *c) const override {
        ++c->lookups;
        PhotonKnn::Result r = photons_.Estimate(hit.p, hit.n, options_.knn, options_.knnRadius);
        c->estimatesAveraged += uint64_t(r.found);
        if (r.found == 0) ++c->empty;
        return r.irradiance;
    }

   private:
    const PhotonKnn &photons_;
    LookupOptions options_;
};

// Casts the same rays and does no lookup: the pure ray-casting cost, for benchmarks.
class RaysOnlyLookup : public IrradianceLookup {
   public:
    Rgb Irradiance(const GatherHit &, LookupCounters *c) const override {
        ++c->lookups;
        return Rgb(0, 0, 0);
    }
};

}  // namespace

std::unique_ptr<IrradianceLookup> MakeLookup(GatherMode mode, const LookupOptions &options,
                                             const LayerStack *layers, const PhotonKnn *photons) {
    switch (mode) {
        case GatherMode::kFootprint:
            return std::make_unique<FootprintLookup>(*layers, options);
        case GatherMode::kAtlas:
            return std::make_unique<NearestLookup>(*layers, options, true);
        case GatherMode::kNearest:
            return std::make_unique<NearestLookup>(*layers, options, false);
        case GatherMode::kPhotons:
            return std::make_unique<PhotonLookup>(*photons, options);
        case GatherMode::kRaysOnly:
            return std::make_unique<RaysOnlyLookup>();
        case GatherMode::kPath:
            return nullptr;
    }
    return nullptr;
}

}  // namespace mg
