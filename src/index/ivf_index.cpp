#include "index/ivf_index.hpp"

#include <fmt/format.h>

#include <cmath>
#include <cstring>

#include "fmloc/core.hpp"

namespace fmloc {
namespace {

// "FMLOCIVF", then little-endian u32 version, metric, dim, nlist, u64 count; the centroids as
// float32 [nlist, dim], then each vector's list as u32 [count].
constexpr char kMagic[8] = {'F', 'M', 'L', 'O', 'C', 'I', 'V', 'F'};
constexpr std::uint32_t kVersion = 1;
constexpr std::size_t kHeader = sizeof kMagic + 4 * sizeof(std::uint32_t) + sizeof(std::uint64_t);

template <class T>
void put(std::vector<std::byte>& out, const T& value) {
  const auto* p = reinterpret_cast<const std::byte*>(&value);
  out.insert(out.end(), p, p + sizeof value);
}

template <class T>
T get(std::span<const std::byte> bytes, std::size_t& at) {
  T value;
  std::memcpy(&value, bytes.data() + at, sizeof value);
  at += sizeof value;
  return value;
}

}  // namespace

IvfIndex::IvfIndex(int dim, IndexMetric metric, std::vector<float> centroids, std::vector<std::uint32_t> lists)
    : dim_(dim), metric_(metric), centroids_(std::move(centroids)), lists_(std::move(lists)) {
  // The members of each list by a counting sort over the lists: loading, not building.
  const std::size_t nlist = centroids_.size() / dim_;
  offsets_.assign(nlist + 1, 0);
  for (const std::uint32_t l : lists_) ++offsets_[l + 1];
  for (std::size_t l = 0; l < nlist; ++l) offsets_[l + 1] += offsets_[l];
  members_.resize(lists_.size());
  std::vector<std::int64_t> next(offsets_.begin(), offsets_.end() - 1);
  for (std::size_t v = 0; v < lists_.size(); ++v) members_[next[lists_[v]]++] = static_cast<std::uint32_t>(v);
}

std::vector<std::byte> IvfIndex::serialize() const {
  std::vector<std::byte> out;
  out.reserve(kHeader + centroids_.size() * sizeof(float) + lists_.size() * sizeof(std::uint32_t));
  for (const char c : kMagic) out.push_back(static_cast<std::byte>(c));
  put(out, kVersion);
  put(out, static_cast<std::uint32_t>(metric_));
  put(out, static_cast<std::uint32_t>(dim_));
  put(out, static_cast<std::uint32_t>(nlist()));
  put(out, static_cast<std::uint64_t>(lists_.size()));
  for (const float x : centroids_) put(out, x);
  for (const std::uint32_t l : lists_) put(out, l);
  return out;
}

IvfIndex IvfIndex::parse(std::span<const std::byte> bytes, std::int64_t count, int dim, IndexMetric metric,
                         const std::string& source) {
  const auto fail = [&](const std::string& why) {
    return Error(fmt::format("{}: the stored global index {} (run fmloc map index again)", source, why));
  };
  if (bytes.size() < kHeader || std::memcmp(bytes.data(), kMagic, sizeof kMagic) != 0)
    throw fail("is not one (no FMLOCIVF header)");
  std::size_t at = sizeof kMagic;
  const auto version = get<std::uint32_t>(bytes, at);
  const auto stored_metric = get<std::uint32_t>(bytes, at);
  const auto stored_dim = get<std::uint32_t>(bytes, at);
  const auto nlist = get<std::uint32_t>(bytes, at);
  const auto stored_count = get<std::uint64_t>(bytes, at);
  if (version != kVersion) throw fail(fmt::format("has version {}, not {}", version, kVersion));
  if (stored_metric != static_cast<std::uint32_t>(metric)) throw fail("is for another metric");
  if (stored_dim != static_cast<std::uint32_t>(dim) || stored_count != static_cast<std::uint64_t>(count))
    throw fail(fmt::format("is for {} vectors of {} dimensions, not {} of {}", stored_count, stored_dim, count, dim));
  if (nlist < 1 || nlist > stored_count) throw fail(fmt::format("has {} lists for {} vectors", nlist, stored_count));
  // Sizes are bounded by count and dim, which are the map's: no overflow below.
  const std::size_t expected = kHeader + std::size_t{nlist} * dim * sizeof(float) + stored_count * sizeof(std::uint32_t);
  if (bytes.size() != expected) throw fail(fmt::format("has {} bytes, not {}", bytes.size(), expected));
  std::vector<float> centroids(std::size_t{nlist} * dim);
  for (float& x : centroids) {
    x = get<float>(bytes, at);
    if (!std::isfinite(x)) throw fail("has a centroid that is not finite");
  }
  std::vector<std::uint32_t> lists(stored_count);
  for (std::uint32_t& l : lists) {
    l = get<std::uint32_t>(bytes, at);
    if (l >= nlist) throw fail(fmt::format("names list {} of {}", l, nlist));
  }
  return IvfIndex(dim, metric, std::move(centroids), std::move(lists));
}

}  // namespace fmloc
