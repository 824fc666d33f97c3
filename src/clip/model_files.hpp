#pragma once
// Which files of a model folder fmloc reads: the weight layout, and the tokenizer (the folder's
// vocab.json + merges.txt, else the BPE file fmloc ships, as OpenCLIP folders often have none).
#include <filesystem>

#include "clip/tokenizer.hpp"
#include "fmloc/clip.hpp"

namespace fmloc {

// Resolves Auto to the layout whose files are present; throws naming what is missing.
ClipModelInfo locate_model_files(const std::filesystem::path& dir, WeightLayout layout);

// Loads the folder's tokenizer and records where it came from in info.tokenizer_source.
Tokenizer load_model_tokenizer(const std::filesystem::path& dir, std::string& source);

}  // namespace fmloc
