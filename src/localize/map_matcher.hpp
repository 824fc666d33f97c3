#pragma once
// Matching against a map (paper, section III-B): the map's reference descriptors indexed once,
// each query matched to its most similar references.
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "descriptor/frame_description.hpp"
#include "index/ivf_index.hpp"
#include "map/map_store.hpp"
#include "match/matcher.hpp"

namespace fmloc {

// Everything of a map localization reads, in memory; nothing refers back to the file.
struct LoadedMap {
  std::filesystem::path file;
  MapSettings settings;
  std::vector<MapLabel> labels;
  std::vector<StoredFrame> frames;  // every one described
  std::vector<MapLabel> room_labels;
  // The answers of language-model and embedding servers the map stores (for maps whose rooms or
  // room embeddings come from a server), by cache key.
  std::map<std::string, std::string> answers;

  // Throws fmloc::Error naming the file for a map that was never built or is unfinished.
  static LoadedMap load(const std::filesystem::path& file);
};

struct MatchOptions {
  // From LocalizerOptions and the map's settings (localizer.cpp's match_options).
  int top_k = kDefaultTopK;
  double theta = kDefaultRoomThreshold;
  int top_n = 1;
  double min_score = kNoMinScore;
  // Landmark labels (ids into the map's labels, increasing): when set, every image's objects are
  // those the rule leaves (landmark_objects), and `landmark_empty` decides about a descriptor the
  // rule leaves without any.
  std::optional<std::vector<int>> landmarks;
  LandmarkRule landmark_rule = LandmarkRule::Intersect;
  LandmarkEmpty landmark_empty = LandmarkEmpty::Fallback;
};

// What the landmark filter leaves of an image's descriptor (without landmarks: the top-k over
// every label), and whether it left no object.
struct FilteredObjects {
  std::vector<ObjectScore> objects;  // what the rule leaves: what localization reports
  std::vector<ObjectScore> matched;  // what matching uses: `objects`, or the top-k over every label (fallback)
  bool emptied = false;              // landmarks are given and the rule left no object
};
FilteredObjects filtered_objects(const FrameDescription& description, float logit_scale_exp, const MatchOptions& options);

// An image's descriptor for matching (filtered_objects(...).matched), the room as `room` (an index
// into a RoomTable the caller keeps, -1 for none).
Descriptor descriptor_of(const FrameDescription& description, float logit_scale_exp, const MatchOptions& options,
                         int room);

// e(room) of eq. 4 for a room label (map/room_embeddings.hpp).
using RoomEmbedding = std::function<std::vector<float>(const std::string& room)>;

// How global_top searches: every reference, or (with an index) the members of the index's nprobe
// lists nearest the query, either way ranked by their exact cosine.
struct GlobalSearch {
  std::shared_ptr<const IvfIndex> index;  // over the references' unit image embeddings
  int nprobe = 0;
};

class MapMatcher {
 public:
  MapMatcher(const LoadedMap& map, MatchOptions options, const RoomEmbedding& room_embedding,
             GlobalSearch global = {});

  // The query's best references; empty when it is unknown (best score below min_score). The
  // query's room embedding comes from its room label (room_embedding: its unit embedding, empty
  // for none). Safe to call from several threads at once.
  std::vector<Match> localize(const FrameDescription& query, std::span<const float> room_embedding) const;
  // The n best references, whatever their score.
  std::vector<Match> top(const FrameDescription& query, std::span<const float> room_embedding, int n) const;
  // A query's descriptor and unit room embedding (empty for none), computed once for the
  // similarity of many pairs.
  struct PreparedQuery {
    Descriptor descriptor;
    std::vector<float> room;
  };
  PreparedQuery prepare(const FrameDescription& query, std::span<const float> room_embedding) const;
  // S_sem of the query and one reference, as localize computes it.
  Similarity similarity(const PreparedQuery& query, int reference) const;
  Descriptor query_descriptor(const FrameDescription& query) const;
  // The query's objects as the landmark filter leaves them, and whether it left none.
  FilteredObjects query_objects(const FrameDescription& query) const;
  // Whether the landmark filter leaves the query no object and the query is then unknown.
  bool refuses(const FrameDescription& query) const;
  // How many references the landmark filter left without an object.
  int emptied_references() const { return emptied_references_; }
  // The n references whose image embeddings have the highest cosine with the query's, best first
  // (equal cosines in reference order): the CLIP global-descriptor ranking. With an index, the
  // best of the references it proposes, fewer than n where it proposes fewer.
  std::vector<std::pair<int, double>> global_top(const FrameDescription& query, int n) const;
  const MatchOptions& options() const { return options_; }
  int size() const { return static_cast<int>(references_.size()); }  // references

 private:
  MatchOptions options_;
  float logit_scale_exp_;
  RoomTable rooms_;
  std::vector<Descriptor> references_;
  int emptied_references_ = 0;
  ReferenceIndex index_;
  std::vector<std::vector<float>> unit_embeddings_;  // the references' image embeddings, normalized
  GlobalSearch global_;
};

// The label ids of `landmarks` in the map's list; a landmark that is not a map label is an error
// naming `source`.
std::vector<int> landmark_ids(const std::vector<std::string>& landmarks, const std::vector<MapLabel>& labels,
                              const std::string& source);

}  // namespace fmloc
