#pragma once
// The map file: one SQLite database with a reference sequence's frames (names, image paths, content
// hashes, poses, ground-truth rooms), what was computed for each (image embedding, the raw cosine
// per object label, the room label) and everything needed to compare new images with them: the
// settings and encoder identity they were computed with, each frame's local features (keypoints
// for geometric verification), the object labels with their text
// embeddings, and the text embeddings of the room labels. Writes are transactions, so a map killed
// at any moment holds every frame finished before and nothing half-written.
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "descriptor/frame_description.hpp"
#include "fmloc/descriptor.hpp"
#include "features/local_features.hpp"
#include "fmloc/clip.hpp"
#include "fmloc/core.hpp"

namespace fmloc {

// The shard a map part holds (fmloc map build --shard K/N): its frames are those of the whole
// sequence whose name hashes to index (map/map_shards.hpp), in sequence order.
struct MapShard {
  int index = 0, count = 1;
  std::string frame_list_sha256;  // of the whole sequence's frame names, in order (frame_list_sha256)
  int sequence_frames = 0;        // frames of the whole sequence
  std::string sequence_options;   // what chose them (SequenceOptions), "" for the defaults
  std::vector<int> positions;     // each frame's position in the whole sequence, ascending
  bool operator==(const MapShard&) const = default;
};

// What makes the descriptors of a map comparable with each other and with a query's.
struct MapSettings {
  std::string encoder_identity;       // SceneEncoder::identity()
  std::string model_source;           // the --model the map was built with: a folder or "synthetic:..."
  Precision precision = Precision::Fp32;  // the engine's; stored only when not fp32 (older maps are fp32)
  float logit_scale_exp = 0;
  int embedding_dim = 0;
  std::string prompt_template;        // CLIP prompt for object and room labels: "a photo of a {}"
  std::string room_prompt_template;   // what the room proposer is asked: "I think I see a {l1}, ..."
  std::string room_proposer;          // the proposer's identity
  std::string room_proposer_options;  // JSON of a language-model proposer's options, "" for the built-in one
  std::vector<std::string> room_vocabulary;  // the built-in proposer's room labels, in file order
  std::string room_embedding_source;  // where e(room) of eq. 4 comes from
  std::string room_embedding_options; // JSON of an embedding server ({"url", "model"}), "" for CLIP's text encoder
  // What the build was asked for (MapBuildOptions), or what the map file records.
  int top_k = kDefaultTopK;
  int room_candidates = 0;
  double theta = kDefaultRoomThreshold;  // the default θ of localize
  std::optional<MapShard> shard;  // a map part's; absent for a map of the whole sequence
  bool operator==(const MapSettings&) const = default;
};

// A label with the text embedding of its prompt.
struct MapLabel {
  std::string text;
  std::vector<float> embedding;
  bool operator==(const MapLabel&) const = default;
};

// A frame of the reference sequence as the map knows it.
struct MapFrame {
  std::string name;    // as in poses.csv, unique
  std::string path;    // the image file it was read from
  std::string sha256;  // lower-case hex of the image file's bytes
  std::optional<Pose> pose;
  std::optional<std::string> true_room;
  bool operator==(const MapFrame&) const = default;
};

// The NetVLAD / Patch-NetVLAD model whose descriptors a map stores (map build --netvlad).
struct NetVladModel {
  std::string identity;     // "patchnetvlad sha256:<checkpoint file>": what makes descriptors comparable
  std::string checkpoint;   // where the checkpoint was when the map was built
  std::string config_name;  // the preset or .ini file named (--patchnetvlad-config)
  std::string config_json;  // the configuration's values (patchnetvlad/config_json)
  // What a frame's stored descriptors are tagged with: identity and configuration together.
  std::string descriptor_identity() const { return identity + " " + config_json; }
  bool operator==(const NetVladModel&) const = default;
};

// One frame's NetVLAD descriptor and its patch descriptors: per patch size, in the configuration's
// order, `patches[p]` columns of `dim` rows (PatchFeatures' layout), one after the other in `data`.
struct NetVladDescriptors {
  std::vector<float> global;
  std::vector<int> patches;
  std::vector<float> data;
  bool operator==(const NetVladDescriptors&) const = default;
};

struct StoredFrame {
  MapFrame frame;
  std::optional<FrameDescription> description;  // absent until computed
};

// The one writer of a map: an exclusive lock on MAP.lock, held from construction to destruction,
// with the holder's process id in it for the message another writer gets. Throws fmloc::Error
// naming the map and the holder when another writer has it. The kernel drops the lock with the
// process, so a killed build leaves no stale lock. Taken before slow work (loading a model), so
// that a second writer refuses at once rather than after that work.
class MapWriterLock {
 public:
  explicit MapWriterLock(const std::filesystem::path& map);
  ~MapWriterLock();
  MapWriterLock(MapWriterLock&& other) noexcept;
  MapWriterLock& operator=(MapWriterLock&&) = delete;
  MapWriterLock(const MapWriterLock&) = delete;
  MapWriterLock& operator=(const MapWriterLock&) = delete;

  const std::filesystem::path& map() const { return map_; }

 private:
  std::filesystem::path map_, path_;
  int fd_ = -1;
};

// Calls are serialized, so one store may be shared by several threads. After a clean close the map
// is the one file; a writer killed mid-transaction leaves a "-journal" beside it, which the next
// ReadWrite open rolls back (a ReadOnly open refuses the map until then).
class MapStore {
 public:
  enum class Mode {
    ReadOnly,   // the file must exist and be a map; nothing is ever written
    ReadWrite,  // creates an empty map when the file does not exist
  };

  // Throws fmloc::Error naming the file when it cannot be opened, is not an SQLite file, or is a
  // database that is not an fmloc map (or of a newer format version).
  static MapStore open(const std::filesystem::path& file, Mode mode);
  // ReadWrite, under a lock already held for the file.
  static MapStore open(MapWriterLock writer);
  ~MapStore();
  MapStore(MapStore&&) noexcept;
  MapStore& operator=(MapStore&&) noexcept;

  const std::filesystem::path& file() const;

  // Absent for a map that was never started.
  std::optional<MapSettings> settings() const;
  // Starts the map over: deletes every frame, label, room label and cached answer, stores the
  // settings and the object labels. One transaction.
  void reset(const MapSettings& settings, std::span<const MapLabel> labels);

  std::vector<MapLabel> labels() const;  // in label order
  // Appends labels (their text must be new) and extends every described frame's cosines with
  // new_cosines[f], f indexing frames() (ignored for frames without a description; each row has
  // labels.size() values). One transaction.
  void append_labels(std::span<const MapLabel> labels, std::span<const std::vector<float>> new_cosines);

  // Makes the stored frame list the given one, in its order: a stored frame with the same name,
  // path and sha256 keeps its description (pose and room are updated), any other loses it; frames
  // not in the list are deleted. One transaction.
  void sync_frames(std::span<const MapFrame> frames);
  std::vector<StoredFrame> frames() const;  // in the order of the last sync_frames
  // Stores descriptions, each for frames()[index]. One transaction.
  void put_descriptions(std::span<const std::pair<int, FrameDescription>> descriptions);

  // The local features of frames()[f] that `extractor` (local_feature_identity) made, nullopt where
  // there are none of that extractor. They stay with a frame as long as its image does.
  std::vector<std::optional<LocalFeatures>> local_features(const std::string& extractor) const;
  // Stores features, each for frames()[index], replacing those of another extractor. One transaction.
  void put_local_features(const std::string& extractor, std::span<const std::pair<int, LocalFeatures>> features);

  // The NetVLAD model the map's descriptors come from; absent for a map built without --netvlad.
  std::optional<NetVladModel> netvlad_model() const;
  // The NetVLAD descriptor of frames()[f] of that model, nullopt where it has none. The patch
  // descriptors stay in the file: patch_descriptors reads one frame's when it is needed.
  std::vector<std::optional<std::vector<float>>> netvlad_descriptors() const;
  // Frame f's patch descriptors (global left empty), of `dim` rows; nullopt where it has none.
  std::optional<NetVladDescriptors> patch_descriptors(int frame, int dim) const;
  // Bytes of the frames' patch descriptors, summed over the frames that have them.
  std::int64_t patch_descriptor_bytes() const;
  // Records the model (a map of version 2 becomes version 3) and stores descriptors, each for
  // frames()[index]; descriptors of another model are removed first. One transaction.
  void put_netvlad(const NetVladModel& model, std::span<const std::pair<int, NetVladDescriptors>> descriptors);

  // Text embeddings of room labels (the proposer's vocabulary and every room chosen), by label.
  std::vector<MapLabel> room_labels() const;  // sorted by text
  void put_room_labels(std::span<const MapLabel> labels);  // a label already stored keeps its embedding

  // A cache of answers from servers (language models, embedding APIs), under a key the caller
  // derives from the request.
  std::optional<std::string> cached_answer(const std::string& key) const;
  std::map<std::string, std::string> cached_answers() const;  // every one, by key
  void put_cached_answer(const std::string& key, const std::string& answer);

  // Data computed from the map and kept with it so that opening it need not compute it again (a
  // search index, the sequence filter's transitions), under a key naming what and with which
  // parameters. Every write of frames, labels, descriptions or NetVLAD descriptors deletes all of
  // it, so what is found is current. nullopt where none is stored under the key.
  std::optional<std::vector<std::byte>> derived(const std::string& key) const;
  bool has_derived(const std::string& key) const;  // without reading it
  // Stores data under the key, replacing what was there (a map becomes version 4). One transaction.
  void put_derived(const std::string& key, std::span<const std::byte> data);

 private:
  struct Impl;
  explicit MapStore(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace fmloc
