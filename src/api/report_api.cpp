// report.hpp: the HTML page of a results file.
#include "api/internal.hpp"
#include "fmloc/report.hpp"
#include "report/html_report.hpp"

namespace fmloc {

HtmlReport html_report(const Map& map, std::span<const ResultRow> results, const Sequence& queries,
                       const std::string& results_source, const ReportOptions& options) {
  const Map::Impl& m = MapAccess::impl(map);
  return html_report(*m.loaded, results, queries, results_source, options, m.simulated);
}

}  // namespace fmloc
