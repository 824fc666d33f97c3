// Landmarks: the landmark study (LandmarkOptions), testing landmarks, label suggestions from a
// language model (LabelSuggestOptions) and landmark files.
#include <pybind11/stl.h>

#include "common.hpp"
#include "fmloc/landmarks.hpp"
#include "options.hpp"
#include "results.hpp"

namespace fmloc::python {

void register_landmarks(py::module_& m) {
  // exclude_radius is for the study over the map's references alone.
  const Keywords<LandmarkOptions> learn("learn_landmarks", {"exclude_radius"});
  learn.record(m);
  m.def("learn_landmarks",
        [learn](const PythonLocalizer& l, const py::handle& sequence, const py::kwargs& kwargs) {
          const Sequence queries = sequence_of(sequence, true);
          const LandmarkOptions o = learn.from(kwargs);
          return to_dict(l.progress.run([&] { return learn_landmarks(*l.localizer, queries, o); }));
        },
        py::arg("localizer"), py::arg("sequence"),
        learn.doc(R"(The landmark study over posed queries, as `fmloc landmarks learn`, with the localizer's landmark_rule
and landmark_empty. search: 'leave-one-out' (the paper's) or 'greedy'; holdout: the share of the queries,
the last ones, held out to test the landmarks on. A dict: labels, rule, empty, search, min_gain,
baseline_error_m, error_without_m, steps [(removed, error_m)], landmarks, learning and held_out (test dicts).)").c_str());

  const Keywords<LandmarkOptions> from_map("learn_landmarks_from_map");
  from_map.record(m);
  m.def("learn_landmarks_from_map",
        [from_map](const PythonLocalizer& l, const py::kwargs& kwargs) {
          const LandmarkOptions o = from_map.from(kwargs);
          return to_dict(l.progress.run([&] { return learn_landmarks_from_map(*l.localizer, o); }));
        },
        py::arg("localizer"),
        from_map.doc("The study with the map's references as the queries (`landmarks learn --from-map`): each matched "
                     "against the references farther than exclude_radius metres.").c_str());

  m.def("test_landmarks",
        [](const PythonLocalizer& l, const py::handle& sequence, const std::vector<std::string>& landmarks) {
          const Sequence queries = sequence_of(sequence, true);
          return to_dict(l.progress.run([&] { return test_landmarks(*l.localizer, queries, landmarks); }));
        },
        py::arg("localizer"), py::arg("sequence"), py::arg("landmarks"),
        "The queries' mean error with every label and with the landmarks (the localizer's landmark_rule).");

  const Keywords<LabelSuggestOptions> suggest("suggest_labels");
  suggest.record(m);
  m.def("suggest_labels",
        [suggest](const py::object& llm_url, const py::object& llm_model, const py::kwargs& kwargs) {
          LabelSuggestOptions o = suggest.from(kwargs);
          suggest.set(o, "llm_url", llm_url);
          suggest.set(o, "llm_model", llm_model);
          return to_dict(without_gil([&] { return suggest_labels(o); }));
        },
        py::kw_only(), py::arg("llm_url"), py::arg("llm_model"),
        suggest.doc(R"(Candidate labels from a language model, as `fmloc labels suggest`: {'rooms': [{room, prompt, labels,
known}], 'labels', 'server', 'text' (the label file)}. Candidates, not landmarks: study them with learn_landmarks.)").c_str());

  m.def("read_landmark_file",
        [](const py::handle& file) {
          const LandmarkFile read = read_landmark_file(as_path(file));
          return py::make_tuple(read.landmarks, std::string(landmark_rule_name(read.rule)));
        },
        py::arg("file"), "A landmark file (`landmarks learn --out`) -> (landmarks, rule).");
}

}  // namespace fmloc::python
