// fmloc map build | merge | index | info | export | add-labels: the reference map file.
#include <fmt/format.h>

#include <cstdio>
#include <map>

#include "cli/command_options.hpp"
#include "cli/commands.hpp"
#include "fmloc/core.hpp"

namespace fmloc::cli {
namespace {

Flags build_flags() {
  Flags flags;
  flags.own("sequence", "DIR", "the reference sequence")
      .own("out", "MAP", "the map file (created, or resumed)")
      .rows<MapBuildOptions>({"rebuild", "local_features", "skip_unmatched_tum_frames", "shard", "netvlad",
                              "patchnetvlad_config", "index.exact_below", "index.nlist"})
      .own("profile", "",
           "print where the time went to stdout: model load, label encoding, decoding,\n"
           "preprocessing, hashing, ORB, encoding, waits and writing, and the steady-state\n"
           "images/s (after model load and label encoding)");
  return descriptor_flags(engine_flags(flags, kModelOrSyntheticHelp));
}

Flags merge_flags() {
  Flags flags;
  return flags.own("out", "MAP", "the merged map (written atomically)")
      .rows<MapMergeOptions>({"allow_missing", "index.exact_below", "index.nlist"});
}

Flags index_flags() {
  Flags flags;
  return flags.rows<GlobalIndexOptions>({"nlist"});
}

Flags add_labels_flags() {
  Flags flags;
  return engine_flags(flags, kModelOrSyntheticHelp, true);
}

constexpr const char* kInfoHelp = R"(usage: fmloc map info MAP

Prints the map's model, settings, label and frame counts and its rooms.
)";

constexpr const char* kExportHelp = R"(usage: fmloc map export MAP --out FILE.csv

Writes one line per frame, sorted by image name: its hash, pose, ground-truth and detected room,
the room candidates, the top-k objects with their scores, and SHA-256 digests of the stored image
embedding and cosines, so two maps with equal exports hold the same numbers.
)";

void print_profile(const MapBuildProfile& p) {
  const auto row = [](const char* stage, double seconds, const char* note = "") {
    fmt::print("  {:<16}{:>8.3f}{}{}\n", stage, seconds, *note ? "  " : "", note);
  };
  fmt::print("map build profile (seconds of wall time)\n");
  row("model load", p.model_load_s, "loading the model, hashing its files");
  row("setup", p.setup_s, "reading the sequence, opening the map");
  row("hashing", p.hashing_s, "the images' SHA-256");
  row("label encoding", p.label_encoding_s);
  row("decode", p.decode_s, "prefetch thread, beside the encoder");
  row("preprocess", p.preprocess_s, "prefetch thread, beside the encoder");
  row("local features", p.local_features_s, "prefetch thread, beside the encoder");
  row("encode", p.encode_s);
  row("describe", p.describe_s, "label cosines, room proposals");
  row("waiting", p.wait_s, "the encoder waiting for the prefetch thread");
  row("writing", p.writing_s);
  row("total", p.total_s);
  fmt::print("steady state    {} frames in {:.3f} s, {:.2f} images/s (after model load and label encoding)\n",
             p.steady_frames, p.steady_s, p.steady_images_per_s());
}

}  // namespace

std::string map_build_help() {
  return R"(usage: fmloc map build --model DIR --sequence DIR --out MAP [options]

Describes every image of the reference sequence (poses.csv, TUM rgb.txt + groundtruth.txt, or a
folder of images) and stores the descriptors, poses, ground-truth rooms, image paths and hashes,
the model's identity and the label list in the SQLite file MAP. Progress goes to stderr. An
interrupted build (killed, or stopped with Ctrl-C) resumes when the same command runs again; a map
built with another model or other settings is refused unless --rebuild is given.

options:
)" + build_flags().help();
}

std::string map_info_help() { return kInfoHelp; }

std::string map_index_help() {
  return R"(usage: fmloc map index MAP [--index-nlist N]

Builds the map's global index over its reference image embeddings and stores it in the map,
replacing one there: an inverted file (FAISS's k-means on a sample, then each reference's list),
which localize's clip-global ranking and local and joint candidates search on maps of
--index-exact-below references or more (map build and merge index such maps themselves). Any
change of the map's frames, labels or descriptions deletes it.

options:
)" + index_flags().help();
}

int run_map_index(const std::vector<std::string>& argv) {
  const Args args("fmloc map index", argv, index_flags().specs());
  if (print_help_if_asked(args, map_index_help())) return 0;
  const std::string map_file = positional_map(args, map_index_help());
  GlobalIndexOptions options;
  apply(args, options);
  const MapIndexSummary index = index_map(map_file, options);
  std::fprintf(stderr, "map index: %s: %d references in %d lists, %.1f MB stored\n", printable(map_file).c_str(),
               index.references, index.lists, index.bytes / 1e6);
  return 0;
}
std::string map_export_help() { return kExportHelp; }

std::string map_add_labels_help() {
  return R"(usage: fmloc map add-labels MAP FILE [--model DIR]

Adds the labels of FILE (one per line) to the map's object list. Only the new label texts are
encoded; every frame's cosines come from its stored image embedding. --model replaces the folder
recorded in the map (the model must be the same).

options:
)" + add_labels_flags().help();
}

int run_map_build(const std::vector<std::string>& argv) {
  const Args args("fmloc map build", argv, build_flags().specs());
  if (print_help_if_asked(args, map_build_help())) return 0;
  const std::string map_file = args.required("out");
  const MapBuildSummary done = build_map(args.required("sequence"), map_file, map_build_options(args));
  std::string features = done.featured > 0 ? fmt::format(", local features for {}", done.featured) : "";
  if (done.netvlad_described > 0) features += fmt::format(", NetVLAD descriptors for {}", done.netvlad_described);
  // Said only where subfolders were read, so that a flat folder's line is as it was.
  if (done.image_folders > 1)
    std::fprintf(stderr, "map build: %d images in %d folders\n", done.frames, done.image_folders);
  std::fprintf(stderr, "map build: %s: %d frames, %d encoded now, %d already described%s\n", map_file.c_str(),
               done.frames, done.encoded, done.already_described, features.c_str());
  if (args.flag("profile")) print_profile(done.profile);
  return 0;
}

namespace {

std::string counts(const std::map<std::string, int>& by_room) {
  std::string out;
  for (const auto& [room, n] : by_room) out += fmt::format("{}{} {}", out.empty() ? "" : ", ", printable(room), n);
  return out.empty() ? std::string("-") : out;
}

}  // namespace

int run_map_info(const std::vector<std::string>& argv) {
  const Args args("fmloc map info", argv, {{"help", false}});
  if (print_help_if_asked(args, kInfoHelp)) return 0;
  const MapInfo i = map_info(positional_map(args, kInfoHelp));
  fmt::print("map            {}\n", printable(i.file.string()));
  fmt::print("frames         {} ({} described{}, {} with poses)\n", i.frames, i.described,
             i.described < i.frames ? ", unfinished: run map build again" : "", i.posed);
  fmt::print("model          {}\n               {}\n", printable(i.model), printable(i.model_identity));
  fmt::print("precision      {}\n", precision_name(i.precision));
  fmt::print("embedding      {} dimensions, logit scale {}\n", i.embedding_dim, i.logit_scale_exp);
  fmt::print("object labels  {} (prompt \"{}\", top-k {})\n", i.labels, printable(i.prompt), i.top_k);
  fmt::print("room proposer  {}\n", printable(i.room_proposer));
  fmt::print("room prompt    \"{}\"\n", printable(i.room_prompt));
  fmt::print("room embedding {}\n", printable(i.room_embeddings));
  fmt::print("theta          {}\n", i.theta);
  fmt::print("local features {} of {} frames ({})\n", i.with_local_features, i.frames, printable(i.local_feature_extractor));
  // Only for a map built with --netvlad, so that other maps' info is as it was.
  if (!i.netvlad_identity.empty()) {
    fmt::print("netvlad        {} of {} frames, {} ({})\n               {}\n", i.with_netvlad, i.frames,
               printable(i.patchnetvlad_config), printable(i.netvlad_checkpoint), printable(i.netvlad_identity));
    fmt::print("patch storage  {:.2f} MB per frame ({:.2f} MB in all), float32, read per frame when matched\n",
               i.with_netvlad > 0 ? i.patch_descriptor_bytes / 1e6 / i.with_netvlad : 0.0, i.patch_descriptor_bytes / 1e6);
  }
  fmt::print("true rooms     {}\n", counts(i.true_rooms));
  fmt::print("rooms found    {}\n", counts(i.rooms_found));
  return 0;
}

int run_map_export(const std::vector<std::string>& argv) {
  const Args args("fmloc map export", argv, {{"out", true}, {"help", false}});
  if (print_help_if_asked(args, kExportHelp)) return 0;
  const std::string map_file = positional_map(args, kExportHelp);
  export_map(map_file, args.required("out"));
  return 0;
}

std::string map_merge_help() {
  return R"(usage: fmloc map merge --out MAP PART... [--allow-missing]

Joins the map parts of a sharded build (map build --shard K/N, one per shard) into the map one
build of the whole sequence gives: the same map export and localize output when the rooms come
from the built-in proposer (rooms from a language model match only where the parts got the same
answers). Every part must be finished and built with the same model, settings, labels, precision,
sequence and sequence options; together they must hold every shard once. MAP is written
atomically.

options:
)" + merge_flags().help();
}

int run_map_merge(const std::vector<std::string>& argv) {
  const Args args("fmloc map merge", argv, merge_flags().specs());
  if (print_help_if_asked(args, map_merge_help())) return 0;
  if (args.positionals().empty()) throw Error("expected the map parts (see fmloc map merge --help)");
  const std::string map_file = args.required("out");
  MapMergeOptions options;
  apply(args, options);
  const std::vector<std::filesystem::path> parts(args.positionals().begin(), args.positionals().end());
  const MapMergeSummary merged = merge_maps(parts, map_file, options);
  std::string missing;
  for (const int k : merged.missing_shards) missing += fmt::format("{}{}/{}", missing.empty() ? "" : ", ", k, merged.shards);
  std::fprintf(stderr, "map merge: %s: %d frames from %d parts of %d shards%s\n", map_file.c_str(), merged.frames,
               merged.parts, merged.shards, missing.empty() ? "" : (", without " + missing).c_str());
  return 0;
}

int run_map_add_labels(const std::vector<std::string>& argv) {
  const Args args("fmloc map add-labels", argv, add_labels_flags().specs());
  if (print_help_if_asked(args, map_add_labels_help())) return 0;
  if (args.positionals().size() != 2) throw Error("expected MAP and FILE (see fmloc map add-labels --help)");
  const std::string map_file = args.positionals()[0], label_file = args.positionals()[1];
  const std::vector<std::string> added = read_label_file(label_file);
  AddLabelsOptions options{.labels_source = label_file};
  apply(args, options);
  add_labels(map_file, added, options);
  const MapInfo after = map_info(map_file);
  std::fprintf(stderr, "map add-labels: %s: %zu labels added (%d in all), %d frames rescored\n", map_file.c_str(),
               added.size(), after.labels, after.frames);
  return 0;
}

}  // namespace fmloc::cli
