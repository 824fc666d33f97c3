#pragma once
// fmloc report's page: one self-contained HTML file (inline CSS, images as data: URIs, no script,
// nothing loaded from anywhere else) with the per-room table of the evaluation, a plot of the
// reference and query poses in the floor plane with each query joined to its match, and a gallery
// of the queries beside their matched references, worst first, like the paper's Fig. 4.
#include <functional>
#include <optional>
#include <span>
#include <string>
#include <string_view>

#include "localize/map_matcher.hpp"
#include "localize/results_file.hpp"
#include "fmloc/report.hpp"
#include "report/thumbnail.hpp"
#include "fmloc/sequence.hpp"

namespace fmloc {

// The page for a results file of `queries` against `map`, with the evaluation's per-room table.
// Throws fmloc::Error naming results_source for results that do not fit the map or the queries
// (see evaluate_results), and naming the image for one that exists but cannot be decoded.
// synthetic: the map's model is a simulated sensor, shown in a banner.
HtmlReport html_report(const LoadedMap& map, std::span<const ResultRow> rows, const Sequence& queries,
                       const std::string& results_source, const ReportOptions& options, bool synthetic);

// The text with &, <, >, " and ' as character references: safe as element text and attribute value.
std::string html_escape(std::string_view text);

}  // namespace fmloc
