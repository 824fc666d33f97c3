#include "map/map_builder.hpp"

#include <fmt/format.h>

#include <chrono>
#include <map>
#include <set>

#include "descriptor/describer.hpp"
#include "descriptor/label_list.hpp"
#include "fmloc/error.hpp"
#include "features/local_features.hpp"
#include "io/data_files.hpp"
#include "io/parallel.hpp"
#include "io/sha256.hpp"
#include "map/map_labels.hpp"
#include "map/room_embeddings.hpp"
#include "map/room_proposers.hpp"

namespace fmloc {
namespace {

// The map's labels may have grown by `map add-labels` since the build started: the build's list
// must be where they begin.
std::string labels_mismatch(const std::vector<std::string>& stored, const std::vector<std::string>& wanted) {
  if (wanted.size() > stored.size())
    return fmt::format("the map has {} object labels, the build {}", stored.size(), wanted.size());
  for (std::size_t i = 0; i < wanted.size(); ++i)
    if (stored[i] != wanted[i])
      return fmt::format("object label {} is \"{}\" in the map, \"{}\" in this build", i + 1, stored[i], wanted[i]);
  return "";
}

}  // namespace

void set_vocabulary_proposer(MapSettings& settings, std::vector<std::string> vocabulary, int candidates) {
  settings.room_vocabulary = std::move(vocabulary);
  settings.room_candidates = candidates;
  settings.room_proposer = vocabulary_proposer_identity(settings.room_vocabulary.size(), candidates);
}

std::vector<std::string> default_object_labels() {
  const std::filesystem::path indoor = find_data_file("indoor_labels.txt");
  return extend_labels(read_label_file(find_data_file("coco_labels.txt")), read_label_file(indoor), indoor.string());
}

std::vector<std::string> default_room_labels() { return read_label_file(find_data_file("room_labels.txt")); }

std::string frame_content_hash(const Frame& frame, const SceneEncoder& encoder) {
  if (encoder.reads_image_files()) return sha256_file_hex(frame.image);
  return sha256_hex(encoder.identity() + '\n' + frame.name);
}

std::string settings_mismatch(const MapSettings& stored, const MapSettings& wanted) {
  auto differs = [](const char* what, const auto& a, const auto& b) {
    return fmt::format("it was built with {} {}, this build asks for {}", what, a, b);
  };
  if (stored.encoder_identity != wanted.encoder_identity)
    return fmt::format("its descriptors come from another model ({}, this build's model is {})",
                       stored.encoder_identity, wanted.encoder_identity);
  if (stored.precision != wanted.precision)
    return differs("MapBuildOptions::engine.precision", precision_name(stored.precision), precision_name(wanted.precision));
  if (stored.prompt_template != wanted.prompt_template)
    return differs("MapBuildOptions::prompt", '"' + stored.prompt_template + '"', '"' + wanted.prompt_template + '"');
  if (stored.room_prompt_template != wanted.room_prompt_template)
    return differs("MapBuildOptions::room_prompt", '"' + stored.room_prompt_template + '"', '"' + wanted.room_prompt_template + '"');
  if (stored.room_proposer != wanted.room_proposer)
    return differs("the room proposer", stored.room_proposer, wanted.room_proposer);
  if (stored.room_vocabulary != wanted.room_vocabulary) return "it was built with another room vocabulary";
  if (stored.room_embedding_source != wanted.room_embedding_source || stored.room_embedding_options != wanted.room_embedding_options)
    return differs("room embeddings from", stored.room_embedding_source, wanted.room_embedding_source);
  if (stored.top_k != wanted.top_k) return differs("MapBuildOptions::top_k", stored.top_k, wanted.top_k);
  if (stored.room_candidates != wanted.room_candidates)
    return differs("MapBuildOptions::room_candidates", stored.room_candidates, wanted.room_candidates);
  if (stored.theta != wanted.theta) return differs("MapBuildOptions::theta", stored.theta, wanted.theta);
  return "";
}

MapBuildProgress build_map(const MapBuildRequest& request, SceneEncoder& encoder,
                           const std::function<bool(const MapBuildProgress&)>& on_progress) {
  MapSettings wanted = request.settings;
  wanted.encoder_identity = encoder.identity();
  wanted.logit_scale_exp = encoder.logit_scale_exp();
  wanted.embedding_dim = encoder.embedding_dim();
  if (request.labels.empty()) throw Error("map build: the object label list is empty");

  // Every frame's hash before the map is touched: a missing or unreadable image fails here.
  std::vector<MapFrame> frames;
  for (const Frame& frame : request.sequence.frames)
    frames.push_back({frame.name, frame.image.string(), frame_content_hash(frame, encoder), frame.pose, frame.room});

  MapStore store = MapStore::open(request.map_file, MapStore::Mode::ReadWrite);
  const std::optional<MapSettings> stored = store.settings();
  bool start_over = !stored;
  if (stored) {
    std::string problem = settings_mismatch(*stored, wanted);
    if (problem.empty()) problem = labels_mismatch(label_texts(store.labels()), request.labels);
    if (!problem.empty() && !request.rebuild)
      throw Error(fmt::format("{}: {} (MapBuildOptions::rebuild starts the map over)", request.map_file.string(), problem));
    start_over = !problem.empty();
  }
  if (start_over) {
    std::vector<MapLabel> labels = encode_map_labels(encoder, request.labels, wanted.prompt_template);
    std::vector<MapLabel> vocabulary = encode_map_labels(encoder, wanted.room_vocabulary, wanted.prompt_template);
    store.reset(wanted, labels);
    store.put_room_labels(vocabulary);
  }
  store.sync_frames(frames);

  const MapSettings settings = *store.settings();
  const std::vector<MapLabel> labels = store.labels();
  MapAnswerCache cache(store);
  HttpOptions http;
  http.deadline_s = request.server_deadline_s;
  std::unique_ptr<RoomProposer> room_proposer =
      make_room_proposer(settings, labels, store.room_labels(), &cache, std::nullopt, http);
  Describer describer(encoder, *room_proposer, label_texts(labels), embedding_matrix(labels, settings.embedding_dim),
                      embeddings_by_text(store.room_labels()),
                      {settings.prompt_template, settings.room_prompt_template, settings.top_k});

  const std::vector<StoredFrame> stored_frames = store.frames();
  const bool with_features = request.local_features && encoder.reads_image_files();
  const LocalFeatureOptions feature_options;
  const std::string extractor = local_feature_identity(feature_options);
  std::vector<std::optional<LocalFeatures>> stored_features = store.local_features(extractor);
  const auto complete = [&](int f) { return stored_frames[f].description && (!with_features || stored_features[f]); };
  MapBuildProgress progress;
  progress.total = static_cast<int>(stored_frames.size());
  for (int f = 0; f < progress.total; ++f) progress.done += complete(f);
  const auto start = std::chrono::steady_clock::now();
  // Batches are fixed runs of the sequence, so that a resumed build encodes the same batches as an
  // uninterrupted one and gets the same floats.
  const int batch = std::max(1, encoder.batch_size());
  for (int first = 0; first < progress.total; first += batch) {
    std::vector<int> pending, pending_features;
    std::vector<Frame> inputs;
    int incomplete = 0;
    for (int f = first; f < std::min(first + batch, progress.total); ++f) {
      incomplete += !complete(f);
      if (!stored_frames[f].description) {
        pending.push_back(f);
        inputs.push_back(request.sequence.frames[f]);
      }
      if (with_features && !stored_features[f]) pending_features.push_back(f);
    }
    if (incomplete == 0) continue;
    if (!pending.empty()) {
      std::vector<FrameDescription> descriptions = describer.describe(image_inputs(inputs));
      std::vector<MapLabel> new_rooms;
      for (const auto& [text, embedding] : describer.room_embeddings()) new_rooms.push_back({text, embedding});
      store.put_room_labels(new_rooms);
      std::vector<std::pair<int, FrameDescription>> rows;
      for (std::size_t i = 0; i < pending.size(); ++i) rows.emplace_back(pending[i], std::move(descriptions[i]));
      store.put_descriptions(rows);
    }
    if (!pending_features.empty()) {
      std::vector<std::pair<int, LocalFeatures>> rows(pending_features.size());
      parallel_for(static_cast<int>(rows.size()), [&](int i) {
        const int f = pending_features[i];
        rows[i] = {f, extract_local_features(request.sequence.frames[f].image, feature_options)};
      });
      store.put_local_features(extractor, rows);
    }
    progress.done += incomplete;
    progress.encoded += static_cast<int>(pending.size());
    progress.featured += static_cast<int>(pending_features.size());
    progress.processed += incomplete;
    progress.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (on_progress && !on_progress(progress) && progress.done < progress.total)
      throw Cancelled(fmt::format("{}: the build stopped after {} of {} frames; run it again to resume",
                                  request.map_file.string(), progress.done, progress.total));
  }
  // With room embeddings from a server, those of the references' rooms are stored in the map
  // too, so that localizing needs the server only for rooms no reference has (and a map shared
  // without the server still localizes).
  if (!settings.room_embedding_options.empty()) {
    RoomEmbedder rooms(settings, describer.room_embeddings(), &cache, std::nullopt, http);
    std::set<std::string> asked;
    for (const StoredFrame& f : store.frames())
      if (f.description && !f.description->room.empty() && asked.insert(f.description->room).second)
        rooms(f.description->room);
  }
  return progress;
}

}  // namespace fmloc
