#include "map/map_builder.hpp"

#include <fmt/format.h>

#include <chrono>
#include <climits>
#include <exception>
#include <map>
#include <set>

#include "descriptor/describer.hpp"
#include "descriptor/label_list.hpp"
#include "fmloc/core.hpp"
#include "features/local_features.hpp"
#include "io/data_files.hpp"
#include "image/decode.hpp"
#include "image/image_input.hpp"
#include "io/prefetch.hpp"
#include "io/sha256.hpp"
#include "map/map_labels.hpp"
#include "map/map_shards.hpp"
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

double seconds_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

// The seconds since `clock`, which moves on to now.
double lap(std::chrono::steady_clock::time_point& clock) {
  const auto now = std::chrono::steady_clock::now();
  const double seconds = std::chrono::duration<double>(now - clock).count();
  clock = now;
  return seconds;
}

// One batch of the build: its frames (indices into the sequence) that need a description, and those
// that need local features.
struct BatchPlan {
  std::vector<int> pending, pending_features;
  int incomplete = 0;  // frames needing either
};

// A batch as the prefetch thread leaves it for the encoder. Reused batch after batch, so that the
// buffers are allocated once.
struct PreparedBatch {
  Matrix inputs;  // the encoder's input of each pending frame, a row each
  std::vector<std::pair<int, LocalFeatures>> features;  // of the pending_features frames
  // The first image error a build without prefetching meets: describing the batch, then (after
  // storing its descriptions) extracting its local features.
  std::exception_ptr describe_error, features_error;
  double decode_s = 0, preprocess_s = 0, local_features_s = 0;
};

// Decodes each image of the batch once, for both the encoder (when it takes prepared input) and
// ORB, on the prefetch thread alone: the encoder's threads keep the cores.
void prepare_batch(const BatchPlan& plan, const std::vector<Frame>& frames, const SceneEncoder* encoder,
                   const LocalFeatureOptions& feature_options, PreparedBatch& out) {
  out.describe_error = out.features_error = nullptr;
  out.decode_s = out.preprocess_s = out.local_features_s = 0;
  out.features.resize(plan.pending_features.size());
  const int floats = encoder ? encoder->input_floats() : 0;
  const std::size_t rows = encoder ? plan.pending.size() : 0;
  out.inputs.rows = static_cast<int>(rows);
  out.inputs.cols = floats;
  out.inputs.data.resize(rows * floats);  // keeps the capacity of earlier batches
  // Both lists ascend: the frames are visited in order, each once.
  std::size_t next_input = 0, next_features = 0;
  Image decoded;
  while (next_input < rows || next_features < plan.pending_features.size()) {
    const int input_frame = next_input < rows ? plan.pending[next_input] : INT_MAX;
    const int features_frame =
        next_features < plan.pending_features.size() ? plan.pending_features[next_features] : INT_MAX;
    const int f = std::min(input_frame, features_frame);
    const bool describe = input_frame == f, featured = features_frame == f;
    auto clock = std::chrono::steady_clock::now();
    try {
      // The encoder's pixel limit when it reads the image, ORB's (the decoder's default) otherwise.
      decoded = decode_input(ImageInput(frames[f].image, frames[f].name),
                             describe ? encoder->max_image_pixels() : kDefaultMaxImagePixels);
    } catch (...) {
      if (describe) {
        out.describe_error = std::current_exception();
        return;
      }
      if (!out.features_error) out.features_error = std::current_exception();
      ++next_features;
      continue;
    }
    out.decode_s += lap(clock);
    if (describe) {
      encoder->prepare_frame(decoded, out.inputs.row(static_cast<int>(next_input++)));
      out.preprocess_s += lap(clock);
    }
    if (featured) {
      const std::uint64_t pixels = static_cast<std::uint64_t>(decoded.width) * decoded.height;
      try {
        // An image within the encoder's limit but not ORB's fails as it does when decoded for ORB.
        out.features[next_features] = {f, pixels > kDefaultMaxImagePixels
                                              ? extract_local_features(frames[f].image, feature_options)
                                              : extract_local_features(decoded, feature_options)};
      } catch (...) {
        if (!out.features_error) out.features_error = std::current_exception();
      }
      ++next_features;
      out.local_features_s += lap(clock);
    }
  }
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
  if (stored.shard != wanted.shard) return differs("MapBuildOptions::shard", shard_text(stored.shard), shard_text(wanted.shard));
  return "";
}

MapBuildProgress build_map(const MapBuildRequest& request, MapWriterLock writer, SceneEncoder& encoder,
                           const std::function<bool(const MapBuildProgress&)>& on_progress) {
  const auto setup_start = std::chrono::steady_clock::now();
  MapBuildProgress progress;
  MapBuildProfile& profile = progress.profile;
  MapSettings wanted = request.settings;
  wanted.encoder_identity = encoder.identity();
  wanted.logit_scale_exp = encoder.logit_scale_exp();
  wanted.embedding_dim = encoder.embedding_dim();
  if (request.labels.empty()) throw Error("map build: the object label list is empty");

  // Every frame's hash before the map is touched: a missing or unreadable image fails here.
  std::vector<MapFrame> frames;
  for (const Frame& frame : request.sequence.frames)
    frames.push_back({frame.name, frame.image.string(), frame_content_hash(frame, encoder), frame.pose, frame.room});
  profile.hashing_s = seconds_since(setup_start);

  MapStore store = MapStore::open(std::move(writer));
  const std::optional<MapSettings> stored = store.settings();
  bool start_over = !stored;
  if (stored) {
    std::string problem = settings_mismatch(*stored, wanted);
    if (problem.empty()) problem = labels_mismatch(label_texts(store.labels()), request.labels);
    if (!problem.empty() && !request.rebuild)
      throw Error(fmt::format("{}: {} (MapBuildOptions::rebuild starts the map over)", store.file().string(), problem));
    start_over = !problem.empty();
  }
  if (start_over) {
    const auto labels_start = std::chrono::steady_clock::now();
    std::vector<MapLabel> labels = encode_map_labels(encoder, request.labels, wanted.prompt_template);
    std::vector<MapLabel> vocabulary = encode_map_labels(encoder, wanted.room_vocabulary, wanted.prompt_template);
    store.reset(wanted, labels);
    store.put_room_labels(vocabulary);
    profile.label_encoding_s = seconds_since(labels_start);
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
  progress.total = static_cast<int>(stored_frames.size());
  for (int f = 0; f < progress.total; ++f) progress.done += complete(f);
  // Batches are fixed runs of the sequence, so that a resumed build encodes the same batches as an
  // uninterrupted one and gets the same floats.
  const int batch = std::max(1, encoder.batch_size());
  std::vector<BatchPlan> plans;
  for (int first = 0; first < progress.total; first += batch) {
    BatchPlan plan;
    for (int f = first; f < std::min(first + batch, progress.total); ++f) {
      plan.incomplete += !complete(f);
      if (!stored_frames[f].description) plan.pending.push_back(f);
      if (with_features && !stored_features[f]) plan.pending_features.push_back(f);
    }
    if (plan.incomplete > 0) plans.push_back(std::move(plan));
  }
  profile.setup_s = seconds_since(setup_start) - profile.hashing_s - profile.label_encoding_s;

  const auto start = std::chrono::steady_clock::now();
  const bool prepared_input = encoder.input_floats() > 0;
  Prefetch<PreparedBatch> prefetch(static_cast<int>(plans.size()), [&](int b, PreparedBatch& out) {
    prepare_batch(plans[b], request.sequence.frames, prepared_input ? &encoder : nullptr, feature_options, out);
  });
  for (const BatchPlan& plan : plans) {
    PreparedBatch& prepared = prefetch.next();
    if (prepared.describe_error) std::rethrow_exception(prepared.describe_error);
    if (!plan.pending.empty()) {
      auto clock = std::chrono::steady_clock::now();
      std::vector<FrameDescription> descriptions;
      if (prepared_input) {
        const Matrix images = encoder.encode_prepared(prepared.inputs);
        profile.encode_s += lap(clock);
        descriptions = describer.describe_encoded(images);
      } else {
        std::vector<Frame> inputs;
        for (const int f : plan.pending) inputs.push_back(request.sequence.frames[f]);
        descriptions = describer.describe(image_inputs(inputs));  // encodes by name
      }
      profile.describe_s += lap(clock);
      std::vector<MapLabel> new_rooms;
      for (const auto& [text, embedding] : describer.room_embeddings()) new_rooms.push_back({text, embedding});
      store.put_room_labels(new_rooms);
      std::vector<std::pair<int, FrameDescription>> rows;
      for (std::size_t i = 0; i < plan.pending.size(); ++i) rows.emplace_back(plan.pending[i], std::move(descriptions[i]));
      store.put_descriptions(rows);
      profile.writing_s += lap(clock);
    }
    if (prepared.features_error) std::rethrow_exception(prepared.features_error);
    if (!plan.pending_features.empty()) {
      auto clock = std::chrono::steady_clock::now();
      store.put_local_features(extractor, prepared.features);
      profile.writing_s += lap(clock);
    }
    profile.decode_s += prepared.decode_s;
    profile.preprocess_s += prepared.preprocess_s;
    profile.local_features_s += prepared.local_features_s;
    progress.done += plan.incomplete;
    progress.encoded += static_cast<int>(plan.pending.size());
    progress.featured += static_cast<int>(plan.pending_features.size());
    progress.processed += plan.incomplete;
    progress.seconds = seconds_since(start);
    profile.wait_s = prefetch.waited_seconds();
    profile.steady_frames = progress.processed;
    profile.steady_s = progress.seconds;
    if (on_progress && !on_progress(progress) && progress.done < progress.total)
      throw Cancelled(fmt::format("{}: the build stopped after {} of {} frames; run it again to resume",
                                  store.file().string(), progress.done, progress.total));
  }
  if (request.netvlad) {
    if (!encoder.reads_image_files())
      throw Error(fmt::format("{}: NetVLAD descriptors need image files; this map's model reads none", store.file().string()));
    // One frame per transaction: an interrupted build keeps what it extracted.
    store.put_netvlad(request.netvlad->model, {});
    const std::vector<std::optional<std::vector<float>>> described = store.netvlad_descriptors();
    MapBuildProgress step = progress;
    step.step = Progress::Step::NetVlad;
    step.done = static_cast<int>(std::ranges::count_if(described, [](const auto& d) { return d.has_value(); }));
    step.processed = 0;
    const auto netvlad_start = std::chrono::steady_clock::now();
    for (int f = 0; f < progress.total; ++f) {
      if (described[f]) continue;
      const std::pair<int, NetVladDescriptors> row{f, request.netvlad->extract(request.sequence.frames[f])};
      store.put_netvlad(request.netvlad->model, std::span(&row, 1));
      ++progress.netvlad_described;
      ++step.done, ++step.processed;
      step.seconds = seconds_since(netvlad_start);
      if (on_progress && !on_progress(step) && step.done < step.total)
        throw Cancelled(fmt::format("{}: the build stopped after NetVLAD descriptors of {} of {} frames; run it again "
                                    "to resume",
                                    store.file().string(), step.done, step.total));
    }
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
  profile.total_s = seconds_since(setup_start);
  return progress;
}

}  // namespace fmloc
