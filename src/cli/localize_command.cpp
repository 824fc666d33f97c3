// fmloc localize: matches every image of a query sequence against a map and writes RESULTS.csv.
#include <fmt/format.h>

#include <cstdio>

#include "cli/commands.hpp"
#include "cli/pipeline_options.hpp"
#include "descriptor/label_list.hpp"
#include "localize/results_file.hpp"
#include "map/map_labels.hpp"

namespace fmloc::cli {
namespace {

const std::string kHelp = std::string(R"(usage: fmloc localize --map MAP --sequence DIR --out RESULTS.csv [options]

Describes every image of the query sequence with the model, labels and prompts recorded in the
map and writes, per query, its best references with their scores:
  query,rank,reference,score,s_obj,s_room,room,objects,tx,ty,tz,qx,qy,qz,qw
`room` and `objects` are the query's room label and top-k objects (label:score;...), the pose is
the matched reference's: the query's position estimate. A query whose best score is below
--min-score gets one row with the reference "unknown".

options:
  --map MAP          the map (fmloc map build)
  --sequence DIR     the query images (poses are not needed)
  --out FILE         the results file (written atomically)
  --top-n N          references per query (default 5)
  --min-score S      below this best score a query is "unknown" (default: never)
  --top-k N          objects per descriptor when matching (default: the map's)
  --theta X          room threshold θ (default: the map's; 1 turns the room term off)
  --landmarks FILE   keep only these labels of each descriptor's top-k (fmloc landmarks learn)
  --llm-url URL      where the map's language-model server is now, if it moved
  --embed-url URL    where the map's embedding server is now, if it moved
  --config FILE      a TOML file of these options, keys named like the long flags
)") + kEncoderOptionsHelp;

}  // namespace

int run_localize(const std::vector<std::string>& argv) {
  const Args args("fmloc localize", argv,
                  with_llm_url(with_encoder_options({{"map", true}, {"sequence", true}, {"out", true}, {"top-n", true},
                                        {"min-score", true}, {"top-k", true}, {"theta", true}, {"landmarks", true}})));
  if (print_help_if_asked(args, kHelp.c_str())) return 0;
  const std::string out_file = args.required("out");
  MapQueries queries = open_map_for_queries(args.required("map"), args);
  MatchOptions options = match_options(queries.map.settings, args);
  if (const auto file = args.last("landmarks"))
    options.landmarks = landmark_ids(read_label_file(*file), queries.map.labels, *file);
  const MapMatcher localizer(queries.map, options, queries.room_embedder());
  const Sequence sequence = queries.read(args.required("sequence"), false);
  const std::vector<FrameDescription> descriptions = describe_with_progress(queries, sequence, "localize");

  const std::vector<std::string> labels = label_texts(queries.map.labels);
  std::vector<ResultRow> rows;
  int unknown = 0;
  for (std::size_t q = 0; q < descriptions.size(); ++q) {
    const FrameDescription& d = descriptions[q];
    ResultRow row{sequence.frames[q].name, 1, std::nullopt, {0, 0, 0}, d.room,
                  objects_field(localizer.query_descriptor(d).objects, labels), std::nullopt};
    const std::vector<Match> matches = localizer.localize(d, queries.room_embedding(d));
    if (matches.empty()) {
      ++unknown;
      rows.push_back(row);
    }
    for (std::size_t rank = 0; rank < matches.size(); ++rank) {
      const StoredFrame& reference = queries.map.frames[matches[rank].reference];
      row.rank = static_cast<int>(rank) + 1;
      row.reference = reference.frame.name;
      row.score = matches[rank].score;
      row.pose = reference.frame.pose;
      rows.push_back(row);
    }
  }
  write_results_csv(out_file, rows);
  std::fprintf(stderr, "localize: %zu queries against %zu references, %d unknown; wrote %s\n", descriptions.size(),
               queries.map.frames.size(), unknown, out_file.c_str());
  return 0;
}

}  // namespace fmloc::cli
