// fmloc serve's parsing of request text that needs no options table (request.hpp): parameter
// values, percent-encoded segments, seq, a search's text. Kept apart so that the fuzz build, which has no tables,
// links it alone.
#include <fmt/format.h>

#include <algorithm>
#include <charconv>

#include "fmloc/core.hpp"
#include "serve/request.hpp"

namespace fmloc::serve {

OptionValue value_of_text(OptionType type, const std::string& text) {
  switch (type) {
    case OptionType::Integer: {
      std::int64_t n = 0;
      const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), n);
      if (ec != std::errc() || end != text.data() + text.size()) throw BadRequest("must be an integer");
      return n;
    }
    case OptionType::Number: {
      // from_chars for double: no locale, no leading '+' or spaces, whole text.
      double x = 0;
      const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), x);
      if (ec != std::errc() || end != text.data() + text.size()) throw BadRequest("must be a number");
      return x;
    }
    case OptionType::Flag:
      if (text == "true") return true;
      if (text == "false") return false;
      throw BadRequest("must be true or false");
    default: return text;
  }
}

std::optional<std::string> percent_decode(std::string_view segment) {
  std::string out;
  for (std::size_t i = 0; i < segment.size(); ++i) {
    char c = segment[i];
    if (c == '%') {
      unsigned byte = 0;
      if (i + 2 >= segment.size()) return std::nullopt;
      const auto [end, ec] = std::from_chars(segment.data() + i + 1, segment.data() + i + 3, byte, 16);
      if (ec != std::errc() || end != segment.data() + i + 3) return std::nullopt;
      c = static_cast<char>(byte);
      i += 2;
    }
    if (c == '\0') return std::nullopt;
    out += c;
  }
  return out;
}

std::uint64_t parse_seq(std::string_view text) {
  std::uint64_t seq = 0;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), seq);
  if (text.empty() || text.size() > 18 || ec != std::errc() || end != text.data() + text.size() ||
      !std::ranges::all_of(text, [](char c) { return c >= '0' && c <= '9'; }))
    throw BadRequest(fmt::format("parameter seq: must be a number of at most 18 digits, not '{}'", printable(text)));
  return seq;
}

std::string search_text(std::string_view q) {
  if (q.size() > kMaxSearchText)
    throw BadRequest(fmt::format("parameter q: at most {} bytes, not {}", kMaxSearchText, q.size()));
  if (std::ranges::any_of(q, [](char c) { return static_cast<unsigned char>(c) < 0x20 || c == 0x7f; }))
    throw BadRequest(fmt::format("parameter q: a control character in '{}'", printable(q)));
  if (q.find_first_not_of(' ') == std::string_view::npos) throw BadRequest("parameter q: empty; what is searched for?");
  return std::string(q);
}

}  // namespace fmloc::serve
