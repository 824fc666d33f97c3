// report.hpp: the HTML page of a results file.
#include <fmt/format.h>

#include "api/internal.hpp"
#include "fmloc/report.hpp"
#include "image/decode.hpp"
#include "report/html_report.hpp"
#include "report/thumbnail.hpp"
#include "io/names.hpp"

namespace fmloc {

std::string_view plot_plane_name(PlotPlane plane) {
  switch (plane) {
    case PlotPlane::XY: return "xy";
    case PlotPlane::XZ: return "xz";
    case PlotPlane::YZ: return "yz";
  }
  return "?";
}

PlotPlane parse_plot_plane(std::string_view name) {
  return parse_name(name, {PlotPlane::XY, PlotPlane::XZ, PlotPlane::YZ}, plot_plane_name, "plane");
}

HtmlReport html_report(const Map& map, std::span<const ResultRow> results, const Sequence& queries,
                       const std::string& results_source, const ReportOptions& options) {
  const Map::Impl& m = MapAccess::impl(map);
  return html_report(*m.loaded, results, queries, results_source, options, m.simulated);
}

std::string thumbnail_jpeg(std::span<const std::uint8_t> encoded, const std::string& name, int height,
                           std::uint64_t max_pixels) {
  return make_thumbnail(decode_image(encoded, name, max_pixels), height).jpeg;
}

}  // namespace fmloc
