#pragma once
// Writer knobs that are not part of the public interface: mg-layer-query-bench uses them to
// measure cell-size and load-factor choices against the same reader.
#include <string>
#include <vector>

#include "formats/layer/layer_file.h"

namespace mg::layer_detail {

// WriteLayerFile with the cell edge = cellSizeFactor × radius and cell-table load <= maxLoad
// (clamped to [0.01, 0.5]). Any such file is a valid v1 file: readers use the header's grid.
uint64_t WriteLayerFileWithGrid(const std::string &path, LayerHeader header,
                                std::vector<LayerEstimate> estimates, float cellSizeFactor,
                                double maxLoad);

}  // namespace mg::layer_detail
