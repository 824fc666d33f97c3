// Evaluation: evaluate, compare_modes (CompareOptions), time order, Markdown tables and RESULTS.csv.
#include <pybind11/stl.h>

#include <fmt/format.h>

#include "common.hpp"
#include "fmloc/evaluation.hpp"
#include "options.hpp"
#include "results.hpp"

namespace fmloc::python {
namespace {

// Results as RESULTS.csv rows: a results file, a dict {query name: Localization}, or a list of
// Localization in the order of the sequence's frames.
std::vector<ResultRow> result_rows_of(const py::handle& results, const Sequence* sequence, std::string& source,
                                      ResultsFormat format = ResultsFormat::Auto) {
  std::vector<ResultRow> rows;
  const auto add = [&](const std::string& query, const py::handle& localization) {
    for (ResultRow& row : result_rows(query, localization.cast<const Localization&>())) rows.push_back(std::move(row));
  };
  if (py::isinstance<py::dict>(results)) {
    source = "results";
    for (const auto& [query, localization] : py::reinterpret_borrow<py::dict>(results))
      add(query.cast<std::string>(), localization);
  } else if (py::isinstance<py::list>(results) || py::isinstance<py::tuple>(results)) {
    source = "results";
    const py::sequence list = py::reinterpret_borrow<py::sequence>(results);
    if (!sequence || static_cast<std::size_t>(py::len(list)) != sequence->frames.size())
      throw Error(fmt::format("results: a list of {} localizations for a sequence of {} frames; pass a dict "
                              "{{query name: localization}} instead",
                              py::len(list), sequence ? sequence->frames.size() : 0));
    for (std::size_t i = 0; i < sequence->frames.size(); ++i) add(sequence->frames[i].name, list[i]);
  } else {
    const Path file = as_path(results);
    source = file.string();
    rows = without_gil([&] { return read_results(file, format).rows; });
  }
  return rows;
}

// The evaluation's keywords are recall_distance and recall_ns, and their defaults the sequence's
// (default_eval_options: VPR datasets are evaluated at 25 m), so they are not EvalOptions' rows.
EvalOptions eval_options(const Sequence& queries, std::optional<double> recall_distance_m,
                         std::optional<std::vector<int>> recall_ns) {
  EvalOptions o = default_eval_options(queries);
  if (recall_distance_m) o.recall_distance_m = *recall_distance_m;
  if (recall_ns) o.recall_ns = *recall_ns;
  return o;
}

std::vector<MethodResult> methods_of(const py::dict& methods) {
  std::vector<MethodResult> out;
  for (const auto& [name, result] : methods) out.emplace_back(name.cast<std::string>(), eval_result_of(result));
  return out;
}

}  // namespace

void register_evaluation(py::module_& m) {
  m.def("evaluate",
        [](const py::handle& map, const py::handle& results, const py::handle& sequence,
           std::optional<double> recall_distance_m, std::optional<std::vector<int>> recall_ns,
           const std::string& results_format) {
          const Map opened = map_of(map);
          const Sequence queries = sequence_of(sequence, true);
          EvalOptions options = eval_options(queries, recall_distance_m, recall_ns);
          options.results_format = parse_results_format(results_format);
          std::string source;
          const std::vector<ResultRow> rows = result_rows_of(results, &queries, source, options.results_format);
          return to_dict(without_gil([&] { return evaluate(opened, rows, queries, source, options); }));
        },
        py::arg("map"), py::arg("results"), py::arg("sequence"), py::kw_only(), py::arg("recall_distance") = py::none(),
        py::arg("recall_ns") = py::none(), py::arg("results_format") = "auto",
        R"(The numbers `fmloc eval` prints: {'rooms': [row, ...], 'total': row, 'recall_distance_m', 'recall_ns'},
a row holding room, queries, localized, unlabelled, mean_error_m, median_error_m, room_detection_pct and
recall_pct {N: %}. results: a RESULTS.csv path, a dict {query name: Localization}, or a list of
Localization in the sequence's frame order. recall_distance in metres; defaults: 1 m and N = 1, 5, 10 (25 m and 1, 5, 10, 20
for VPR datasets). results_format: how a results path is read, as `fmloc eval --results-format` (auto, fmloc, csv,
patchnetvlad, kapture-pairs, hloc-pairs, hloc-poses, vpr-preds); with pose estimates (hloc-poses) each row also holds
pose_estimated, pose_translation_error_m and pose_rotation_error_deg {'mean', 'median'} and pose_recall_pct.)");

  const Keywords<CompareOptions> compare("compare_modes", {"recall_distance_m", "recall_ns", "results_format"});
  compare.record(m);
  m.def("compare_modes",
        [compare](const PythonLocalizer& l, const py::handle& sequence, std::optional<double> recall_distance_m,
                  std::optional<std::vector<int>> recall_ns, const py::kwargs& kwargs) {
          const Sequence queries = sequence_of(sequence, true);
          CompareOptions o = compare.from(kwargs);
          o.eval = eval_options(queries, recall_distance_m, recall_ns);
          py::dict out;
          for (const auto& [name, result] : l.progress.run([&] { return compare_modes(*l.localizer, queries, o); }))
            out[py::str(name)] = to_dict(result);
          return out;
        },
        py::arg("localizer"), py::arg("sequence"), py::kw_only(), py::arg("recall_distance") = py::none(),
        py::arg("recall_ns") = py::none(),
        compare.doc("Every mode on the queries: {mode name: evaluate()'s dict}, as `fmloc eval --compare`; each of "
                    "filters ('hmm', 'hmm-smooth') adds every mode once more, filtered ('semantic+hmm', ...). "
                    "recall_distance, recall_ns: as evaluate's.").c_str());

  m.def("time_order", [](const py::handle& sequence) { return time_order(sequence_of(sequence, false)); },
        py::arg("sequence"),
        "The frames' indices in the order they were taken (TUM by timestamp, poses.csv in file order, an image "
        "folder by name), for feeding a filtered Trajectory.");
  m.def("to_markdown", [](const py::dict& result, const std::string& title) { return to_markdown(eval_result_of(result), title); },
        py::arg("result"), py::arg("title") = "", "evaluate()'s dict as `fmloc eval`'s Markdown table.");
  m.def("comparison_markdown", [](const py::dict& methods) { return comparison_markdown(methods_of(methods)); },
        py::arg("methods"), "{name: evaluate() dict} as the paper's table: per room mean error and room detection.");
  m.def("recall_comparison_markdown",
        [](const py::dict& methods) { return recall_comparison_markdown(methods_of(methods)); }, py::arg("methods"),
        "{name: evaluate() dict} as one line per method: mean and median error, room detection, Recall@N.");
  m.def("write_results_csv",
        [](const py::handle& file, const py::dict& results) {
          std::string source;
          const std::vector<ResultRow> rows = result_rows_of(results, nullptr, source);
          const Path out = as_path(file);
          without_gil([&] {
            write_results_csv(out, rows);
            return 0;
          });
        },
        py::arg("file"), py::arg("results"), "Writes {query name: Localization} as RESULTS.csv (for fmloc eval and report).");
}

}  // namespace fmloc::python
