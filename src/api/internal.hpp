#pragma once
// What the public API's parts share behind fmloc.hpp: the implementations of Map, Localizer and
// Trajectory, and the model a name resolves to.
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "descriptor/scene_encoder.hpp"
#include "filter/sequence_filter.hpp"
#include "filter/transitions.hpp"
#include "fmloc/fmloc.hpp"
#include "fmloc/patchnetvlad.hpp"
#include "localize/local_score_sources.hpp"
#include "localize/map_matcher.hpp"
#include "localize/map_queries.hpp"
#include "localize/method_rankings.hpp"
#include "map/map_store.hpp"

namespace fmloc {

// A model name: a registered scheme's ("synthetic:..."), else a CLIP folder or a pulled hub
// repository id (a folder of that name wins).
std::unique_ptr<SceneEncoder> open_model(const std::string& model, const ClipOptions& options);
bool is_simulated_model(const std::string& model);
// The map's model (or `model`, where it moved), whose identity must be the map's, at the map's
// precision unless allow_precision_mismatch (errors name Owner::engine.precision).
std::unique_ptr<SceneEncoder> open_map_model(const LoadedMap& map, const std::optional<std::string>& model,
                                             const ClipOptions& options, bool allow_precision_mismatch,
                                             const char* owner);
// ---- The global index (index_api.cpp) ------------------------------------------------------------

// How a localizer with these options searches the map by image embedding: the map's stored index
// where the options and the map's size call for it, else exactly (and, for Auto on a map over the
// threshold without an index, one line on the log naming fmloc map index).
GlobalSearch global_search(const LoadedMap& map, const GlobalIndexOptions& options);
// What map build and map merge do at their end: a map of options.exact_below frames or more gets
// the filter's transitions and (unless kind is exact) the global index, where it has none yet.
void index_if_large(const std::filesystem::path& map_file, int frames, const GlobalIndexOptions& options);

// ---- NetVLAD and Patch-NetVLAD (netvlad_api.cpp) -----------------------------------------------

// The model map build --netvlad records: the checkpoint's hash, where it is, the configuration.
NetVladModel netvlad_model_of(const std::string& checkpoint, const std::string& config_name,
                              const PatchNetVladConfig& config);
// What extracting a frame stores (map build --netvlad).
NetVladDescriptors netvlad_descriptors_of(const PatchNetVladExtractor& extractor, const Frame& frame);

// A map's NetVLAD descriptors for localizing: the NetVLAD ones read once, the patch descriptors of
// each candidate read from the map file when a query needs them. Safe to call from several threads.
class NetVladReferences {
 public:
  // The map's model, its checkpoint where it is now when `checkpoint` is given (LocalizerOptions::netvlad);
  // a checkpoint whose hash is not the map's, or a map without NetVLAD descriptors on every
  // frame, is an error naming the file.
  // Of several maps (join_maps), their references one after the other.
  NetVladReferences(std::span<const std::filesystem::path> map_files, const std::optional<std::string>& checkpoint,
                    const ClipOptions& engine);
  const PatchNetVladConfig& config() const { return config_; }
  // The query's NetVLAD ranking of every reference (netvlad, netvlad_l2sq); with candidates > 0
  // the top that many reranked by Patch-NetVLAD (scores, reranked) as match_patchnetvlad does.
  PatchNetVladQueryMatch match(const PatchNetVladFeatures& query, int candidates) const;
  // Patch-NetVLAD's scores of the query against some references, whatever their NetVLAD rank
  // (normalized among them alone): the joint rule's S_pat of references outside the candidates.
  std::vector<PatchNetVladScore> scores(const PatchNetVladFeatures& query, std::span<const int> references) const;
  PatchNetVladFeatures extract(const ImageInput& frame) const;  // the query's features

 private:
  std::vector<MapStore> stores_;
  std::vector<int> first_;  // stores_[i] holds references first_[i]..first_[i + 1] - 1
  PatchNetVladConfig config_;
  std::unique_ptr<PatchNetVladExtractor> extractor_;
  std::vector<float> globals_;  // [references, num_pcs]
  int references_ = 0;
  int threads_ = 0;
};

// S_pat from Patch-NetVLAD for queries[i] with its match matches[i] (NetVladReferences::match with
// candidates): listed and chosen as it reranks them; S_pat = -weighted of a candidate's score, and
// of any other reference computed when asked.
std::unique_ptr<LocalScores> patchnetvlad_scores(const NetVladReferences& references,
                                                 std::vector<PatchNetVladFeatures> queries,
                                                 std::span<const PatchNetVladQueryMatch> matches);

struct Map::Impl {
  std::shared_ptr<const LoadedMap> loaded;
  bool simulated = false;
  // Several maps joined (join_maps): the maps whose frames `loaded` holds one after the other.
  std::vector<Map> parts;

  // The stored local features (of every part), read from the file on first use and then shared.
  std::shared_ptr<const std::vector<LocalFeatures>> reference_features() const;

 private:
  mutable std::mutex mutex_;
  mutable std::shared_ptr<const std::vector<LocalFeatures>> features_;
};

struct MapAccess {
  static const Map::Impl& impl(const Map& map) { return *map.impl_; }
  static Map make(std::shared_ptr<const Map::Impl> impl) { return Map(std::move(impl)); }
};

// Several maps of one build as the one a Localizer ranks (map_set.cpp): the frames of maps[0],
// then maps[1]'s, and so on; maps[0]'s settings and labels, every map's room labels and stored
// answers. Maps of other builds (map_shards.hpp's build_fields, and their NetVLAD descriptors) are
// refused, naming the difference; so are two maps of one file name (results name maps by it).
// One map is returned as it is.
Map join_maps(std::span<const Map> maps);
// The name results give a map's references: its file name.
std::string map_name(const Map& map);

// What localizing frames gathers about them: each one's description and unit room embedding, and
// for local and joint matching its candidates with S_sem and S_pat.
struct Evidence {
  std::vector<FrameDescription> descriptions;
  std::vector<std::vector<float>> rooms;
  std::vector<std::vector<JointCandidate>> candidates;  // empty when not gathered
  std::vector<PatchNetVladQueryMatch> retrieved;        // netvlad, patchnetvlad: empty when not gathered

  Evidence frame(std::size_t i) const;  // frame i's alone
  void append(Evidence&& more);
  std::size_t size() const { return descriptions.size(); }
};

// ---- The sequence filter's transitions, kept with the map (transitions_api.cpp) ----------------

// The places of a map's frames, in its order, as the filter's transitions read them.
std::vector<ReferencePlace> reference_places(std::span<const StoredFrame> frames);
// What MapStore::derived keeps the transitions of a motion scale under: the double's shortest
// exact text, so that the motion a localizer picks finds them.
std::string transitions_key(double motion_m);
// Computes the transitions of the store's frames at the motion scale a trajectory of default
// options uses (TrajectoryOptions::filter_motion_m) and stores them, unless they are there or the
// map has no frames (index_map and index_if_large call it). frames: the store's, where the caller
// has read them already (at a million frames, reading them again costs seconds); empty: read here.
void store_transitions(MapStore& store, std::span<const StoredFrame> frames = {});
// The stored transitions of a motion scale, nullopt where there are none or they are not of
// `references` states (the file changed since the map was loaded); a stored graph that is not one
// is an fmloc::Error naming the map.
std::optional<TransitionGraph> stored_transitions(const MapStore& store, double motion_m, std::size_t references);

struct Localizer::Impl {
  explicit Impl(std::span<const Map> maps) : maps(maps.begin(), maps.end()), map(join_maps(maps)) {}

  std::vector<Map> maps;  // as given
  Map map;                // the maps joined: what is ranked
  std::vector<int> first_reference;  // maps[i]'s references are first_reference[i]..first_reference[i + 1] - 1
  std::vector<std::string> map_names;  // with several maps, each one's map_name
  std::vector<TransitionGraph::Link> links;  // the maps' connections (LocalizerOptions::map_connections)
  std::size_t map_of(int reference) const;   // the index into maps of a reference's map
  // The connections file's pairs as links between references; errors name the file and line.
  std::vector<TransitionGraph::Link> connections(const std::filesystem::path& file) const;
  LocalizerOptions options;
  MatchMode method;
  LocalSource source = LocalSource::Orb;  // of local and joint
  std::unique_ptr<MapQueries> queries;
  std::unique_ptr<MapMatcher> matcher;
  RankingOptions ranking;
  std::vector<std::string> labels;

  // Describes the frames (the first of them is the caller's frame `first`) and, with candidates,
  // computes their local scores and candidates; reports progress through options.on_progress.
  // S_pat from `local` (the localizer's own source, unless a comparison picks another). With
  // netvlad, each frame's NetVLAD ranking too, and with rerank its Patch-NetVLAD reranking.
  struct Gathered {
    bool candidates = false;
    std::optional<LocalSource> local;
    bool netvlad = false, rerank = false;
  };
  Evidence gather(std::span<const ImageInput> frames, int first, const Gathered& what) const;
  Evidence gather_for_mode(std::span<const ImageInput> frames, int first) const;  // what `method` needs
  // The rankings of the frames under a method; joint normalized as asked.
  std::vector<Ranking> rank(MatchMode method, const Evidence& evidence, const RankingOptions& ranking,
                            LocalNormalization normalization, double prior_local_max) const;
  Localization localization(const FrameDescription& description, const Ranking& ranking) const;
  const LocalScoreSource& local_scores() const;  // made on first use
  const NetVladReferences& netvlad() const;       // made on first use
  int patchnetvlad_candidates() const;            // the option, else the map's configuration's

  // Sequence filtering. The candidates of the frames as the filter reads them (kFilterCandidates
  // or more per frame, no minimum score); the map's transitions for a motion scale, made on first
  // use and shared; the posteriors of frames from their candidates; a frame's localization from
  // its posterior (min_score applies to it).
  std::vector<Ranking> filter_candidates(MatchMode method, const Evidence& evidence, LocalNormalization normalization,
                                         double prior_local_max) const;
  std::shared_ptr<const TransitionGraph> transitions(double motion_m) const;
  double motion_estimate() const;  // TransitionGraph::typical_motion of the map, made on first use
  std::vector<Belief> posteriors(SequenceFilter filter, const FilterParameters& parameters, const TransitionGraph& graph,
                                 std::span<const Ranking> candidates) const;
  Ranking posterior_ranking(const FrameDescription& description, std::span<const float> room, const Belief& posterior,
                            int top_n) const;

 private:
  mutable std::mutex mutex_;
  mutable std::unique_ptr<LocalScoreSource> local_scores_;
  mutable std::unique_ptr<NetVladReferences> netvlad_;
  mutable std::map<double, std::shared_ptr<const TransitionGraph>> transitions_;  // by motion scale
  mutable std::optional<double> motion_estimate_;
};

struct LocalizerAccess {
  static const Localizer::Impl& impl(const Localizer& localizer) { return *localizer.impl_; }
};


}  // namespace fmloc
