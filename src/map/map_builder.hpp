#pragma once
// `fmloc map build`: describes every frame of a reference sequence into a map file, in batches that
// are each stored in one transaction, so that a build killed at any moment resumes where it stopped
// when run again, and gives the same map as an uninterrupted one.
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "descriptor/room_proposer.hpp"
#include "descriptor/scene_encoder.hpp"
#include "llm/http_client.hpp"
#include "map/map_store.hpp"
#include "fmloc/core.hpp"
#include "fmloc/sequence.hpp"

namespace fmloc {

// Sets the built-in proposer's vocabulary and candidate count, and its identity with them.
void set_vocabulary_proposer(MapSettings& settings, std::vector<std::string> vocabulary, int candidates);
// The room embedding source of CLIP's text encoder, the settings' default.
inline constexpr const char* kClipRoomEmbeddings =
    "the vision-language model's text encoder (the --prompt of each room label)";
// The shipped object list: data/coco_labels.txt, then data/indoor_labels.txt.
std::vector<std::string> default_object_labels();
// The shipped room vocabulary: data/room_labels.txt.
std::vector<std::string> default_room_labels();

struct MapBuildRequest {
  Sequence sequence;
  // The settings to build with; encoder_identity, logit_scale_exp and embedding_dim are the
  // encoder's, filled in by build_map.
  MapSettings settings;
  std::vector<std::string> labels;  // the object list
  bool rebuild = false;             // start over when the map was built with other settings
  // Extract each image's local features too (for local and joint matching); ignored for an
  // encoder that reads no image files (the simulator).
  bool local_features = true;
  double server_deadline_s = HttpOptions{}.deadline_s;  // per request to a language-model or embedding server
  // NetVLAD and patch descriptors of each frame too, after the descriptions (map build --netvlad).
  struct NetVlad {
    NetVladModel model;
    std::function<NetVladDescriptors(const Frame&)> extract;
  };
  std::optional<NetVlad> netvlad;
};

struct MapBuildProgress {
  // Build: the descriptions and local features; then NetVlad, when asked for, with done the frames
  // that have NetVLAD descriptors.
  Progress::Step step = Progress::Step::Build;
  int done = 0, total = 0;  // frames with a description (and local features, when asked for), of all
  int encoded = 0;          // frames described by this run
  int featured = 0;         // frames given local features by this run
  int netvlad_described = 0;  // frames given NetVLAD descriptors by this run
  int processed = 0;        // frames this run described or gave local features, for the rate
  double seconds = 0;       // since this run started encoding
  MapBuildProfile profile;  // all but model_load_s, which is the caller's
};

// The frames are decoded, preprocessed and given local features on a prefetch thread, one batch
// ahead of the encoder; the map is the one a build without it gives. Throws fmloc::Error, before
// writing anything, when the map holds descriptors of other settings (unless rebuild) and for
// settings that cannot work; image errors name the image. on_progress
// comes after each stored batch; when it returns false the build stops there and throws
// fmloc::Cancelled (running it again resumes). The room proposer is the one the settings name
// (map/room_proposers.hpp); its answers are cached in the map. The map is the one `writer` locks.
MapBuildProgress build_map(const MapBuildRequest& request, MapWriterLock writer, SceneEncoder& encoder,
                           const std::function<bool(const MapBuildProgress&)>& on_progress);

// The content hash a map records for a frame: of its image file, or for an encoder that reads no
// files (the simulator) of the encoder's identity and the frame's name.
std::string frame_content_hash(const Frame& frame, const SceneEncoder& encoder);

// Why a map with settings `stored` cannot take descriptors made with `wanted`, or "" when it can.
std::string settings_mismatch(const MapSettings& stored, const MapSettings& wanted);

}  // namespace fmloc
