#pragma once
// Text from files and servers on its way to a terminal: the one escaping function of fmloc. Every
// room, label, image name, model name or error message the command line prints from a map, a
// sequence, a label file or a server goes through it, so that no escape sequence acts on the
// user's terminal and no line break forges a line of output.
#include <string>
#include <string_view>

#include "fmloc/export.hpp"

namespace fmloc {

// The text with control characters written as \xNN: C0 (newlines too, \x0a), DEL, and C1 (so the
// ESC of a terminal escape sequence, and its 8-bit form U+009B), and invalid UTF-8 replaced by
// U+FFFD. Valid UTF-8 text without control characters comes back unchanged; the result is
// printable's own fixed point (a backslash is left as it is).
FMLOC_API std::string printable(std::string_view text);

}  // namespace fmloc
