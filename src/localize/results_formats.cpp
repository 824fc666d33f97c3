// The field's results files (fmloc/results.hpp ResultsFormat), each read as its tool writes it;
// results_file.cpp owns fmloc's own RESULTS.csv and the predictions CSV.
#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <string_view>

#include "fmloc/core.hpp"
#include "io/csv.hpp"
#include "io/names.hpp"
#include "io/quaternion.hpp"
#include "io/text.hpp"
#include "localize/results_file.hpp"

namespace fmloc {
namespace fs = std::filesystem;
namespace {


// kapture's table_from_file (github:naver/kapture kapture/io/csv.py): blank lines and lines
// starting with # are skipped, the others split at each comma and every field stripped.
std::vector<Record> kapture_table(std::string_view text) {
  std::vector<Record> records;
  int line = 0;
  for (const std::string_view row : split_lines(without_bom(text))) {
    ++line;
    if (trimmed(row).empty() || row.starts_with('#')) continue;
    Record record{line, {}};
    for (std::size_t p = 0;; ++p) {
      const std::size_t comma = std::min(row.find(',', p), row.size());
      record.fields.emplace_back(trimmed(row.substr(p, comma - p)));
      if ((p = comma) == row.size()) break;
    }
    records.push_back(std::move(record));
  }
  return records;
}

void require_fields(const Record& record, std::size_t count, std::string_view layout, const fs::path& file) {
  if (record.fields.size() != count)
    Location{file, record.line}.fail(fmt::format("{} fields, expected {} ({})", record.fields.size(), count, layout));
  for (const std::string& field : record.fields)
    if (field.empty()) Location{file, record.line}.fail(fmt::format("an empty field ({})", layout));
}

// Rows ranked in file order: each query's first pair is its rank 1.
std::vector<ResultRow> ranked_pairs(std::span<const Record> records, std::string_view layout, const fs::path& file) {
  std::map<std::string, int> ranks;
  std::vector<ResultRow> rows;
  for (const Record& record : records) {
    require_fields(record, 2, layout, file);
    rows.push_back({.query = record.fields[0], .rank = ++ranks[record.fields[0]], .reference = record.fields[1]});
  }
  return rows;
}

// Patch-NetVLAD's feature_match.py write_kapture_output (github:QVPR/Patch-NetVLAD): "# kapture
// format: 1.0", "# query_image, map_image", then query_full_path + ', ' + ref_image_name per line.
std::vector<ResultRow> read_patchnetvlad(const fs::path& file) {
  return ranked_pairs(kapture_table(read_file(file)), "Patch-NetVLAD's \"query, map\"", file);
}

// kapture-localization's tools/kapture_compute_image_pairs.py writes table_to_file(fid, pairs,
// header='# query_image, map_image, score'): "# kapture format: 1.1", that header, then "q, m, s".
// Its reader get_ordered_pairs_from_file ranks each query's maps by score, the highest first, ties
// in file order (Python's stable sort).
std::vector<ResultRow> read_kapture_pairs(const fs::path& file) {
  std::map<std::string, std::vector<ResultRow>> by_query;
  std::vector<std::string> order;
  for (const Record& record : kapture_table(read_file(file))) {
    require_fields(record, 3, "kapture's \"query, map, score\"", file);
    const std::string& query = record.fields[0];
    auto [it, added] = by_query.try_emplace(query);
    if (added) order.push_back(query);
    it->second.push_back({.query = query,
                          .reference = record.fields[1],
                          .score = parse_number(record.fields[2], "score", Location{file, record.line})});
  }
  std::vector<ResultRow> rows;
  for (const std::string& query : order) {
    std::vector<ResultRow>& pairs = by_query[query];
    std::ranges::stable_sort(pairs, std::greater{}, &ResultRow::score);
    for (std::size_t r = 0; r < pairs.size(); ++r) {
      pairs[r].rank = static_cast<int>(r) + 1;
      rows.push_back(std::move(pairs[r]));
    }
  }
  return rows;
}

// hloc's pairs_from_retrieval.py (github:cvg/Hierarchical-Localization): "\n".join(" ".join([i, j])).
std::vector<ResultRow> read_hloc_pairs(const fs::path& file) {
  return ranked_pairs(parse_words(read_file(file)), "hloc's \"query reference\"", file);
}

// hloc's utils/io.py write_poses: f"{name} {qvec} {tvec}\n" with qvec w x y z and tvec of
// cam_from_world (localize_sfm.py, localize_inloc.py). fmloc's poses are camera-to-world:
// R^T and -R^T t.
std::vector<ResultRow> read_hloc_poses(const fs::path& file) {
  static constexpr std::array<std::string_view, 7> kColumns = {"qw", "qx", "qy", "qz", "tx", "ty", "tz"};
  std::map<std::string, int> lines;
  std::vector<ResultRow> rows;
  for (const Record& record : parse_words(read_file(file))) {
    require_fields(record, 8, "hloc's \"name qw qx qy qz tx ty tz\"", file);
    const Location where{file, record.line};
    std::array<double, 7> v{};
    for (std::size_t i = 0; i < v.size(); ++i) v[i] = parse_number(record.fields[i + 1], kColumns[i], where);
    const double norm = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2] + v[3] * v[3]);
    if (!(std::abs(norm - 1) <= 1e-3)) where.fail(fmt::format("quaternion (qw, qx, qy, qz) has norm {}, not 1", norm));
    const Quaternion world_from_cam = conjugate({v[1] / norm, v[2] / norm, v[3] / norm, v[0] / norm});
    const std::array<double, 3> r_t = rotate(world_from_cam, {v[4], v[5], v[6]});
    if (const auto [it, added] = lines.emplace(record.fields[0], record.line); !added)
      where.fail(fmt::format("query {} has a pose on line {} already", as_quoted(record.fields[0]), it->second));
    rows.push_back({.query = record.fields[0], .estimate = Pose{{-r_t[0], -r_t[1], -r_t[2]}, world_from_cam}});
  }
  return rows;
}

// One file of VPR-methods-evaluation's preds/ folder, as visualizations.py save_file_with_paths
// writes it (github:gmberton/VPR-methods-evaluation): "\n".join(["Query path:", query + "\n",
// "Predictions paths:", "\n".join(preds) + "\n", "Positives paths:", ...]).
void read_vpr_pred(const fs::path& file, std::vector<ResultRow>& rows) {
  const std::string text = read_file(file);
  std::vector<std::string_view> lines = split_lines(text);
  for (std::string_view& line : lines)
    if (line.ends_with('\r')) line.remove_suffix(1);
  const auto expect = [&](std::size_t i, std::string_view what) {
    if (i >= lines.size() || lines[i] != what)
      Location{file, static_cast<int>(i) + 1}.fail(
          fmt::format("expected \"{}\" (VPR-methods-evaluation's preds file)", what));
  };
  expect(0, "Query path:");
  if (lines.size() < 2 || lines[1].empty()) Location{file, 2}.fail("no query path after \"Query path:\"");
  expect(2, "");
  expect(3, "Predictions paths:");
  int rank = 0;
  for (std::size_t i = 4; i < lines.size() && !lines[i].empty(); ++i)
    rows.push_back({.query = std::string(lines[1]), .rank = ++rank, .reference = std::string(lines[i])});
  if (rank == 0) Location{file, 5}.fail("no prediction after \"Predictions paths:\"");
}

// save_preds names each query's file f"{query_index:03d}.txt" beside its .jpg; they are read in
// query index order.
std::vector<ResultRow> read_vpr_preds(const fs::path& dir) {
  std::vector<std::pair<unsigned long long, fs::path>> files;
  std::error_code ec;
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    const std::string_view stem = std::string_view(name).substr(0, name.size() - 4);
    if (!name.ends_with(".txt") || stem.empty() || stem.size() > 18 ||
        !std::ranges::all_of(stem, [](char c) { return c >= '0' && c <= '9'; }))
      continue;
    files.emplace_back(std::stoull(std::string(stem)), it->path());
  }
  if (ec) throw Error(fmt::format("{}: cannot list the folder: {}", dir.string(), ec.message()));
  if (files.empty())
    throw Error(fmt::format("{}: no NNN.txt files (VPR-methods-evaluation's preds/ folder, written with "
                            "--num_preds_to_save N)",
                            dir.string()));
  std::ranges::sort(files);
  std::vector<ResultRow> rows;
  for (const auto& [index, file] : files) read_vpr_pred(file, rows);
  return rows;
}

}  // namespace

std::string_view results_format_name(ResultsFormat format) {
  switch (format) {
    case ResultsFormat::Auto: return "auto";
    case ResultsFormat::Fmloc: return "fmloc";
    case ResultsFormat::Csv: return "csv";
    case ResultsFormat::PatchNetVlad: return "patchnetvlad";
    case ResultsFormat::KapturePairs: return "kapture-pairs";
    case ResultsFormat::HlocPairs: return "hloc-pairs";
    case ResultsFormat::HlocPoses: return "hloc-poses";
    case ResultsFormat::VprPreds: return "vpr-preds";
  }
  return "?";
}

ResultsFormat parse_results_format(std::string_view name) {
  return parse_name(name,
                    {ResultsFormat::Auto, ResultsFormat::Fmloc, ResultsFormat::Csv, ResultsFormat::PatchNetVlad,
                     ResultsFormat::KapturePairs, ResultsFormat::HlocPairs, ResultsFormat::HlocPoses,
                     ResultsFormat::VprPreds},
                    results_format_name, "results format");
}

namespace {

// The fields of a file's first line as parsed; none when it parsed to no record (a BOM alone).
std::vector<std::string> first_fields(const std::vector<Record>& records) {
  return records.empty() ? std::vector<std::string>{} : records.front().fields;
}

}  // namespace

ResultsFormat detect_results_format(const fs::path& path) {
  std::error_code ec;
  if (fs::is_directory(path, ec)) return ResultsFormat::VprPreds;
  const std::string text = read_file(path);
  // The comment lines first: kapture's and Patch-NetVLAD's headers name their columns.
  std::string_view first;
  for (const std::string_view row : split_lines(without_bom(text))) {
    const std::string_view line = trimmed(row);
    if (line == "# query_image, map_image, score") return ResultsFormat::KapturePairs;
    if (line == "# query_image, map_image") return ResultsFormat::PatchNetVlad;
    if (!line.empty() && !line.starts_with('#')) {
      first = line;
      break;
    }
  }
  if (first.empty()) throw Error(fmt::format("{}: no results in the file (only blank or # lines)", path.string()));
  if (first.find(',') != std::string_view::npos) {
    const std::vector<std::string> header = first_fields(parse_csv(first, path));
    const auto names = [&](std::string_view column) { return std::ranges::count(header, column) > 0; };
    if (is_results_header(header)) return ResultsFormat::Fmloc;
    if (names("query") && names("reference")) return ResultsFormat::Csv;
    const std::size_t fields = first_fields(kapture_table(first)).size();
    if (fields == 2) return ResultsFormat::PatchNetVlad;
    if (fields == 3) return ResultsFormat::KapturePairs;
    return ResultsFormat::Csv;  // its reader says what the header lacks
  }
  const std::size_t words = first_fields(parse_words(first)).size();
  if (words == 2) return ResultsFormat::HlocPairs;
  if (words == 8) return ResultsFormat::HlocPoses;
  throw Error(fmt::format("{}: cannot tell the results format from the first line ({} fields, no comma); name it "
                          "with --results-format",
                          path.string(), words));
}

ResultsFile read_results(const fs::path& path, ResultsFormat format) {
  if (format == ResultsFormat::Auto) {
    format = detect_results_format(path);
    // Read as before the other formats came: RESULTS.csv by its header, else predictions.
    if (format == ResultsFormat::Fmloc || format == ResultsFormat::Csv) return {format, read_results_csv(path)};
  }
  std::error_code ec;
  if ((format == ResultsFormat::VprPreds) != fs::is_directory(path, ec))
    throw Error(fmt::format("{}: {} (results format {})", path.string(),
                            format == ResultsFormat::VprPreds ? "not a folder" : "a folder, not a file",
                            results_format_name(format)));
  switch (format) {
    case ResultsFormat::Fmloc:
      if (!is_results_csv(path))
        throw Error(fmt::format("{}: not fmloc's RESULTS.csv (its first line is not the header of fmloc localize's "
                                "rows); for other predictions use --results-format csv",
                                path.string()));
      return {format, read_results_csv(path)};
    case ResultsFormat::Csv: return {format, read_results_csv(path)};
    case ResultsFormat::PatchNetVlad: return {format, read_patchnetvlad(path)};
    case ResultsFormat::KapturePairs: return {format, read_kapture_pairs(path)};
    case ResultsFormat::HlocPairs: return {format, read_hloc_pairs(path)};
    case ResultsFormat::HlocPoses: return {format, read_hloc_poses(path)};
    case ResultsFormat::VprPreds: return {format, read_vpr_preds(path)};
    case ResultsFormat::Auto: break;
  }
  throw Error("read_results: not a ResultsFormat");
}

}  // namespace fmloc
