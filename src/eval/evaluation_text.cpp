#include "fmloc/metrics.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <set>
#include <vector>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "io/text.hpp"

namespace fmloc {
namespace {

constexpr double kUndefined = std::numeric_limits<double>::quiet_NaN();

std::vector<const RoomRow*> rows_of(const EvalResult& result) {
  std::vector<const RoomRow*> rows;
  for (const RoomRow& row : result.rooms) rows.push_back(&row);
  rows.push_back(&result.total);
  return rows;
}

std::string fixed(double value, int decimals) {
  return std::isnan(value) ? "-" : fmt::format("{:.{}f}", value, decimals);
}

// A pipe or a line break in a room name would end the cell or the table.
std::string markdown_cell(std::string_view text) {
  std::string cell;
  for (char c : text) {
    if (c == '|') cell += "\\|";
    else cell += c == '\n' || c == '\r' ? ' ' : c;
  }
  return printable(cell);
}

std::string markdown_line(const std::vector<std::string>& cells) {
  std::string line = "|";
  for (const std::string& cell : cells) line += fmt::format(" {} |", markdown_cell(cell));
  return line + "\n";
}

// The header, then the alignment row: the first column left, the numbers right.
std::string markdown_header(const std::vector<std::string>& headers) {
  std::vector<std::string> alignment(headers.size(), "---:");
  alignment.front() = "---";
  return markdown_line(headers) + markdown_line(alignment);
}

std::string csv_field(const std::string& text) {
  if (text.find_first_of(",\"\r\n") == std::string::npos) return text;
  std::string quoted = "\"";
  for (char c : text) quoted += c == '"' ? std::string("\"\"") : std::string(1, c);
  return quoted + "\"";
}

// The shortest text that reads back as the same double.
std::string csv_number(double value) { return std::isnan(value) ? "" : fmt::format("{}", value); }

nlohmann::json json_number(double value) { return std::isnan(value) ? nlohmann::json(nullptr) : nlohmann::json(value); }

// The estimates' table: per room the errors and the pose recall at each threshold.
std::string pose_markdown(const EvalResult& result) {
  std::vector<std::string> headers{"room", "queries", "estimated", "mean error [m]", "median error [m]",
                                   "mean rotation [deg]", "median rotation [deg]"};
  for (const auto& [metres, degrees] : kPoseRecallThresholds)
    headers.push_back(result.rotation_evaluated ? fmt::format("({} m, {} deg) [%]", metres, degrees)
                                                : fmt::format("({} m) [%]", metres));
  std::string text = "\n#### Error of the 6-DoF pose estimates\n\n" + markdown_header(headers);
  for (const RoomRow* row : rows_of(result)) {
    const PoseErrors& pose = *row->pose;
    std::vector<std::string> cells{row->room, std::to_string(row->queries), std::to_string(pose.estimated),
                                   fixed(pose.mean_translation_m, 2), fixed(pose.median_translation_m, 2),
                                   fixed(pose.mean_rotation_deg, 2), fixed(pose.median_rotation_deg, 2)};
    for (double recall : pose.recall_pct) cells.push_back(fixed(recall, 1));
    text += markdown_line(cells);
  }
  text += "\nPose recall: % of queries whose estimate is within the thresholds (strictly); a query without an "
          "estimate fails.\n";
  if (!result.rotation_evaluated)
    text += "\nThe ground truth has no orientation (VPR layout): rotation errors are not reported, and the pose "
            "recall counts the translation alone.\n";
  return text;
}

bool has_estimates(const EvalResult& result) { return result.total.pose.has_value(); }

}  // namespace

std::string to_markdown(const EvalResult& result, std::string_view title) {
  std::string text = title.empty() ? "" : fmt::format("### {}\n\n", printable(title));
  if (has_estimates(result)) text += "#### Error to the matched reference (the paper's)\n\n";
  std::vector<std::string> headers{"room", "queries", "localized", "mean error [m]", "median error [m]",
                                   "room detection [%]"};
  for (int n : result.options.recall_ns) headers.push_back(fmt::format("R@{}", n));
  text += markdown_header(headers);
  for (const RoomRow* row : rows_of(result)) {
    std::vector<std::string> cells{row->room, std::to_string(row->queries), std::to_string(row->localized),
                                   fixed(row->mean_error_m, 2), fixed(row->median_error_m, 2),
                                   fixed(row->room_detection_pct, 1)};
    for (double recall : row->recall_pct) cells.push_back(fixed(recall, 1));
    text += markdown_line(cells);
  }
  if (!result.options.recall_ns.empty())
    text += fmt::format("\nR@N: % of queries with one of their first N matches within {:.2f} m.\n",
                        result.options.recall_distance_m);
  if (result.total.unlabelled > 0)
    text += fmt::format("\nQueries without a ground-truth room, left out of the room detection rate: {}.\n",
                        result.total.unlabelled);
  return has_estimates(result) ? text + pose_markdown(result) : text;
}

std::string to_csv(const EvalResult& result) {
  std::string text = "room,queries,localized,unlabelled,mean_error_m,median_error_m,room_detection_pct";
  for (int n : result.options.recall_ns) text += fmt::format(",recall_at_{}_pct", n);
  if (has_estimates(result)) {
    text += ",pose_estimated,pose_translation_mean_m,pose_translation_median_m,pose_rotation_mean_deg,"
            "pose_rotation_median_deg";
    for (const auto& [metres, degrees] : kPoseRecallThresholds)
      text += fmt::format(",pose_recall_{}m_{}deg_pct", metres, degrees);
  }
  text += "\n";
  for (const RoomRow* row : rows_of(result)) {
    text += fmt::format("{},{},{},{},{},{},{}", csv_field(row->room), row->queries, row->localized, row->unlabelled,
                        csv_number(row->mean_error_m), csv_number(row->median_error_m),
                        csv_number(row->room_detection_pct));
    for (double recall : row->recall_pct) text += fmt::format(",{}", csv_number(recall));
    if (const std::optional<PoseErrors>& pose = row->pose) {
      text += fmt::format(",{},{},{},{},{}", pose->estimated, csv_number(pose->mean_translation_m),
                          csv_number(pose->median_translation_m), csv_number(pose->mean_rotation_deg),
                          csv_number(pose->median_rotation_deg));
      for (double recall : pose->recall_pct) text += fmt::format(",{}", csv_number(recall));
    }
    text += "\n";
  }
  return text;
}

std::string to_json(const EvalResult& result) {
  nlohmann::json rows = nlohmann::json::array();
  for (const RoomRow* row : rows_of(result)) {
    nlohmann::json recall = nlohmann::json::array();
    for (double value : row->recall_pct) recall.push_back(json_number(value));
    rows.push_back({{"room", row->room},
                    {"queries", row->queries},
                    {"localized", row->localized},
                    {"unlabelled", row->unlabelled},
                    {"mean_error_m", json_number(row->mean_error_m)},
                    {"median_error_m", json_number(row->median_error_m)},
                    {"room_detection_pct", json_number(row->room_detection_pct)},
                    {"recall_pct", recall}});
    if (const std::optional<PoseErrors>& pose = row->pose) {
      nlohmann::json& r = rows.back();
      const auto mean_median = [](double mean, double median) {
        return nlohmann::json{{"mean", json_number(mean)}, {"median", json_number(median)}};
      };
      r["pose_estimated"] = pose->estimated;
      r["pose_translation_error_m"] = mean_median(pose->mean_translation_m, pose->median_translation_m);
      if (result.rotation_evaluated)
        r["pose_rotation_error_deg"] = mean_median(pose->mean_rotation_deg, pose->median_rotation_deg);
      nlohmann::json pose_recall = nlohmann::json::array();
      for (double value : pose->recall_pct) pose_recall.push_back(json_number(value));
      r["pose_recall_pct"] = pose_recall;
    }
  }
  nlohmann::json options{{"recall_distance_m", result.options.recall_distance_m},
                         {"recall_ns", result.options.recall_ns}};
  if (has_estimates(result)) {
    nlohmann::json thresholds = nlohmann::json::array();
    for (const auto& [metres, degrees] : kPoseRecallThresholds)
      thresholds.push_back(result.rotation_evaluated ? nlohmann::json{{"translation_m", metres}, {"rotation_deg", degrees}}
                                                     : nlohmann::json{{"translation_m", metres}});
    options["pose_recall_thresholds"] = thresholds;
    options["rotation_evaluated"] = result.rotation_evaluated;
  }
  // Room names may come from a language model: invalid UTF-8 becomes U+FFFD rather than an error.
  return nlohmann::json{{"options", options}, {"rows", rows}}.dump(2, ' ', false, nlohmann::json::error_handler_t::replace) + "\n";
}

namespace {

struct Column {
  int decimals;
  bool lower_is_better;
};

// One line per method: its name, then values[m] as the columns say; the best value of each column
// is bold, every method that ties with it as printed too (a lone method has nothing to beat).
std::string comparison_table(const std::vector<std::string>& headers,
                             std::span<const std::pair<std::string, EvalResult>> methods,
                             const std::vector<std::vector<double>>& values, const std::vector<Column>& columns) {
  std::vector<std::vector<std::string>> cells(methods.size());
  for (size_t m = 0; m < methods.size(); ++m) cells[m].push_back(methods[m].first);
  for (size_t column = 0; column < columns.size(); ++column) {
    const auto [decimals, lower_is_better] = columns[column];
    double best = kUndefined;
    for (const auto& line : values) {
      const double v = line[column];
      if (!std::isnan(v) && (std::isnan(best) || (lower_is_better ? v < best : v > best))) best = v;
    }
    const std::string best_text = fixed(best, decimals);
    for (size_t m = 0; m < methods.size(); ++m) {
      const std::string text = fixed(values[m][column], decimals);
      cells[m].push_back(methods.size() > 1 && !std::isnan(best) && text == best_text ? "**" + text + "**" : text);
    }
  }
  std::string text = markdown_header(headers);
  for (const auto& line : cells) text += markdown_line(line);
  return text;
}

}  // namespace

std::string comparison_markdown(std::span<const std::pair<std::string, EvalResult>> methods) {
  std::set<std::string> rooms;
  for (const auto& [name, result] : methods)
    for (const RoomRow& row : result.rooms) rooms.insert(row.room);
  std::vector<std::string> headers{"method"};
  for (const std::string& room : rooms) {
    headers.push_back(room + " mean error [m]");
    headers.push_back(room + " room detection [%]");
  }
  headers.push_back("total mean error [m]");
  headers.push_back("total room detection [%]");

  // values[m]: per room, then the total, the mean error and the detection rate; undefined where a
  // method saw no query of that room.
  std::vector<std::vector<double>> values;
  for (const auto& [name, result] : methods) {
    std::vector<double>& line = values.emplace_back();
    for (const std::string& room : rooms) {
      const auto row = std::find_if(result.rooms.begin(), result.rooms.end(),
                                    [&](const RoomRow& r) { return r.room == room; });
      line.push_back(row == result.rooms.end() ? kUndefined : row->mean_error_m);
      line.push_back(row == result.rooms.end() ? kUndefined : row->room_detection_pct);
    }
    line.push_back(result.total.mean_error_m);
    line.push_back(result.total.room_detection_pct);
  }

  std::vector<Column> columns;
  for (std::size_t c = 0; c + 1 < headers.size(); ++c) columns.push_back(c % 2 == 0 ? Column{2, true} : Column{1, false});
  return comparison_table(headers, methods, values, columns);
}

std::string recall_comparison_markdown(std::span<const std::pair<std::string, EvalResult>> methods) {
  if (methods.empty()) return "";
  const EvalOptions& options = methods.front().second.options;
  std::vector<std::string> headers{"method", "mean error [m]", "median error [m]", "room detection [%]"};
  std::vector<Column> columns{{2, true}, {2, true}, {1, false}};
  for (const int n : options.recall_ns) {
    headers.push_back(fmt::format("R@{} [%]", n));
    columns.push_back({1, false});
  }
  std::vector<std::vector<double>> values;
  for (const auto& [name, result] : methods) {
    std::vector<double>& line = values.emplace_back();
    line = {result.total.mean_error_m, result.total.median_error_m, result.total.room_detection_pct};
    line.insert(line.end(), result.total.recall_pct.begin(), result.total.recall_pct.end());
  }
  return comparison_table(headers, methods, values, columns) +
         fmt::format("\nR@N: % of queries with one of their first N matches within {:.2f} m.\n",
                     options.recall_distance_m);
}

}  // namespace fmloc
