#include "fmloc/version.hpp"

namespace fmloc {

const char* version() { return FMLOC_VERSION_STRING; }

}  // namespace fmloc
