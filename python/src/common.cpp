// common.hpp: paths, maps, sequences and progress callables from Python.
#include "common.hpp"

#include <pybind11/stl.h>

namespace fmloc::python {

Path as_path(const py::handle& h) {
  return Path(py::str(py::module_::import("os").attr("fspath")(h)).cast<std::string>());
}

std::vector<std::string> texts_of(const py::handle& texts) {
  if (py::isinstance<py::str>(texts)) return {texts.cast<std::string>()};
  return texts.cast<std::vector<std::string>>();
}

Map map_of(const py::handle& map) {
  if (py::isinstance<Map>(map)) return map.cast<Map>();
  const Path file = as_path(map);
  return without_gil([&] { return Map::open(file); });
}

Sequence sequence_of(const py::handle& sequence, bool require_poses) {
  if (py::isinstance<Sequence>(sequence)) return sequence.cast<Sequence>();
  const Path dir = as_path(sequence);
  return without_gil([&] {
    return read_sequence(dir, {.require_poses = require_poses, .require_image_files = false});
  });
}

PythonProgress::PythonProgress(py::object callable) : state_(std::make_shared<State>()) {
  if (callable.is(py::bool_(true))) callable = py::module_::import("fmloc").attr("ProgressBar")();
  state_->callable = std::move(callable);
}

ProgressCallback PythonProgress::callback() const {
  return [state = state_](const Progress& p) {
    const py::gil_scoped_acquire gil;
    if (state->error) return false;
    try {
      if (PyErr_CheckSignals() != 0) throw py::error_already_set();
      if (!state->callable.is_none()) {
        const py::object answer = state->callable(p);
        if (answer.is(py::bool_(false))) return false;
      }
      return true;
    } catch (py::error_already_set& e) {
      state->error = std::move(e);
      return false;
    }
  };
}

void PythonProgress::raise_stored() const {
  py::error_already_set error = std::move(*state_->error);
  state_->error.reset();
  throw error;
}

}  // namespace fmloc::python
