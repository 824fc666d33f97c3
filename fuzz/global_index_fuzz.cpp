// A map's stored global index (src/index/ivf_index.hpp, fmloc map index): the bytes the map
// holds under its derived key, parsed for the vectors of the map they claim (their header's dim
// and count, when small) and for a map of 3 vectors of 2 dimensions. What parses must serialize
// back to the same bytes.
#include <cstring>
#include <vector>

#include "fuzz_support.hpp"
#include "index/ivf_index.hpp"

namespace {

using namespace fmloc;

void parse_as(std::span<const std::byte> bytes, std::int64_t count, int dim) {
  fuzz::run([&] {
    const IvfIndex index = IvfIndex::parse(bytes, count, dim, IndexMetric::InnerProduct, "fuzz.fmloc");
    const std::vector<std::byte> again = index.serialize();
    FUZZ_CHECK(again.size() == bytes.size() && std::memcmp(again.data(), bytes.data(), bytes.size()) == 0);
  });
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::span<const std::byte> bytes(reinterpret_cast<const std::byte*>(data), size);
  parse_as(bytes, 3, 2);
  if (size >= 32) {
    std::uint32_t dim;
    std::uint64_t count;
    std::memcpy(&dim, data + 16, sizeof dim);
    std::memcpy(&count, data + 24, sizeof count);
    if (dim >= 1 && dim <= 4096 && count >= 1 && count <= 1 << 16) parse_as(bytes, static_cast<std::int64_t>(count), static_cast<int>(dim));
  }
  return 0;
}
