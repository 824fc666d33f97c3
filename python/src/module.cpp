// fmloc._fmloc: the Python package's extension module, a thin layer over the public C++ API
// (include/fmloc/). Names and defaults are the API's: the keywords of each callable are the rows
// of its options table (options.hpp), nested option structs flattened (LlmOptions::url -> llm_url,
// ClipOptions::threads -> threads). Every computation runs with the GIL released.
#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include <fmt/format.h>

#include "common.hpp"
#include "fmloc/core.hpp"
#include "fmloc/version.hpp"
#include "results.hpp"

namespace fmloc::python {
namespace {

const char* step_name(Progress::Step step) {
  switch (step) {
    case Progress::Step::Build: return "build";
    case Progress::Step::Describe: return "describe";
    case Progress::Step::LocalFeatures: return "local-features";
    case Progress::Step::Verify: return "verify";
    case Progress::Step::NetVlad: return "netvlad";
  }
  return "?";
}

void register_progress_and_frames(py::module_& m) {
  py::class_<Progress>(m, "Progress", "What long work reports as it goes (the progress= callables' argument).")
      .def_property_readonly("step", [](const Progress& p) { return step_name(p.step); },
                             "'build', 'describe', 'local-features' or 'verify'")
      .def_readonly("done", &Progress::done, "frames done in this step")
      .def_readonly("total", &Progress::total, "frames of this step")
      .def_readonly("processed", &Progress::processed, "frames this call worked on (a resumed build skips some)")
      .def_readonly("seconds", &Progress::seconds, "since the step began")
      .def("__repr__", [](const Progress& p) {
        return fmt::format("Progress(step='{}', done={}, total={}, seconds={:.1f})", step_name(p.step), p.done, p.total,
                           p.seconds);
      });

  py::class_<FrameTable>(m, "Frames", "A map's or a sequence's frames, column by column.")
      .def_readonly("names", &FrameTable::names, "image names, as in poses.csv")
      .def_readonly("images", &FrameTable::images, "image paths")
      .def_readonly("poses", &FrameTable::poses, "float64 [N, 7]: tx, ty, tz, qx, qy, qz, qw (camera-to-world); NaN rows without a pose")
      .def_readonly("rooms", &FrameTable::rooms, "ground-truth rooms, None where not annotated")
      .def_readonly("times_ns", &FrameTable::times_ns, "when each image was taken (TUM), None where not known")
      .def("__len__", [](const FrameTable& t) { return t.names.size(); });
}

}  // namespace
}  // namespace fmloc::python

PYBIND11_MODULE(_fmloc, m) {
  using namespace fmloc;
  using namespace fmloc::python;
  // numpy now, with the GIL held by this one thread: pybind11 before 2.12 imports it lazily on the
  // first array, under a static guard that two threads' first calls deadlock on.
  py::module_::import("numpy");
  (void)py::dtype::of<std::uint8_t>();

  m.doc() = "fmloc: vision-based robot localization with foundation models (the C++ engine's bindings)";
  m.attr("__version__") = version();

  const auto error = py::register_exception<Error>(m, "Error", PyExc_RuntimeError);
  py::register_exception<Cancelled>(m, "Cancelled", error.ptr());

  // Warnings of the library reach Python's warnings module; none after the interpreter's end.
  set_log_callback([](LogLevel, std::string_view message) {
    const py::gil_scoped_acquire gil;
    try {
      py::module_::import("warnings").attr("warn")(std::string(message), py::module_::import("builtins").attr("RuntimeWarning"));
    } catch (py::error_already_set& e) {
      e.discard_as_unraisable("fmloc warning");
    }
  });
  py::module_::import("atexit").attr("register")(py::cpp_function([] { set_log_callback({}); }));

  m.attr("_keywords") = py::dict();
  register_options(m);
  register_progress_and_frames(m);
  register_clip(m);
  register_maps(m);
  register_localizing(m);
  register_evaluation(m);
  register_landmarks(m);
  register_align(m);
  register_patchnetvlad(m);
}
