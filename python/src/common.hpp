#pragma once
// What the files of the extension module share: paths and sequences from Python, work without the
// GIL, progress callables, and each file's registration function (module.cpp calls them in order).
#include <pybind11/pybind11.h>

#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "fmloc/fmloc.hpp"

namespace fmloc::python {

namespace py = pybind11;
using Path = std::filesystem::path;

// A str or os.PathLike as a path.
Path as_path(const py::handle& h);
// A str is one text, else a list of texts.
std::vector<std::string> texts_of(const py::handle& texts);
// An fmloc.Map, or a map file opened.
Map map_of(const py::handle& map);
// An fmloc.Sequence, or a sequence folder read.
Sequence sequence_of(const py::handle& sequence, bool require_poses);

template <typename Work>
auto without_gil(Work&& work) {
  const py::gil_scoped_release released;
  return work();
}

// A Python progress callable (or None, or True for fmloc.ProgressBar()) as a ProgressCallback.
// It is installed even for None, so that Ctrl-C stops the work between batches: the work then
// ends as the callable's own exception would, raising it (KeyboardInterrupt) once the work has
// stopped cleanly. A callable returning False stops the work with fmloc.Cancelled.
class PythonProgress {
 public:
  explicit PythonProgress(py::object callable);
  ProgressCallback callback() const;

  // Runs work with the GIL released. An exception the callable raised
  // (or Ctrl-C) reaches the caller, also when the work ended without needing to stop (the callable
  // raised after the last step).
  template <typename Work>
  auto run(Work&& work) const {
    auto result = [&] {
      try {
        const py::gil_scoped_release released;
        return work();
      } catch (const Cancelled&) {
        if (!state_->error) throw;
        raise_stored();
      }
    }();
    if (state_->error) raise_stored();
    return result;
  }

 private:
  [[noreturn]] void raise_stored() const;

  struct State {
    py::object callable;
    std::optional<py::error_already_set> error;
  };
  std::shared_ptr<State> state_;
};

// fmloc.Localizer. A C++ Localizer may be used from several threads at once (fmloc.hpp); the
// progress callable's state is the one thing its calls share here, and that only with the GIL held.
struct PythonLocalizer {
  PythonProgress progress;
  std::unique_ptr<Localizer> localizer;
};

void register_clip(py::module_& m);
void register_maps(py::module_& m);
void register_localizing(py::module_& m);
void register_evaluation(py::module_& m);
void register_landmarks(py::module_& m);
void register_align(py::module_& m);
void register_patchnetvlad(py::module_& m);
void register_options(py::module_& m);

}  // namespace fmloc::python
