#include "report/html_report.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <charconv>
#include <chrono>
#include <cmath>
#include <limits>
#include <map>

#include "eval/results_evaluation.hpp"
#include "fmloc/core.hpp"

namespace fmloc {
namespace {

constexpr double kUndefined = std::numeric_limits<double>::quiet_NaN();
constexpr const char* kReferenceColour = "#d62020";
constexpr const char* kQueryColour = "#1f5fd0";
// The error scale, green (no error) through amber to red (the largest error of the page).
constexpr std::array<std::array<int, 3>, 3> kErrorStops = {{{26, 150, 65}, {253, 174, 97}, {215, 25, 28}}};
constexpr const char* kRefusedColour = "#555555";

constexpr const char* kStyle = R"(
body { font-family: system-ui, sans-serif; margin: 1.5em; color: #222; background: #fff; }
h1 { margin-bottom: 0.2em; }
.synthetic { background: #fff3cd; border: 1px solid #e0c060; padding: 0.4em 0.8em; display: inline-block; }
dl.sources { display: grid; grid-template-columns: max-content auto; gap: 0.2em 1em; }
dl.sources dt { font-weight: bold; }
dl.sources dd { margin: 0; word-break: break-all; }
table.rooms { border-collapse: collapse; }
table.rooms th, table.rooms td { border: 1px solid #bbb; padding: 0.25em 0.6em; text-align: right; }
table.rooms th:first-child, table.rooms td:first-child { text-align: left; }
table.rooms tr.total { font-weight: bold; background: #f2f2f2; }
.note { color: #555; font-size: 0.9em; }
.gallery { display: flex; flex-wrap: wrap; gap: 1em; }
.entry { border: 1px solid #ccc; border-left: 6px solid; padding: 0.5em; }
.entry .head { margin-bottom: 0.4em; }
.entry .error { color: #fff; padding: 0.1em 0.5em; border-radius: 0.3em; font-weight: bold; }
.pair { display: flex; gap: 0.6em; align-items: flex-start; }
figure { margin: 0; font-size: 0.85em; overflow-wrap: anywhere; }
figure img, .no-image { display: block; border: 1px solid #999; }
.no-image { background: #eee; color: #555; display: flex; align-items: center; justify-content: center;
               text-align: center; word-break: break-all; box-sizing: border-box; padding: 0.5em; }
.refused-match { background: #f4f4f4; border: 1px dashed #999; color: #555; padding: 0.5em; box-sizing: border-box; }
code { white-space: nowrap; }
.same-room { color: #1a7a30; }
.other-room { color: #c01818; }
)";

std::string fixed(double value, int decimals) {
  return std::isnan(value) ? "-" : fmt::format("{:.{}f}", value, decimals);
}

// A colour of the error scale for error / largest_error.
std::string error_colour(double fraction) {
  const double t = std::clamp(fraction, 0.0, 1.0) * (kErrorStops.size() - 1);
  const std::size_t low = std::min(static_cast<std::size_t>(t), kErrorStops.size() - 2);
  const double f = t - low;
  std::array<int, 3> c{};
  for (int i = 0; i < 3; ++i)
    c[i] = static_cast<int>(std::lround(kErrorStops[low][i] + f * (kErrorStops[low + 1][i] - kErrorStops[low][i])));
  return fmt::format("#{:02x}{:02x}{:02x}", c[0], c[1], c[2]);
}

// What the page knows of one query: its frame, its rank-1 result and the error of that match.
struct QueryOutcome {
  const Frame* frame = nullptr;
  const ResultRow* result = nullptr;  // the rank-1 row, or the "unknown" row of a refused query
  int reference = -1;                 // index into the map's frames; -1 = refused
  double error_m = kUndefined;
};

std::vector<QueryOutcome> outcomes_of(const LoadedMap& map, std::span<const ResultRow> rows, const Sequence& queries) {
  std::map<std::string, int> reference_index;
  for (std::size_t r = 0; r < map.frames.size(); ++r) reference_index.emplace(map.frames[r].frame.name, static_cast<int>(r));
  std::map<std::string, const ResultRow*> first_rows;
  for (const ResultRow& row : rows) {  // a ranking wins over an "unknown" row, as in the evaluation
    if (row.reference && row.rank == 1) first_rows[row.query] = &row;
    else if (!row.reference) first_rows.emplace(row.query, &row);
  }
  std::vector<QueryOutcome> outcomes;
  for (const Frame& frame : queries.frames) {
    QueryOutcome outcome{&frame, first_rows.at(frame.name)};
    if (outcome.result->reference) {
      outcome.reference = reference_index.at(*outcome.result->reference);
      outcome.error_m = translation_distance(*frame.pose, *map.frames[outcome.reference].frame.pose);
    }
    outcomes.push_back(outcome);
  }
  return outcomes;
}

// The colour scale's top: the largest error, 1 m when there is none.
double largest_error(std::span<const QueryOutcome> outcomes) {
  double largest = 0;
  for (const QueryOutcome& o : outcomes)
    if (!std::isnan(o.error_m)) largest = std::max(largest, o.error_m);
  return largest > 0 ? largest : 1.0;
}

// ---- the per-room table ------------------------------------------------------------------------

std::string room_table(const EvalResult& result) {
  std::string html = "<table class=\"rooms\">\n<thead><tr><th>room</th><th>queries</th><th>localized</th>"
                     "<th>mean error [m]</th><th>median error [m]</th><th>room detection [%]</th>";
  for (int n : result.options.recall_ns) html += fmt::format("<th>R@{}</th>", n);
  html += "</tr></thead>\n<tbody>\n";
  const auto add_row = [&](const RoomRow& row, const char* css_class) {
    html += fmt::format("<tr{}><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td>",
                        css_class ? fmt::format(" class=\"{}\"", css_class) : "", html_escape(row.room), row.queries,
                        row.localized, fixed(row.mean_error_m, 2), fixed(row.median_error_m, 2),
                        fixed(row.room_detection_pct, 1));
    for (double recall : row.recall_pct) html += fmt::format("<td>{}</td>", fixed(recall, 1));
    html += "</tr>\n";
  };
  for (const RoomRow& row : result.rooms) add_row(row, nullptr);
  add_row(result.total, "total");
  html += "</tbody>\n</table>\n";
  html += "<p class=\"note\">Error: the distance between a query's true position and its rank-1 reference's. "
          "Room detection: the share of the queries whose rank-1 reference lies in their ground-truth room; a "
          "refused query counts as wrong.";
  if (!result.options.recall_ns.empty())
    html += fmt::format(" R@N: % of queries with one of their first N matches within {:.2f} m.",
                        result.options.recall_distance_m);
  if (result.total.unlabelled > 0)
    html += fmt::format(" Queries without a ground-truth room, left out of the room detection rate: {}.",
                        result.total.unlabelled);
  return html + "</p>\n";
}

// ---- the trajectory plot -----------------------------------------------------------------------

std::array<double, 2> project(const std::array<double, 3>& t, PlotPlane plane) {
  switch (plane) {
    case PlotPlane::XY: return {t[0], t[1]};
    case PlotPlane::XZ: return {t[0], t[2]};
    case PlotPlane::YZ: return {t[1], t[2]};
  }
  return {0, 0};
}

std::array<const char*, 2> axis_names(PlotPlane plane) {
  switch (plane) {
    case PlotPlane::XY: return {"x", "y"};
    case PlotPlane::XZ: return {"x", "z"};
    case PlotPlane::YZ: return {"y", "z"};
  }
  return {"?", "?"};
}

// World coordinates in the plane to SVG pixels: equal scale on both axes, the points fitted with a
// margin into at most kMaxSide pixels a side, the first axis right, the second up.
class PlotFrame {
 public:
  static constexpr double kMaxSide = 760, kMinWidth = 560, kMinHeight = 160, kMargin = 12;

  explicit PlotFrame(std::span<const std::array<double, 2>> points) {
    std::array<double, 2> low{points[0]}, high{points[0]};
    for (const auto& p : points)
      for (int a = 0; a < 2; ++a) low[a] = std::min(low[a], p[a]), high[a] = std::max(high[a], p[a]);
    double span = std::max(high[0] - low[0], high[1] - low[1]);
    if (span <= 0) span = 1;  // one point, or all at one place
    const double pad = 0.05 * span;
    double width = high[0] - low[0] + 2 * pad, height = high[1] - low[1] + 2 * pad;
    scale_ = std::min(kMaxSide / width, kMaxSide / height);
    // A thin trajectory (a corridor) gets room around it, so that the plot and its legend fit.
    const double shown_width = std::max(width, kMinWidth / scale_), shown_height = std::max(height, kMinHeight / scale_);
    u0_ = low[0] - pad - (shown_width - width) / 2;
    v1_ = high[1] + pad + (shown_height - height) / 2;
    width_px_ = shown_width * scale_;
    height_px_ = shown_height * scale_;
  }

  double x(double u) const { return kMargin + (u - u0_) * scale_; }
  double y(double v) const { return kMargin + (v1_ - v) * scale_; }
  double scale() const { return scale_; }
  double width_px() const { return width_px_; }
  double height_px() const { return height_px_; }

 private:
  double u0_ = 0, v1_ = 0, scale_ = 1, width_px_ = 0, height_px_ = 0;
};

// A scale bar's length: 1, 2 or 5 times a power of ten, at most `most` metres.
double nice_length(double most) {
  const double power = std::pow(10.0, std::floor(std::log10(most)));
  for (double step : {5.0, 2.0, 1.0})
    if (step * power <= most) return step * power;
  return power;
}

std::string position_text(const std::array<double, 3>& t) { return fmt::format("({:.2f}, {:.2f}, {:.2f})", t[0], t[1], t[2]); }

std::string trajectory_svg(const LoadedMap& map, std::span<const QueryOutcome> outcomes, PlotPlane plane,
                           double max_error) {
  std::vector<std::array<double, 2>> points;
  for (const StoredFrame& f : map.frames) points.push_back(project(f.frame.pose->t, plane));
  for (const QueryOutcome& o : outcomes) points.push_back(project(o.frame->pose->t, plane));
  const PlotFrame frame(points);
  constexpr double kLegendHeight = 64;
  const double m = PlotFrame::kMargin, width = frame.width_px() + 2 * m, plot_bottom = m + frame.height_px();
  std::string svg = fmt::format(
      "<svg class=\"trajectories\" width=\"{0:.0f}\" height=\"{1:.0f}\" viewBox=\"0 0 {0:.0f} {1:.0f}\" "
      "role=\"img\" font-size=\"12\">\n<title>reference (red) and query (blue) positions, each query joined to its "
      "match</title>\n",
      width, plot_bottom + m + kLegendHeight);
  svg += "<defs><linearGradient id=\"error-scale\">";
  for (std::size_t s = 0; s < kErrorStops.size(); ++s)
    svg += fmt::format("<stop offset=\"{}%\" stop-color=\"{}\"/>", 100 * s / (kErrorStops.size() - 1),
                       error_colour(double(s) / (kErrorStops.size() - 1)));
  svg += "</linearGradient></defs>\n";
  svg += fmt::format("<rect x=\"{:.1f}\" y=\"{:.1f}\" width=\"{:.1f}\" height=\"{:.1f}\" fill=\"none\" stroke=\"#ddd\"/>\n",
                     m, m, frame.width_px(), frame.height_px());

  for (const QueryOutcome& o : outcomes) {
    if (o.reference < 0) continue;
    const MapFrame& reference = map.frames[o.reference].frame;
    const auto q = project(o.frame->pose->t, plane), r = project(reference.pose->t, plane);
    svg += fmt::format(
        "<line class=\"match\" x1=\"{:.1f}\" y1=\"{:.1f}\" x2=\"{:.1f}\" y2=\"{:.1f}\" stroke=\"{}\" stroke-width=\"1.5\">"
        "<title>{} → {}: {:.2f} m</title></line>\n",
        frame.x(q[0]), frame.y(q[1]), frame.x(r[0]), frame.y(r[1]), error_colour(o.error_m / max_error),
        html_escape(o.frame->name), html_escape(reference.name), o.error_m);
  }
  for (const StoredFrame& f : map.frames) {
    const auto p = project(f.frame.pose->t, plane);
    svg += fmt::format("<circle class=\"ref\" cx=\"{:.1f}\" cy=\"{:.1f}\" r=\"3\" fill=\"{}\"><title>reference {} {}{}"
                       "</title></circle>\n",
                       frame.x(p[0]), frame.y(p[1]), kReferenceColour, html_escape(f.frame.name),
                       position_text(f.frame.pose->t),
                       f.frame.true_room ? ", room " + html_escape(*f.frame.true_room) : "");
  }
  for (const QueryOutcome& o : outcomes) {
    const auto p = project(o.frame->pose->t, plane);
    const std::string what =
        o.reference < 0 ? "refused"
                        : fmt::format("→ {}, error {:.2f} m", html_escape(map.frames[o.reference].frame.name), o.error_m);
    svg += fmt::format("<circle class=\"query{}\" cx=\"{:.1f}\" cy=\"{:.1f}\" r=\"4\" {}><title>query {} {}: {}"
                       "</title></circle>\n",
                       o.reference < 0 ? " refused" : "", frame.x(p[0]), frame.y(p[1]),
                       o.reference < 0 ? fmt::format("fill=\"#fff\" stroke=\"{}\" stroke-width=\"2\"", kQueryColour)
                                       : fmt::format("fill=\"{}\"", kQueryColour),
                       html_escape(o.frame->name), position_text(o.frame->pose->t), what);
  }

  // A scale bar at the bottom left, the axis names at the ends of their axes.
  const double bar_m = nice_length(frame.width_px() / frame.scale() / 5), bar_y = plot_bottom - 10;
  svg += fmt::format("<path d=\"M{0:.1f} {1:.1f}v4h{2:.1f}v-4\" fill=\"none\" stroke=\"#333\"/>"
                     "<text x=\"{3:.1f}\" y=\"{4:.1f}\" text-anchor=\"middle\">{5} m</text>\n",
                     m + 10, bar_y - 4, bar_m * frame.scale(), m + 10 + bar_m * frame.scale() / 2, bar_y - 8, bar_m);
  const auto [right, up] = axis_names(plane);
  svg += fmt::format("<text x=\"{:.1f}\" y=\"{:.1f}\" text-anchor=\"end\" fill=\"#666\">{} →</text>"
                     "<text x=\"{:.1f}\" y=\"{:.1f}\" fill=\"#666\">↑ {}</text>\n",
                     width - m - 4, plot_bottom - 6, right, m + 4, m + 14, up);

  // The legend: the error scale in metres, then the symbols.
  const double ly = plot_bottom + m + 8, bar_width = 200;
  svg += fmt::format("<text x=\"{:.1f}\" y=\"{:.1f}\">error to the match [m]</text>\n", m, ly + 4);
  svg += fmt::format("<rect class=\"legend\" x=\"{:.1f}\" y=\"{:.1f}\" width=\"{:.0f}\" height=\"10\" "
                     "fill=\"url(#error-scale)\"/>\n",
                     m, ly + 10, bar_width);
  for (const double fraction : {0.0, 0.5, 1.0})
    svg += fmt::format("<text x=\"{:.1f}\" y=\"{:.1f}\" text-anchor=\"{}\">{:.2f}</text>\n", m + fraction * bar_width,
                       ly + 34, fraction == 0 ? "start" : fraction == 1 ? "end" : "middle", fraction * max_error);
  const double sx = m + bar_width + 40;
  svg += fmt::format("<circle class=\"legend\" cx=\"{:.1f}\" cy=\"{:.1f}\" r=\"3\" fill=\"{}\"/>"
                     "<text x=\"{:.1f}\" y=\"{:.1f}\">reference</text>\n",
                     sx, ly + 15, kReferenceColour, sx + 8, ly + 19);
  svg += fmt::format("<circle class=\"legend\" cx=\"{:.1f}\" cy=\"{:.1f}\" r=\"4\" fill=\"{}\"/>"
                     "<text x=\"{:.1f}\" y=\"{:.1f}\">query</text>\n",
                     sx + 90, ly + 15, kQueryColour, sx + 98, ly + 19);
  if (std::ranges::any_of(outcomes, [](const QueryOutcome& o) { return o.reference < 0; }))
    svg += fmt::format("<circle class=\"legend\" cx=\"{:.1f}\" cy=\"{:.1f}\" r=\"4\" fill=\"#fff\" stroke=\"{}\" "
                       "stroke-width=\"2\"/><text x=\"{:.1f}\" y=\"{:.1f}\">refused query</text>\n",
                       sx + 160, ly + 15, kQueryColour, sx + 168, ly + 19);
  return svg + "</svg>\n";
}

// ---- the gallery -------------------------------------------------------------------------------

// "label 0.412, label 0.2" from the results' "label:score;label:score"; the field as it is when it
// is not in that form.
std::string objects_text(const std::string& field) {
  if (field.empty()) return "none";
  std::string text;
  for (std::size_t start = 0; start < field.size();) {
    const std::size_t end = std::min(field.find(';', start), field.size());
    const std::string_view item = std::string_view(field).substr(start, end - start);
    const std::size_t colon = item.rfind(':');
    double score = 0;
    const char* score_end = item.data() + item.size();
    if (colon == std::string_view::npos ||
        std::from_chars(item.data() + colon + 1, score_end, score).ptr != score_end)
      return field;
    text += fmt::format("{}{} {:.3g}", text.empty() ? "" : ", ", item.substr(0, colon), score);
    start = end + 1;
  }
  return text;
}

std::string objects_text(std::span<const ObjectScore> objects, std::span<const MapLabel> labels) {
  std::string text;
  for (const ObjectScore& o : objects) text += fmt::format("{}{} {:.3g}", text.empty() ? "" : ", ", labels[o.label].text, o.score);
  return text;
}

// Each image of the gallery once: a thumbnail, or nothing for an image that is not on disk or
// lies outside the folders the page may embed images of.
class Thumbnails {
 public:
  Thumbnails(const std::vector<std::string>& files, std::span<const std::filesystem::path> folders,
             const ReportOptions& options) {
    std::vector<std::string> present;
    for (const std::string& file : files) {
      std::error_code ec;
      if (by_file_.contains(file)) continue;
      by_file_[file] = std::nullopt;
      if (std::filesystem::is_regular_file(file, ec) && image_inside(file, folders)) present.push_back(file);
      else ++missing_;
    }
    const auto start = std::chrono::steady_clock::now();
    for (std::size_t i = 0; i < present.size(); ++i) {
      by_file_[present[i]] = thumbnail_of_file(present[i], options.thumbnail_height);
      if (options.on_thumbnail)
        options.on_thumbnail(static_cast<int>(i + 1), static_cast<int>(present.size()),
                             std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
    }
    made_ = static_cast<int>(present.size());
  }

  const std::optional<Thumbnail>& of(const std::string& file) const { return by_file_.at(file); }
  int made() const { return made_; }
  int missing() const { return missing_; }

 private:
  std::map<std::string, std::optional<Thumbnail>> by_file_;
  int made_ = 0, missing_ = 0;
};

std::string image_box(const std::optional<Thumbnail>& thumbnail, const std::string& name, int height) {
  if (thumbnail)
    return fmt::format("<img src=\"{}\" width=\"{}\" height=\"{}\" alt=\"{}\">", data_uri("image/jpeg", thumbnail->jpeg),
                       thumbnail->width, thumbnail->height, html_escape(name));
  return fmt::format("<div class=\"no-image\" style=\"width:{}px;height:{}px\">{}<br>(no image file)</div>",
                     height * 4 / 3, height, html_escape(name));
}

int box_width(const std::optional<Thumbnail>& thumbnail, int height) {
  return std::max(thumbnail ? thumbnail->width : height * 4 / 3, height);
}

std::string room_line(const std::string& label, const std::optional<std::string>& true_room) {
  return fmt::format("room label: {}<br>true room: {}", label.empty() ? "none" : html_escape(label),
                     true_room ? html_escape(*true_room) : "not annotated");
}

std::string gallery_entry(const LoadedMap& map, const QueryOutcome& o, int rank, double max_error,
                          const Thumbnails& thumbnails, int height) {
  const std::string colour = o.reference < 0 ? kRefusedColour : error_colour(o.error_m / max_error);
  const std::string error = o.reference < 0 ? "refused" : fmt::format("{:.2f} m", o.error_m);
  std::string html = fmt::format("<div class=\"entry\" style=\"border-left-color:{0}\">\n<div class=\"head\">{1}. "
                                 "<span class=\"error\" style=\"background:{0}\">{2}</span></div>\n<div class=\"pair\">\n",
                                 colour, rank, error);
  const std::string query_file = o.frame->image.string();
  const auto& query_thumbnail = thumbnails.of(query_file);
  html += fmt::format("<figure class=\"query\" style=\"width:{}px\">{}<figcaption><b>query</b> {}<br>{}<br>objects: {}"
                      "</figcaption></figure>\n",
                      box_width(query_thumbnail, height), image_box(query_thumbnail, o.frame->name, height),
                      html_escape(o.frame->name), room_line(o.result->room, o.frame->room),
                      html_escape(objects_text(o.result->objects)));
  if (o.reference < 0) {
    html += fmt::format("<div class=\"refused-match\" style=\"width:{}px;height:{}px\">refused: no reference scored "
                        "above localize's <code>--min-score</code></div>\n",
                        height * 4 / 3, height);
  } else {
    const StoredFrame& reference = map.frames[o.reference];
    const auto& reference_thumbnail = thumbnails.of(reference.frame.path);
    const Descriptor descriptor =
        descriptor_of(*reference.description, map.settings.logit_scale_exp, {.top_k = map.settings.top_k}, -1);
    std::string verdict;
    if (o.frame->room && reference.frame.true_room)
      verdict = *o.frame->room == *reference.frame.true_room ? "<br><span class=\"same-room\">same room ✓</span>"
                                                             : "<br><span class=\"other-room\">another room ✗</span>";
    html += fmt::format("<figure class=\"reference\" style=\"width:{}px\">{}<figcaption><b>match</b> {}<br>{}{}<br>"
                        "objects: {}</figcaption></figure>\n",
                        box_width(reference_thumbnail, height),
                        image_box(reference_thumbnail, reference.frame.name, height), html_escape(reference.frame.name),
                        room_line(reference.description->room, reference.frame.true_room), verdict,
                        html_escape(objects_text(descriptor.objects, map.labels)));
  }
  return html + "</div>\n</div>\n";
}

const char* plane_name(PlotPlane plane) {
  switch (plane) {
    case PlotPlane::XY: return "x-y";
    case PlotPlane::XZ: return "x-z";
    case PlotPlane::YZ: return "y-z";
  }
  return "?";
}

}  // namespace

std::string html_escape(std::string_view text) {
  std::string out;
  out.reserve(text.size());
  for (char c : text) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      case '\'': out += "&#39;"; break;
      default: out += c;
    }
  }
  return out;
}

HtmlReport html_report(const LoadedMap& map, std::span<const ResultRow> rows, const Sequence& queries,
                       const std::string& results_source, const ReportOptions& options, bool synthetic) {
  std::vector<MapFrame> references;
  for (const StoredFrame& f : map.frames) {
    if (!f.frame.pose)
      throw Error(fmt::format("{}: frame \"{}\" has no pose; the report needs every reference's", map.file.string(),
                              f.frame.name));
    references.push_back(f.frame);
  }
  // Checks that the results fit the map and the queries, which everything below relies on.
  const EvalResult evaluation = evaluate_results(references, rows, queries, results_source, {});
  const std::vector<QueryOutcome> outcomes = outcomes_of(map, rows, queries);
  const double max_error = largest_error(outcomes);

  // Worst first: the refused queries, then by falling error; ties in sequence order.
  std::vector<const QueryOutcome*> worst_first;
  for (const QueryOutcome& o : outcomes) worst_first.push_back(&o);
  std::ranges::stable_sort(worst_first, [](const QueryOutcome* a, const QueryOutcome* b) {
    constexpr double kRefused = std::numeric_limits<double>::infinity();
    const double ea = a->reference < 0 ? kRefused : a->error_m, eb = b->reference < 0 ? kRefused : b->error_m;
    return ea > eb;
  });
  if (options.gallery_size && *options.gallery_size < static_cast<int>(worst_first.size()))
    worst_first.resize(*options.gallery_size);
  std::vector<std::string> files;
  for (const QueryOutcome* o : worst_first) {
    files.push_back(o->frame->image.string());
    if (o->reference >= 0) files.push_back(map.frames[o->reference].frame.path);
  }
  std::vector<std::filesystem::path> folders = options.image_folders;
  folders.push_back(queries.dir);
  const Thumbnails thumbnails(files, folders, options);

  HtmlReport report;
  report.queries = static_cast<int>(outcomes.size());
  report.refused = static_cast<int>(std::ranges::count_if(outcomes, [](const QueryOutcome& o) { return o.reference < 0; }));
  report.gallery_entries = static_cast<int>(worst_first.size());
  report.thumbnails = thumbnails.made();
  report.missing_images = thumbnails.missing();

  std::string& html = report.html;
  html = fmt::format("<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>fmloc report: {}"
                     "</title>\n<style>{}</style>\n</head>\n<body>\n<h1>fmloc report</h1>\n",
                     html_escape(std::filesystem::path(results_source).filename().string()), kStyle);
  if (synthetic)
    html += fmt::format("<p class=\"synthetic\">SYNTHETIC: the map was built from the synthetic world ({}) with a "
                        "simulated sensor, not CLIP on real images; its frames have poses but no image files.</p>\n",
                        html_escape(map.settings.model_source));
  html += fmt::format("<dl class=\"sources\"><dt>results</dt><dd>{}</dd><dt>map</dt><dd>{} ({} references, model {})</dd>"
                      "<dt>queries</dt><dd>{} ({} queries, {} refused)</dd></dl>\n",
                      html_escape(results_source), html_escape(map.file.string()), map.frames.size(),
                      html_escape(map.settings.model_source), html_escape(queries.dir.string()), report.queries,
                      report.refused);
  html += "<h2>Per room</h2>\n" + room_table(evaluation);
  html += fmt::format("<h2>Trajectories ({} plane)</h2>\n<p class=\"note\">References red, queries blue at their true "
                      "positions; each line joins a query to its rank-1 match, coloured by the error. Hover for "
                      "names.</p>\n",
                      plane_name(options.plane));
  html += trajectory_svg(map, outcomes, options.plane, max_error);
  html += fmt::format("<h2>Queries and their matches, worst first</h2>\n<p class=\"note\">{} of {} queries{}.",
                      report.gallery_entries, report.queries, report.refused > 0 ? ", the refused ones first" : "");
  if (report.missing_images > 0)
    html += fmt::format(" {} of the images shown are not on this disk, so their boxes show the name instead.",
                        report.missing_images);
  html += "</p>\n<div class=\"gallery\">\n";
  for (std::size_t i = 0; i < worst_first.size(); ++i)
    html += gallery_entry(map, *worst_first[i], static_cast<int>(i + 1), max_error, thumbnails, options.thumbnail_height);
  html += "</div>\n</body>\n</html>\n";
  return report;
}

// Whether the file, its symlinks resolved, lies inside one of the folders. A folder that is empty
// (""), missing or not a folder holds nothing: its canonical form would be "" or a parent, which
// every path starts with.
bool image_inside(const std::filesystem::path& file, std::span<const std::filesystem::path> folders) {
  std::error_code ec;
  const std::filesystem::path real = std::filesystem::weakly_canonical(file, ec);
  if (ec) return false;
  for (const std::filesystem::path& folder : folders) {
    if (folder.empty() || !std::filesystem::is_directory(folder, ec)) continue;
    const std::filesystem::path root = std::filesystem::canonical(folder, ec);
    if (ec || root.empty()) continue;
    if (std::ranges::mismatch(root, real).in1 == root.end()) return true;
  }
  return false;
}

}  // namespace fmloc
