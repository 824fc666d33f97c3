#pragma once
// Local-feature scores S_pat computed outside fmloc (the official Patch-NetVLAD or NetVLAD code):
// one score for every query × reference pair, read from a file that `--local-scores` names.
//  * .npy (by extension, any case): NumPy format 1.0, 2.0 or 3.0, a 2-D array of shape
//    (queries, references) in the order of the query sequence and of the map's frames, C or Fortran
//    order, little-endian float32/float64 or integers of 1 to 8 bytes.
//  * otherwise CSV (RFC 4180, BOM and CRLF accepted): a header row whose first cell is any text
//    (e.g. "query") followed by reference image names, then one row per query: its image name and
//    its scores. Rows and columns may come in any order; each pair must be there exactly once.
// Scores are >= 0, higher is better; distances (options.are_distances) become 1 / (1 + d).
#include <filesystem>
#include <span>
#include <string>
#include <vector>

#include "features/local_scores.hpp"

namespace fmloc {

// S_pat for every query (row, in the query sequence's order) and reference (column, in the map's
// frame order).
struct ScoreMatrix {
  int queries = 0, references = 0;
  std::vector<double> values;  // row-major, queries × references

  double at(int q, int r) const { return values[static_cast<std::size_t>(q) * references + r]; }
};

struct ScoreMatrixOptions {
  bool are_distances = false;  // the file holds distances d >= 0, lower is better
};

// Throws fmloc::Error naming the file (and the line, row or column) for a shape that is not
// (query_names.size(), reference_names.size()), a truncated or unsupported .npy, a CSV name that is
// not a query or reference, a duplicate or missing pair, and a value that is not finite or is
// negative.
ScoreMatrix read_score_matrix(const std::filesystem::path& file, std::span<const std::string> query_names,
                              std::span<const std::string> reference_names, const ScoreMatrixOptions& options = {});

// Whether the file is read as .npy (by its extension, any case), else as CSV.
bool is_npy(const std::filesystem::path& file);
// The query names of a CSV file's first column, in row order.
std::vector<std::string> score_matrix_queries(const std::filesystem::path& file);

// A matrix the caller holds (row-major, queries × references), checked like a file's: `source`
// names it in errors.
ScoreMatrix score_matrix_of(std::span<const float> values, int queries, int references, const std::string& source,
                            const ScoreMatrixOptions& options = {});

// The scores of a matrix as local scores: every pair has its score already.
class MatrixScores : public LocalScores {
 public:
  explicit MatrixScores(ScoreMatrix matrix) : matrix_(std::move(matrix)) {}
  bool covers_every_reference() const override { return true; }
  double score(int query, int reference) const override { return matrix_.at(query, reference); }

 private:
  ScoreMatrix matrix_;
};

}  // namespace fmloc
