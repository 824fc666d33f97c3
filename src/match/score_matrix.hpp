#pragma once
// Local-feature scores S_pat computed outside fmloc (the official Patch-NetVLAD or NetVLAD code),
// read from a file that `--local-scores` names: one score for every query × reference pair, or
// for the pairs the file lists (each query's candidates, as Patch-NetVLAD scores its top 100).
//  * .npy (by extension, any case): NumPy format 1.0, 2.0 or 3.0, C or Fortran order,
//    little-endian float32/float64 or integers of 1 to 8 bytes. Either a 2-D array of shape
//    (queries, references) in the order of the query sequence and of the map's frames, or, with
//    options.pairs, a 1-D array of one score per line of that pairs file.
//  * the pairs file: hloc's pairs format, "query reference" per line (names separated by spaces
//    or tabs), blank lines ignored; each pair at most once.
//  * CSV (RFC 4180, BOM and CRLF accepted) whose header is exactly query,reference,score: one
//    listed pair per row, each at most once.
//  * otherwise CSV: a header row whose first cell is any text (e.g. "query") followed by reference
//    image names, then one row per query: its image name and its scores. Rows and columns may come
//    in any order; each pair must be there exactly once.
// A pair a file does not list has no score: it is no candidate of local matching, and its S_pat is
// 0. Scores are finite; by default >= 0 and higher is better. Distances (options.are_distances,
// >= 0) become 1 / (1 + d); scores where lower is better (options.lower_is_better, any sign)
// become max - s, the maximum over the file. Names match frames as in results files
// (io/frame_names.hpp): by their last path components, else by their file name.
#include <filesystem>
#include <optional>
#include <span>
#include <string>
#include <vector>


namespace fmloc {

// S_pat for every query (row, in the query sequence's order) and reference (column, in the map's
// frame order), or for the pairs a file lists.
struct ScoreMatrix {
  int queries = 0, references = 0;
  std::vector<double> values;  // row-major, queries × references; empty when listed
  // The listed pairs, by query then reference (compressed rows): query q's references are
  // listed_reference[listed_start[q] .. listed_start[q + 1]), their scores listed_score's.
  bool listed = false;
  std::vector<std::size_t> listed_start;
  std::vector<int> listed_reference;
  std::vector<double> listed_score;

  double at(int q, int r) const { return values[static_cast<std::size_t>(q) * references + r]; }
  // The pair's score, or none for a pair the file does not list.
  std::optional<double> find(int q, int r) const;
  // The references listed for the query (empty unless listed).
  std::span<const int> listed_references(int q) const;
};

struct ScoreMatrixOptions {
  bool are_distances = false;    // the file holds distances d >= 0, lower is better
  bool lower_is_better = false;  // the file holds scores s of any sign, lower is better
  std::filesystem::path pairs;   // a 1-D .npy's pairs, in hloc's pairs format
};

// Throws fmloc::Error naming the file (and the line, row or column) for a shape that is not
// (query_names.size(), reference_names.size()) or (pairs,), a truncated or unsupported .npy, a
// name that is not a query or reference, a duplicate pair or a missing one of a full matrix, and a
// value that is not finite or is negative where it must not be.
ScoreMatrix read_score_matrix(const std::filesystem::path& file, std::span<const std::string> query_names,
                              std::span<const std::string> reference_names, const ScoreMatrixOptions& options = {});

// Whether the file is read as .npy (by its extension, any case), else as CSV.
bool is_npy(const std::filesystem::path& file);
// The query names a file names (a CSV's first column, a .npy's pairs file), each once, in the order
// they first come.
std::vector<std::string> score_matrix_queries(const std::filesystem::path& file,
                                              const std::filesystem::path& pairs = {});

// A matrix the caller holds (row-major, queries × references), checked like a file's: `source`
// names it in errors.
ScoreMatrix score_matrix_of(std::span<const float> values, int queries, int references, const std::string& source,
                            const ScoreMatrixOptions& options = {});

}  // namespace fmloc
