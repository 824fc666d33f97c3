// The text and array files users hand fmloc. The first byte picks what the rest is:
//   p  a sequence's poses.csv            t  TUM rgb.txt, a NUL byte, groundtruth.txt (optional)
//   r  a results or predictions CSV      n  a .npy score matrix of 2 queries x 3 references
//   s  the same as a CSV score matrix    c  any CSV (io/csv.hpp)
//      (or a CSV of listed pairs)        l  hloc pairs, a NUL byte, a 1-D .npy of their scores
//   i  a folder's _images_paths.txt
// (another first byte picks by its value modulo 8). TUM frames without a pose are kept. What reads must write back to the same
// (poses.csv, RESULTS.csv, for text that is valid UTF-8), and a CSV must parse to fields that
// csv_field writes back to the same records.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include "fmloc/results.hpp"
#include "fmloc/sequence.hpp"
#include "fuzz_support.hpp"
#include "io/csv.hpp"
#include "io/text.hpp"
#include "match/score_matrix.hpp"

namespace {

namespace fs = std::filesystem;
using namespace fmloc;

bool is_utf8(std::string_view text) { return valid_utf8(text) == text; }

void read_sequence_folder(const fs::path& dir) {
  const Sequence sequence = read_sequence(dir, {.keep_unmatched_tum_frames = true, .require_image_files = false});
  FUZZ_CHECK(!sequence.frames.empty());
  for (const Frame& frame : sequence.frames) {
    if (!is_utf8(frame.name) || (frame.room && !is_utf8(*frame.room))) return;
    if (frame.pose) {
      double norm = 0;
      for (const double q : frame.pose->q) norm += q * q;
      FUZZ_CHECK(std::abs(norm - 1) < 1e-9);
    }
  }
  // poses.csv has poses for all frames or none.
  if (!sequence.has_poses() && std::ranges::any_of(sequence.frames, [](const Frame& f) { return f.pose.has_value(); }))
    return;
  const fs::path copy = fuzz::scratch_dir() / "written";
  fs::create_directories(copy);
  write_poses_csv(copy / "poses.csv", sequence.frames);
  const Sequence again = read_sequence(copy, {.require_image_files = false});
  FUZZ_CHECK(again.frames.size() == sequence.frames.size());
  for (std::size_t i = 0; i < sequence.frames.size(); ++i) {
    const Frame &a = sequence.frames[i], &b = again.frames[i];
    FUZZ_CHECK(a.name == b.name && a.pose == b.pose && a.room == b.room);
  }
}

bool same_rows(const std::vector<ResultRow>& a, const std::vector<ResultRow>& b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i) {
    const ResultRow &x = a[i], &y = b[i];
    if (x.query != y.query || x.rank != y.rank || x.reference != y.reference || x.score != y.score ||
        x.s_obj != y.s_obj || x.s_room != y.s_room || x.room != y.room || x.objects != y.objects || x.pose != y.pose)
      return false;
  }
  return true;
}

void round_trip_results(const fs::path& file) {
  const std::vector<ResultRow> rows = read_results_csv(file);
  for (const ResultRow& row : rows)
    if (!is_utf8(row.query) || !is_utf8(row.reference.value_or("")) || !is_utf8(row.room) || !is_utf8(row.objects))
      return;
  const fs::path copy = fuzz::scratch_dir() / "written.csv";
  write_results_csv(copy, rows);
  FUZZ_CHECK(same_rows(read_results_csv(copy), rows));
}

void read_scores(const fs::path& file, const fs::path& pairs = {}) {
  const std::vector<std::string> queries = {"q0", "q1"}, references = {"r0", "r1", "r2"};
  score_matrix_queries(file, pairs);
  // Lower first: it accepts negative scores, which the others refuse.
  for (const ScoreMatrixOptions& options : {ScoreMatrixOptions{.lower_is_better = true, .pairs = pairs},
                                           ScoreMatrixOptions{.pairs = pairs},
                                           ScoreMatrixOptions{.are_distances = true, .pairs = pairs}}) {
    const ScoreMatrix m = read_score_matrix(file, queries, references, options);
    FUZZ_CHECK(m.queries == 2 && m.references == 3);
    const std::vector<double>& scores = m.listed ? m.listed_score : m.values;
    FUZZ_CHECK(m.listed ? m.values.empty() && m.listed_start.size() == 3 && m.listed_start[2] == scores.size() &&
                              m.listed_reference.size() == scores.size()
                        : scores.size() == 6);
    for (const double v : scores) FUZZ_CHECK(std::isfinite(v) && v >= 0);
    for (int q = 0; q < m.queries; ++q) {
      const std::span<const int> listed = m.listed_references(q);
      for (std::size_t k = 0; k < listed.size(); ++k) {
        FUZZ_CHECK(listed[k] >= 0 && listed[k] < 3 && (k == 0 || listed[k - 1] < listed[k]));
        FUZZ_CHECK(m.find(q, listed[k]).has_value());
      }
    }
  }
}

void parse_any_csv(std::string_view text) {
  const std::vector<Record> records = parse_csv(text, "input.csv");
  if (!is_utf8(text)) return;
  // After a header line: a leading BOM is dropped from a file's start, where no writer puts data.
  std::string written = "header\n";
  for (const Record& record : records) {
    FUZZ_CHECK(record.line >= 1);
    for (std::size_t f = 0; f < record.fields.size(); ++f) written += (f ? "," : "") + csv_field(record.fields[f]);
    written += '\n';
  }
  const std::vector<Record> again = parse_csv(written, "written.csv");
  // A record of one empty field writes an empty line, which the parser skips.
  std::size_t r = 1;
  for (const Record& record : records) {
    if (record.fields.size() == 1 && record.fields[0].empty()) continue;
    FUZZ_CHECK(r < again.size() && again[r].fields == record.fields);
    ++r;
  }
  FUZZ_CHECK(r == again.size());
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  const std::string_view payload = fuzz::as_text(data + 1, size - 1);
  constexpr std::string_view kKinds = "ptrnscli";
  const char kind = kKinds.find(static_cast<char>(data[0])) != std::string_view::npos
                        ? static_cast<char>(data[0]) : kKinds[data[0] % kKinds.size()];
  const fs::path dir = fuzz::scratch_dir() / "sequence";
  fs::remove_all(dir);
  fs::remove_all(fuzz::scratch_dir() / "written");
  fs::remove(fuzz::scratch_dir() / "sequence_images_paths.txt");
  fs::create_directories(dir);
  return fuzz::run([&] {
    switch (kind) {
      case 'p':
        fuzz::scratch_file("sequence/poses.csv", payload);
        read_sequence_folder(dir);
        break;
      case 't': {
        const std::size_t nul = payload.find('\0');
        fuzz::scratch_file("sequence/rgb.txt", payload.substr(0, nul));
        if (nul != std::string_view::npos) fuzz::scratch_file("sequence/groundtruth.txt", payload.substr(nul + 1));
        read_sequence_folder(dir);
        break;
      }
      case 'r': round_trip_results(fuzz::scratch_file("results.csv", payload)); break;
      case 'n': read_scores(fuzz::scratch_file("scores.npy", payload)); break;
      case 's': read_scores(fuzz::scratch_file("scores.csv", payload)); break;
      case 'c': parse_any_csv(payload); break;
      case 'l': {
        const std::size_t nul = std::min(payload.find('\0'), payload.size());
        const fs::path pairs = fuzz::scratch_file("pairs.txt", payload.substr(0, nul));
        read_scores(fuzz::scratch_file("scores.npy", payload.substr(std::min(nul + 1, payload.size()))), pairs);
        break;
      }
      case 'i':
        fuzz::scratch_file("sequence_images_paths.txt", payload);
        read_sequence_folder(dir);
        break;
    }
  });
}
