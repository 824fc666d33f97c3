// fmloc localize --map-connections (parse_map_connections): any bytes either give connections, each
// of four non-empty fields on a line after the header's, or one fmloc::Error.
#include <string>

#include "filter/map_connections.hpp"
#include "fuzz_support.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text = fmloc::fuzz::as_text(data, size);
  return fmloc::fuzz::run([&] {
    int line = 1;
    for (const fmloc::MapConnection& c : fmloc::parse_map_connections(text, "connections.csv")) {
      FUZZ_CHECK(!c.map_a.empty() && !c.frame_a.empty() && !c.map_b.empty() && !c.frame_b.empty());
      FUZZ_CHECK(c.line > line);
      line = c.line;
    }
  });
}
