#pragma once
// A layer chain handed over as a directory (mg-render --layers DIR, mg-run --layers-from DIR):
// its *.mglayer files, ordered by the level their headers record, not by their names.
#include <string>
#include <vector>

namespace mg {

// True when `path` names a directory (not "-", not a file).
bool IsDirectory(const std::string &path);

// The *.mglayer files of `dir` (temporaries <name>.tmp.<pid> skipped), in level order 0..L-1.
// Throws FormatError naming the directory when it has none, and the files when two hold the
// same level or a level is missing. Whether they form one chain (parent hashes, scene hash)
// is the reader's check (stages/render/layer_stack.h).
std::vector<std::string> LayerChainFiles(const std::string &dir);

}  // namespace mg
