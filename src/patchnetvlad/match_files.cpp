// feature_match.py on feature files: the features read from feature_extract.py's .npy files, the
// predictions written as write_kapture_output writes them.
#include <fmt/format.h>

#include <chrono>
#include <string>

#include "fmloc/core.hpp"
#include "fmloc/patchnetvlad.hpp"
#include "io/csv.hpp"
#include "io/npy.hpp"
#include "patchnetvlad/match.hpp"

namespace fmloc {

namespace fs = std::filesystem;

namespace {

// A float32 C-order matrix of `rows` rows (any when rows < 0) from a .npy file.
const float* npy_matrix(const NpyFile& file, int rows, int& out_rows, int& out_columns) {
  const NpyHeader& h = file.header();
  if (h.dtype != NpyDtype{'f', 4} || h.fortran_order || h.shape.size() != 2)
    throw Error(fmt::format("{}: expected a C-order float32 matrix, found {} {}{}", file.path().string(),
                            h.dtype.descr(), h.shape_text(), h.fortran_order ? " in Fortran order" : ""));
  if (h.shape[0] == 0 || h.shape[1] == 0 || h.shape[0] > 1u << 30 || h.shape[1] > 1u << 30)
    throw Error(fmt::format("{}: a matrix of shape {} is not features", file.path().string(), h.shape_text()));
  out_rows = static_cast<int>(h.shape[0]);
  out_columns = static_cast<int>(h.shape[1]);
  if (rows >= 0 && out_rows != rows)
    throw Error(fmt::format("{}: {} rows for the {} images of the list", file.path().string(), out_rows, rows));
  return reinterpret_cast<const float*>(file.data());
}

struct GlobalFeatures {
  NpyFile file;
  int rows = 0, dim = 0;
  const float* data = nullptr;
  GlobalFeatures(const fs::path& path, int images) : file(path) { data = npy_matrix(file, images, rows, dim); }
};

// One image's patch features of every patch size, mapped.
struct ImagePatches {
  std::vector<NpyFile> files;
  std::vector<PatchFeatures> features;
  ImagePatches(const fs::path& folder, const fs::path& image, const PatchNetVladConfig& config) {
    for (const int p : config.patch_sizes)
      files.emplace_back(folder / fmt::format("patchfeats_psize{}_{}.npy", p, image.stem().string()));
    for (const NpyFile& f : files) {
      PatchFeatures pf;
      pf.data = npy_matrix(f, -1, pf.dim, pf.patches);
      features.push_back(pf);
    }
  }
};

std::string kapture(std::span<const fs::path> query_images, std::span<const fs::path> index_images,
                    std::span<const PatchNetVladQueryMatch> matches, bool reranked) {
  std::string out = "# kapture format: 1.0\n# query_image, map_image\n";
  for (std::size_t q = 0; q < matches.size(); ++q)
    for (const int row : reranked ? matches[q].reranked : matches[q].netvlad)
      out += query_images[q].string() + ", " + index_images[row].string() + "\n";
  return out;
}

}  // namespace

std::vector<PatchNetVladQueryMatch> match_patchnetvlad(const PatchNetVladConfig& config,
                                                       std::span<const fs::path> query_images,
                                                       std::span<const fs::path> index_images,
                                                       const fs::path& query_features, const fs::path& index_features,
                                                       const PatchNetVladMatchOptions& options) {
  config.check();  // before any file is read
  if (query_images.empty() || index_images.empty())
    throw Error(fmt::format("Patch-NetVLAD matching needs query and index images ({} and {} given)",
                            query_images.size(), index_images.size()));
  const GlobalFeatures queries(query_features / "globalfeats.npy", static_cast<int>(query_images.size()));
  const GlobalFeatures index(index_features / "globalfeats.npy", static_cast<int>(index_images.size()));
  if (queries.dim != index.dim)
    throw Error(fmt::format("{} has {} dimensions, {} has {}", queries.file.path().string(), queries.dim,
                            index.file.path().string(), index.dim));
  const int k = std::min(index.rows, config.candidates());
  const NearestRows nearest = nearest_l2(queries.data, queries.rows, index.data, index.rows, index.dim, k);

  std::vector<PatchNetVladQueryMatch> matches(query_images.size());
  const auto start = std::chrono::steady_clock::now();
  for (std::size_t q = 0; q < query_images.size(); ++q) {
    PatchNetVladQueryMatch& m = matches[q];
    m.netvlad.assign(nearest.rows.begin() + q * k, nearest.rows.begin() + (q + 1) * k);
    m.netvlad_l2sq.assign(nearest.l2sq.begin() + q * k, nearest.l2sq.begin() + (q + 1) * k);
    const ImagePatches query(query_features, query_images[q], config);
    std::vector<ImagePatches> candidates;
    std::vector<PatchFeatures> features;
    candidates.reserve(k);
    for (const int row : m.netvlad) {
      const ImagePatches& c = candidates.emplace_back(index_features, index_images[row], config);
      features.insert(features.end(), c.features.begin(), c.features.end());
    }
    m.scores = score_patchnetvlad_candidates(config, query.features, features, options.threads);
    for (const int position : patchnetvlad_order(m.scores)) m.reranked.push_back(m.netvlad[position]);
    if (options.on_progress) {
      const int done = static_cast<int>(q + 1), total = static_cast<int>(query_images.size());
      const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      if (!options.on_progress({Progress::Step::Verify, done, total, done, seconds}))
        throw Cancelled(fmt::format("patchnetvlad match: stopped after {} of {} queries", done, total));
    }
  }
  return matches;
}

void write_patchnetvlad_matches(const fs::path& out, const PatchNetVladConfig& config,
                                std::span<const fs::path> query_images, std::span<const fs::path> index_images,
                                std::span<const PatchNetVladQueryMatch> matches) {
  std::error_code ec;
  fs::create_directories(out, ec);
  if (ec) throw Error(fmt::format("{}: cannot create the folder: {}", out.string(), ec.message()));
  write_file_atomic(out / "NetVLAD_predictions.txt", kapture(query_images, index_images, matches, false));
  write_file_atomic(out / "PatchNetVLAD_predictions.txt", kapture(query_images, index_images, matches, true));
  std::string csv = "query,reference";
  for (const int p : config.patch_sizes) csv += fmt::format(",score_psize{}", p);
  csv += ",weighted_score,normalized_score\n";
  for (std::size_t q = 0; q < matches.size(); ++q) {
    const PatchNetVladQueryMatch& m = matches[q];
    for (const int position : patchnetvlad_order(m.scores)) {
      const PatchNetVladScore& s = m.scores[position];
      csv += csv_field(query_images[q].string()) + "," + csv_field(index_images[m.netvlad[position]].string());
      for (const double raw : s.raw) csv += fmt::format(",{}", raw);
      csv += fmt::format(",{},{}\n", s.weighted, s.normalized);
    }
  }
  write_file_atomic(out / "PatchNetVLAD_scores.csv", csv);
}

}  // namespace fmloc
