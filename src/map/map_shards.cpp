#include "map/map_shards.hpp"

#include <fcntl.h>
#include <fmt/format.h>
#include <unistd.h>

#include <algorithm>
#include <charconv>
#include <map>
#include <set>

#include "features/local_features.hpp"
#include "fmloc/core.hpp"
#include "io/atomic_files.hpp"
#include "io/sha256.hpp"

namespace fmloc {
namespace {

namespace fs = std::filesystem;

// A whole decimal number, nothing around it.
std::optional<long long> whole_number(std::string_view text) {
  long long value = 0;
  const auto [end, error] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (error != std::errc() || end != text.data() + text.size() || text.empty()) return std::nullopt;
  return value;
}

ShardChoice slurm_shard(const std::string& what, const std::function<const char*(const char*)>& getenv) {
  constexpr const char* kNames[] = {"SLURM_ARRAY_TASK_ID", "SLURM_ARRAY_TASK_MIN", "SLURM_ARRAY_TASK_MAX",
                                    "SLURM_ARRAY_TASK_STEP", "SLURM_ARRAY_TASK_COUNT"};
  std::string seen;
  std::map<std::string, long long> value;
  for (const char* name : kNames) {
    const char* text = getenv(name);
    seen += fmt::format("{}{}={}", seen.empty() ? "" : ", ", name, text ? printable(text) : "(unset)");
    if (!text) continue;
    const std::optional<long long> number = whole_number(text);
    if (!number) throw Error(fmt::format("{} auto: {} is '{}', not a whole number", what, name, printable(text)));
    value[name] = *number;
  }
  for (const char* name : {"SLURM_ARRAY_TASK_ID", "SLURM_ARRAY_TASK_MIN", "SLURM_ARRAY_TASK_COUNT"})
    if (!value.contains(name))
      throw Error(fmt::format("{} auto: not a task of a Slurm job array ({} is unset; {})", what, name, seen));
  const long long id = value["SLURM_ARRAY_TASK_ID"], min = value["SLURM_ARRAY_TASK_MIN"],
                  count = value["SLURM_ARRAY_TASK_COUNT"];
  const long long step = value.contains("SLURM_ARRAY_TASK_STEP") ? value["SLURM_ARRAY_TASK_STEP"] : 1;
  const long long max = value.contains("SLURM_ARRAY_TASK_MAX") ? value["SLURM_ARRAY_TASK_MAX"] : min + (count - 1) * step;
  // One range min, min + step, ..., max of count tasks, this task one of them.
  if (step < 1 || count < 1 || count > 1'000'000 || max != min + (count - 1) * step || id < min || id > max ||
      (id - min) % step != 0)
    throw Error(fmt::format("{} auto: the Slurm job array is not one contiguous range of tasks ({}); submit it as "
                            "--array=MIN-MAX[:STEP]",
                            what, seen));
  return {static_cast<int>((id - min) / step), static_cast<int>(count)};
}

// A part opened for merging: its settings, labels and frames (without their descriptions, which
// are read again when written, a part at a time).
struct Part {
  fs::path file;
  MapSettings settings;
  MapShard shard;
  std::vector<MapLabel> labels;
  std::vector<MapFrame> frames;
  bool local_features = false;
  std::optional<NetVladModel> netvlad;  // the model of its NetVLAD descriptors (map build --netvlad)
};

std::string labels_digest(std::span<const MapLabel> labels) {
  std::string all;
  for (const MapLabel& label : labels) {
    all += label.text;
    all += '\0';
    all.append(reinterpret_cast<const char*>(label.embedding.data()), label.embedding.size() * sizeof(float));
  }
  return fmt::format("{} labels, sha256 {}", labels.size(), sha256_hex(all).substr(0, 16));
}

}  // namespace

BuildFields build_fields(const MapSettings& s, std::span<const MapLabel> labels) {
  std::string vocabulary;
  for (const std::string& room : s.room_vocabulary) vocabulary += room + '\0';
  return {
      {"model identity", s.encoder_identity},
      {"precision", std::string(precision_name(s.precision))},
      {"logit scale", fmt::format("{}", s.logit_scale_exp)},
      {"embedding dimension", fmt::format("{}", s.embedding_dim)},
      {"prompt", s.prompt_template},
      {"room prompt", s.room_prompt_template},
      {"room proposer", s.room_proposer},
      {"room proposer options", s.room_proposer_options},
      {"room vocabulary", fmt::format("{} rooms, sha256 {}", s.room_vocabulary.size(), sha256_hex(vocabulary).substr(0, 16))},
      {"room embeddings", s.room_embedding_source + ' ' + s.room_embedding_options},
      {"top_k", fmt::format("{}", s.top_k)},
      {"room candidates", fmt::format("{}", s.room_candidates)},
      {"theta", fmt::format("{}", s.theta)},
      {"object labels", labels_digest(labels)},
  };
}

std::pair<const char*, std::string> netvlad_field(const std::optional<NetVladModel>& netvlad) {
  return {"NetVLAD descriptors", netvlad ? netvlad->descriptor_identity() : std::string("none")};
}

void check_same_build(std::string_view what, const fs::path& first, const BuildFields& expected, const fs::path& other,
                      const BuildFields& fields) {
  for (std::size_t i = 0; i < fields.size(); ++i)
    if (fields[i].second != expected[i].second)
      throw Error(fmt::format("{}: {} differs: {} has {}, {} has {}", what, fields[i].first, printable(first.string()),
                              printable(expected[i].second), printable(other.string()), printable(fields[i].second)));
}

namespace {

constexpr std::string_view kNotOneBuild = "map merge: the parts are not of one build";

// What every part of one build shares, by name, as text.
BuildFields shared_fields(const Part& p) {
  BuildFields fields = build_fields(p.settings, p.labels);
  fields.insert(fields.end(),
                {{"shard count", fmt::format("{}", p.shard.count)},
                 {"frame list", fmt::format("{} frames, sha256 {}", p.shard.sequence_frames, p.shard.frame_list_sha256)},
                 {"sequence options", p.shard.sequence_options.empty() ? "the defaults" : p.shard.sequence_options}});
  return fields;
}

// What a part's frames show of its build. A part without frames (a shard the hash gave none) shows
// nothing, so it agrees with any.
BuildFields frame_fields(const Part& p) {
  if (p.frames.empty()) return {};
  return {{"local features", p.local_features ? local_feature_identity({}) : std::string("none")},
          netvlad_field(p.netvlad)};
}

Part open_part(const fs::path& file) {
  const MapStore store = MapStore::open(file, MapStore::Mode::ReadOnly);
  Part part{file, {}, {}, {}, {}, false, store.netvlad_model()};
  const std::optional<MapSettings> settings = store.settings();
  if (!settings) throw Error(fmt::format("map merge: {}: the map was never built (run its fmloc map build)", file.string()));
  if (!settings->shard)
    throw Error(fmt::format("map merge: {}: not a map part (it was built without MapBuildOptions::shard)", file.string()));
  part.settings = *settings;
  part.shard = *settings->shard;
  part.settings.shard.reset();
  part.labels = store.labels();
  const std::vector<StoredFrame> frames = store.frames();
  const std::vector<std::optional<LocalFeatures>> features = store.local_features(local_feature_identity({}));
  int described = 0, featured = 0;
  for (const StoredFrame& f : frames) {
    described += f.description.has_value();
    part.frames.push_back(f.frame);
  }
  for (const auto& f : features) featured += f.has_value();
  int with_netvlad = 0;
  if (part.netvlad)
    for (const auto& d : store.netvlad_descriptors()) with_netvlad += d.has_value();
  const int n = static_cast<int>(frames.size());
  const std::string shard = fmt::format("shard {}/{}", part.shard.index, part.shard.count);
  if (described < n || (featured > 0 && featured < n) || (part.netvlad && with_netvlad < n))
    throw Error(fmt::format("map merge: {}: {} is unfinished: {} of {} frames described, {} with local features{} "
                            "(run its map build again to finish it)",
                            file.string(), shard, described, n, featured,
                            part.netvlad ? fmt::format(", {} with NetVLAD descriptors", with_netvlad) : ""));
  part.local_features = featured > 0;
  if (part.shard.positions.size() != frames.size())
    throw Error(fmt::format("map merge: {}: {} records {} sequence positions for its {} frames", file.string(), shard,
                            part.shard.positions.size(), n));
  for (const MapFrame& f : part.frames)
    if (shard_of(f.name, part.shard.count) != part.shard.index)
      throw Error(fmt::format("map merge: {}: frame '{}' does not belong to {}", file.string(), printable(f.name), shard));
  return part;
}

// Each frame of the merged map, by its position in the whole sequence: the part holding it and its
// index there.
using FramesByPosition = std::map<int, std::pair<const Part*, std::size_t>>;

// Writes the merged map into the new file `tmp`, a part at a time.
void write_merged(const fs::path& tmp, const std::vector<Part>& parts, const FramesByPosition& by_position) {
  MapStore out = MapStore::open(tmp, MapStore::Mode::ReadWrite);
  out.reset(parts.front().settings, parts.front().labels);
  // The frames in sequence order, as one build lists them.
  std::vector<MapFrame> frames;
  std::map<int, int> merged_index;
  for (const auto& [position, at] : by_position) {
    merged_index[position] = static_cast<int>(frames.size());
    frames.push_back(at.first->frames[at.second]);
  }
  out.sync_frames(frames);
  const std::string extractor = local_feature_identity({});
  for (const Part& p : parts) {
    const MapStore part = MapStore::open(p.file, MapStore::Mode::ReadOnly);
    std::vector<StoredFrame> stored = part.frames();
    std::vector<std::optional<LocalFeatures>> features = part.local_features(extractor);
    if (stored.size() != p.frames.size())
      throw Error(fmt::format("map merge: {} changed while it was merged", p.file.string()));
    std::vector<std::pair<int, FrameDescription>> descriptions;
    std::vector<std::pair<int, LocalFeatures>> local;
    for (std::size_t i = 0; i < stored.size(); ++i) {
      if (!stored[i].description) throw Error(fmt::format("map merge: {} changed while it was merged", p.file.string()));
      const int at = merged_index.at(p.shard.positions[i]);
      descriptions.emplace_back(at, std::move(*stored[i].description));
      if (features[i]) local.emplace_back(at, std::move(*features[i]));
    }
    out.put_descriptions(descriptions);
    if (!local.empty()) out.put_local_features(extractor, local);
    if (p.netvlad) {
      // A frame at a time: its patch descriptors can be tens of MB (the performance preset).
      const std::vector<std::optional<std::vector<float>>> globals = part.netvlad_descriptors();
      for (std::size_t i = 0; i < globals.size(); ++i) {
        std::optional<NetVladDescriptors> d =
            part.patch_descriptors(static_cast<int>(i), static_cast<int>(globals[i]->size()));
        if (!d) throw Error(fmt::format("map merge: {}: frame {} has no patch descriptors", p.file.string(), i));
        d->global = *globals[i];
        const std::pair<int, NetVladDescriptors> frame{merged_index.at(p.shard.positions[i]), std::move(*d)};
        out.put_netvlad(*p.netvlad, {&frame, 1});
      }
    }
    out.put_room_labels(part.room_labels());  // the same text has the same embedding; the first part's stays
    for (const auto& [key, answer] : part.cached_answers()) out.put_cached_answer(key, answer);
  }
}

}  // namespace

ShardChoice parse_shard(std::string_view text, const std::string& what,
                        const std::function<const char*(const char*)>& getenv) {
  if (text.empty()) return {};
  if (text == "auto") return slurm_shard(what, getenv);
  const std::size_t slash = text.find('/');
  const std::optional<long long> k = whole_number(text.substr(0, slash)),
                                 n = slash == std::string_view::npos ? std::nullopt : whole_number(text.substr(slash + 1));
  if (!k || !n || *n < 1 || *n > 1'000'000 || *k < 0 || *k >= *n)
    throw Error(fmt::format("{}: '{}' is not K/N with 0 <= K < N (nor auto)", what, printable(text)));
  return {static_cast<int>(*k), static_cast<int>(*n)};
}

int shard_of(std::string_view frame_name, int count) {
  const std::string digest = sha256_hex(frame_name);
  return static_cast<int>(std::stoull(digest.substr(0, 16), nullptr, 16) % static_cast<unsigned long long>(count));
}

std::string frame_list_sha256(std::span<const Frame> frames) {
  std::string names;
  for (const Frame& f : frames) (names += f.name) += '\0';
  return sha256_hex(names);
}

MapShard take_shard(Sequence& sequence, ShardChoice choice, std::string sequence_options) {
  MapShard shard{choice.index, choice.count, frame_list_sha256(sequence.frames),
                 static_cast<int>(sequence.frames.size()), std::move(sequence_options), {}};
  std::vector<Frame> kept;
  for (std::size_t i = 0; i < sequence.frames.size(); ++i)
    if (shard_of(sequence.frames[i].name, choice.count) == choice.index) {
      shard.positions.push_back(static_cast<int>(i));
      kept.push_back(std::move(sequence.frames[i]));
    }
  sequence.frames = std::move(kept);
  return shard;
}

std::string shard_text(const std::optional<MapShard>& shard) {
  if (!shard) return "the whole sequence";
  return fmt::format("shard {}/{} of {} frames (frame list sha256 {}{})", shard->index, shard->count,
                     shard->sequence_frames, shard->frame_list_sha256.substr(0, 16),
                     shard->sequence_options.empty() ? "" : ", " + shard->sequence_options);
}

MergedParts merge_map_parts(std::span<const fs::path> files, const fs::path& out, bool allow_missing) {
  if (files.empty()) throw Error("map merge: no parts given");
  std::vector<Part> parts;
  for (const fs::path& file : files) {
    if (fs::exists(out) && fs::exists(file) && fs::equivalent(file, out))
      throw Error(fmt::format("map merge: {} is both a part and the output", file.string()));
    parts.push_back(open_part(file));
  }
  const Part& first = parts.front();
  const auto first_fields = shared_fields(first);
  const auto with_frames = std::ranges::find_if(parts, [](const Part& p) { return !p.frames.empty(); });
  std::map<int, const Part*> by_index;
  for (const Part& p : parts) {
    check_same_build(kNotOneBuild, first.file, first_fields, p.file, shared_fields(p));
    if (with_frames != parts.end())
      check_same_build(kNotOneBuild, with_frames->file, frame_fields(*with_frames), p.file, frame_fields(p));
    const auto [at, added] = by_index.emplace(p.shard.index, &p);
    if (!added)
      throw Error(fmt::format("map merge: {} and {} are both shard {}/{}", at->second->file.string(), p.file.string(),
                              p.shard.index, p.shard.count));
  }
  const int count = first.shard.count;
  MergedParts merged{static_cast<int>(parts.size()), count, 0, {}};
  for (int k = 0; k < count; ++k)
    if (!by_index.contains(k)) merged.missing_shards.push_back(k);
  if (!merged.missing_shards.empty() && !allow_missing) {
    std::string missing;
    for (const int k : merged.missing_shards) missing += fmt::format("{}{}/{}", missing.empty() ? "" : ", ", k, count);
    throw Error(fmt::format("map merge: {} of the {} shards {} missing: {} (MapMergeOptions::allow_missing merges "
                            "the others)",
                            merged.missing_shards.size(), count, merged.missing_shards.size() == 1 ? "is" : "are",
                            missing));
  }
  // Each frame of the sequence once.
  FramesByPosition by_position;
  for (const Part& p : parts)
    for (std::size_t i = 0; i < p.frames.size(); ++i) {
      const auto [at, added] = by_position.emplace(p.shard.positions[i], std::pair{&p, i});
      if (!added)
        throw Error(fmt::format("map merge: frame '{}' is in both {} and {}", printable(p.frames[i].name),
                                at->second.first->file.string(), p.file.string()));
    }
  merged.frames = static_cast<int>(by_position.size());
  if (merged.missing_shards.empty() && merged.frames != first.shard.sequence_frames)
    throw Error(fmt::format("map merge: the parts hold {} of the sequence's {} frames", merged.frames,
                            first.shard.sequence_frames));

  // Written beside `out` and renamed over it: `out` is the old map or the whole new one, never half.
  MapWriterLock writer(out);
  const fs::path tmp = create_beside(out, [](const char* name) {
    const int fd = ::open(name, O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
    return fd >= 0 && ::close(fd) == 0;
  });
  try {
    write_merged(tmp, parts, by_position);
    fs::rename(tmp, out);
  } catch (...) {
    std::error_code ignored;
    fs::remove(tmp, ignored);
    fs::remove(fs::path(tmp.string() + "-journal"), ignored);
    throw;
  }
  sync_folder(out.parent_path().empty() ? fs::path(".") : out.parent_path());
  return merged;
}

}  // namespace fmloc
