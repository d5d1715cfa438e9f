#pragma once
// A small JSON reader for the stages' --stats files (JsonObject in stats.h writes them): mg-run
// reads each stage's peak from them, mg-bench its timings.
#include <string>
#include <utility>
#include <vector>

namespace mg {

struct JsonValue {
    enum Kind { kNull, kBool, kNumber, kString, kArray, kObject } kind = kNull;
    bool boolean = false;
    double number = 0;
    std::string string;
    std::vector<JsonValue> array;
    std::vector<std::pair<std::string, JsonValue>> object;

    // The member at a dotted path ("times.emit_s"), or nullptr.
    const JsonValue *Find(const std::string &dottedPath) const;
    // The number at a dotted path; NaN for null (the stages write non-finite numbers as null).
    // Throws std::runtime_error when the path is missing or not a number.
    double Number(const std::string &dottedPath) const;
    std::string String(const std::string &dottedPath) const;
};

// Throws std::runtime_error with the byte offset on malformed text.
JsonValue ParseJson(const std::string &text);
JsonValue ReadJsonFile(const std::string &path);

}  // namespace mg
