#pragma once
// Text from files and servers on its way out: into CSV and JSON, which must be valid UTF-8, and to
// a terminal, where control characters (escape sequences) must not act.
#include <cstdint>
#include <string>
#include <string_view>

#include "fmloc/core.hpp"

namespace fmloc {

// The text with every invalid UTF-8 sequence replaced by U+FFFD.
std::string valid_utf8(std::string_view text);


// A command the user may copy from a message: the printable text, single-quoted for a POSIX
// shell unless it is made of characters that need no quotes (paths of letters, digits, /._-).
std::string shell_word(std::string_view text);

// The text without the leading and trailing characters of `space` (by default the ASCII
// whitespace of C's isspace and Python's str.strip()).
inline constexpr std::string_view kAsciiWhitespace = " \t\n\v\f\r";
std::string_view trimmed(std::string_view text, std::string_view space = kAsciiWhitespace);

// "16 MiB" for a multiple of a MiB, else "N bytes": caps as messages name them.
std::string byte_count_text(std::uint64_t bytes);

}  // namespace fmloc
