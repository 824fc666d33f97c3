#pragma once
// fmloc's API for robot programs: build a map from a reference sequence (images with camera
// poses), open it, and localize new images against it with FM-Loc's semantic descriptors, local
// features, or the paper's joint rule of the two.
//
//   fmloc::build_map("office/reference", "office.fmloc", {.model = "clip-vit-base-patch32"});
//   const fmloc::Map map = fmloc::Map::open("office.fmloc");
//   fmloc::Localizer localizer(map);        // loads the model the map was built with
//   fmloc::Localization where = localizer.localize("frame.jpg");
//   if (where.known()) use(where.matches[0].pose);
//
// A Map is read-only once opened and a Localizer may be called from several threads at once.
// Errors are fmloc::Error with a one-line message that names the file and the problem.
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "fmloc/error.hpp"
#include "fmloc/pose.hpp"

namespace fmloc {

struct MapBuildOptions {
  std::string model;                    // a CLIP model folder (Hugging Face or OpenCLIP layout)
  std::vector<std::string> labels;      // the object list; empty: the shipped COCO + indoor lists
  std::string prompt = "a photo of a {}";
  int top_k = 5;                        // objects per descriptor
  int room_candidates = 5;              // room labels the built-in proposer offers CLIP per image
  double theta = 0.75;                  // the room threshold θ of the paper's eq. 4
  bool rebuild = false;                 // start over a map built with another model or settings
  int threads = 0;                      // 0: all cores
  int batch_size = 16;
  std::function<void(int done, int total)> on_progress;
};

// Describes every image of the sequence folder (poses.csv, TUM rgb.txt + groundtruth.txt, or images
// alone) into the map file; resumes an interrupted build of the same map.
void build_map(const std::filesystem::path& sequence_dir, const std::filesystem::path& map_file,
               const MapBuildOptions& options);

class Map {
 public:
  static Map open(const std::filesystem::path& file);
  std::size_t size() const;                 // reference frames
  std::string model() const;                // the model source the map was built with
  std::vector<std::string> labels() const;  // the object list

 private:
  friend class Localizer;
  struct Impl;
  explicit Map(std::shared_ptr<const Impl> impl);
  std::shared_ptr<const Impl> impl_;
};

struct DetectedObject {
  std::string label;
  float score;  // s(l): softmax over the label list
};

struct ReferenceMatch {
  std::string reference;     // the reference image's name, as in its poses.csv
  std::optional<Pose> pose;  // its camera pose: the query's position estimate
  double score;              // what the mode ranks by (MatchMode)
  double object_score, room_score;  // S_obj and S_room of the pair: S_sem = S_obj + S_room
};

// How a query is matched (fmloc localize --mode):
enum class MatchMode {
  Semantic,    // S_sem = S_obj + S_room, the paper's eq. 2
  Local,       // S_pat: ORB keypoints verified with RANSAC (inliers) over a candidate set
  Joint,       // the paper's rule of the two, S_pat normalized online: by the highest best-match
               // S_pat of the images this Localizer has localized so far
  ClipGlobal,  // the cosine of the CLIP image embeddings
};

struct Localization {
  std::string room;                     // the query's room label
  std::vector<DetectedObject> objects;  // its top-k objects, best first
  std::vector<ReferenceMatch> matches;  // best first; empty when below min_score
  bool known() const { return !matches.empty(); }
};

struct LocalizerOptions {
  int top_n = 1;                          // matches per query
  std::optional<double> min_score;        // below this best score a query is unknown
  std::optional<double> theta;            // default: the map's
  std::optional<int> top_k;               // default: the map's
  std::vector<std::string> landmarks;     // when given, descriptors keep only these labels
  std::optional<std::string> model;       // where the map's model is now, if it moved
  int threads = 0;
  MatchMode mode = MatchMode::Semantic;
  int local_candidates = 20;              // Local, Joint: references verified per query, the top
                                          // this many by image-embedding cosine and by S_sem
};

class Localizer {
 public:
  explicit Localizer(const Map& map, const LocalizerOptions& options = {});
  ~Localizer();
  Localizer(Localizer&&) noexcept;
  Localizer& operator=(Localizer&&) noexcept;

  // Joint: images localized at the same moment from several threads may not see each other's
  // local scores in the normalizer.
  Localization localize(const std::filesystem::path& image) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace fmloc
