// The escaping function (fmloc::printable, include/fmloc/core.hpp): for any bytes, the result
// is valid UTF-8 without a control character (C0, DEL, C1), printable leaves it as it is, and text
// that is valid UTF-8 without control characters comes back unchanged.
#include <string>

#include "fmloc/core.hpp"
#include "fuzz_support.hpp"
#include "io/text.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text = fmloc::fuzz::as_text(data, size);
  return fmloc::fuzz::run([&] {
    const std::string out = fmloc::printable(text);
    FUZZ_CHECK(fmloc::valid_utf8(out) == out);
    for (std::size_t i = 0; i < out.size(); ++i) {
      const auto c = static_cast<unsigned char>(out[i]);
      FUZZ_CHECK(c >= 0x20 && c != 0x7F);
      // C1 controls are U+0080..U+009F: the bytes C2 80..C2 9F.
      if (c == 0xC2 && i + 1 < out.size()) FUZZ_CHECK(static_cast<unsigned char>(out[i + 1]) >= 0xA0);
    }
    FUZZ_CHECK(fmloc::printable(out) == out);
    if (fmloc::valid_utf8(text) == text && out.find('\\') == std::string::npos) FUZZ_CHECK(out == text);
  });
}
