// A stored transition graph (filter/transition_bytes.cpp), as a map keeps it: bytes that parse are
// a graph whose rows sum to 1, with every transition's state in range, and serialize back to the
// same bytes.
#include <cmath>

#include "filter/transitions.hpp"
#include "fuzz_support.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace fmloc;
  const std::span<const std::byte> bytes(reinterpret_cast<const std::byte*>(data), size);
  return fuzz::run([&] {
    const TransitionGraph graph = TransitionGraph::of_bytes(bytes, "input");
    const std::vector<std::byte> back = graph.bytes();
    FUZZ_CHECK(std::equal(back.begin(), back.end(), bytes.begin(), bytes.end()));
    for (int i = 0; i < graph.size(); ++i) {
      double sum = 0;
      for (const Transition& t : graph.from(i)) {
        FUZZ_CHECK(t.state >= 0 && t.state < graph.size());
        sum += t.probability;
      }
      FUZZ_CHECK(std::abs(sum - 1) < 1e-6);
    }
  });
}
