// TransitionGraph::bytes and of_bytes: the graph as a map keeps it (docs/formats.md, "Stored
// transitions"). Little-endian, in order:
//   "FMLTRAN1"; u64 states n; u64 transitions m; u64 room links l;
//   u32 × n: each row's length; i32 × m: the rows' states; f64 × m: their probabilities;
//   l × (u32 length, bytes, u32 length, bytes): the room links' two names.
#include <fmt/format.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>

#include "filter/transitions.hpp"
#include "fmloc/core.hpp"

namespace fmloc {
namespace {

static_assert(std::endian::native == std::endian::little, "the arrays are written in memory order");
constexpr char kMagic[8] = {'F', 'M', 'L', 'T', 'R', 'A', 'N', '1'};
// A row of the balanced matrix sums to 1 within the balancing's tolerance; a stored one is allowed this.
constexpr double kRowSumTolerance = 1e-9;

template <typename T>
void append(std::vector<std::byte>& out, std::span<const T> values) {
  const std::size_t at = out.size();
  out.resize(at + values.size_bytes());
  if (!values.empty()) std::memcpy(out.data() + at, values.data(), values.size_bytes());
}
template <typename T>
void append_one(std::vector<std::byte>& out, const T& value) {
  append(out, std::span(&value, 1));
}

// Reads the bytes front to back; a read past the end is an error.
class Reader {
 public:
  Reader(std::span<const std::byte> bytes, std::string_view what) : bytes_(bytes), what_(what) {}
  std::size_t left() const { return bytes_.size() - at_; }
  [[noreturn]] void fail(const std::string& why) const {
    throw Error(fmt::format("{}: not a transition graph: {}", what_, why));
  }
  template <typename T>
  std::vector<T> read(std::uint64_t count, std::string_view name) {
    if (count > left() / sizeof(T)) fail(fmt::format("{} {} go past the end of its {} bytes", count, name, bytes_.size()));
    std::vector<T> values(count);
    if (count > 0) std::memcpy(values.data(), bytes_.data() + at_, count * sizeof(T));
    at_ += count * sizeof(T);
    return values;
  }
  template <typename T>
  T read_one(std::string_view name) {
    return read<T>(1, name)[0];
  }
  std::string read_text(std::string_view name) {
    const std::vector<char> text = read<char>(read_one<std::uint32_t>(name), name);
    return {text.begin(), text.end()};
  }

 private:
  std::span<const std::byte> bytes_;
  std::string_view what_;
  std::size_t at_ = 0;
};

}  // namespace

std::vector<std::byte> TransitionGraph::bytes() const {
  std::vector<std::byte> out;
  const auto n = static_cast<std::uint64_t>(size());
  out.reserve(32 + 4 * n + 12 * transitions_.size());
  append(out, std::span<const char>(kMagic));
  append_one(out, n);
  append_one(out, static_cast<std::uint64_t>(transitions_.size()));
  append_one(out, static_cast<std::uint64_t>(room_links_.size()));
  std::vector<std::uint32_t> lengths;
  for (std::size_t i = 0; i < n; ++i) lengths.push_back(static_cast<std::uint32_t>(row_begin_[i + 1] - row_begin_[i]));
  append(out, std::span<const std::uint32_t>(lengths));
  std::vector<std::int32_t> states;
  std::vector<double> probabilities;
  for (const Transition& t : transitions_) {
    states.push_back(t.state);
    probabilities.push_back(t.probability);
  }
  append(out, std::span<const std::int32_t>(states));
  append(out, std::span<const double>(probabilities));
  for (const auto& link : room_links_)
    for (const std::string* name : {&link.first, &link.second}) {
      append_one(out, static_cast<std::uint32_t>(name->size()));
      append(out, std::span<const char>(*name));
    }
  return out;
}

TransitionGraph TransitionGraph::of_bytes(std::span<const std::byte> bytes, std::string_view what) {
  Reader in(bytes, what);
  const std::vector<char> magic = in.read<char>(sizeof kMagic, "header bytes");
  if (!std::equal(magic.begin(), magic.end(), kMagic)) in.fail("it does not start with FMLTRAN1");
  const auto n = in.read_one<std::uint64_t>("state count");
  const auto m = in.read_one<std::uint64_t>("transition count");
  const auto l = in.read_one<std::uint64_t>("room link count");
  if (n < 1 || n > static_cast<std::uint64_t>(std::numeric_limits<std::int32_t>::max()))
    in.fail(fmt::format("{} states", n));
  const std::vector<std::uint32_t> lengths = in.read<std::uint32_t>(n, "row lengths");
  const std::vector<std::int32_t> states = in.read<std::int32_t>(m, "states");
  const std::vector<double> probabilities = in.read<double>(m, "probabilities");

  TransitionGraph graph;
  graph.row_begin_.reserve(n + 1);
  graph.row_begin_.push_back(0);
  for (const std::uint32_t length : lengths) {
    if (length > m - graph.row_begin_.back()) in.fail(fmt::format("its rows hold more than its {} transitions", m));
    graph.row_begin_.push_back(graph.row_begin_.back() + length);
  }
  if (graph.row_begin_.back() != m) in.fail(fmt::format("its rows hold {} of its {} transitions", graph.row_begin_.back(), m));
  graph.transitions_.reserve(m);
  for (std::size_t k = 0; k < m; ++k) graph.transitions_.push_back({states[k], probabilities[k]});
  for (int i = 0; i < graph.size(); ++i) {
    double sum = 0;
    int previous = -1;
    for (const Transition& t : graph.from(i)) {
      if (t.state <= previous || t.state >= graph.size())
        in.fail(fmt::format("row {}: state {} is not a state after {}", i, t.state, previous));
      if (!(t.probability > 0 && t.probability <= 1 + kRowSumTolerance))
        in.fail(fmt::format("row {}: probability {} of state {}", i, t.probability, t.state));
      previous = t.state;
      sum += t.probability;
    }
    if (!(std::abs(sum - 1) <= kRowSumTolerance)) in.fail(fmt::format("row {} sums to {}, not 1", i, sum));
  }
  // The rows are sorted and in range, so T's transpose is looked up by bisection.
  for (int i = 0; i < graph.size(); ++i)
    for (const Transition& t : graph.from(i)) {
      const std::span<const Transition> back = graph.from(t.state);
      const auto it = std::ranges::lower_bound(back, i, {}, &Transition::state);
      if (it == back.end() || it->state != i || !(std::abs(it->probability - t.probability) <= kRowSumTolerance))
        in.fail(fmt::format("T({}, {}) is not T({}, {})", i, t.state, t.state, i));
    }
  if (l > in.left() / 8) in.fail(fmt::format("{} room links go past the end", l));
  for (std::uint64_t k = 0; k < l; ++k) {
    std::string a = in.read_text("room name bytes");
    std::string b = in.read_text("room name bytes");
    if (!(a < b) || (!graph.room_links_.empty() && !(graph.room_links_.back() < std::pair(a, b))))
      in.fail(fmt::format("room link {} is not in order", k));
    graph.room_links_.emplace_back(std::move(a), std::move(b));
  }
  if (in.left() > 0) in.fail(fmt::format("{} bytes after its end", in.left()));
  return graph;
}

}  // namespace fmloc
