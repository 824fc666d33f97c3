#pragma once
// Approximate global retrieval (issue 28): an inverted file over the vectors of a map. FAISS's
// k-means places nlist centroids and each vector belongs to the list of its nearest one. A search
// probes the lists of the query's nprobe nearest centroids and hands their members back as
// candidates, which the caller scores exactly from the vectors it holds: the index keeps no copy
// of them, only the centroids and each vector's list (4 bytes a vector).
#include <cstdint>
#include <functional>
#include <span>
#include <string>
#include <vector>

namespace fmloc {

enum class IndexMetric : std::uint32_t { InnerProduct = 0, L2 = 1 };

// Row r (dim floats) of the vectors indexed, however the caller keeps them.
using VectorRow = std::function<const float*(std::int64_t row)>;

struct IvfBuildOptions {
  int nlist = 0;                  // lists; 0: sqrt(count), at least 1
  int train_points_per_list = 64; // k-means sample (FAISS's own cap: 256 per centroid)
  int seed = 1234;                // FAISS's default seed
};

class IvfIndex {
 public:
  // k-means over an even sample of the vectors (spherical for the inner product: unit centroids),
  // then every vector's list. The same vectors and options give the same index.
  static IvfIndex build(const VectorRow& row, std::int64_t count, int dim, IndexMetric metric,
                        const IvfBuildOptions& options = {});
  // The stored form (docs/formats.md, "Global index"): parsed by parse below, never by FAISS.
  std::vector<std::byte> serialize() const;
  // The index of `serialize` for count vectors of dim; bytes that are not one, or one of other
  // vectors, are one fmloc::Error naming `source`.
  static IvfIndex parse(std::span<const std::byte> bytes, std::int64_t count, int dim, IndexMetric metric,
                        const std::string& source);

  // For each of the n queries (rows of dim floats): the members of its nprobe nearest lists,
  // appended to candidates[q] in list order (candidates has n entries). Safe from several threads.
  void probe(const float* queries, int n, int nprobe, std::span<std::vector<std::int64_t>> candidates) const;

  int nlist() const { return static_cast<int>(offsets_.size()) - 1; }
  int dim() const { return dim_; }
  std::int64_t size() const { return static_cast<std::int64_t>(lists_.size()); }

 private:
  IvfIndex(int dim, IndexMetric metric, std::vector<float> centroids, std::vector<std::uint32_t> lists);

  int dim_;
  IndexMetric metric_;
  std::vector<float> centroids_;         // [nlist, dim]
  std::vector<std::uint32_t> lists_;     // each vector's list
  std::vector<std::int64_t> offsets_;    // members_[offsets_[l], offsets_[l + 1]) are list l's
  std::vector<std::uint32_t> members_;   // the vectors, by list, in increasing order within one
};

}  // namespace fmloc
