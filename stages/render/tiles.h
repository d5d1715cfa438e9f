#pragma once
// Rendering by tiles (mg-render --tile I/N) and joining the tiles' EXRs into the image an
// untiled render writes, byte for byte (mg-render --assemble). The tiling is fixed: tile i of n
// is the band of rows [floor(H i / n), floor(H (i+1) / n)) across the whole width (the renderer
// is parallel over rows). A tile is a full-size EXR, black outside its band, with the
// attributes of the untiled render except mipgather.crop (its band) and mipgather.tile ("i/n").
#include <cstdint>
#include <string>
#include <vector>

#include "formats/image/image.h"

namespace mg {

constexpr char kTileAttribute[] = "mipgather.tile";
constexpr char kCropAttribute[] = "mipgather.crop";

struct TileWindow {
    int x0 = 0, y0 = 0, x1 = 0, y1 = 0;  // x1, y1 exclusive
};

// Tile `index` of `count` of a width x height image (count <= height: no tile is empty).
TileWindow TileOf(int width, int height, uint32_t index, uint32_t count);
// "x0,y0,x1,y1", as --crop takes it.
std::string CropText(const TileWindow &window);

// Reads the tiles (any order) and joins them. Refuses, with FormatError(path, ...): a file that
// is no tile, tiles of different counts, sizes, channels or attributes (renders of other
// inputs or options), a tile whose crop is not its band of the fixed tiling, one given twice
// (overlap), one missing. The result is what the untiled render holds: crop "none", no tile
// attribute, every pixel from the tile whose band holds it.
Image AssembleTiles(const std::vector<std::string> &paths);

}  // namespace mg
