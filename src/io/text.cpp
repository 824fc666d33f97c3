#include "io/text.hpp"

#include <fmt/format.h>

#include <cstdint>

namespace fmloc {
namespace {

constexpr std::string_view kReplacement = "\xEF\xBF\xBD";  // U+FFFD

// The length of the valid UTF-8 sequence at text[i], or 0 (RFC 3629: no overlong forms, no
// surrogates, nothing past U+10FFFF). code is set to its code point.
std::size_t sequence_at(std::string_view text, std::size_t i, char32_t& code) {
  const auto byte = [&](std::size_t k) { return static_cast<std::uint8_t>(text[i + k]); };
  const std::uint8_t b = byte(0);
  std::size_t length;
  if (b < 0x80) {
    code = b;
    return 1;
  }
  if (b >= 0xC2 && b <= 0xDF) length = 2, code = b & 0x1F;
  else if (b >= 0xE0 && b <= 0xEF) length = 3, code = b & 0x0F;
  else if (b >= 0xF0 && b <= 0xF4) length = 4, code = b & 0x07;
  else return 0;
  if (i + length > text.size()) return 0;
  for (std::size_t k = 1; k < length; ++k) {
    if ((byte(k) & 0xC0) != 0x80) return 0;
    code = (code << 6) | (byte(k) & 0x3F);
  }
  const char32_t smallest = length == 2 ? 0x80 : length == 3 ? 0x800 : 0x10000;
  if (code < smallest || code > 0x10FFFF || (code >= 0xD800 && code <= 0xDFFF)) return 0;
  return length;
}

template <typename Append>
std::string transform(std::string_view text, Append append) {
  std::string out;
  out.reserve(text.size());
  for (std::size_t i = 0; i < text.size();) {
    char32_t code = 0;
    const std::size_t length = sequence_at(text, i, code);
    if (length == 0) {
      out += kReplacement;
      ++i;
    } else {
      append(out, text.substr(i, length), code);
      i += length;
    }
  }
  return out;
}

}  // namespace

std::string_view trimmed(std::string_view text, std::string_view space) {
  const std::size_t begin = text.find_first_not_of(space);
  if (begin == std::string_view::npos) return {};
  return text.substr(begin, text.find_last_not_of(space) - begin + 1);
}

std::string valid_utf8(std::string_view text) {
  return transform(text, [](std::string& out, std::string_view bytes, char32_t) { out += bytes; });
}

std::string printable(std::string_view text) {
  return transform(text, [](std::string& out, std::string_view bytes, char32_t code) {
    if (code < 0x20 || code == 0x7F || (code >= 0x80 && code < 0xA0))
      out += fmt::format("\\x{:02x}", static_cast<unsigned>(code));
    else
      out += bytes;
  });
}

std::string byte_count_text(std::uint64_t bytes) {
  constexpr std::uint64_t kMiB = std::uint64_t{1} << 20;
  if (bytes >= kMiB && bytes % kMiB == 0) return fmt::format("{} MiB", bytes / kMiB);
  return fmt::format("{} bytes", bytes);
}

std::string shell_word(std::string_view text) {
  const std::string word = printable(text);
  constexpr std::string_view kPlain = "abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_-+=.,/:@%";
  if (!word.empty() && word.find_first_not_of(kPlain) == std::string::npos) return word;
  std::string quoted = "'";
  for (const char c : word) quoted += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return quoted + "'";
}

}  // namespace fmloc
