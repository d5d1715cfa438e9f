#include "stages/run/resume.h"

#include <sys/stat.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <stdexcept>

#include "formats/common/atomic_file.h"
#include "formats/common/content_hash.h"
#include "formats/common/format_error.h"
#include "formats/layer/layer_file.h"
#include "formats/photons/photon_file.h"
#include "stages/core/json_reader.h"
#include "stages/core/stats.h"

namespace mg {

namespace {

constexpr int kStepLogVersion = 1;

std::vector<std::pair<std::string, uint64_t>> ReadHashes(const JsonValue *object) {
    std::vector<std::pair<std::string, uint64_t>> out;
    if (!object || object->kind != JsonValue::kObject) throw std::runtime_error("not an object");
    for (const auto &[key, value] : object->object) {
        if (value.kind != JsonValue::kString) throw std::runtime_error("hash is not a string");
        out.emplace_back(key, std::strtoull(value.string.c_str(), nullptr, 16));
    }
    return out;
}

std::string HashesText(const std::vector<std::pair<std::string, uint64_t>> &hashes) {
    std::string s = "{";
    for (size_t i = 0; i < hashes.size(); ++i)
        s += (i ? ", " : "") + JsonQuote(hashes[i].first) + ": " + JsonQuote(HashToHex(hashes[i].second));
    return s + "}";
}

}  // namespace

StepLog::StepLog(std::string path, bool forget) : path_(std::move(path)) {
    struct stat st {};
    if (forget || stat(path_.c_str(), &st) != 0) return;
    try {
        const JsonValue root = ReadJsonFile(path_);
        if (root.Number("version") != kStepLogVersion) return;
        const JsonValue *steps = root.Find("steps");
        if (!steps || steps->kind != JsonValue::kArray) return;
        for (const JsonValue &s : steps->array) {
            StepRecord r;
            r.name = s.String("name");
            const JsonValue *options = s.Find("options");
            if (!options || options->kind != JsonValue::kArray) throw std::runtime_error("options");
            for (const JsonValue &o : options->array) r.options.push_back(o.string);
            r.inputs = ReadHashes(s.Find("inputs"));
            r.outputs = ReadHashes(s.Find("outputs"));
            steps_.push_back(std::move(r));
        }
    } catch (const std::exception &) {
        steps_.clear();  // a damaged record: start again
    }
}

const StepRecord *StepLog::Match(const StepRecord &want, std::string *why) const {
    why->clear();
    for (const StepRecord &r : steps_) {
        if (r.name != want.name) continue;
        if (r.options != want.options) {
            *why = "options changed";
            return nullptr;
        }
        if (r.inputs != want.inputs) {
            *why = "its inputs changed";
            for (size_t i = 0; i < want.inputs.size() && i < r.inputs.size(); ++i)
                if (want.inputs[i] != r.inputs[i]) {
                    *why = want.inputs[i].first == "program"
                               ? "its executable changed (another build)"
                               : want.inputs[i].first + " changed";
                    break;
                }
            return nullptr;
        }
        return &r;
    }
    return nullptr;
}

void StepLog::Record(const StepRecord &step) {
    auto it = std::find_if(steps_.begin(), steps_.end(),
                           [&](const StepRecord &r) { return r.name == step.name; });
    if (it != steps_.end())
        *it = step;
    else
        steps_.push_back(step);
    std::string text = "{\n  \"version\": " + std::to_string(kStepLogVersion) + ",\n  \"steps\": [";
    for (size_t i = 0; i < steps_.size(); ++i) {
        const StepRecord &r = steps_[i];
        std::string options;
        for (size_t k = 0; k < r.options.size(); ++k)
            options += (k ? ", " : "") + JsonQuote(r.options[k]);
        text += std::string(i ? "," : "") + "\n    {\"name\": " + JsonQuote(r.name) +
                ",\n     \"options\": [" + options + "],\n     \"inputs\": " +
                HashesText(r.inputs) + ",\n     \"outputs\": " + HashesText(r.outputs) + "}";
    }
    text += "\n  ]\n}\n";
    AtomicOutputFile out(path_);
    out.Write(text.data(), text.size());
    out.Commit();
}

std::vector<std::string> RecordedOptions(const std::vector<std::string> &argv,
                                         const std::string &outDir, const std::string &scene) {
    std::vector<std::string> out;
    const std::string prefix = outDir + "/";
    for (size_t i = 1; i < argv.size(); ++i) {
        const std::string &a = argv[i];
        if (a == "--threads" || a == "--memory") {
            ++i;
            continue;
        }
        if (a == "--quiet") continue;
        if (a == scene)
            out.push_back("SCENE");
        else if (a.rfind(prefix, 0) == 0)
            out.push_back(a.substr(prefix.size()));
        else
            out.push_back(a);
    }
    return out;
}

uint64_t FileContentHash(const std::string &path, bool verify) {
    char magic[8] = {};
    if (FILE *f = std::fopen(path.c_str(), "rb")) {
        size_t n = std::fread(magic, 1, sizeof magic, f);
        std::fclose(f);
        if (n != sizeof magic) std::memset(magic, 0, sizeof magic);
    } else {
        throw FormatError(path, FormatError::kNoOffset, "missing");
    }
    if (std::memcmp(magic, kPhotonMagic, 8) == 0) {
        if (!verify) return PeekPhotonTrailer(path, nullptr).contentHash;
        PhotonReader reader(path);  // checks every chunk and the content hash
        std::vector<Photon> chunk;
        while (reader.NextChunk(&chunk)) {
        }
        return reader.trailer().contentHash;
    }
    if (std::memcmp(magic, kLayerMagic, 8) == 0) {
        IrradianceLayer layer(path);
        if (verify) layer.Verify();
        return layer.header().contentHash;
    }
    return HashFile(path);
}

std::string CheckOutputs(const StepRecord &record, const std::string &dir,
                         const std::vector<std::string> &mayBeMissing) {
    for (const auto &[name, hash] : record.outputs) {
        const std::string path = dir + "/" + name;
        struct stat st {};
        if (stat(path.c_str(), &st) != 0) {
            if (std::count(mayBeMissing.begin(), mayBeMissing.end(), name)) continue;
            return name + " is missing";
        }
        try {
            if (FileContentHash(path, true) != hash) return name + " changed since it was made";
        } catch (const std::exception &e) {
            return name + " does not verify (" + e.what() + ")";
        }
    }
    return "";
}

}  // namespace mg
