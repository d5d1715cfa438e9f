#include "formats/layer/layer_chain.h"

#include <dirent.h>
#include <sys/stat.h>

#include <algorithm>
#include <map>

#include "formats/common/format_error.h"
#include "formats/layer/layer_file.h"

namespace mg {

bool IsDirectory(const std::string &path) {
    struct stat st {};
    return path != "-" && stat(path.c_str(), &st) == 0 && S_ISDIR(st.st_mode);
}

std::vector<std::string> LayerChainFiles(const std::string &dir) {
    DIR *d = opendir(dir.c_str());
    if (!d) throw FormatError(dir, FormatError::kNoOffset, "cannot open the directory");
    std::vector<std::string> names;
    for (dirent *e; (e = readdir(d)) != nullptr;) {
        const std::string name = e->d_name;
        const std::string ext = ".mglayer";
        if (name.size() > ext.size() && name.compare(name.size() - ext.size(), ext.size(), ext) == 0 &&
            name.find(".tmp.") == std::string::npos)
            names.push_back(name);
    }
    closedir(d);
    std::sort(names.begin(), names.end());  // deterministic messages
    if (names.empty()) throw FormatError(dir, FormatError::kNoOffset, "holds no .mglayer file");
    const std::string prefix = dir.back() == '/' ? dir : dir + "/";
    std::map<uint32_t, std::string> byLevel;
    for (const std::string &name : names) {
        const std::string path = prefix + name;
        const uint32_t level = IrradianceLayer(path).header().level;
        auto [it, fresh] = byLevel.emplace(level, path);
        if (!fresh)
            throw FormatError(dir, FormatError::kNoOffset,
                              "two files of level " + std::to_string(level) + ": " + it->second +
                                  " and " + path + " (one chain per directory)");
    }
    std::vector<std::string> chain;
    for (const auto &[level, path] : byLevel) {
        if (level != chain.size())
            throw FormatError(dir, FormatError::kNoOffset,
                              "level " + std::to_string(chain.size()) + " is missing (the next is " +
                                  path + ", level " + std::to_string(level) + ")");
        chain.push_back(path);
    }
    return chain;
}

}  // namespace mg
