// Localizing: fmloc.Match, fmloc.Localization, fmloc.Localizer (LocalizerOptions) and
// fmloc.Trajectory (TrajectoryOptions).
#include <pybind11/numpy.h>
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "common.hpp"
#include "images.hpp"
#include "options.hpp"
#include "results.hpp"

namespace fmloc::python {
namespace {

// The C++ Trajectory's calls take turns on its own lock, so threads may share it.
struct PythonTrajectory {
  const PythonLocalizer& localizer;
  Trajectory trajectory;
};

std::string shape_of(const py::array& a) {
  std::string text = "(";
  for (py::ssize_t d = 0; d < a.ndim(); ++d) text += (d ? ", " : "") + std::to_string(a.shape(d));
  return text + (a.ndim() == 1 ? ",)" : ")");
}

// local_scores= (None, a CSV or .npy file, or a float array (queries, references)) and its query
// names into the options; an array must have a column per reference of the map and, when the
// queries are named, a row per query.
void set_local_scores(LocalScoresOptions& o, const py::object& scores,
                      const std::optional<std::vector<std::string>>& queries, std::size_t references) {
  if (queries) o.query_names = *queries;
  if (scores.is_none()) return;
  if (!py::isinstance<py::array>(scores)) {
    o.file = as_path(scores);
    return;
  }
  const auto matrix = py::array_t<float, py::array::c_style | py::array::forcecast>::ensure(scores);
  const std::string rows = queries ? std::to_string(queries->size()) : "queries";
  if (!matrix || matrix.ndim() != 2 || static_cast<std::size_t>(matrix.shape(1)) != references ||
      (queries && static_cast<std::size_t>(matrix.shape(0)) != queries->size()))
    throw Error(fmt::format("local_scores: a score array must have the shape (queries, references) = ({}, {}), not {}",
                            rows, references, matrix ? shape_of(matrix) : "that of a non-numeric array"));
  o.matrix.assign(matrix.data(), matrix.data() + matrix.size());
}

// fmloc serve's answer (docs/serve.md) as the local Localizer gives it.
Localization localization_from_server(const std::string& text) {
  try {
    const nlohmann::json a = nlohmann::json::parse(text);
    Localization l{.room = a.at("room")};
    for (const auto& o : a.at("objects")) l.objects.push_back({o.at("label"), o.at("score")});
    for (const auto& m : a.at("matches")) {
      std::optional<Pose> pose;
      if (!m.at("pose").is_null()) pose = Pose{m["pose"].at("t"), m["pose"].at("q")};
      l.matches.push_back({m.at("reference"), pose, m.at("score"), m.at("s_obj"), m.at("s_room")});
    }
    return l;
  } catch (const nlohmann::json::exception& e) {
    throw Error(fmt::format("the server's answer is not a localization: {}", e.what()));
  }
}

void register_results(py::module_& m) {
  py::class_<ReferenceMatch>(m, "Match", "A matched reference frame.")
      .def_readonly("reference", &ReferenceMatch::reference, "the reference image's name")
      .def_property_readonly("pose", [](const ReferenceMatch& r) { return pose_array(r.pose); },
                             "float64 [7] (tx, ty, tz, qx, qy, qz, qw): the frame's position estimate, or None")
      .def_readonly("score", &ReferenceMatch::score, "what the mode ranks by")
      .def_readonly("s_obj", &ReferenceMatch::object_score, "S_obj of the pair")
      .def_readonly("s_room", &ReferenceMatch::room_score, "S_room of the pair (S_sem = s_obj + s_room)")
      .def_readonly("map", &ReferenceMatch::map,
                    "localizing against several maps: the reference's map, by its file name; else ''")
      .def("__repr__", [](const ReferenceMatch& r) { return fmt::format("Match('{}', score={:.4f})", r.reference, r.score); });
  py::class_<Localization>(m, "Localization", "Where one frame is: its room, objects and best references.")
      .def_readonly("room", &Localization::room, "the frame's room label")
      .def_property_readonly("objects",
                             [](const Localization& l) {
                               py::list objects;
                               for (const DetectedObject& o : l.objects) objects.append(py::make_tuple(o.label, o.score));
                               return objects;
                             },
                             "its top-k objects as (label, score), best first")
      .def_readonly("landmarks_left_none", &Localization::landmarks_left_none,
                    "landmarks are given and left the descriptor no object (landmark_empty chose what matched)")
      .def_readonly("matches", &Localization::matches, "best first; empty when below min_score")
      .def_property_readonly("known", &Localization::known)
      .def_static("_from_server", &localization_from_server,
                  "A Localization from fmloc serve's JSON answer (fmloc.Client; docs/serve.md).")
      .def("__repr__", [](const Localization& l) {
        return l.known() ? fmt::format("Localization(room='{}', best='{}')", l.room, l.matches[0].reference)
                         : fmt::format("Localization(room='{}', unknown)", l.room);
      });
}

void register_localizer(py::module_& m) {
  const Keywords<LocalizerOptions> keywords("Localizer");
  keywords.record(m);
  py::class_<PythonLocalizer>(m, "Localizer", keywords.doc(R"(Localizes frames against a map (LocalizerOptions), or a list of maps of one build ranked together
(each match names its map). mode: 'semantic',
'local', 'joint', 'clip-global', 'netvlad' or 'patchnetvlad' (a map built with netvlad=CHECKPOINT). local_scores: S_pat from another program, a CSV or .npy file or a float
array (queries, references) in the order of local_score_queries (or of the frames localized). One
Localizer may be used from several threads at once.)").c_str())
      .def(py::init([keywords](const py::handle& map, const py::object& local_scores,
                               const std::optional<std::vector<std::string>>& local_score_queries, py::object progress,
                               const py::kwargs& kwargs) {
             // A map, or a list of maps of one build ranked together.
             std::vector<Map> opened;
             if (py::isinstance<py::list>(map) || py::isinstance<py::tuple>(map))
               for (const py::handle& one : map) opened.push_back(map_of(one));
             else
               opened.push_back(map_of(map));
             std::size_t references = 0;
             for (const Map& one : opened) references += one.size();
             LocalizerOptions o = keywords.from(kwargs);
             set_local_scores(o.local_scores, local_scores, local_score_queries, references);
             auto l = std::make_unique<PythonLocalizer>(PythonLocalizer{PythonProgress(std::move(progress)), nullptr});
             o.on_progress = l->progress.callback();
             l->localizer = without_gil([&] { return std::make_unique<Localizer>(std::span<const Map>(opened), o); });
             return l;
           }),
           py::arg("map"), py::kw_only(), py::arg("local_scores") = py::none(),
           py::arg("local_score_queries") = py::none(), py::arg("progress") = py::none())
      .def("localize",
           [](const PythonLocalizer& l, const py::handle& frame, const std::string& format, const py::object& name) {
             const ImageBatch batch = one_image(frame, format, name);
             return l.progress.run([&] { return l.localizer->localize(batch.inputs.front()); });
           },
           py::arg("frame"), py::arg("format") = "RGB", py::arg("name") = py::none(),
           "One frame on its own (a path, bytes or a uint8 array) -> Localization.")
      .def("localize_batch",
           [](const PythonLocalizer& l, const py::handle& frames, const std::string& format, const py::object& names) {
             const ImageBatch batch = image_batch(frames, format, names);
             return l.progress.run([&] { return l.localizer->localize(batch.inputs); });
           },
           py::arg("frames"), py::arg("format") = "RGB", py::arg("names") = py::none(),
           "Several frames (a list, an NxHxWxC array or an fmloc.Sequence), each on its own -> [Localization].")
      .def("scores",
           [](const PythonLocalizer& l, const py::handle& frames, const std::string& format, const py::object& names) {
             bool single = false;
             const ImageBatch batch = images(frames, format, names, single);
             py::array_t<float> all = to_array(l.progress.run([&] { return l.localizer->scores(batch.inputs); }));
             return single ? py::array_t<float>(all[py::int_(0)]) : all;
           },
           py::arg("frames"), py::arg("format") = "RGB", py::arg("names") = py::none(),
           R"(The mode's score of every reference, in map order: float32 [N] for one frame, [F, N] for several.
Local and joint verify only each frame's candidates; the other references are NaN.)")
      .def("search",
           [](const PythonLocalizer& l, const py::handle& texts, const py::kwargs& kwargs) {
             return search([&](std::span<const std::string> t, const SearchOptions& o) { return l.localizer->search(t, o); },
                           texts, kwargs);
           },
           py::arg("texts"), search_doc().c_str())
      .def_property_readonly("map", [](const PythonLocalizer& l) { return l.localizer->map(); }, "the (first) map")
      .def_property_readonly(
          "maps",
          [](const PythonLocalizer& l) {
            const std::span<const Map> maps = l.localizer->maps();
            return std::vector<Map>(maps.begin(), maps.end());
          },
          "the maps, as given");
}

void register_trajectory(py::module_& m) {
  const Keywords<TrajectoryOptions> keywords("Trajectory");
  keywords.record(m);
  py::class_<PythonTrajectory>(m, "Trajectory", keywords.doc(R"(The frames of one camera path, localized in order: frame t uses
only frames up to t (the joint rule's running normalizer, the filter's belief). Several may share a
Localizer; calls on one Trajectory from several threads take turns.
filter: 'none', 'hmm' (the forward filter over the map's reference frames: localize gives each frame's
posterior given the frames so far) or 'hmm-smooth' (whole() gives it given every frame), as `localize --filter`;
feed the frames in time order (fmloc.time_order). filter_motion_m: how far the camera moves per frame,
'auto': the map's median step between consecutive references (filter_motion says the value used);
filter_temperature: the emissions' tau, default the mode's.)").c_str())
      .def(py::init([keywords](const PythonLocalizer& l, const py::kwargs& kwargs) {
             return std::make_unique<PythonTrajectory>(l, Trajectory(*l.localizer, keywords.from(kwargs)));
           }),
           py::arg("localizer"), py::keep_alive<1, 2>())
      .def_property_readonly("filter", [](const PythonTrajectory& t) {
        return std::string(sequence_filter_name(t.trajectory.options().filter));
      })
      .def_property_readonly(
          "filter_motion", [](const PythonTrajectory& t) { return t.trajectory.filter_motion(); },
          "The motion scale its filter uses (filter_motion_m or the map's estimate); 0 unfiltered.")
      .def("localize",
           [](PythonTrajectory& t, const py::handle& frame, const std::string& format, const py::object& name) {
             const ImageBatch batch = one_image(frame, format, name);
             return t.localizer.progress.run([&] { return t.trajectory.localize(batch.inputs.front()); });
           },
           py::arg("frame"), py::arg("format") = "RGB", py::arg("name") = py::none())
      .def("localize_batch",
           [](PythonTrajectory& t, const py::handle& frames, const std::string& format, const py::object& names) {
             const ImageBatch batch = image_batch(frames, format, names);
             return t.localizer.progress.run([&] { return t.trajectory.localize(batch.inputs); });
           },
           py::arg("frames"), py::arg("format") = "RGB", py::arg("names") = py::none())
      .def("whole", [](const PythonTrajectory& t) { return without_gil([&] { return t.trajectory.whole(); }); },
           "Every frame so far, decided over the whole trajectory (joint: normalized by the maximum of all).")
      .def("__len__", [](const PythonTrajectory& t) { return without_gil([&] { return t.trajectory.size(); }); });
}

}  // namespace

void register_localizing(py::module_& m) {
  register_results(m);
  register_localizer(m);
  register_trajectory(m);
}

}  // namespace fmloc::python
