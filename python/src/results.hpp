#pragma once
// fmloc's results as Python values: frames as arrays, evaluations and map information as dicts.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <functional>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "fmloc/align.hpp"
#include "fmloc/clip.hpp"
#include "fmloc/evaluation.hpp"
#include "fmloc/fmloc.hpp"
#include "fmloc/landmarks.hpp"

namespace fmloc::python {

namespace py = pybind11;

// A map's or a sequence's frames, column by column.
struct FrameTable {
  std::vector<std::string> names;
  std::vector<std::string> images;          // paths
  py::array_t<double> poses;                // [N, 7]: tx, ty, tz, qx, qy, qz, qw; NaN rows without a pose
  std::vector<std::optional<std::string>> rooms;  // ground truth, None where not annotated
  std::vector<std::optional<std::int64_t>> times_ns;  // None where the layout has no timestamps
};
FrameTable frame_table(std::span<const Frame> frames);

py::array_t<float> to_array(const Matrix& m);
py::object pose_array(const std::optional<Pose>& pose);  // [7] or None

// Each result struct's dict is made from one table of its keys (results.cpp).
py::dict to_dict(const MapBuildSummary& summary);
py::dict to_dict(const EvalResult& result);
EvalResult eval_result_of(const py::handle& dict);  // back from to_dict's form
py::dict to_dict(const MapInfo& info);
py::dict to_dict(const LandmarkTest& test);
py::dict to_dict(const LandmarkStudyResult& study);
py::dict to_dict(const Alignment& alignment);
py::dict to_dict(const LabelSuggestions& suggestions);
// Map.search and Localizer.search: `texts` one str or a list of them, `kwargs` SearchOptions'
// keywords; the results as `fmloc search --json` prints them, a dict per text (one dict for one str).
using Search = std::function<std::vector<SearchResult>(std::span<const std::string>, const SearchOptions&)>;
py::object search(const Search& searcher, const py::handle& texts, const py::kwargs& kwargs);
// Their docstring, with the keywords.
const std::string& search_doc();

}  // namespace fmloc::python
