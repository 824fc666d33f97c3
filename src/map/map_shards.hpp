#pragma once
// Map builds past one machine: `map build --shard K/N` describes only the frames whose name hashes
// to shard K into a map part, and merge_map_parts joins the parts into the map one build of the
// whole sequence gives.
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "fmloc/sequence.hpp"
#include "map/map_store.hpp"

namespace fmloc {

struct ShardChoice {
  int index = 0, count = 0;  // count 0: the whole sequence
};

// "" (the whole sequence), "K/N" with 0 <= K < N, or "auto": K and N from a Slurm job array,
// K = (SLURM_ARRAY_TASK_ID - SLURM_ARRAY_TASK_MIN) / SLURM_ARRAY_TASK_STEP (1 when unset),
// N = SLURM_ARRAY_TASK_COUNT; an array that is not one contiguous range is refused, naming the
// variables. Errors start with `what`.
ShardChoice parse_shard(std::string_view text, const std::string& what,
                        const std::function<const char*(const char*)>& getenv = [](const char* name) {
                          return std::getenv(name);
                        });

// The shard (of `count`) a frame belongs to: fixed by its name alone, so that listing the sequence
// again, in any order, does not move a frame.
int shard_of(std::string_view frame_name, int count);

// The digest of the frame names, in order, that every part of one build records.
std::string frame_list_sha256(std::span<const Frame> frames);

// Keeps only the shard's frames of the sequence, and returns what the part records.
MapShard take_shard(Sequence& sequence, ShardChoice choice, std::string sequence_options);

// "the whole sequence", or "shard K/N of ..." for messages.
std::string shard_text(const std::optional<MapShard>& shard);

// What maps of one build agree on, by name, as text: the model identity, precision, prompts, room
// proposer and vocabulary, room embeddings, top_k, theta and the object labels.
using BuildFields = std::vector<std::pair<const char*, std::string>>;
BuildFields build_fields(const MapSettings& settings, std::span<const MapLabel> labels);
// Which NetVLAD descriptors a map's frames store (map build --netvlad), "none" for none.
std::pair<const char*, std::string> netvlad_field(const std::optional<NetVladModel>& netvlad);
// Throws "<what>: <field> differs: <first> has ..., <other> has ..." for the first field of
// `fields` that differs from `expected`'s (of the same names).
void check_same_build(std::string_view what, const std::filesystem::path& first, const BuildFields& expected,
                      const std::filesystem::path& other, const BuildFields& fields);

struct MergedParts {
  int parts = 0, shards = 0, frames = 0;
  std::vector<int> missing_shards;  // merged anyway (allow_missing)
};

// Checks that the parts are of one build (model, settings, labels, precision, frame list, sequence
// options, local features), finished, and together cover each frame once (every shard, unless
// allow_missing), then writes the map one build gives to `out`, atomically (a temporary file beside
// it, renamed). Throws fmloc::Error naming the parts and what differs or is missing, before `out`
// is touched.
MergedParts merge_map_parts(std::span<const std::filesystem::path> parts, const std::filesystem::path& out,
                            bool allow_missing);

}  // namespace fmloc
