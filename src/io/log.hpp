#pragma once
// The library's side of fmloc/core.hpp: a warning goes to the caller's callback, or nowhere.
#include <string_view>

#include "fmloc/core.hpp"

namespace fmloc {

void log_warning(std::string_view message);

}  // namespace fmloc
