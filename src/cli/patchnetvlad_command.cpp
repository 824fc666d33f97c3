// fmloc patchnetvlad: drop-ins for the official Patch-NetVLAD scripts (feature_match.py).
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "cli/args.hpp"
#include "cli/command_options.hpp"
#include "cli/commands.hpp"
#include "cli/progress.hpp"
#include "fmloc/patchnetvlad.hpp"
#include "fmloc/core.hpp"

namespace fmloc::cli {
namespace {

namespace fs = std::filesystem;

constexpr const char* kConfigHelp = "performance, speed, storage (the official .ini files) or an .ini file";
constexpr const char* kImagesHelp = "a folder (natural order) or a list file (a path a line, from the current folder)";

Flags match_flags() {
  Flags flags;
  return flags.own("patchnetvlad-config", "PRESET|FILE", kConfigHelp)
      .own("query-images", "DIR_OR_LIST", std::string("the query images: ") + kImagesHelp)
      .own("index-images", "DIR_OR_LIST", "the index (database) images, likewise")
      .own("query-features", "DIR", "the query images' features (globalfeats.npy, patchfeats_psize{P}_{stem}.npy)")
      .own("index-features", "DIR", "the index images' features")
      .own("out", "DIR", "where the predictions and scores go (created)")
      .rows<PatchNetVladMatchOptions>();
}

}  // namespace

std::string patchnetvlad_match_help() {
  return R"(usage: fmloc patchnetvlad match --patchnetvlad-config PRESET|FILE --query-images DIR_OR_LIST
                                --index-images DIR_OR_LIST --query-features DIR --index-features DIR
                                --out DIR [options]

Does what Patch-NetVLAD's feature_match.py does, on the features its feature_extract.py writes:
retrieves each query's NetVLAD candidates (exact L2 over the global descriptors, as its faiss
IndexFlatL2; as many as n_values_all's largest), matches their patch descriptors (mutual nearest
neighbours per patch size), scores them with the configuration's matcher (RANSAC or
spatialApproximator) and reranks them by the weighted z-scores. Writes DIR/NetVLAD_predictions.txt
and DIR/PatchNetVLAD_predictions.txt as the official script writes them (image paths as the lists
give them), and DIR/PatchNetVLAD_scores.csv: each query's candidates, best first, with the score of
each patch size, their weighted sum and the z-score (docs/formats.md).

options:
)" + match_flags().help();
}

int run_patchnetvlad_match(const std::vector<std::string>& argv) {
  const Args args("fmloc patchnetvlad match", argv, match_flags().specs());
  if (print_help_if_asked(args, patchnetvlad_match_help())) return 0;
  const PatchNetVladConfig config = patchnetvlad_config(args.required("patchnetvlad-config"));
  const std::vector<fs::path> queries = patchnetvlad_image_list(args.required("query-images"));
  const std::vector<fs::path> index = patchnetvlad_image_list(args.required("index-images"));
  const fs::path out = args.required("out");
  PatchNetVladMatchOptions options;
  apply(args, options);
  options.on_progress = progress_lines("patchnetvlad match");
  const auto matches =
      match_patchnetvlad(config, queries, index, args.required("query-features"), args.required("index-features"), options);
  write_patchnetvlad_matches(out, config, queries, index, matches);
  std::fprintf(stderr, "patchnetvlad match: %zu queries against %zu index images; wrote %s\n", queries.size(),
               index.size(), printable((out / "PatchNetVLAD_predictions.txt").string()).c_str());
  return 0;
}

}  // namespace fmloc::cli
