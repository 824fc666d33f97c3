// fmloc map build | info | export | add-labels: the reference map file.
#include <fmt/format.h>

#include <algorithm>
#include <cstdio>
#include <map>

#include "cli/commands.hpp"
#include "cli/pipeline_options.hpp"
#include "cli/progress.hpp"
#include "descriptor/label_list.hpp"
#include "io/csv.hpp"
#include "io/file_io.hpp"
#include "io/sha256.hpp"
#include "localize/results_file.hpp"
#include "map/map_builder.hpp"
#include "map/map_labels.hpp"

namespace fmloc::cli {
namespace {

constexpr const char* kUsage = R"(usage: fmloc map <build|info|export|add-labels> ...

  build       describe a reference sequence into a map file (resumable)
  info        summarize a map
  export      write every descriptor as sorted CSV
  add-labels  add object labels to a map, encoding only the new label texts

Run fmloc map <subcommand> --help for its options.
)";

const std::string kBuildHelp = std::string(R"(usage: fmloc map build --model DIR --sequence DIR --out MAP [options]

Describes every image of the reference sequence (poses.csv, TUM rgb.txt + groundtruth.txt, or a
folder of images) and stores the descriptors, poses, ground-truth rooms, image paths and hashes,
the model's identity and the label list in the SQLite file MAP. Progress goes to stderr. An
interrupted build resumes when the same command runs again; a map built with another model or
other settings is refused unless --rebuild is given.

options:
  --sequence DIR     the reference sequence
  --out MAP          the map file (created, or resumed)
  --rebuild          start the map over when it holds descriptors of other settings
  --no-local-features  skip the ORB keypoints local and joint matching verify against (they are
                     extracted by default; the same build without this flag adds them later)
)") + kEncoderOptionsHelp + kDescriptorOptionsHelp;

constexpr const char* kInfoHelp = R"(usage: fmloc map info MAP

Prints the map's model, settings, label and frame counts and its rooms.
)";

constexpr const char* kExportHelp = R"(usage: fmloc map export MAP --out FILE.csv

Writes one line per frame, sorted by image name: its hash, pose, ground-truth and detected room,
the room candidates, the top-k objects with their scores, and SHA-256 digests of the stored image
embedding and cosines, so two maps with equal exports hold the same numbers.
)";

const std::string kAddLabelsHelp = std::string(R"(usage: fmloc map add-labels MAP FILE [--model DIR]

Adds the labels of FILE (one per line) to the map's object list. Only the new label texts are
encoded; every frame's cosines come from its stored image embedding. --model replaces the folder
recorded in the map (the model must be the same).

options:
)") + kEncoderOptionsHelp;

std::string floats_digest(const std::vector<float>& values) {
  return sha256_hex({reinterpret_cast<const char*>(values.data()), values.size() * sizeof(float)});
}

std::string join(const std::vector<std::string>& items, const char* separator) {
  return fmt::format("{}", fmt::join(items, separator));
}

std::string positional_map(const Args& args, const char* usage) {
  if (args.positionals().empty()) throw Error(std::string("the map file is missing: ") + usage);
  return args.positionals().front();
}

int run_build(const std::vector<std::string>& argv) {
  const Args args("fmloc map build", argv,
                  with_descriptor_options(with_encoder_options({{"sequence", true}, {"out", true}, {"rebuild", false}, {"no-local-features", false}})));
  if (print_help_if_asked(args, kBuildHelp.c_str())) return 0;
  MapBuildRequest request;
  request.map_file = args.required("out");
  request.settings = descriptor_settings(args);
  request.labels = object_labels(args);
  request.rebuild = args.flag("rebuild");
  request.local_features = !args.flag("no-local-features");
  std::unique_ptr<SceneEncoder> encoder = open_encoder(request.settings.model_source, args);
  request.sequence = read_sequence(args.required("sequence"), {.require_image_files = encoder->reads_image_files()});
  ProgressLine line;
  const MapBuildProgress done = build_map(request, *encoder, [&](const MapBuildProgress& p) {
    line.images("map build", p.done, p.total, p.processed, p.seconds);
  });
  const std::string features = done.featured > 0 ? fmt::format(", local features for {}", done.featured) : "";
  std::fprintf(stderr, "map build: %s: %d frames, %d encoded now, %d already described%s\n",
               request.map_file.string().c_str(), done.total, done.encoded, done.total - done.encoded,
               features.c_str());
  return 0;
}

int run_info(const std::vector<std::string>& argv) {
  const Args args("fmloc map info", argv, {{"help", false}});
  if (print_help_if_asked(args, kInfoHelp)) return 0;
  const MapStore store = MapStore::open(positional_map(args, kInfoHelp), MapStore::Mode::ReadOnly);
  const std::optional<MapSettings> s = store.settings();
  if (!s) throw Error(store.file().string() + ": the map was never built (run fmloc map build)");
  const std::vector<StoredFrame> frames = store.frames();
  int described = 0, posed = 0;
  std::map<std::string, int> true_rooms, rooms;
  for (const StoredFrame& f : frames) {
    posed += f.frame.pose.has_value();
    if (f.frame.true_room) ++true_rooms[*f.frame.true_room];
    if (f.description) {
      ++described;
      ++rooms[f.description->room.empty() ? "(none)" : f.description->room];
    }
  }
  auto counts = [](const std::map<std::string, int>& m) {
    std::string out;
    for (const auto& [room, n] : m) out += fmt::format("{}{} {}", out.empty() ? "" : ", ", room, n);
    return out.empty() ? std::string("-") : out;
  };
  fmt::print("map            {}\n", store.file().string());
  fmt::print("frames         {} ({} described{}, {} with poses)\n", frames.size(), described,
             described < static_cast<int>(frames.size()) ? ", unfinished: run map build again" : "", posed);
  fmt::print("model          {}\n               {}\n", s->model_source, s->encoder_identity);
  fmt::print("embedding      {} dimensions, logit scale {}\n", s->embedding_dim, s->logit_scale_exp);
  fmt::print("object labels  {} (prompt \"{}\", top-k {})\n", store.labels().size(), s->prompt_template, s->top_k);
  fmt::print("room proposer  {}\n", s->room_proposer);
  fmt::print("room prompt    \"{}\"\n", s->room_prompt_template);
  fmt::print("room embedding {}\n", s->room_embedding_source);
  fmt::print("theta          {}\n", s->theta);
  const std::string extractor = local_feature_identity(LocalFeatureOptions{});
  const auto with_features = std::ranges::count_if(store.local_features(extractor), [](const auto& f) { return f.has_value(); });
  fmt::print("local features {} of {} frames ({})\n", with_features, frames.size(), extractor);
  fmt::print("true rooms     {}\n", counts(true_rooms));
  fmt::print("rooms found    {}\n", counts(rooms));
  return 0;
}

int run_export(const std::vector<std::string>& argv) {
  const Args args("fmloc map export", argv, {{"out", true}, {"help", false}});
  if (print_help_if_asked(args, kExportHelp)) return 0;
  const MapStore store = MapStore::open(positional_map(args, kExportHelp), MapStore::Mode::ReadOnly);
  const std::string out_file = args.required("out");
  const std::optional<MapSettings> s = store.settings();
  if (!s) throw Error(store.file().string() + ": the map was never built (run fmloc map build)");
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
      out += fmt::format("{},{},{},{},{}\n", csv_field(d.room), csv_field(join(d.room_candidates, ";")),
                         csv_field(objects_field(top_k(label_scores(d.cosines, s->logit_scale_exp), s->top_k), labels)),
                         floats_digest(d.image_embedding), floats_digest(d.cosines));
    } else {
      out += ",,,,\n";
    }
  }
  write_file_atomic(out_file, out);
  return 0;
}

int run_add_labels(const std::vector<std::string>& argv) {
  const Args args("fmloc map add-labels", argv, with_encoder_options({}));
  if (print_help_if_asked(args, kAddLabelsHelp.c_str())) return 0;
  if (args.positionals().size() != 2) throw Error("expected MAP and FILE (see fmloc map add-labels --help)");
  const std::filesystem::path label_file = args.positionals()[1];
  MapStore store = MapStore::open(args.positionals()[0], MapStore::Mode::ReadWrite);
  const std::optional<MapSettings> s = store.settings();
  if (!s) throw Error(store.file().string() + ": the map was never built (run fmloc map build)");
  const std::vector<std::string> existing = label_texts(store.labels());
  const std::vector<std::string> added = read_label_file(label_file);
  extend_labels(existing, added, label_file.string());  // a label the map has is an error naming the file

  std::unique_ptr<SceneEncoder> encoder = open_map_encoder(store.file(), *s, args.last("model"), clip_options(args));
  const std::vector<MapLabel> labels = encode_map_labels(*encoder, added, s->prompt_template);
  const std::vector<StoredFrame> frames = store.frames();
  Matrix images(static_cast<int>(frames.size()), s->embedding_dim);
  for (std::size_t f = 0; f < frames.size(); ++f)
    if (frames[f].description) std::ranges::copy(frames[f].description->image_embedding, images.row(static_cast<int>(f)));
  const Matrix new_cosines = cosines(images, embedding_matrix(labels, s->embedding_dim));
  std::vector<std::vector<float>> rows;
  for (int f = 0; f < new_cosines.rows; ++f) rows.emplace_back(new_cosines.row(f), new_cosines.row(f) + new_cosines.cols);
  store.append_labels(labels, rows);
  std::fprintf(stderr, "map add-labels: %s: %zu labels added (%zu in all), %zu frames rescored\n",
               store.file().string().c_str(), added.size(), existing.size() + added.size(), frames.size());
  return 0;
}

}  // namespace

int run_map(const std::vector<std::string>& args) {
  if (args.empty() || args[0] == "--help" || args[0] == "-h") {
    std::fputs(kUsage, args.empty() ? stderr : stdout);
    return args.empty() ? 2 : 0;
  }
  const std::vector<std::string> rest(args.begin() + 1, args.end());
  if (args[0] == "build") return run_build(rest);
  if (args[0] == "info") return run_info(rest);
  if (args[0] == "export") return run_export(rest);
  if (args[0] == "add-labels") return run_add_labels(rest);
  throw Error(fmt::format("unknown subcommand '{}' (build, info, export or add-labels)", args[0]));
}

}  // namespace fmloc::cli
