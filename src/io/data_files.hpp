#pragma once
// Files fmloc ships under data/ (CLIP's BPE vocabulary, label lists), found at run time.
#include <filesystem>
#include <string>

namespace fmloc {

// Looks in $FMLOC_DATA_DIR, then <prefix>/share/fmloc next to the installed executable, then data/
// beside the shared object fmloc is part of (the Python package), then the installed data folder,
// then the source tree's data/ (for builds that were never installed). Throws fmloc::Error when absent.
std::filesystem::path find_data_file(const std::string& name);

}  // namespace fmloc
