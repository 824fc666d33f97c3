// report.hpp: the HTML page of a results file.
#include <fmt/format.h>

#include "api/internal.hpp"
#include "fmloc/report.hpp"
#include "report/html_report.hpp"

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
  for (const PlotPlane plane : {PlotPlane::XY, PlotPlane::XZ, PlotPlane::YZ})
    if (name == plot_plane_name(plane)) return plane;
  throw Error(fmt::format("'{}' is not a plane (xy, xz or yz)", name));
}

HtmlReport html_report(const Map& map, std::span<const ResultRow> results, const Sequence& queries,
                       const std::string& results_source, const ReportOptions& options) {
  const Map::Impl& m = MapAccess::impl(map);
  return html_report(*m.loaded, results, queries, results_source, options, m.simulated);
}

}  // namespace fmloc
