#pragma once
// fmloc's API: build a map from a reference sequence (images with camera poses), open it, and
// localize new camera frames against it with FM-Loc's semantic descriptors, local features, or the
// paper's joint rule of the two. This is the one place the pipeline is put together: the fmloc
// command line and the Python package are built on it.
//
//   fmloc::build_map("office/reference", "office.fmloc", {.model = "clip-vit-base-patch32"});
//   const fmloc::Map map = fmloc::Map::open("office.fmloc");
//   const fmloc::Localizer localizer(map);   // loads the model the map was built with
//   fmloc::Localization where = localizer.localize("frame.jpg");
//   if (where.known()) use(where.matches[0].pose);
//
// A robot localizing the frames of its camera along its path keeps the state that depends on
// earlier frames in a Trajectory:
//
//   fmloc::Trajectory path(localizer);
//   for (;;) {
//     cv::Mat bgr = camera.grab();
//     fmloc::Localization here = path.localize(fmloc::ImageView{bgr.data, bgr.cols, bgr.rows, bgr.step,
//                                                               fmloc::PixelFormat::BGR8});
//   }
//
// Threads: a Map and a Localizer may be used from several threads at once. Concurrent calls take
// turns on the vision-language model (each encoding uses every thread the options allow) and match
// in parallel. A Trajectory's calls from several threads take turns: it is one path, in the order
// the calls come.
//
// Errors are fmloc::Error with a one-line message naming the file, or the option as
// Struct::field; fmloc::Cancelled when a progress callback asked to stop.
#include <array>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "fmloc/clip.hpp"
#include "fmloc/core.hpp"
#include "fmloc/export.hpp"
#include "fmloc/image.hpp"
#include "fmloc/descriptor.hpp"
#include "fmloc/results.hpp"
#include "fmloc/sequence.hpp"
#include "fmloc/version.hpp"

namespace fmloc {

// ---- Labels ------------------------------------------------------------------------------------

// One label per line; blank lines and lines starting with '#' are skipped, surrounding whitespace
// is trimmed. A duplicate label or a file without labels is an error naming the file and line.
FMLOC_API std::vector<std::string> read_label_file(const std::filesystem::path& file);
// base followed by extra; a label of extra already in base is an error naming extra_source.
FMLOC_API std::vector<std::string> extend_labels(std::vector<std::string> base, const std::vector<std::string>& extra,
                                       const std::string& extra_source);
// The shipped object list: the 80 COCO classes, then the indoor objects (data/indoor_labels.txt).
FMLOC_API std::vector<std::string> default_object_labels();
// The shipped room vocabulary of the built-in room proposer (data/room_labels.txt).
FMLOC_API std::vector<std::string> default_room_labels();

// ---- Progress ----------------------------------------------------------------------------------

// Progress and ProgressCallback: fmloc/core.hpp (align.hpp reports through them too).

// ---- Building a map ----------------------------------------------------------------------------

// The room proposer of the paper: a language model on an OpenAI-compatible server (llama-server,
// Ollama, vLLM, OpenAI). The API key comes from FMLOC_LLM_API_KEY, else OPENAI_API_KEY.
struct FMLOC_API LlmOptions {
  std::string url;  // http://host:port, a trailing /v1 allowed; empty: the built-in proposer
  std::string model;
  std::string api = "completions";  // or "chat"
  int samples = 5;                  // completions per image
  double temperature = 0.7;
};

// The longest a request to a language-model or embedding server may take, answer included (a
// server that sends a byte now and then cannot hold a run longer); answers are at most 64 MiB.
inline constexpr double kDefaultServerDeadline = 300;

// e(room) of eq. 4 from a server's /v1/embeddings (as the paper took GPT-3's) instead of CLIP's
// text encoder.
struct FMLOC_API EmbeddingServerOptions {
  std::string url;  // empty: CLIP's text encoder
  std::string model;
};

// How the clip-global ranking and the local and joint candidates find a query's references of the
// most similar image embedding (docs/guide.md, "Large maps"): over every reference, or through
// the map's stored inverted-file index (index_map), whose candidates are then ranked exactly.
enum class GlobalIndexKind {
  Auto,   // the stored index on maps of exact_below references or more, else every reference
  Exact,  // every reference
  Ivf,    // the stored index, whatever the map's size (an error where the map has none)
};
// "auto", "exact", "ivf".
FMLOC_API std::string_view global_index_kind_name(GlobalIndexKind kind);
FMLOC_API GlobalIndexKind parse_global_index_kind(std::string_view name);

struct FMLOC_API GlobalIndexOptions {
  GlobalIndexKind kind = GlobalIndexKind::Auto;
  int exact_below = 50000;  // Auto: smaller maps are searched exactly (and map build, merge index larger ones)
  int nprobe = 32;          // lists searched per query (FAISS's IndexIVF default: 1)
  int nlist = 0;            // building: lists; 0: sqrt(references) (FAISS's guide: 4-16 sqrt(N))
  // Throws fmloc::Error naming the first option out of range as Struct::field (options.hpp's table).
  void check() const;
};

struct FMLOC_API MapIndexSummary {
  int references = 0, lists = 0;
  std::size_t bytes = 0;  // stored
};

// Builds the global index over the map's reference image embeddings (FAISS's k-means on a sample,
// then each reference's list) and stores it in the map, replacing one there, with the sequence
// filter's transitions at the default motion scale. They stay until the map's frames, labels or
// descriptions change (the map's derived data).
FMLOC_API MapIndexSummary index_map(const std::filesystem::path& map_file, const GlobalIndexOptions& options = {});

struct FMLOC_API MapBuildOptions {
  std::string model;                // a CLIP model folder or a pulled hub repository id
  std::vector<std::string> labels;  // the object list; empty: default_object_labels()
  std::string prompt = std::string(kDefaultPrompt);  // CLIP prompt of object and room labels; {} is the label
  int top_k = kDefaultTopK;         // objects per descriptor
  // What the room proposer is asked: {l1}..{l9} are the image's best objects, {objects} all of its
  // top-k joined by ", ".
  std::string room_prompt = std::string(kDefaultRoomPrompt);
  std::vector<std::string> room_labels;  // the built-in proposer's vocabulary; empty: default_room_labels()
  int room_candidates = 5;               // room labels the built-in proposer offers CLIP per image
  double theta = kDefaultRoomThreshold;  // the room threshold θ of eq. 4 (1 turns the room term off)
  LlmOptions llm;                        // rooms from a language model instead of the built-in proposer
  EmbeddingServerOptions embeddings;     // room embeddings from a server instead of CLIP
  double server_deadline_s = kDefaultServerDeadline;  // seconds per request to those servers
  bool rebuild = false;                  // start over a map built with another model or settings
  bool skip_unmatched_tum_frames = false;  // drop TUM images without a pose within 20 ms (SequenceOptions)
  GlobalIndexOptions index;              // a finished map of index.exact_below frames or more keeps its index and transitions
  bool local_features = true;            // store ORB keypoints too, for local and joint matching
  // "K/N": describe only shard K (0..N-1) of N into a map part for merge_maps, the frames split by
  // a hash of their name; "auto": K and N from a Slurm job array's SLURM_ARRAY_TASK_* variables;
  // "": the whole sequence.
  std::string shard;
  // A Patch-NetVLAD checkpoint (official format): store each frame's NetVLAD descriptor and its
  // patch descriptors too, for the netvlad and patchnetvlad modes; the same build with it adds them
  // to a map built without. Empty: none.
  std::string netvlad;
  std::string patchnetvlad_config = "speed";  // its configuration: a preset or an .ini file
  ClipOptions engine;                    // threads, batch size, weight layout, image size limit, precision
  ProgressCallback on_progress;
  // Throws fmloc::Error naming the first option out of range as Struct::field (options.hpp's table).
  void check() const;
};

struct FMLOC_API MapBuildSummary {
  int frames = 0;
  int encoded = 0;           // frames described by this call
  int already_described = 0;
  int featured = 0;          // frames given local features by this call
  MapBuildProfile profile;   // where this call's time went
  int image_folders = 0;     // a folder of images alone: the folders its images are in (Sequence)
  int netvlad_described = 0; // frames given NetVLAD and patch descriptors by this call
};

// Describes every image of the sequence folder (poses.csv, TUM rgb.txt + groundtruth.txt, images
// alone, or the VPR-datasets layout) into the map file, one transaction per batch: an interrupted
// build (killed, or stopped through on_progress) resumes when called again with the same options,
// and gives the map an uninterrupted one gives. A map built with another model or other settings
// is refused unless options.rebuild.
FMLOC_API MapBuildSummary build_map(const std::filesystem::path& sequence_dir, const std::filesystem::path& map_file,
                          const MapBuildOptions& options);

struct FMLOC_API MapMergeOptions {
  bool allow_missing = false;  // merge the parts given although some shards are missing
  GlobalIndexOptions index;    // a merged map of index.exact_below frames or more keeps its index and transitions
  // Throws fmloc::Error naming the first option out of range as Struct::field (options.hpp's table).
  void check() const;
};

struct FMLOC_API MapMergeSummary {
  int parts = 0, shards = 0, frames = 0;
  std::vector<int> missing_shards;  // merged without them (MapMergeOptions::allow_missing)
};

// Joins the map parts of a sharded build (MapBuildOptions::shard) into the map one build of the
// whole sequence gives: the same `map export` and localization, when the rooms come from the
// built-in proposer (rooms from a language model match only where the parts got the same answers).
// Checks first that every part is finished and of one build (model, settings, labels, precision,
// frame list, sequence options, local features) and that together they hold each frame once and
// every shard (unless options.allow_missing); throws fmloc::Error naming what differs or is missing.
// Writes map_file atomically (a temporary file beside it, renamed over it).
FMLOC_API MapMergeSummary merge_maps(std::span<const std::filesystem::path> parts,
                                     const std::filesystem::path& map_file, const MapMergeOptions& options = {});

struct FMLOC_API AddLabelsOptions {
  std::optional<std::string> model;  // where the map's model is now, if it moved (the same model)
  ClipOptions engine;
  bool allow_precision_mismatch = false;  // encode at another engine.precision than the map's
  std::string labels_source = "the added labels";  // where the labels come from, for messages
  // Throws fmloc::Error naming the first option out of range as Struct::field (options.hpp's table).
  void check() const;
};

// Adds labels to the map's object list, encoding only the new label texts; every frame's cosines
// come from its stored image embedding. One transaction. A label the map has already is an error.
FMLOC_API void add_labels(const std::filesystem::path& map_file, std::span<const std::string> labels,
                const AddLabelsOptions& options = {});

// ---- Reading a map -----------------------------------------------------------------------------

// What `fmloc map info` prints; also for a map whose build has not finished.
struct FMLOC_API MapInfo {
  std::filesystem::path file;
  int frames = 0, described = 0, posed = 0, with_local_features = 0;
  std::string model;             // the model source the map was built with
  std::string model_identity;    // what makes its descriptors comparable ("clip sha256:...")
  Precision precision = Precision::Fp32;  // the engine precision it was built at
  int embedding_dim = 0;
  float logit_scale_exp = 0;
  int labels = 0;
  std::string prompt, room_prompt;
  int top_k = 0;
  std::string room_proposer, room_embeddings;
  double theta = 0;
  std::string local_feature_extractor;
  // NetVLAD (map build --netvlad): the checkpoint and configuration, and the frames described.
  std::string netvlad_checkpoint, netvlad_identity, patchnetvlad_config;
  int with_netvlad = 0;
  std::int64_t patch_descriptor_bytes = 0;  // of every frame together
  std::map<std::string, int> true_rooms, rooms_found;  // frames per room ("(none)": no room found)
};
FMLOC_API MapInfo map_info(const std::filesystem::path& map_file);

// Writes one line per frame, sorted by image name: its hash, pose, ground-truth and detected room,
// the room candidates, the top-k objects with their scores, and SHA-256 digests of the stored image
// embedding and cosines, so that two maps with equal exports hold the same numbers.
FMLOC_API void export_map(const std::filesystem::path& map_file, const std::filesystem::path& csv_file);

// ---- Searching a map in words --------------------------------------------------------------------

// Where is the coffee machine? Map::search and Localizer::search rank the map's frames by the CLIP
// cosine of the prompt-filled text with each frame's stored image embedding, and its rooms by the
// mean of their best frames' cosines (docs/guide.md has the measurements behind both).
enum class SearchBy { Frame, Room };
FMLOC_API std::string_view search_by_name(SearchBy by);  // "frame", "room"
// Throws fmloc::Error for any other name.
FMLOC_API SearchBy parse_search_by(std::string_view name);

// How a text that is one of the map's object labels is scored: by its cosine alone, or fused with
// the label score s(l) the map stores (the softmax over the label list) by the mean of the two
// rank percentiles.
enum class SearchLabelScores { Cosine, Fused };
FMLOC_API std::string_view search_label_scores_name(SearchLabelScores scores);  // "cosine", "fused"
FMLOC_API SearchLabelScores parse_search_label_scores(std::string_view name);

struct FMLOC_API SearchOptions {
  int top = 5;                         // results per text
  SearchBy by = SearchBy::Frame;       // what is ranked
  std::optional<std::string> prompt;   // {} is the text; default: the map's prompt
  int room_frames = 3;                 // a room's score: the mean of its best this many frames' scores
  SearchLabelScores label_scores = SearchLabelScores::Cosine;
  // Throws fmloc::Error naming the first option out of range as Struct::field (options.hpp's table).
  void check() const;
};

struct FMLOC_API FrameHit {
  std::string name;          // the reference image's name, as in its poses.csv
  std::optional<Pose> pose;
  std::string room;          // the room fmloc found in it (what it shows); "" for none
  double score;              // the cosine (fused: the mean rank percentile, 1 best)
};

struct FMLOC_API RoomHit {
  std::string room;
  double score;                            // the mean of its best frames' scores
  std::vector<FrameHit> frames;            // those frames (SearchOptions::room_frames), best first
  std::optional<std::array<double, 3>> centroid;  // the mean position of its posed frames
};

// One text's ranking, best first: frames (SearchBy::Frame) or rooms (SearchBy::Room).
struct FMLOC_API SearchResult {
  std::string text;
  SearchBy by = SearchBy::Frame;
  std::vector<FrameHit> frames;
  std::vector<RoomHit> rooms;
};

// The results as fmloc search --json prints them (docs/formats.md): a JSON array with one object
// per text, and a newline.
FMLOC_API std::string search_json(std::span<const SearchResult> results);

// A built map, loaded once and shared: copies of a Map and every Localizer made from it share one
// copy of its frames and descriptors. Opening and localizing never write the map file, so a map in
// a read-only folder works.
class FMLOC_API Map {
 public:
  // Throws fmloc::Error naming the file for a file that is not a map, or one that was never built
  // or is unfinished (run build_map again).
  static Map open(const std::filesystem::path& file);

  const std::filesystem::path& file() const;
  std::size_t size() const;                 // reference frames
  std::string model() const;                // the model source the map was built with
  std::vector<std::string> labels() const;  // the object list
  std::vector<Frame> frames() const;        // name, image path, pose, ground-truth room; in map order
  Matrix embeddings() const;                // [frames, embedding dim]: the image embeddings, unit rows
  MapInfo info() const;
  // Each text's ranking of the map's frames or rooms (see SearchOptions). Loads the map's model
  // for the call; a Localizer keeps it loaded (Localizer::search).
  std::vector<SearchResult> search(std::span<const std::string> texts, const SearchOptions& options = {}) const;

  struct Impl;  // opaque

 private:
  friend struct MapAccess;
  explicit Map(std::shared_ptr<const Impl> impl);
  std::shared_ptr<const Impl> impl_;
};

// The frames to localize against the map, read as read_sequence reads them, with their image files
// required (SequenceOptions::require_image_files) where the map's model reads images.
FMLOC_API Sequence read_queries(const Map& map, const std::filesystem::path& dir, SequenceOptions options = {});

// ---- Localizing --------------------------------------------------------------------------------

// Which way a score file's scores are better.
enum class LocalScoreOrder {
  Higher,  // scores >= 0, higher is better (the default)
  Lower,   // scores of any sign, lower is better: S_pat = (the maximum over the file) - s
};
FMLOC_API std::string_view local_score_order_name(LocalScoreOrder order);
FMLOC_API LocalScoreOrder parse_local_score_order(std::string_view name);

// S_pat from another program (Patch-NetVLAD, NetVLAD) instead of ORB features. Scores of every
// pair make every reference a candidate of local and joint matching; scores of some pairs (each
// query's candidates) add those: a pair they leave out is no candidate of the local match, and its
// Ŝ_pat in the joint rule is 0. The formats are docs/formats.md's.
struct FMLOC_API LocalScoresOptions {
  // A CSV file with a header row of reference image names and a first column of query image names,
  // or a CSV with the header query,reference,score and a row per listed pair, or a .npy file of
  // shape (queries, references) in query_names and map order, or a 1-D .npy of the scores of the
  // pairs file's pairs.
  std::filesystem::path file;
  // Or the matrix itself, row-major [queries, references] in query_names and map order.
  std::vector<float> matrix;
  // The queries of the rows, matched with the frames' names (a CSV file names its own; a .npy
  // file needs them); empty for the matrix: its rows are the frames in the order they are
  // localized (a Trajectory's, or a batch's).
  std::vector<std::string> query_names;
  bool are_distances = false;  // the scores are distances d: S_pat = 1 / (1 + d)
  LocalScoreOrder order = LocalScoreOrder::Higher;  // not Lower with are_distances
  // A 1-D .npy file's pairs, in hloc's pairs format: "query reference" per line, in the array's order.
  std::filesystem::path pairs;
  bool given() const { return !file.empty() || !matrix.empty(); }
};

// Where local and joint matching take S_pat from.
enum class LocalSource {
  Orb,           // the map's ORB keypoints verified against the query's (the synthetic world: simulated)
  PatchNetVlad,  // Patch-NetVLAD (the map's descriptors, map build --netvlad): I_p is its reranked
                 // top-1 among NetVLAD's candidates, S_pat(i, r) = -sum_p w_p raw_p(i, r), its
                 // weighted score before the per-query z-scores; computed for every reference the
                 // joint rule compares, the semantic match included, candidate of NetVLAD or not
  File,          // LocalizerOptions::local_scores
};
// "orb", "patchnetvlad", "file".
FMLOC_API std::string_view local_source_name(LocalSource source);
FMLOC_API LocalSource parse_local_source(std::string_view name);

// The per-user answer cache (LocalizerOptions::answer_cache, LabelSuggestOptions::answer_cache of
// the command line): $XDG_CACHE_HOME/fmloc/answers.sqlite, else ~/.cache/fmloc/answers.sqlite. A
// relative XDG_CACHE_HOME is ignored with a warning (log callback), as the XDG spec says; empty
// when neither gives a folder (in memory).
FMLOC_API std::filesystem::path user_answer_cache();

struct FMLOC_API LocalizerOptions {
  int top_n = 5;                      // matches per frame
  std::optional<double> min_score;    // below this best score a frame is unknown
  std::optional<double> theta;        // default: the map's
  std::optional<int> top_k;           // objects per descriptor; default: the map's
  std::vector<std::string> landmarks; // when given, descriptors keep only these labels, by landmark_rule
  LandmarkRule landmark_rule = LandmarkRule::Intersect;    // also how learn_landmarks removes labels
  LandmarkEmpty landmark_empty = LandmarkEmpty::Fallback;  // a descriptor the landmarks leave empty
  MatchMode mode = MatchMode::Semantic;
  int local_candidates = 20;          // Local, Joint: references verified per frame, the top this
                                      // many by image-embedding cosine and by S_sem
  GlobalIndexOptions index;           // ClipGlobal, Local, Joint: how the image-embedding top is found
  LocalScoresOptions local_scores;    // Local, Joint: S_pat from another program
  // Local, Joint: where S_pat comes from; default: File with local_scores, else Orb.
  std::optional<LocalSource> local_source;
  // PatchNetVlad: NetVLAD candidates reranked per frame; default: the map's configuration's
  // largest n_values_all (PatchNetVladConfig::candidates).
  std::optional<int> patchnetvlad_candidates;
  // Where the map's Patch-NetVLAD checkpoint is now, if it moved (the same file: its hash is checked).
  std::optional<std::string> netvlad;
  std::optional<std::string> model;   // where the map's model is now, if it moved
  // The servers the map names (rooms from a language model, room embeddings) are asked only when
  // given here, in this run: the map may come from anyone, and requests carry the API key and the
  // frames' labels. Without them the answers stored in the map and the answer cache serve, and an
  // answer neither has fails naming the server, before anything is sent.
  std::optional<std::string> llm_url;        // the map's language-model server (or where it is now)
  std::optional<std::string> embedding_url;  // the map's embedding server (or where it is now)
  double server_deadline_s = kDefaultServerDeadline;  // seconds per request to those servers
  // Where answers of those servers are kept between runs (after those the map stores): an SQLite
  // file, opened (created when missing) at the first answer a server is needed for; one that cannot
  // be created is a warning and the answers stay in memory. Empty: in memory, for this Localizer
  // only. The command line's is user_answer_cache().
  std::filesystem::path answer_cache;
  // Several maps: where two join, for the sequence filter. A CSV file with the header
  // map_a,frame_a,map_b,frame_b and a row per pair of reference frames (maps by file name,
  // docs/formats.md); each pair gets a transition as if the two were neighbours. Empty: the
  // filter never moves from one map to another (but by its uniform floor).
  std::filesystem::path map_connections;
  ClipOptions engine;                 // threads, batch size, weight layout, image size limit, precision
  // A map records the precision it was built at; frames encoded at another one are refused unless
  // this is set (their embeddings differ from the map's by the precision's rounding).
  bool allow_precision_mismatch = false;
  ProgressCallback on_progress;       // for batches and trajectories
  // Throws fmloc::Error naming the first option out of range as Struct::field (options.hpp's table).
  void check() const;
};

struct FMLOC_API DetectedObject {
  std::string label;
  float score;  // s(l): softmax over the label list
};

struct FMLOC_API ReferenceMatch {
  std::string reference;            // the reference image's name, as in its poses.csv
  std::optional<Pose> pose;         // its camera pose: the frame's position estimate
  double score;                     // what the mode ranks by
  double object_score, room_score;  // S_obj and S_room of the pair: S_sem = S_obj + S_room
  std::string map;  // localizing against several maps: the reference's map, by its file name; else ""
};

struct FMLOC_API Localization {
  std::string room;                     // the frame's room label
  // Its top-k objects, best first; with landmarks, those the landmark rule leaves (what matching
  // then used when none is left is LocalizerOptions::landmark_empty's choice).
  std::vector<DetectedObject> objects;
  bool landmarks_left_none = false;     // landmarks are given and left the descriptor no object
  std::vector<ReferenceMatch> matches;  // best first; empty when below min_score or refused
  bool known() const { return !matches.empty(); }
};

// RESULTS.csv rows of one localized frame.
FMLOC_API std::vector<ResultRow> result_rows(std::string_view query, const Localization& localization);

class FMLOC_API Localizer {
 public:
  // Loads the map's model (options.model, if it moved) and prepares matching. Throws
  // fmloc::Error for options out of range, naming them as LocalizerOptions::field.
  explicit Localizer(const Map& map, const LocalizerOptions& options = {});
  // Against several maps built with the same model and settings (floors, wings), ranked together
  // as one map holding their references one after the other would rank them; each match names its
  // map (ReferenceMatch::map). Maps of other builds are refused, naming what differs (as
  // merge_maps names it), and so are two maps of one file name. The sequence filter moves between
  // the references of one map only, unless LocalizerOptions::map_connections joins two.
  explicit Localizer(std::span<const Map> maps, const LocalizerOptions& options = {});
  ~Localizer();
  Localizer(Localizer&&) noexcept;
  Localizer& operator=(Localizer&&) noexcept;

  // One frame, on its own: it depends on no other call.
  Localization localize(const ImageInput& frame) const;
  // Several frames, encoded in batches, each on its own; one result per frame, in order.
  std::vector<Localization> localize(std::span<const ImageInput> frames) const;
  // The mode's score of every reference for each frame on its own, as localize ranks them (before
  // top_n and min_score): [frames, map size], in map order (several maps: their references one
  // after the other), for fusing with other methods' scores.
  // Local and joint verify only each frame's candidates (local_candidates, or every reference with
  // local_scores): the others are NaN.
  Matrix scores(std::span<const ImageInput> frames) const;
  // Each text's ranking of the map's frames or rooms, with the texts encoded by the loaded model.
  std::vector<SearchResult> search(std::span<const std::string> texts, const SearchOptions& options = {}) const;

  const Map& map() const;  // the first of several maps
  std::span<const Map> maps() const;
  const LocalizerOptions& options() const;
  // The motion scale of a filter (TrajectoryOptions::filter_motion_m): the value given, else the
  // map's own step, the median distance between consecutive references in map order (metres); 1
  // (reference along the map's order) for a map without reference poses.
  double filter_motion(std::optional<double> filter_motion_m) const;

  struct Impl;  // opaque

 private:
  friend struct LocalizerAccess;
  std::unique_ptr<Impl> impl_;
};

// How a Trajectory combines the evidence of its frames (fmloc localize --filter): a hidden Markov
// model whose states are the map's reference frames. Each frame's scores under the mode become
// likelihoods exp(score / τ), one temperature τ per mode (S_sem: 0.5, inliers: 4, S_sem + Ŝ_pat:
// 0.5, cosine: 0.002; chosen on the synthetic floor, see docs/guide.md) over the mode's candidates
// (semantic, clip-global: the best 64; local, joint: the verified ones), every other reference
// taking the lowest candidate's. Transitions
// follow the map's geometry: a Gaussian in the distance of the reference poses with the motion
// scale as sigma, over each reference's 32 nearest within 3 sigma, cut where the room graph (rooms
// whose references lie within 1.5 m of each other) does not join the two rooms; without reference
// poses the same Gaussian along the map's order. A floor of 0.01 of uniform transitions lets the
// filter recover when the robot is carried elsewhere. A match's score is then its posterior.
enum class SequenceFilter {
  None,       // every frame on its own
  Hmm,        // the forward filter: frame t's posterior uses the frames up to t
  HmmSmooth,  // forward-backward: Trajectory::whole() gives each frame its posterior given every
              // frame (Trajectory::localize, online, is the forward filter)
};
// "none", "hmm", "hmm-smooth".
FMLOC_API std::string_view sequence_filter_name(SequenceFilter filter);
// Throws fmloc::Error for any other name.
FMLOC_API SequenceFilter parse_sequence_filter(std::string_view name);

struct FMLOC_API TrajectoryOptions {
  SequenceFilter filter = SequenceFilter::None;
  // How far the camera moves per frame, metres: the sigma of the transitions' Gaussian. Without
  // reference poses, in references along the map's order. Unset: the map's own step,
  // Localizer::filter_motion (the reference run's step, which is a query run's only where both
  // were taken at the same rate: on the synthetic floor 0.53 m against the queries' 1.36 m).
  std::optional<double> filter_motion_m = 1.0;
  // τ of the emissions, in the units of the mode's score; default: the mode's above. The cosines
  // of a real CLIP model spread differently from the synthetic sensor's: calibrate it there.
  std::optional<double> filter_temperature;
  // Throws fmloc::Error naming the first option out of range as Struct::field (options.hpp's table).
  void check() const;
};

// The frames of one camera path, localized in order (time order: see time_order). What depends on
// earlier frames lives here: the joint rule's normalizer and the sequence filter's belief. Its calls
// take turns (a robot's threads may feed one path); several Trajectories may share a Localizer, and
// the map's transitions, computed on a Localizer's first filtered Trajectory, are shared too.
class FMLOC_API Trajectory {
 public:
  // The localizer must outlive it. Throws fmloc::Error for options out of range, naming them as
  // TrajectoryOptions::field.
  explicit Trajectory(const Localizer& localizer, const TrajectoryOptions& options = {});
  ~Trajectory();
  Trajectory(Trajectory&&) noexcept;
  Trajectory& operator=(Trajectory&&) noexcept;

  // The next frame(s), online: frame t uses only frames up to t (filtered: the forward filter).
  Localization localize(const ImageInput& frame);
  std::vector<Localization> localize(std::span<const ImageInput> frames);
  // Every frame so far, decided over the whole trajectory (joint: normalized by the maximum over
  // all its frames, the paper's rule and fmloc localize's default; Hmm: the forward filter over
  // those scores; HmmSmooth: forward-backward; other modes unfiltered as online).
  std::vector<Localization> whole() const;
  std::size_t size() const;
  const TrajectoryOptions& options() const;
  // The motion scale its filter uses (localizer.filter_motion(options().filter_motion_m)); 0
  // unfiltered.
  double filter_motion() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// ---- Serving -----------------------------------------------------------------------------------

// fmloc serve: the HTTP service that localizes frames against one map (docs/serve.md).
struct FMLOC_API ServeOptions {
  std::string listen = "127.0.0.1:8470";  // host:port; port 0 picks a free one
  // A file holding the token every route but /healthz needs; required beyond loopback.
  std::filesystem::path token_file;
  // The folder of the map's reference images: thumbnails are served for images inside it only.
  std::filesystem::path image_folder;
  int workers = 8;                 // threads answering connections
  int queue = 16;                  // connections waiting for a worker; beyond them: 503
  std::uint64_t max_body_bytes = 16ull << 20;
  double read_timeout_s = 10, write_timeout_s = 10;
  double trajectory_idle_s = 600;  // a trajectory without frames for this long is ended
  int max_trajectories = 32;
  int max_subscribers = 4;         // /v1/events streams, each holding a worker: below workers
  int localizer_variants = 2;      // localizers for other query options, each with its model
  // Throws fmloc::Error naming the first option out of range as Struct::field (options.hpp's table).
  void check() const;
};

}  // namespace fmloc
