// fmloc landmarks learn: the paper's leave-one-label-out study (section IV-C, Table III).
#include <fmt/format.h>

#include <algorithm>
#include <cstdio>
#include <numeric>
#include <utility>

#include "cli/commands.hpp"
#include "cli/pipeline_options.hpp"
#include "io/file_io.hpp"
#include "landmarks/landmark_study.hpp"
#include "map/map_labels.hpp"

namespace fmloc::cli {
namespace {

const std::string kHelp = std::string(R"(usage: fmloc landmarks learn --map MAP --sequence DIR --out FILE [--test DIR] [options]

Localizes the query sequence against the map once with every object label and once without each
label (the softmax renormalised over the rest, so the next label moves up), and prints the change
of the mean translation error per label. Labels whose removal raises it by at least --min-gain are
written to FILE, one per line, for fmloc localize --landmarks. Room labels stay those chosen over
the full label list during the study. With --test DIR the landmarks are also tried on another
query sequence, to see whether they generalize.

options:
  --map MAP          the map
  --sequence DIR     the query sequence to learn on (poses required)
  --out FILE         the landmark list to write
  --test DIR         a second query sequence (poses required) to test the landmarks on
  --min-gain M       the error increase in metres that makes a landmark (default 0.1)
  --top-k N          objects per descriptor (default: the map's)
  --theta X          room threshold θ (default: the map's)
)") + kEncoderOptionsHelp;

std::vector<StudyFrame> study_frames(const std::vector<FrameDescription>& descriptions, const std::vector<Pose>& poses,
                                     const RoomTable& rooms) {
  std::vector<StudyFrame> out;
  for (std::size_t i = 0; i < descriptions.size(); ++i) {
    const auto room = std::ranges::find(rooms.labels, descriptions[i].room);
    out.push_back({descriptions[i].cosines,
                   descriptions[i].room.empty() ? -1 : static_cast<int>(room - rooms.labels.begin()), poses[i].t});
  }
  return out;
}

std::vector<Pose> poses_of(const Sequence& sequence) {
  std::vector<Pose> out;
  for (const Frame& f : sequence.frames) out.push_back(*f.pose);
  return out;
}

// The mean distance from each query to its rank-1 reference.
double mean_error(const MapMatcher& localizer, const MapQueries& queries, const std::vector<FrameDescription>& described,
                  const Sequence& sequence) {
  double sum = 0;
  for (std::size_t q = 0; q < described.size(); ++q) {
    const std::vector<Match> best = localizer.localize(described[q], queries.room_embedding(described[q]));
    sum += translation_distance(*sequence.frames[q].pose, *queries.map.frames[best.front().reference].frame.pose);
  }
  return sum / described.size();
}

int run_learn(const std::vector<std::string>& argv) {
  const Args args("fmloc landmarks learn", argv,
                  with_llm_url(with_encoder_options({{"map", true}, {"sequence", true}, {"out", true}, {"test", true},
                                        {"min-gain", true}, {"top-k", true}, {"theta", true}})));
  if (print_help_if_asked(args, kHelp.c_str())) return 0;
  const std::string out_file = args.required("out");
  const double min_gain = args.number("min-gain", kDefaultLandmarkGain);
  MapQueries queries = open_map_for_queries(args.required("map"), args);
  const MatchOptions options = match_options(queries.map.settings, args);
  std::vector<Pose> reference_poses;
  std::vector<FrameDescription> references;
  for (const StoredFrame& f : queries.map.frames) {
    if (!f.frame.pose) throw Error(fmt::format("map frame \"{}\" has no pose; the study needs them", f.frame.name));
    reference_poses.push_back(*f.frame.pose);
    references.push_back(*f.description);
  }
  const Sequence learn = queries.read(args.required("sequence"), true);
  const std::optional<Sequence> test = args.last("test") ? std::optional(queries.read(*args.last("test"), true)) : std::nullopt;
  const std::vector<FrameDescription> learned = describe_with_progress(queries, learn, "landmarks learn");

  RoomTable rooms;
  for (const std::vector<FrameDescription>* described : {&std::as_const(references), &learned})
    for (const FrameDescription& d : *described)
      if (!d.room.empty() && std::ranges::find(rooms.labels, d.room) == rooms.labels.end())
        rooms.add(d.room, queries.room_embedding(d));
  const LandmarkStudy study = landmark_study(study_frames(references, reference_poses, rooms),
                                             study_frames(learned, poses_of(learn), rooms), rooms,
                                             {queries.map.settings.logit_scale_exp, options.top_k, options.theta},
                                             args.non_negative_int("threads", 0));
  const std::vector<int> landmarks = select_landmarks(study, min_gain);
  const std::vector<std::string> labels = label_texts(queries.map.labels);

  std::vector<int> order(labels.size());
  std::iota(order.begin(), order.end(), 0);
  std::ranges::stable_sort(order, std::greater{}, [&](int l) { return study.error_without_m[l]; });
  fmt::print("Leave-one-label-out on {} ({} queries, {} references, {} labels); mean error with every label: {:.3f} m.\n"
             "Room labels stay those of the full label list during the study.\n\n"
             "| label | mean error without it [m] | change [m] | landmark |\n|---|---:|---:|:---:|\n",
             learn.dir.string(), learned.size(), references.size(), labels.size(), study.baseline_error_m);
  for (const int l : order)
    fmt::print("| {} | {:.3f} | {:+.3f} | {} |\n", labels[l], study.error_without_m[l],
               study.error_without_m[l] - study.baseline_error_m, std::ranges::binary_search(landmarks, l) ? "yes" : "");
  fmt::print("\n{} landmarks (removal raises the error by >= {} m) written to {}\n", landmarks.size(), min_gain, out_file);

  std::string file = fmt::format("# fmloc landmarks learn: labels whose removal raised the mean error on {} by >= {} m\n",
                                 learn.dir.string(), min_gain);
  for (const int l : landmarks) file += labels[l] + '\n';
  write_file_atomic(out_file, file);

  if (test) {
    const std::vector<FrameDescription> tested = describe_with_progress(queries, *test, "landmarks test");
    MatchOptions filtered = options;
    filtered.top_n = 1;
    const double full = mean_error(MapMatcher(queries.map, filtered, queries.room_embedder()), queries, tested, *test);
    filtered.landmarks = landmarks;
    const double with_landmarks = mean_error(MapMatcher(queries.map, filtered, queries.room_embedder()), queries, tested, *test);
    fmt::print("Test on {} ({} queries): mean error {:.3f} m with every label, {:.3f} m with the {} landmarks ({:+.3f} m)\n",
               test->dir.string(), tested.size(), full, with_landmarks, landmarks.size(), with_landmarks - full);
  }
  return 0;
}

}  // namespace

int run_landmarks(const std::vector<std::string>& args) {
  if (args.empty() || args[0] != "learn") {
    if (!args.empty() && (args[0] == "--help" || args[0] == "-h")) {
      std::fputs(kHelp.c_str(), stdout);
      return 0;
    }
    throw Error("expected the subcommand learn (fmloc landmarks learn --help)");
  }
  return run_learn({args.begin() + 1, args.end()});
}

}  // namespace fmloc::cli
