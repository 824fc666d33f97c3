#pragma once
// The options every command that loads a CLIP model shares.
#include <string>
#include <vector>

#include "cli/args.hpp"
#include "fmloc/clip.hpp"

namespace fmloc::cli {

// How the model is loaded and run, shared by every command that loads one.
constexpr const char* kModelTuningHelp = R"(  --layout NAME      auto (default), hf or open_clip: which weight file of the folder to load
  --threads N        compute threads (default: all cores)
  --batch-size N     images per forward pass (default 16)
  --max-pixels N     refuse images with more pixels (default 89478485, Pillow's limit)
)";
inline const std::string kModelOptionsHelp =
    std::string("  --model DIR        CLIP model folder (Hugging Face or OpenCLIP layout)\n") + kModelTuningHelp;

std::vector<OptionSpec> with_model_options(std::vector<OptionSpec> options);
ClipOptions clip_options(const Args& args);
ClipModel load_model(const Args& args);

// Prints help and returns true when --help was given.
bool print_help_if_asked(const Args& args, const char* help);

}  // namespace fmloc::cli
