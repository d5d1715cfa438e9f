#include "stages/core/json_reader.h"

#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace mg {

namespace {

class JsonParser {
   public:
    explicit JsonParser(const std::string &text) : s_(text) {}
    JsonValue Parse() {
        JsonValue v = Value();
        Space();
        if (i_ != s_.size()) Fail("trailing characters");
        return v;
    }

   private:
    [[noreturn]] void Fail(const std::string &what) const {
        throw std::runtime_error("JSON: " + what + " at byte " + std::to_string(i_));
    }
    void Space() {
        while (i_ < s_.size() && std::strchr(" \t\r\n", s_[i_])) ++i_;
    }
    bool Eat(char c) {
        Space();
        if (i_ < s_.size() && s_[i_] == c) return ++i_, true;
        return false;
    }
    void Expect(char c) {
        if (!Eat(c)) Fail(std::string("expected '") + c + "'");
    }
    bool Word(const char *w) {
        size_t n = std::strlen(w);
        if (s_.compare(i_, n, w) != 0) return false;
        i_ += n;
        return true;
    }
    std::string Str() {
        Expect('"');
        std::string out;
        while (i_ < s_.size() && s_[i_] != '"') {
            char c = s_[i_++];
            if (c != '\\') {
                out += c;
                continue;
            }
            if (i_ >= s_.size()) Fail("unterminated escape");
            char e = s_[i_++];
            switch (e) {
                case 'n':
                    out += '\n';
                    break;
                case 't':
                    out += '\t';
                    break;
                case 'r':
                    out += '\r';
                    break;
                case 'b':
                    out += '\b';
                    break;
                case 'f':
                    out += '\f';
                    break;
                case 'u': {
                    if (i_ + 4 > s_.size()) Fail("short \\u escape");
                    unsigned code = unsigned(std::stoul(s_.substr(i_, 4), nullptr, 16));
                    i_ += 4;
                    out += code < 0x80 ? char(code) : '?';  // stats files hold ASCII
                    break;
                }
                default:
                    out += e;
            }
        }
        if (i_ >= s_.size()) Fail("unterminated string");
        ++i_;
        return out;
    }
    JsonValue Value() {
        Space();
        if (i_ >= s_.size()) Fail("unexpected end");
        JsonValue v;
        char c = s_[i_];
        if (c == '{') {
            ++i_;
            v.kind = JsonValue::kObject;
            if (Eat('}')) return v;
            do {
                Space();
                std::string key = Str();
                Expect(':');
                v.object.emplace_back(key, Value());
            } while (Eat(','));
            Expect('}');
        } else if (c == '[') {
            ++i_;
            v.kind = JsonValue::kArray;
            if (Eat(']')) return v;
            do v.array.push_back(Value());
            while (Eat(','));
            Expect(']');
        } else if (c == '"') {
            v.kind = JsonValue::kString;
            v.string = Str();
        } else if (Word("true")) {
            v.kind = JsonValue::kBool;
            v.boolean = true;
        } else if (Word("false")) {
            v.kind = JsonValue::kBool;
        } else if (Word("null")) {
            v.kind = JsonValue::kNull;
        } else {
            const char *begin = s_.c_str() + i_;
            char *end = nullptr;
            v.number = std::strtod(begin, &end);
            if (end == begin) Fail("bad value");
            v.kind = JsonValue::kNumber;
            i_ += size_t(end - begin);
        }
        return v;
    }
    const std::string &s_;
    size_t i_ = 0;
};

}  // namespace

const JsonValue *JsonValue::Find(const std::string &path) const {
    const JsonValue *v = this;
    size_t start = 0;
    while (v && start <= path.size()) {
        size_t dot = path.find('.', start);
        std::string key =
            path.substr(start, dot == std::string::npos ? std::string::npos : dot - start);
        const JsonValue *next = nullptr;
        if (v->kind == kObject)
            for (const auto &kv : v->object)
                if (kv.first == key) next = &kv.second;
        v = next;
        if (dot == std::string::npos) break;
        start = dot + 1;
    }
    return v;
}

double JsonValue::Number(const std::string &path) const {
    const JsonValue *v = Find(path);
    if (!v) throw std::runtime_error("stats: no field '" + path + "'");
    if (v->kind == kNull) return NAN;
    if (v->kind != kNumber) throw std::runtime_error("stats: '" + path + "' is not a number");
    return v->number;
}

std::string JsonValue::String(const std::string &path) const {
    const JsonValue *v = Find(path);
    if (!v || v->kind != kString) throw std::runtime_error("stats: no string field '" + path + "'");
    return v->string;
}

JsonValue ParseJson(const std::string &text) { return JsonParser(text).Parse(); }

JsonValue ReadJsonFile(const std::string &path) {
    try {
        std::ifstream in(path, std::ios::binary);
        if (!in) throw std::runtime_error("cannot open");
        std::stringstream ss;
        ss << in.rdbuf();
        return ParseJson(ss.str());
    } catch (const std::runtime_error &e) {
        throw std::runtime_error(path + ": " + e.what());
    }
}

}  // namespace mg
