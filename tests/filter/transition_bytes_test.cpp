// TransitionGraph::bytes and of_bytes (filter/transition_bytes.cpp): the graph a map keeps comes
// back bit for bit, and bytes that are not such a graph are one clear error.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <functional>
#include <limits>

#include "filter/transitions.hpp"
#include "fmloc/core.hpp"

namespace fmloc {
namespace {

// Six references along a corridor of three rooms, so that the graph has room links.
TransitionGraph corridor() {
  std::vector<ReferencePlace> places;
  for (int i = 0; i < 6; ++i) places.push_back({std::array<double, 3>{0.5 * i, 0, 1}, std::string(1, char('a' + i / 2))});
  return TransitionGraph::of_places(places, 0.5);
}

TEST(TransitionBytes, GiveBackTheGraphBitForBit) {
  const TransitionGraph graph = corridor();
  ASSERT_FALSE(graph.room_links().empty());
  const std::vector<std::byte> bytes = graph.bytes();
  const TransitionGraph back = TransitionGraph::of_bytes(bytes, "test");
  EXPECT_TRUE(back == graph);
  EXPECT_EQ(back.bytes(), bytes);
  EXPECT_EQ(back.room_links(), graph.room_links());
  // 32 header bytes, a length per row, 12 bytes per transition, the links' names.
  std::size_t names = 0;
  for (const auto& [a, b] : graph.room_links()) names += 8 + a.size() + b.size();
  EXPECT_EQ(bytes.size(), 32 + 4 * std::size_t(graph.size()) + 12 * graph.transitions() + names);
}

// Throws fmloc::Error whose message names the source and says what is wrong.
void expect_refused(std::vector<std::byte> bytes, const std::function<void(std::vector<std::byte>&)>& spoil,
                    const std::string& why) {
  spoil(bytes);
  try {
    TransitionGraph::of_bytes(bytes, "map.fmloc: derived 'transitions motion=0.5'");
    ADD_FAILURE() << "accepted: " << why;
  } catch (const Error& e) {
    const std::string message = e.what();
    EXPECT_EQ(message.rfind("map.fmloc: derived 'transitions motion=0.5': not a transition graph: ", 0), 0u) << message;
    EXPECT_NE(message.find(why), std::string::npos) << message;
  }
}

TEST(TransitionBytes, RefuseWhatIsNotAGraph) {
  const TransitionGraph graph = corridor();
  const std::vector<std::byte> bytes = graph.bytes();
  const std::size_t n = graph.size(), m = graph.transitions();
  const std::size_t states = 32 + 4 * n, probabilities = states + 4 * m;
  const auto put_int = [](std::vector<std::byte>& b, std::size_t at, std::int32_t v) { std::memcpy(b.data() + at, &v, 4); };
  const auto put_double = [](std::vector<std::byte>& b, std::size_t at, double v) { std::memcpy(b.data() + at, &v, 8); };
  expect_refused(bytes, [](auto& b) { b.clear(); }, "go past the end");
  expect_refused(bytes, [](auto& b) { b[0] = std::byte{'X'}; }, "FMLTRAN1");
  expect_refused(bytes, [](auto& b) { b.pop_back(); }, "go past the end");
  expect_refused(bytes, [](auto& b) { b.push_back(std::byte{0}); }, "1 bytes after its end");
  expect_refused(bytes, [](auto& b) { std::memset(b.data() + 8, 0, 8); }, "0 states");
  expect_refused(bytes, [](auto& b) { b[16] = std::byte{0xff}; b[23] = std::byte{0x7f}; }, "go past the end");
  expect_refused(bytes, [&](auto& b) { put_int(b, 32, 1000); }, "more than its");
  expect_refused(bytes, [&](auto& b) { put_int(b, 32, 1); }, "its rows hold");
  expect_refused(bytes, [&](auto& b) { put_int(b, states, int(n)); }, "row 0: state 6 is not a state");
  expect_refused(bytes, [&](auto& b) { put_int(b, states, -1); }, "row 0: state -1");
  expect_refused(bytes, [&](auto& b) { put_int(b, states + 4, 0); }, "row 0: state 0 is not a state after 0");
  expect_refused(bytes, [&](auto& b) { put_double(b, probabilities, std::nan("")); }, "row 0: probability nan");
  expect_refused(bytes, [&](auto& b) { put_double(b, probabilities, 0); }, "row 0: probability 0");
  expect_refused(bytes, [&](auto& b) { put_double(b, probabilities, 1e300); }, "row 0: probability");
  // Moving mass within a row keeps its sum but breaks the symmetry.
  expect_refused(bytes, [&](auto& b) {
    double p0, p1;
    std::memcpy(&p0, b.data() + probabilities, 8);
    std::memcpy(&p1, b.data() + probabilities + 8, 8);
    put_double(b, probabilities, p0 - 0.01);
    put_double(b, probabilities + 8, p1 + 0.01);
  }, "is not T(");
  expect_refused(bytes, [&](auto& b) { put_double(b, probabilities, 0.001); }, "row 0 sums to");
  expect_refused(bytes, [&](auto& b) { b[probabilities + 8 * m + 4] ^= std::byte{0xff}; }, "not in order");
}

}  // namespace
}  // namespace fmloc
