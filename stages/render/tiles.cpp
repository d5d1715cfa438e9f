#include "stages/render/tiles.h"

#include <algorithm>
#include <cstdio>
#include <stdexcept>

#include "formats/common/format_error.h"

namespace mg {

TileWindow TileOf(int width, int height, uint32_t index, uint32_t count) {
    if (count == 0 || index >= count || int64_t(count) > height)
        throw std::invalid_argument("TileOf: tile " + std::to_string(index) + "/" +
                                    std::to_string(count) + " of " + std::to_string(height) +
                                    " rows");
    TileWindow w;
    w.x1 = width;
    w.y0 = int(int64_t(height) * index / count);
    w.y1 = int(int64_t(height) * (index + 1) / count);
    return w;
}

std::string CropText(const TileWindow &w) {
    return std::to_string(w.x0) + "," + std::to_string(w.y0) + "," + std::to_string(w.x1) + "," +
           std::to_string(w.y1);
}

namespace {

struct Tile {
    std::string path;
    Image image;
    uint32_t index = 0, count = 0;
};

[[noreturn]] void Refuse(const std::string &path, const std::string &what) {
    throw FormatError(path, FormatError::kNoOffset, what);
}

// The attributes that must agree between tiles: all but the tile's own two.
std::vector<std::pair<std::string, std::string>> SharedAttributes(const Image &image) {
    std::vector<std::pair<std::string, std::string>> out;
    for (const auto &a : image.stringAttributes)
        if (a.first != kTileAttribute && a.first != kCropAttribute) out.push_back(a);
    std::sort(out.begin(), out.end());
    return out;
}

}  // namespace

Image AssembleTiles(const std::vector<std::string> &paths) {
    if (paths.empty()) throw std::invalid_argument("AssembleTiles: no tiles");
    std::vector<Tile> tiles;
    for (const std::string &path : paths) {
        Tile t{path, ReadExr(path)};
        const std::string *tag = t.image.FindAttribute(kTileAttribute);
        unsigned long long i = 0, n = 0;
        int used = 0;
        if (!tag || std::sscanf(tag->c_str(), "%llu/%llu%n", &i, &n, &used) != 2 ||
            used != int(tag->size()) || n == 0 || i >= n)
            Refuse(path, "not a tile of mg-render --tile (no valid " + std::string(kTileAttribute) +
                             " attribute)");
        t.index = uint32_t(i);
        t.count = uint32_t(n);
        tiles.push_back(std::move(t));
    }
    const Tile &first = tiles[0];
    const auto shared = SharedAttributes(first.image);
    for (const Tile &t : tiles) {
        const std::string than = " than " + first.path;
        if (t.count != first.count)
            Refuse(t.path, "a tile of " + std::to_string(t.count) + ", not " +
                               std::to_string(first.count) + " tiles" + " like " + first.path);
        if (t.image.width != first.image.width || t.image.height != first.image.height)
            Refuse(t.path, "another image size" + than);
        if (t.image.channelNames != first.image.channelNames)
            Refuse(t.path, "other channels" + than);
        const auto mine = SharedAttributes(t.image);
        if (mine != shared) {
            std::string name = "the attributes";
            for (size_t k = 0; k < std::min(mine.size(), shared.size()); ++k)
                if (mine[k] != shared[k]) {
                    name = mine[k].first == shared[k].first ? mine[k].first : "the attribute set";
                    break;
                }
            Refuse(t.path, "rendered with another " + name + than + " (another input or option)");
        }
        const std::string band = CropText(TileOf(t.image.width, t.image.height, t.index, t.count));
        const std::string *crop = t.image.FindAttribute(kCropAttribute);
        if (!crop || *crop != band)
            Refuse(t.path, "tile " + std::to_string(t.index) + "/" + std::to_string(t.count) +
                               " has crop " + (crop ? *crop : std::string("none")) +
                               ", not its band " + band);
    }
    std::sort(tiles.begin(), tiles.end(),
              [](const Tile &a, const Tile &b) { return a.index < b.index; });
    for (size_t k = 1; k < tiles.size(); ++k)
        if (tiles[k].index == tiles[k - 1].index)
            Refuse(tiles[k].path, "tile " + std::to_string(tiles[k].index) + "/" +
                                      std::to_string(first.count) + " is given twice (also " +
                                      tiles[k - 1].path + "): tiles overlap");
    for (uint32_t i = 0; i < tiles[0].count; ++i)
        if (i >= tiles.size() || tiles[i].index != i)
            Refuse(tiles[0].path, "tile " + std::to_string(i) + "/" +
                                      std::to_string(tiles[0].count) + " is missing");

    Image out = tiles[0].image;
    const size_t width = size_t(out.width);
    for (const Tile &t : tiles) {
        const TileWindow w = TileOf(out.width, out.height, t.index, t.count);
        for (size_t c = 0; c < out.channels.size(); ++c)
            std::copy(t.image.channels[c].begin() + size_t(w.y0) * width,
                      t.image.channels[c].begin() + size_t(w.y1) * width,
                      out.channels[c].begin() + size_t(w.y0) * width);
    }
    auto &attrs = out.stringAttributes;
    attrs.erase(std::remove_if(attrs.begin(), attrs.end(),
                               [](const auto &a) { return a.first == kTileAttribute; }),
                attrs.end());
    out.SetAttribute(kCropAttribute, "none");
    return out;
}

}  // namespace mg
