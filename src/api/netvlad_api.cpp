// internal.hpp: the NetVLAD and patch descriptors of maps (map build --netvlad) and localizing by them.
#include <fmt/format.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <map>
#include <mutex>
#include <numeric>

#include "api/internal.hpp"
#include "io/json.hpp"
#include "io/sha256.hpp"
#include "patchnetvlad/match.hpp"

namespace fmloc {
namespace {

std::string config_json(const PatchNetVladConfig& c) {
  nlohmann::json j = {{"resize", {c.resize_width, c.resize_height}},
                      {"match_resize", {c.match_resize_width, c.match_resize_height}},
                      {"matcher", c.matcher == PatchMatcher::ransac ? "RANSAC" : "spatialApproximator"},
                      {"patch_weights", c.patch_weights},
                      {"recall_ns", c.recall_ns},
                      {"pooling", c.pooling},
                      {"num_pcs", c.num_pcs},
                      {"patch_sizes", c.patch_sizes},
                      {"strides", c.strides}};
  return j.dump();
}

PatchNetVladConfig config_of(const NetVladModel& model, const std::filesystem::path& map) {
  const std::string what = map.string() + ": setting 'netvlad_config_values'";
  try {
    const nlohmann::json j = parse_json(model.config_json, what);
    PatchNetVladConfig c;
    c.resize_width = j.at("resize").at(0);
    c.resize_height = j.at("resize").at(1);
    c.match_resize_width = j.at("match_resize").at(0);
    c.match_resize_height = j.at("match_resize").at(1);
    c.matcher = j.at("matcher") == "RANSAC" ? PatchMatcher::ransac : PatchMatcher::spatial_approximator;
    c.patch_weights = j.at("patch_weights").get<std::vector<double>>();
    c.recall_ns = j.at("recall_ns").get<std::vector<int>>();
    c.pooling = j.at("pooling");
    c.num_pcs = j.at("num_pcs");
    c.patch_sizes = j.at("patch_sizes").get<std::vector<int>>();
    c.strides = j.at("strides").get<std::vector<int>>();
    c.check();
    return c;
  } catch (const nlohmann::json::exception&) {
  } catch (const Error&) {
  }
  throw Error(what + " is not a Patch-NetVLAD configuration");
}

std::string checkpoint_identity(const std::filesystem::path& checkpoint) {
  return "patchnetvlad sha256:" + sha256_file_hex(checkpoint);
}

// A stored frame's patch descriptors as the matcher takes them, one per patch size.
std::vector<PatchFeatures> features_of(const NetVladDescriptors& d, int dim) {
  std::vector<PatchFeatures> out;
  std::size_t offset = 0;
  for (const int patches : d.patches) {
    out.push_back({d.data.data() + offset, dim, patches});
    offset += static_cast<std::size_t>(patches) * dim;
  }
  return out;
}

}  // namespace

NetVladModel netvlad_model_of(const std::string& checkpoint, const std::string& config_name,
                              const PatchNetVladConfig& config) {
  return {checkpoint_identity(checkpoint), std::filesystem::absolute(checkpoint).string(), config_name,
          config_json(config)};
}

NetVladDescriptors netvlad_descriptors_of(const PatchNetVladExtractor& extractor, const Frame& frame) {
  PatchNetVladFeatures f = extractor.extract(ImageInput(frame.image, frame.name));
  NetVladDescriptors d;
  d.global = std::move(f.global);
  const int dim = extractor.config().num_pcs;
  for (const std::vector<float>& patches : f.patches) {
    d.patches.push_back(static_cast<int>(patches.size() / dim));
    d.data.insert(d.data.end(), patches.begin(), patches.end());
  }
  return d;
}

NetVladReferences::NetVladReferences(std::span<const std::filesystem::path> map_files,
                                     const std::optional<std::string>& checkpoint, const ClipOptions& engine)
    : threads_(engine.threads) {
  first_.push_back(0);
  for (const std::filesystem::path& map_file : map_files) {
    const MapStore& store = stores_.emplace_back(MapStore::open(map_file, MapStore::Mode::ReadOnly));
    const std::optional<NetVladModel> model = store.netvlad_model();
    if (!model)
      throw Error(fmt::format("{}: the map has no NetVLAD descriptors (build it with fmloc map build --netvlad CHECKPOINT)",
                              map_file.string()));
    if (!extractor_) {  // the first map's model; the others have the same (join_maps)
      const std::string file = checkpoint.value_or(model->checkpoint);
      if (checkpoint_identity(file) != model->identity)
        throw Error(fmt::format("{}: the map's NetVLAD descriptors come from another checkpoint ({}); {} is {}", file,
                                model->identity, checkpoint ? "it" : "the file the map names", checkpoint_identity(file)));
      config_ = config_of(*model, map_file);
      extractor_ = std::make_unique<PatchNetVladExtractor>(
          file, config_, PatchNetVladExtractOptions{.threads = engine.threads, .max_image_pixels = engine.max_image_pixels});
    }
    const std::vector<std::optional<std::vector<float>>> globals = store.netvlad_descriptors();
    for (std::size_t f = 0; f < globals.size(); ++f) {
      if (!globals[f] || globals[f]->size() != static_cast<std::size_t>(config_.num_pcs))
        throw Error(fmt::format("{}: frame {} has {} NetVLAD descriptor (run fmloc map build --netvlad again)",
                                map_file.string(), f, globals[f] ? "a malformed" : "no"));
      globals_.insert(globals_.end(), globals[f]->begin(), globals[f]->end());
    }
    first_.push_back(first_.back() + static_cast<int>(globals.size()));
  }
  references_ = first_.back();
}

PatchNetVladFeatures NetVladReferences::extract(const ImageInput& frame) const { return extractor_->extract(frame); }

std::vector<PatchNetVladScore> NetVladReferences::scores(const PatchNetVladFeatures& query,
                                                         std::span<const int> references) const {
  const int dim = config_.num_pcs;
  std::vector<PatchFeatures> query_features;
  for (const std::vector<float>& patches : query.patches)
    query_features.push_back({patches.data(), dim, static_cast<int>(patches.size() / dim)});
  std::vector<NetVladDescriptors> stored;
  std::vector<PatchFeatures> features;
  stored.reserve(references.size());
  for (const int r : references) {
    const std::size_t map = std::ranges::upper_bound(first_, r) - first_.begin() - 1;
    std::optional<NetVladDescriptors> d = stores_.at(map).patch_descriptors(r - first_[map], dim);
    if (!d) throw Error(fmt::format("{}: frame {} has no patch descriptors", stores_[map].file().string(), r - first_[map]));
    const std::vector<PatchFeatures> f = features_of(stored.emplace_back(std::move(*d)), dim);
    features.insert(features.end(), f.begin(), f.end());
  }
  return score_patchnetvlad_candidates(config_, query_features, features, threads_);
}

PatchNetVladQueryMatch NetVladReferences::match(const PatchNetVladFeatures& query, int candidates) const {
  PatchNetVladQueryMatch m;
  const NearestRows nearest = nearest_l2(query.global.data(), 1, globals_.data(), references_, config_.num_pcs, references_);
  m.netvlad = nearest.rows;
  m.netvlad_l2sq = nearest.l2sq;
  if (candidates <= 0) return m;
  const std::span<const int> reranked(m.netvlad.data(), std::min<std::size_t>(candidates, m.netvlad.size()));
  m.scores = scores(query, reranked);
  for (const int position : patchnetvlad_order(m.scores)) m.reranked.push_back(reranked[position]);
  return m;
}

namespace {

class PatchNetVladScores : public LocalScores {
 public:
  PatchNetVladScores(const NetVladReferences& references, std::vector<PatchNetVladFeatures> queries,
                     std::span<const PatchNetVladQueryMatch> matches)
      : references_(references), queries_(std::move(queries)), known_(queries_.size()) {
    for (std::size_t q = 0; q < queries_.size(); ++q) {
      const PatchNetVladQueryMatch& m = matches[q];
      listed_.emplace_back(m.reranked);
      for (std::size_t c = 0; c < m.scores.size(); ++c) known_[q][m.netvlad[c]] = -m.scores[c].weighted;
    }
  }
  bool covers_every_reference() const override { return false; }
  double score(int query, int reference) const override {
    {
      const std::lock_guard lock(mutex_);
      if (const auto it = known_.at(query).find(reference); it != known_[query].end()) return it->second;
    }
    const double s = -references_.scores(queries_.at(query), std::span(&reference, 1)).front().weighted;
    const std::lock_guard lock(mutex_);
    known_[query][reference] = s;
    return s;
  }
  std::span<const int> listed(int query) const override { return listed_.at(query); }
  int chosen(int query) const override { return listed_.at(query).empty() ? -1 : listed_[query].front(); }

 private:
  const NetVladReferences& references_;
  std::vector<PatchNetVladFeatures> queries_;
  std::vector<std::vector<int>> listed_;               // the reranked candidates
  mutable std::vector<std::map<int, double>> known_;  // S_pat by reference
  mutable std::mutex mutex_;
};

}  // namespace

std::unique_ptr<LocalScores> patchnetvlad_scores(const NetVladReferences& references,
                                                 std::vector<PatchNetVladFeatures> queries,
                                                 std::span<const PatchNetVladQueryMatch> matches) {
  return std::make_unique<PatchNetVladScores>(references, std::move(queries), matches);
}

}  // namespace fmloc
