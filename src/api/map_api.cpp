// fmloc.hpp: building, changing and reading maps.
#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>

#include "api/internal.hpp"
#include "descriptor/label_list.hpp"
#include "descriptor/room_proposer.hpp"
#include "io/csv.hpp"
#include "fmloc/core.hpp"
#include "io/sha256.hpp"
#include "llm/llm_room_proposer.hpp"
#include "localize/results_file.hpp"
#include "map/map_builder.hpp"
#include "map/map_labels.hpp"
#include "map/map_shards.hpp"
#include "map/room_embeddings.hpp"
#include "map/room_proposers.hpp"

namespace fmloc {
namespace {

// The map settings the options ask for (the encoder's fields are filled in by the build), each
// option checked; errors name the option.
MapSettings settings_of(const MapBuildOptions& o) {
  o.check();
  const auto fail = [](const std::string& why) { return Error("MapBuildOptions::" + why); };
  MapSettings s;
  s.model_source = o.model;
  s.prompt_template = o.prompt;
  s.room_prompt_template = o.room_prompt;
  s.top_k = o.top_k;
  s.theta = o.theta;
  s.room_embedding_source = kClipRoomEmbeddings;
  try {
    fill_prompt(s.prompt_template, "");
  } catch (const Error& e) {
    throw fail(std::string("prompt: ") + e.what());
  }
  try {
    fill_room_prompt(s.room_prompt_template, std::vector<std::string>(s.top_k));  // asks for no more than top-k objects
  } catch (const Error& e) {
    throw fail(std::string("room_prompt: ") + e.what());
  }
  std::vector<std::string> rooms = o.room_labels.empty() ? default_room_labels() : o.room_labels;
  extend_labels({}, rooms, "MapBuildOptions::room_labels");  // no duplicates
  set_vocabulary_proposer(s, std::move(rooms), o.room_candidates);
  if (!o.llm.url.empty()) {
    LlmRoomProposerOptions llm;
    llm.base_url = o.llm.url;
    llm.model = o.llm.model;
    try {
      llm.api = parse_llm_api(o.llm.api);
    } catch (const Error& e) {
      throw fail(std::string("llm.api: ") + e.what());
    }
    llm.samples = o.llm.samples;
    llm.temperature = o.llm.temperature;
    set_llm_proposer(s, llm);
  } else if (!o.llm.model.empty()) {
    throw fail("llm.model needs MapBuildOptions::llm.url (the server's base URL)");
  }
  if (!o.embeddings.url.empty()) {
    if (o.embeddings.model.empty()) throw fail("embeddings.model is required with MapBuildOptions::embeddings.url");
    set_embedding_server(s, o.embeddings.url, o.embeddings.model);
  } else if (!o.embeddings.model.empty()) {
    throw fail("embeddings.model needs MapBuildOptions::embeddings.url (the server's base URL)");
  }
  return s;
}

std::string floats_digest(const std::vector<float>& values) {
  return sha256_hex({reinterpret_cast<const char*>(values.data()), values.size() * sizeof(float)});
}

MapSettings built_settings(const MapStore& store) {
  const std::optional<MapSettings> s = store.settings();
  if (!s) throw Error(store.file().string() + ": the map was never built (run fmloc map build)");
  return *s;
}

}  // namespace

MapBuildSummary build_map(const std::filesystem::path& sequence_dir, const std::filesystem::path& map_file,
                          const MapBuildOptions& options) {
  MapBuildRequest request;
  request.settings = settings_of(options);
  request.settings.precision = options.engine.precision;
  request.labels = options.labels.empty() ? default_object_labels() : options.labels;
  if (request.labels.empty()) throw Error("MapBuildOptions::labels: the object label list is empty");
  extend_labels({}, request.labels, "MapBuildOptions::labels");  // no duplicates
  request.rebuild = options.rebuild;
  request.local_features = options.local_features;
  request.server_deadline_s = options.server_deadline_s;
  const ShardChoice shard = parse_shard(options.shard, "MapBuildOptions::shard");
  const auto start = std::chrono::steady_clock::now();
  // Locked before the model loads, so that a second build refuses at once.
  MapWriterLock writer(map_file);
  std::unique_ptr<SceneEncoder> encoder = open_model(options.model, options.engine);
  std::shared_ptr<const PatchNetVladExtractor> netvlad;
  if (!options.netvlad.empty()) {
    const PatchNetVladConfig config = patchnetvlad_config(options.patchnetvlad_config);
    netvlad = std::make_shared<const PatchNetVladExtractor>(
        options.netvlad, config,
        PatchNetVladExtractOptions{.threads = options.engine.threads, .max_image_pixels = options.engine.max_image_pixels});
    request.netvlad = {netvlad_model_of(options.netvlad, options.patchnetvlad_config, config),
                       [netvlad](const Frame& frame) { return netvlad_descriptors_of(*netvlad, frame); }};
  }
  const double model_load_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  request.sequence = read_sequence(sequence_dir, {.skip_unmatched_tum_frames = options.skip_unmatched_tum_frames,
                                                 .require_image_files = encoder->reads_image_files()});
  if (shard.count > 0)
    request.settings.shard = take_shard(request.sequence, shard,
                                        options.skip_unmatched_tum_frames ? "skip_unmatched_tum_frames" : "");
  const int image_folders = request.sequence.image_folders;
  const double read_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() - model_load_s;
  MapBuildProgress done = build_map(request, std::move(writer), *encoder, [&](const MapBuildProgress& p) {
    return !options.on_progress || options.on_progress({p.step, p.done, p.total, p.processed, p.seconds});
  });
  done.profile.model_load_s = model_load_s;
  done.profile.setup_s += read_s;
  if (shard.count == 0 && done.done == done.total) index_if_large(map_file, done.total, options.index);
  done.profile.total_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return {done.total,   done.encoded,  done.total - done.encoded, done.featured,
          done.profile, image_folders, done.netvlad_described};
}

MapMergeSummary merge_maps(std::span<const std::filesystem::path> parts, const std::filesystem::path& map_file,
                           const MapMergeOptions& options) {
  options.check();
  MergedParts merged = merge_map_parts(parts, map_file, options.allow_missing);
  index_if_large(map_file, merged.frames, options.index);
  return {merged.parts, merged.shards, merged.frames, std::move(merged.missing_shards)};
}

void add_labels(const std::filesystem::path& map_file, std::span<const std::string> labels,
                const AddLabelsOptions& options) {
  options.check();
  if (!std::filesystem::exists(map_file)) throw Error(map_file.string() + ": no such map");
  MapStore store = MapStore::open(map_file, MapStore::Mode::ReadWrite);
  const MapSettings s = built_settings(store);
  const std::vector<std::string> existing = label_texts(store.labels());
  const std::vector<std::string> added(labels.begin(), labels.end());
  extend_labels(existing, added, options.labels_source);  // a label the map has is an error

  LoadedMap loaded{store.file(), s, {}, {}, {}, {}};
  std::unique_ptr<SceneEncoder> encoder = open_map_model(loaded, options.model, options.engine, options.allow_precision_mismatch, "AddLabelsOptions");
  const std::vector<MapLabel> encoded = encode_map_labels(*encoder, added, s.prompt_template);
  const std::vector<StoredFrame> frames = store.frames();
  Matrix images(static_cast<int>(frames.size()), s.embedding_dim);
  for (std::size_t f = 0; f < frames.size(); ++f)
    if (frames[f].description) std::ranges::copy(frames[f].description->image_embedding, images.row(static_cast<int>(f)));
  const Matrix new_cosines = cosines(images, embedding_matrix(encoded, s.embedding_dim));
  std::vector<std::vector<float>> rows;
  for (int f = 0; f < new_cosines.rows; ++f) rows.emplace_back(new_cosines.row(f), new_cosines.row(f) + new_cosines.cols);
  store.append_labels(encoded, rows);
}

MapInfo map_info(const std::filesystem::path& map_file) {
  const MapStore store = MapStore::open(map_file, MapStore::Mode::ReadOnly);
  const MapSettings s = built_settings(store);
  MapInfo info;
  info.file = store.file();
  const std::vector<StoredFrame> frames = store.frames();
  info.frames = static_cast<int>(frames.size());
  for (const StoredFrame& f : frames) {
    info.posed += f.frame.pose.has_value();
    if (f.frame.true_room) ++info.true_rooms[*f.frame.true_room];
    if (f.description) {
      ++info.described;
      ++info.rooms_found[f.description->room.empty() ? "(none)" : f.description->room];
    }
  }
  info.model = s.model_source;
  info.model_identity = s.encoder_identity;
  info.precision = s.precision;
  info.embedding_dim = s.embedding_dim;
  info.logit_scale_exp = s.logit_scale_exp;
  info.labels = static_cast<int>(store.labels().size());
  info.prompt = s.prompt_template;
  info.room_prompt = s.room_prompt_template;
  info.top_k = s.top_k;
  info.room_proposer = s.room_proposer;
  info.room_embeddings = s.room_embedding_source;
  info.theta = s.theta;
  info.local_feature_extractor = local_feature_identity(LocalFeatureOptions{});
  info.with_local_features = static_cast<int>(std::ranges::count_if(
      store.local_features(info.local_feature_extractor), [](const auto& f) { return f.has_value(); }));
  if (const std::optional<NetVladModel> netvlad = store.netvlad_model()) {
    info.netvlad_checkpoint = netvlad->checkpoint;
    info.netvlad_identity = netvlad->identity;
    info.patchnetvlad_config = netvlad->config_name;
    info.with_netvlad = static_cast<int>(
        std::ranges::count_if(store.netvlad_descriptors(), [](const auto& d) { return d.has_value(); }));
    info.patch_descriptor_bytes = store.patch_descriptor_bytes();
  }
  return info;
}

void export_map(const std::filesystem::path& map_file, const std::filesystem::path& csv_file) {
  const MapStore store = MapStore::open(map_file, MapStore::Mode::ReadOnly);
  const MapSettings s = built_settings(store);
  const std::vector<std::string> labels = label_texts(store.labels());
  std::vector<StoredFrame> frames = store.frames();
  std::ranges::sort(frames, {}, [](const StoredFrame& f) { return f.frame.name; });
  std::string out =
      "image,sha256,tx,ty,tz,qx,qy,qz,qw,true_room,room,room_candidates,objects,embedding_sha256,cosines_sha256\n";
  for (const StoredFrame& f : frames) {
    out += csv_field(f.frame.name) + ',' + f.frame.sha256 + ',';
    if (f.frame.pose)
      out += fmt::format("{},{},{},{},{},{},{},", f.frame.pose->t[0], f.frame.pose->t[1], f.frame.pose->t[2],
                         f.frame.pose->q[0], f.frame.pose->q[1], f.frame.pose->q[2], f.frame.pose->q[3]);
    else
      out += ",,,,,,,";
    out += csv_field(f.frame.true_room.value_or("")) + ',';
    if (f.description) {
      const FrameDescription& d = *f.description;
      out += fmt::format("{},{},{},{},{}\n", csv_field(d.room), csv_field(fmt::format("{}", fmt::join(d.room_candidates, ";"))),
                         csv_field(objects_field(top_k(label_scores(d.cosines, s.logit_scale_exp), s.top_k), labels)),
                         floats_digest(d.image_embedding), floats_digest(d.cosines));
    } else {
      out += ",,,,\n";
    }
  }
  write_file_atomic(csv_file, out);
}

// ---- Map ---------------------------------------------------------------------------------------

std::shared_ptr<const std::vector<LocalFeatures>> Map::Impl::reference_features() const {
  const std::lock_guard lock(mutex_);
  if (features_) return features_;
  if (parts.empty()) return features_ = load_reference_features(*loaded);
  auto joined = std::make_shared<std::vector<LocalFeatures>>();
  for (const Map& part : parts) {
    const std::shared_ptr<const std::vector<LocalFeatures>> features = MapAccess::impl(part).reference_features();
    joined->insert(joined->end(), features->begin(), features->end());
  }
  return features_ = std::move(joined);
}

Map::Map(std::shared_ptr<const Impl> impl) : impl_(std::move(impl)) {}

Map Map::open(const std::filesystem::path& file) {
  auto impl = std::make_shared<Impl>();
  impl->loaded = std::make_shared<const LoadedMap>(LoadedMap::load(file));
  impl->simulated = is_simulated_model(impl->loaded->settings.model_source);
  return Map(std::move(impl));
}

const std::filesystem::path& Map::file() const { return impl_->loaded->file; }
std::size_t Map::size() const { return impl_->loaded->frames.size(); }
std::string Map::model() const { return impl_->loaded->settings.model_source; }
std::vector<std::string> Map::labels() const { return label_texts(impl_->loaded->labels); }
MapInfo Map::info() const { return map_info(file()); }

Sequence read_queries(const Map& map, const std::filesystem::path& dir, SequenceOptions options) {
  options.require_image_files = !MapAccess::impl(map).simulated;  // a simulated sensor knows its frames by name
  return read_sequence(dir, options);
}

std::vector<Frame> Map::frames() const {
  std::vector<Frame> frames;
  for (const StoredFrame& f : impl_->loaded->frames)
    frames.push_back({f.frame.name, f.frame.path, f.frame.pose, f.frame.true_room});
  return frames;
}

Matrix Map::embeddings() const {
  const LoadedMap& map = *impl_->loaded;
  Matrix out(static_cast<int>(map.frames.size()), map.settings.embedding_dim);
  for (std::size_t f = 0; f < map.frames.size(); ++f)
    std::ranges::copy(map.frames[f].description->image_embedding, out.row(static_cast<int>(f)));
  return out;
}

}  // namespace fmloc
