#pragma once
// RESULTS.csv, what `fmloc localize` writes and `fmloc eval` reads: one row per query and rank,
//   query,rank,reference,score,s_obj,s_room,room,objects,tx,ty,tz,qx,qy,qz,qw
// and, localized against several maps, a last column `map`: the reference's map, by file name.
// `room` is the query's room label, `objects` its top-k as label:score;..., the pose that of the
// matched reference (the position estimate). A query whose best score is below the minimum score
// has one row with reference "unknown" and empty score and pose fields.
//
// `fmloc eval` also reads any method's plain predictions: a CSV whose header is not the one above
// but names a `query` and a `reference` column (any order, other columns ignored), optionally
// `rank` (a positive integer; without it a query's ranks are 1, 2, ... in row order) and `score`.
// A reference "unknown" or empty means the method refused the query.
//
// It reads the field's files too (ResultsFormat; docs/formats.md shows each as its tool writes it).
#include <filesystem>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "fmloc/export.hpp"
#include "fmloc/core.hpp"

namespace fmloc {

inline constexpr std::string_view kUnknownReference = "unknown";

// How a query is matched (fmloc localize --mode):
enum class MatchMode {
  Semantic,    // S_sem = S_obj + S_room, the paper's eq. 2
  Local,       // S_pat: ORB keypoints verified with RANSAC (inliers) over a candidate set
  Joint,       // the paper's rule of the two (section IV-D), S_pat normalized by the largest
               // best-match S_pat: of the frames so far (Localizer: the frame itself; Trajectory:
               // its frames up to this one; Trajectory::whole: all of them)
  ClipGlobal,  // the cosine of the CLIP image embeddings
  NetVlad,     // NetVLAD retrieval (the map's descriptors, map build --netvlad): 1 - |q - r|^2 / 2
  PatchNetVlad,  // Patch-NetVLAD: NetVLAD's candidates reranked as feature_match.py does; the
                 // score is minus its normalized (z-scored) score, higher is better
};
// "semantic", "local", "joint", "clip-global", "netvlad", "patchnetvlad".
FMLOC_API std::string_view match_mode_name(MatchMode mode);
// Throws fmloc::Error for any other name.
FMLOC_API MatchMode parse_match_mode(std::string_view name);

struct FMLOC_API ResultRow {
  std::string query;
  int rank = 1;
  std::optional<std::string> reference;  // nullopt: unknown
  double score = 0;                      // what the method ranks by
  double s_obj = 0, s_room = 0;          // the semantic parts: S_sem = s_obj + s_room
  std::string room;
  std::string objects;  // label:score;...
  std::optional<Pose> pose;  // the matched reference's pose, not an estimate of the query's
  std::optional<Pose> estimate;  // a 6-DoF estimate of the query's pose (hloc-poses), camera-to-world
  std::string map;  // localized against several maps: the reference's map (RESULTS.csv's last column); else ""
};

// Who wrote a results file (fmloc eval --results-format):
enum class ResultsFormat {
  Auto,          // decided from the first lines; a folder is vpr-preds
  Fmloc,         // RESULTS.csv of fmloc localize (the header above)
  Csv,           // any method's predictions: a CSV with query and reference columns (above)
  PatchNetVlad,  // Patch-NetVLAD's predictions: two # lines, then "query, map" per line, ranked in file order
  KapturePairs,  // kapture-localization's pairsfile: # lines, then "query, map, score", the higher score first
  HlocPairs,     // hloc's retrieval pairs: "query reference" per line, ranked in file order
  HlocPoses,     // hloc's poses: "name qw qx qy qz tx ty tz", camera-from-world; read as estimates
  VprPreds,      // VPR-methods-evaluation's preds/ folder: NNN.txt of "Query path:" and "Predictions paths:"
};
// "auto", "fmloc", "csv", "patchnetvlad", "kapture-pairs", "hloc-pairs", "hloc-poses", "vpr-preds".
FMLOC_API std::string_view results_format_name(ResultsFormat format);
// Throws fmloc::Error for any other name.
FMLOC_API ResultsFormat parse_results_format(std::string_view name);

struct FMLOC_API ResultsFile {
  ResultsFormat format = ResultsFormat::Fmloc;  // the format read, never Auto
  std::vector<ResultRow> rows;  // per query its ranks 1, 2, ... in order; names as the file writes them
};
// The file (a folder for vpr-preds) in the format; Auto reads it as detect_results_format says.
// hloc's camera-from-world (R, t) becomes the estimate's camera-to-world (R^T, -R^T t). Throws
// fmloc::Error naming the file and line for a layout that is not the format's.
FMLOC_API ResultsFile read_results(const std::filesystem::path& path, ResultsFormat format = ResultsFormat::Auto);
// The format that the first lines (or a folder) of `path` show; throws fmloc::Error when they show none.
FMLOC_API ResultsFormat detect_results_format(const std::filesystem::path& path);

// Writes the rows (atomically).
FMLOC_API void write_results_csv(const std::filesystem::path& file, std::span<const ResultRow> rows);
// RESULTS.csv, or a predictions file whose rows carry only query, rank, reference and score (its
// s_obj and s_room are 0). Throws fmloc::Error naming the file and line for a wrong header, field
// count, rank or number.
FMLOC_API std::vector<ResultRow> read_results_csv(const std::filesystem::path& file);
// Whether the file has RESULTS.csv's header (fmloc localize's own rows, with each query's room and
// objects), not another method's predictions.
FMLOC_API bool is_results_csv(const std::filesystem::path& file);

}  // namespace fmloc
