// fmloc serve's own parsing of request text (src/serve/request_text.cpp). The first byte picks
// what the rest is:
//   p  a percent-encoded path segment: decoded, it has no NUL, and encoding it back decodes the same
//   s  a frame's seq: refused, or at most 18 digits whose value prints back as the text (no '+')
//   v  a query parameter's value, the next byte picking the type (integer, number, flag, text):
//      refused, or a value of that type (an integer's text only digits and a sign)
//   q  a search's text: refused, or the same text, of 1 to kMaxSearchText bytes, not only spaces,
//      with no control character
// (another first byte picks by its value modulo 4). Refusals are BadRequest, an fmloc::Error. The
// options tables that apply the values (request.cpp) are not in the fuzz build.
#include <fmt/format.h>

#include <string>

#include "fuzz_support.hpp"
#include "serve/request.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  const char kind = std::string_view("psvq").find(static_cast<char>(data[0])) != std::string_view::npos
                        ? static_cast<char>(data[0])
                        : "psvq"[data[0] % 4];
  std::string_view text = fmloc::fuzz::as_text(data + 1, size - 1);
  return fmloc::fuzz::run([&] {
    using namespace fmloc;
    using namespace fmloc::serve;
    switch (kind) {
      case 'p':
        if (const auto decoded = percent_decode(text)) {
          FUZZ_CHECK(decoded->find('\0') == std::string::npos);
          std::string encoded;
          for (const char c : *decoded) encoded += fmt::format("%{:02X}", static_cast<unsigned char>(c));
          FUZZ_CHECK(percent_decode(encoded) == decoded);
        }
        break;
      case 's': {
        const std::uint64_t seq = parse_seq(text);
        FUZZ_CHECK(text.size() <= 18 && std::to_string(seq) == std::string(text).erase(0, std::min(text.find_first_not_of('0'), text.size() - 1)));
        break;
      }
      case 'q': {
        const std::string searched = search_text(text);
        FUZZ_CHECK(searched == text && !searched.empty() && searched.size() <= kMaxSearchText &&
                   searched.find_first_not_of(' ') != std::string::npos);
        for (const char c : searched) FUZZ_CHECK(static_cast<unsigned char>(c) >= 0x20 && c != 0x7f);
        break;
      }
      default: {
        if (text.empty()) return;
        constexpr OptionType kTypes[] = {OptionType::Integer, OptionType::Number, OptionType::Flag, OptionType::Text};
        const OptionType type = kTypes[static_cast<unsigned char>(text[0]) % 4];
        const std::string value(text.substr(1));
        const OptionValue v = value_of_text(type, value);
        if (type == OptionType::Integer) {
          FUZZ_CHECK(std::holds_alternative<std::int64_t>(v) && !value.empty() &&
                     value.find_first_not_of("-0123456789") == std::string::npos);
        } else if (type == OptionType::Number) {
          FUZZ_CHECK(std::holds_alternative<double>(v));
        } else if (type == OptionType::Flag) {
          FUZZ_CHECK(std::get<bool>(v) == (value == "true"));
        } else {
          FUZZ_CHECK(std::get<std::string>(v) == value);
        }
      }
    }
  });
}
