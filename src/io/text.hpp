#pragma once
// Text from files and servers on its way out: into CSV and JSON, which must be valid UTF-8, and to
// a terminal, where control characters (escape sequences) must not act.
#include <string>
#include <string_view>

namespace fmloc {

// The text with every invalid UTF-8 sequence replaced by U+FFFD.
std::string valid_utf8(std::string_view text);

// The text with control characters (C0, DEL, C1, and so the ESC of terminal escape sequences)
// written as \xNN, and invalid UTF-8 replaced: safe to print.
std::string printable(std::string_view text);

}  // namespace fmloc
