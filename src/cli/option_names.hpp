#pragma once
// The library names options as the API spells them (LocalizerOptions::top_k); the command line
// says --top-k instead.
#include <string>

namespace fmloc::cli {

// The message with every API option name the command line has a flag for replaced by the flag.
std::string with_flag_names(std::string message);

}  // namespace fmloc::cli
