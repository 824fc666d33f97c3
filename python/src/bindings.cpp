// fmloc._fmloc: the Python package's extension module, a thin layer over the public C++ API
// (include/fmloc/). Names and defaults are the API's; nested option structs are flattened into
// keyword arguments (LlmOptions::url -> llm_url, ClipOptions::threads -> threads). Every
// computation runs with the GIL released.
#include <pybind11/functional.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <fmt/format.h>

#include <memory>
#include <optional>

#include "fmloc/align.hpp"
#include "fmloc/clip.hpp"
#include "fmloc/eval.hpp"
#include "fmloc/fmloc.hpp"
#include "fmloc/hub.hpp"
#include "fmloc/landmarks.hpp"
#include "fmloc/log.hpp"
#include "fmloc/synthetic.hpp"
#include "fmloc/version.hpp"
#include "images.hpp"
#include "results.hpp"

namespace fmloc::python {
namespace {

using Path = std::filesystem::path;

// ---- Options -----------------------------------------------------------------------------------

WeightLayout parse_layout(const std::string& layout) {
  if (layout == "auto") return WeightLayout::Auto;
  if (layout == "hf") return WeightLayout::HuggingFace;
  if (layout == "open_clip") return WeightLayout::OpenClip;
  throw Error(fmt::format("layout must be 'auto', 'hf' or 'open_clip', not '{}'", layout));
}

Precision parse_precision(const std::string& precision) {
  if (const auto p = precision_from_name(precision)) return *p;
  throw Error(fmt::format("precision must be 'fp32' or 'bf16', not '{}'", precision));
}

ClipOptions engine_options(int threads, int batch_size, const std::string& layout, std::uint64_t max_image_pixels,
                           const std::string& precision) {
  return {parse_layout(layout), threads, max_image_pixels, batch_size, parse_precision(precision)};
}

const char* step_name(Progress::Step step) {
  switch (step) {
    case Progress::Step::Build: return "build";
    case Progress::Step::Describe: return "describe";
    case Progress::Step::LocalFeatures: return "local-features";
    case Progress::Step::Verify: return "verify";
  }
  return "?";
}

// A Python progress callable (or None, or True for fmloc.ProgressBar()) as a ProgressCallback.
// It is installed even for None, so that Ctrl-C stops the work between batches: the work then
// ends as the callable's own exception would, raising it (KeyboardInterrupt) once the work has
// stopped cleanly. A callable returning False stops the work with fmloc.Cancelled.
class PythonProgress {
 public:
  explicit PythonProgress(py::object callable) : state_(std::make_shared<State>()) {
    if (callable.is(py::bool_(true))) callable = py::module_::import("fmloc").attr("ProgressBar")();
    state_->callable = std::move(callable);
  }

  ProgressCallback callback() const {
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

  // Runs work with the GIL released. An exception the callable raised (or Ctrl-C) reaches the caller,
  // also when the work ended without needing to stop (the callable raised after the last step).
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
  [[noreturn]] void raise_stored() const {
    py::error_already_set error = std::move(*state_->error);
    state_->error.reset();
    throw error;
  }

  struct State {
    py::object callable;
    std::optional<py::error_already_set> error;
  };
  std::shared_ptr<State> state_;
};

template <typename Work>
auto without_gil(Work&& work) {
  const py::gil_scoped_release released;
  return work();
}

Path as_path(const py::handle& h) {
  return Path(py::str(py::module_::import("os").attr("fspath")(h)).cast<std::string>());
}

// ---- Clip --------------------------------------------------------------------------------------

class Clip {
 public:
  Clip(const std::string& model, int threads, int batch_size, const std::string& layout, std::uint64_t max_image_pixels,
       const std::string& precision)
      : model_(without_gil([&] {
          return ClipModel::load(resolve_model_dir(model),
                                 engine_options(threads, batch_size, layout, max_image_pixels, precision));
        })) {}

  py::array_t<float> encode_images(const py::handle& x, const std::string& format, bool normalize) {
    bool single = false;
    const ImageBatch batch = images(x, format, py::none(), single);
    return to_array(without_gil([&] {
      Matrix embeds = model_.encode_images(batch.inputs).embeds;
      return normalize ? normalize_rows(embeds) : embeds;
    }));
  }

  py::array_t<float> encode_texts(const std::vector<std::string>& texts, bool normalize) {
    return to_array(without_gil([&] {
      Matrix embeds = model_.encode_texts(texts).embeds;
      return normalize ? normalize_rows(embeds) : embeds;
    }));
  }

  std::vector<std::vector<std::int32_t>> tokenize(const std::vector<std::string>& texts) const {
    return without_gil([&] {
      std::vector<std::vector<std::int32_t>> ids;
      for (const std::string& text : texts) ids.push_back(model_.tokenize(text));
      return ids;
    });
  }

  py::array_t<float> preprocess(const py::handle& image, const std::string& format) const {
    const ImageBatch batch = one_image(image, format, py::none());
    const auto size = static_cast<py::ssize_t>(model_.geometry().image_size);
    py::array_t<float> chw({py::ssize_t{3}, size, size});
    float* out = chw.mutable_data();
    without_gil([&] {
      model_.preprocess(batch.inputs.front(), out);
      return 0;
    });
    return chw;
  }

  const ClipModel& model() const { return model_; }

 private:
  ClipModel model_;
};

// A str is one text.
std::vector<std::string> texts_of(const py::handle& texts) {
  if (py::isinstance<py::str>(texts)) return {texts.cast<std::string>()};
  return texts.cast<std::vector<std::string>>();
}

// ---- Localizer and Trajectory ------------------------------------------------------------------

struct PythonLocalizer {
  PythonProgress progress;
  std::unique_ptr<Localizer> localizer;
};

LocalScoresOptions local_scores_of(const py::object& scores, const std::optional<std::vector<std::string>>& queries,
                                   bool are_distances) {
  LocalScoresOptions o;
  o.are_distances = are_distances;
  if (queries) o.query_names = *queries;
  if (scores.is_none()) return o;
  if (py::isinstance<py::array>(scores)) {
    const auto matrix = py::array_t<float, py::array::c_style | py::array::forcecast>::ensure(scores);
    if (!matrix || matrix.ndim() != 2)
      throw Error("LocalizerOptions::local_scores: a score array must be 2-D, (queries, references)");
    o.matrix.assign(matrix.data(), matrix.data() + matrix.size());
    return o;
  }
  o.file = as_path(scores);
  return o;
}

Map map_of(const py::handle& map) {
  if (py::isinstance<Map>(map)) return map.cast<Map>();
  const Path file = as_path(map);
  return without_gil([&] { return Map::open(file); });
}

std::vector<Localization> localize_frames(const PythonLocalizer& l, const py::handle& frames, const std::string& format,
                                          const py::object& names) {
  const ImageBatch batch = image_batch(frames, format, names);
  return l.progress.run([&] { return l.localizer->localize(batch.inputs); });
}

struct PythonTrajectory {
  const PythonLocalizer& localizer;
  Trajectory trajectory;
};

// ---- Evaluation --------------------------------------------------------------------------------

Sequence sequence_of(const py::handle& sequence, bool require_poses) {
  if (py::isinstance<Sequence>(sequence)) return sequence.cast<Sequence>();
  const Path dir = as_path(sequence);
  return without_gil([&] {
    return read_sequence(dir, {.require_poses = require_poses, .require_image_files = false});
  });
}

// Results as RESULTS.csv rows: a results file, a dict {query name: Localization}, or a list of
// Localization in the order of the sequence's frames.
std::vector<ResultRow> result_rows_of(const py::handle& results, const Sequence* sequence, std::string& source) {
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
    rows = without_gil([&] { return read_results_csv(file); });
  }
  return rows;
}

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
}  // namespace fmloc::python

PYBIND11_MODULE(_fmloc, m) {
  using namespace fmloc;
  using namespace fmloc::python;
  m.doc() = "fmloc: vision-based robot localization with foundation models (the C++ engine's bindings)";
  m.attr("__version__") = version();

  const auto error = py::register_exception<Error>(m, "Error", PyExc_RuntimeError);
  py::register_exception<Cancelled>(m, "Cancelled", error.ptr());
  register_synthetic_models();  // maps of the synthetic world (fmloc demo) open here too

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

  // ---- Clip ----
  py::class_<Clip>(m, "Clip", R"(The CLIP engine on its own: a model folder (Hugging Face or OpenCLIP layout) or a
pulled hub repository id. Encodings are float32 arrays, one row per input.)")
      .def(py::init<const std::string&, int, int, const std::string&, std::uint64_t, const std::string&>(),
           py::arg("model"), py::arg("threads") = 0, py::kw_only(), py::arg("batch_size") = ClipOptions{}.batch_size,
           py::arg("layout") = "auto", py::arg("max_image_pixels") = ClipOptions{}.max_image_pixels,
           py::arg("precision") = "fp32",
           "threads: 0 for all cores (or OMP_NUM_THREADS); layout: 'auto', 'hf' or 'open_clip'; precision: 'fp32' or "
           "'bf16' (needs avx512_bf16 or AMX)")
      .def("encode_images", &Clip::encode_images, py::arg("images"), py::arg("format") = "RGB", py::arg("normalize") = false,
           R"(Image embeddings [N, D]. images: a path, bytes of a JPEG or PNG file, a uint8 array HxW, HxWxC or
NxHxWxC, or a list of those; format: the arrays' channels, 'RGB', 'BGR' (cv2.imread), 'RGBA' or 'GRAY'.
normalize: divide each row by its L2 norm.)")
      .def("encode_texts", [](Clip& c, const py::handle& texts, bool normalize) { return c.encode_texts(texts_of(texts), normalize); },
           py::arg("texts"), py::arg("normalize") = false, "Text embeddings [T, D] of a list of texts (or one str).")
      .def("tokenize", [](const Clip& c, const py::handle& texts) { return c.tokenize(texts_of(texts)); }, py::arg("texts"),
           "Token ids of each text: start token, BPE ids, end token; unpadded, as `fmloc tokenize` prints them.")
      .def("preprocess", &Clip::preprocess, py::arg("image"), py::arg("format") = "RGB",
           "The model input of one image: float32 [3, S, S], as encode_images computes it.")
      .def_property_readonly("logit_scale", [](const Clip& c) { return c.model().logit_scale(); }, "as stored")
      .def_property_readonly("logit_scale_exp", [](const Clip& c) { return c.model().logit_scale_exp(); },
                             "exp(logit_scale), the factor of the logits")
      .def_property_readonly("image_size", [](const Clip& c) { return c.model().geometry().image_size; })
      .def_property_readonly("embed_dim", [](const Clip& c) { return c.model().geometry().embed_dim; })
      .def_property_readonly("context_length", [](const Clip& c) { return c.model().geometry().context_length; });

  // ---- Sequences and maps ----
  py::class_<Sequence>(m, "Sequence", "An image sequence folder (poses.csv, TUM RGB-D, images alone or VPR datasets).")
      .def_property_readonly("dir", [](const Sequence& s) { return s.dir.string(); })
      .def_property_readonly("layout",
                             [](const Sequence& s) {
                               switch (s.layout) {
                                 case SequenceLayout::PosesCsv: return "poses.csv";
                                 case SequenceLayout::TumRgbd: return "tum";
                                 case SequenceLayout::ImageFolder: return "images";
                                 case SequenceLayout::VprDatasets: return "vpr-datasets";
                               }
                               return "?";
                             })
      .def_property_readonly("frames", [](const Sequence& s) { return frame_table(s.frames); })
      .def("has_poses", &Sequence::has_poses)
      .def("has_rooms", &Sequence::has_rooms)
      .def("__len__", [](const Sequence& s) { return s.frames.size(); });
  m.def("read_sequence",
        [](const py::handle& dir, bool require_poses, bool require_image_files, bool skip_unmatched_tum_frames) {
          const Path folder = as_path(dir);
          return without_gil([&] {
            return read_sequence(folder, {require_poses, skip_unmatched_tum_frames, require_image_files});
          });
        },
        py::arg("dir"), py::kw_only(), py::arg("require_poses") = false, py::arg("require_image_files") = true,
        py::arg("skip_unmatched_tum_frames") = false, "Reads a sequence folder in whichever layout it has.");

  m.def("default_object_labels", &default_object_labels, "The 80 COCO classes, then the indoor objects fmloc ships.");
  m.def("default_room_labels", &default_room_labels, "The built-in room proposer's vocabulary.");
  m.def("read_label_file", [](const py::handle& file) { return read_label_file(as_path(file)); }, py::arg("file"),
        "One label per line; blank lines and lines starting with '#' are skipped.");

  m.def("build_map",
        [](const py::handle& sequence, const py::handle& out, const std::string& model,
           std::optional<std::vector<std::string>> labels, const std::string& prompt, int top_k,
           const std::string& room_prompt, std::optional<std::vector<std::string>> room_labels, int room_candidates,
           double theta, const std::string& llm_url, const std::string& llm_model, const std::string& llm_api,
           int llm_samples, double llm_temperature, const std::string& embedding_url,
           const std::string& embedding_model, double server_deadline_s, bool rebuild, bool local_features, int threads,
           int batch_size, const std::string& layout, std::uint64_t max_image_pixels, const std::string& precision,
           py::object progress) {
          MapBuildOptions o;
          o.model = model;
          if (labels) o.labels = *labels;
          o.prompt = prompt;
          o.top_k = top_k;
          o.room_prompt = room_prompt;
          if (room_labels) o.room_labels = *room_labels;
          o.room_candidates = room_candidates;
          o.theta = theta;
          o.llm = {llm_url, llm_model, llm_api, llm_samples, llm_temperature};
          o.embeddings = {embedding_url, embedding_model};
          o.server_deadline_s = server_deadline_s;
          o.rebuild = rebuild;
          o.local_features = local_features;
          o.engine = engine_options(threads, batch_size, layout, max_image_pixels, precision);
          const PythonProgress reporter(std::move(progress));
          o.on_progress = reporter.callback();
          const Path dir = as_path(sequence), file = as_path(out);
          const MapBuildSummary s = reporter.run([&] { return build_map(dir, file, o); });
          py::dict summary;
          summary["frames"] = s.frames;
          summary["encoded"] = s.encoded;
          summary["already_described"] = s.already_described;
          summary["featured"] = s.featured;
          using namespace pybind11::literals;
          const MapBuildProfile& t = s.profile;
          summary["profile"] = py::dict(
              "model_load_s"_a = t.model_load_s, "setup_s"_a = t.setup_s, "hashing_s"_a = t.hashing_s,
              "label_encoding_s"_a = t.label_encoding_s, "decode_s"_a = t.decode_s, "preprocess_s"_a = t.preprocess_s,
              "local_features_s"_a = t.local_features_s, "encode_s"_a = t.encode_s, "describe_s"_a = t.describe_s,
              "wait_s"_a = t.wait_s, "writing_s"_a = t.writing_s, "total_s"_a = t.total_s,
              "steady_frames"_a = t.steady_frames, "steady_s"_a = t.steady_s,
              "steady_images_per_s"_a = t.steady_images_per_s());
          return summary;
        },
        py::arg("sequence"), py::arg("out"), py::kw_only(), py::arg("model"), py::arg("labels") = py::none(),
        py::arg("prompt") = std::string(kDefaultPrompt), py::arg("top_k") = 5,
        py::arg("room_prompt") = std::string(kDefaultRoomPrompt), py::arg("room_labels") = py::none(),
        py::arg("room_candidates") = 5, py::arg("theta") = 0.75, py::arg("llm_url") = "", py::arg("llm_model") = "",
        py::arg("llm_api") = "completions", py::arg("llm_samples") = 5, py::arg("llm_temperature") = 0.7,
        py::arg("embedding_url") = "", py::arg("embedding_model") = "",
        py::arg("server_deadline_s") = kDefaultServerDeadline, py::arg("rebuild") = false,
        py::arg("local_features") = true, py::arg("threads") = 0, py::arg("batch_size") = ClipOptions{}.batch_size,
        py::arg("layout") = "auto", py::arg("max_image_pixels") = ClipOptions{}.max_image_pixels,
        py::arg("precision") = "fp32", py::arg("progress") = py::none(),
        R"(Describes every image of the sequence folder into the map file (MapBuildOptions). Resumable: an
interrupted build (Ctrl-C, a killed process, progress returning False) continues when called again with
the same options. progress: a callable taking an fmloc.Progress, or True for a bar on stderr.
Returns {frames, encoded, already_described, featured, profile}, profile being where the time went
(MapBuildProfile, as `fmloc map build --profile` prints it).)");

  m.def("add_labels",
        [](const py::handle& map_file, const std::vector<std::string>& labels, std::optional<std::string> model,
           int threads, int batch_size, const std::string& layout, std::uint64_t max_image_pixels,
           const std::string& labels_source, const std::string& precision, bool allow_precision_mismatch) {
          const Path file = as_path(map_file);
          without_gil([&] {
            AddLabelsOptions o{model, engine_options(threads, batch_size, layout, max_image_pixels, precision)};
            o.allow_precision_mismatch = allow_precision_mismatch;
            o.labels_source = labels_source;
            add_labels(file, labels, o);
            return 0;
          });
        },
        py::arg("map"), py::arg("labels"), py::kw_only(), py::arg("model") = py::none(), py::arg("threads") = 0,
        py::arg("batch_size") = ClipOptions{}.batch_size, py::arg("layout") = "auto",
        py::arg("max_image_pixels") = ClipOptions{}.max_image_pixels, py::arg("labels_source") = "the added labels",
        py::arg("precision") = "fp32", py::arg("allow_precision_mismatch") = false,
        "Adds labels to the map's object list (one transaction), encoding only the new label texts.");
  m.def("map_info", [](const py::handle& file) { return to_dict(without_gil([&, f = as_path(file)] { return map_info(f); })); },
        py::arg("map"), "What `fmloc map info` prints, as a dict; also for an unfinished map.");
  m.def("export_map",
        [](const py::handle& map_file, const py::handle& csv_file) {
          const Path map = as_path(map_file), csv = as_path(csv_file);
          without_gil([&] {
            export_map(map, csv);
            return 0;
          });
        },
        py::arg("map"), py::arg("out"), "Writes `fmloc map export`'s CSV.");

  py::class_<Map>(m, "Map", "A built map, loaded once; copies share it. Opening never writes the file.")
      .def(py::init([](const py::handle& file) { return map_of(file); }), py::arg("file"))
      .def("__len__", &Map::size)
      .def_property_readonly("file", [](const Map& map) { return map.file().string(); })
      .def_property_readonly("model", &Map::model, "the model source the map was built with")
      .def_property_readonly("labels", &Map::labels, "the object list")
      .def_property_readonly("frames", [](const Map& map) { return frame_table(map.frames()); },
                             "the reference frames: names, images, poses [N, 7], rooms")
      .def("embeddings", [](const Map& map) { return to_array(without_gil([&] { return map.embeddings(); })); },
           "float32 [N, D]: the reference images' CLIP embeddings, unit rows, in map order")
      .def("info", [](const Map& map) { return to_dict(without_gil([&] { return map.info(); })); })
      .def_property_readonly("reads_image_files", &Map::reads_image_files)
      .def("__repr__", [](const Map& map) { return fmt::format("fmloc.Map('{}', {} frames)", map.file().string(), map.size()); });

  // ---- Localizing ----
  py::class_<ReferenceMatch>(m, "Match", "A matched reference frame.")
      .def_readonly("reference", &ReferenceMatch::reference, "the reference image's name")
      .def_property_readonly("pose", [](const ReferenceMatch& r) { return pose_array(r.pose); },
                             "float64 [7] (tx, ty, tz, qx, qy, qz, qw): the frame's position estimate, or None")
      .def_readonly("score", &ReferenceMatch::score, "what the mode ranks by")
      .def_readonly("s_obj", &ReferenceMatch::object_score, "S_obj of the pair")
      .def_readonly("s_room", &ReferenceMatch::room_score, "S_room of the pair (S_sem = s_obj + s_room)")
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
      .def("__repr__", [](const Localization& l) {
        return l.known() ? fmt::format("Localization(room='{}', best='{}')", l.room, l.matches[0].reference)
                         : fmt::format("Localization(room='{}', unknown)", l.room);
      });

  py::class_<PythonLocalizer>(m, "Localizer", R"(Localizes frames against a map (LocalizerOptions). mode: 'semantic',
'local', 'joint' or 'clip-global'. local_scores: S_pat from another program, a CSV or .npy file or a float
array (queries, references) in the order of local_score_queries (or of the frames localized).)")
      .def(py::init([](const py::handle& map, const std::string& mode, int top_n, std::optional<double> min_score,
                       std::optional<double> theta, std::optional<int> top_k,
                       std::optional<std::vector<std::string>> landmarks, const std::string& landmark_rule,
                       const std::string& landmark_empty, int local_candidates, const py::object& local_scores, std::optional<std::vector<std::string>> local_score_queries,
                       bool local_scores_are_distances, std::optional<std::string> model,
                       std::optional<std::string> llm_url, std::optional<std::string> embedding_url,
                       double server_deadline_s, std::optional<Path> answer_cache, int threads, int batch_size,
                       const std::string& layout, std::uint64_t max_image_pixels, const std::string& precision,
                       bool allow_precision_mismatch, py::object progress) {
             const Map opened = map_of(map);
             LocalizerOptions o;
             o.mode = parse_match_mode(mode);
             o.top_n = top_n;
             o.min_score = min_score;
             o.theta = theta;
             o.top_k = top_k;
             if (landmarks) o.landmarks = *landmarks;
             o.landmark_rule = parse_landmark_rule(landmark_rule);
             o.landmark_empty = parse_landmark_empty(landmark_empty);
             o.local_candidates = local_candidates;
             o.local_scores = local_scores_of(local_scores, local_score_queries, local_scores_are_distances);
             o.model = model;
             o.llm_url = llm_url;
             o.embedding_url = embedding_url;
             o.server_deadline_s = server_deadline_s;
             if (answer_cache) o.answer_cache = *answer_cache;
             o.engine = engine_options(threads, batch_size, layout, max_image_pixels, precision);
             o.allow_precision_mismatch = allow_precision_mismatch;
             auto l = std::make_unique<PythonLocalizer>(PythonLocalizer{PythonProgress(std::move(progress)), nullptr});
             o.on_progress = l->progress.callback();
             l->localizer = without_gil([&] { return std::make_unique<Localizer>(opened, o); });
             return l;
           }),
           py::arg("map"), py::kw_only(), py::arg("mode") = "semantic", py::arg("top_n") = 5,
           py::arg("min_score") = py::none(), py::arg("theta") = py::none(), py::arg("top_k") = py::none(),
           py::arg("landmarks") = py::none(), py::arg("landmark_rule") = "intersect",
           py::arg("landmark_empty") = "fallback", py::arg("local_candidates") = 20, py::arg("local_scores") = py::none(),
           py::arg("local_score_queries") = py::none(), py::arg("local_scores_are_distances") = false,
           py::arg("model") = py::none(), py::arg("llm_url") = py::none(), py::arg("embedding_url") = py::none(),
           py::arg("server_deadline_s") = kDefaultServerDeadline, py::arg("answer_cache") = py::none(),
           py::arg("threads") = 0, py::arg("batch_size") = ClipOptions{}.batch_size, py::arg("layout") = "auto",
           py::arg("max_image_pixels") = ClipOptions{}.max_image_pixels, py::arg("precision") = "fp32",
           py::arg("allow_precision_mismatch") = false, py::arg("progress") = py::none())
      .def("localize",
           [](const PythonLocalizer& l, const py::handle& frame, const std::string& format, const py::object& name) {
             const ImageBatch batch = one_image(frame, format, name);
             return l.progress.run([&] { return l.localizer->localize(batch.inputs.front()); });
           },
           py::arg("frame"), py::arg("format") = "RGB", py::arg("name") = py::none(),
           "One frame on its own (a path, bytes or a uint8 array) -> Localization.")
      .def("localize_batch", &localize_frames, py::arg("frames"), py::arg("format") = "RGB", py::arg("names") = py::none(),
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
      .def_property_readonly("map", [](const PythonLocalizer& l) { return l.localizer->map(); });

  py::class_<PythonTrajectory>(m, "Trajectory", R"(The frames of one camera path, localized in order: frame t uses
only frames up to t (the joint rule's running normalizer, the filter's belief). One per thread; several may
share a Localizer.)")
      .def(py::init([](const PythonLocalizer& l, const std::string& filter, double filter_motion_m,
                       std::optional<double> filter_temperature) {
             const TrajectoryOptions o{.filter = parse_sequence_filter(filter), .filter_motion_m = filter_motion_m,
                                       .filter_temperature = filter_temperature};
             return std::make_unique<PythonTrajectory>(PythonTrajectory{l, Trajectory(*l.localizer, o)});
           }),
           py::arg("localizer"), py::kw_only(), py::arg("filter") = "none",
           py::arg("filter_motion_m") = TrajectoryOptions{}.filter_motion_m, py::arg("filter_temperature") = py::none(),
           py::keep_alive<1, 2>(),
           R"(filter: 'none', 'hmm' (the forward filter over the map's reference frames: localize gives each frame's
posterior given the frames so far) or 'hmm-smooth' (whole() gives it given every frame), as `localize --filter`;
feed the frames in time order (fmloc.time_order). filter_motion_m: how far the camera moves per frame;
filter_temperature: the emissions' tau, default the mode's.)")
      .def_property_readonly("filter", [](const PythonTrajectory& t) {
        return std::string(sequence_filter_name(t.trajectory.options().filter));
      })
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
      .def("__len__", [](const PythonTrajectory& t) { return t.trajectory.size(); });

  // ---- Evaluation ----
  m.def("evaluate",
        [](const py::handle& map, const py::handle& results, const py::handle& sequence,
           std::optional<double> recall_distance_m, std::optional<std::vector<int>> recall_ns) {
          const Map opened = map_of(map);
          const Sequence queries = sequence_of(sequence, true);
          std::string source;
          const std::vector<ResultRow> rows = result_rows_of(results, &queries, source);
          const EvalOptions options = eval_options(queries, recall_distance_m, recall_ns);
          return to_dict(without_gil([&] { return evaluate(opened, rows, queries, source, options); }));
        },
        py::arg("map"), py::arg("results"), py::arg("sequence"), py::kw_only(), py::arg("recall_distance") = py::none(),
        py::arg("recall_ns") = py::none(),
        R"(The numbers `fmloc eval` prints: {'rooms': [row, ...], 'total': row, 'recall_distance_m', 'recall_ns'},
a row holding room, queries, localized, unlabelled, mean_error_m, median_error_m, room_detection_pct and
recall_pct {N: %}. results: a RESULTS.csv path, a dict {query name: Localization}, or a list of
Localization in the sequence's frame order. recall_distance in metres; defaults: 1 m and N = 1, 5, 10 (25 m and 1, 5, 10, 20
for VPR datasets).)");
  m.def("compare_modes",
        [](const PythonLocalizer& l, const py::handle& sequence, bool online, std::optional<int> top_n,
           std::optional<double> recall_distance_m, std::optional<std::vector<int>> recall_ns,
           const std::vector<std::string>& filters, double filter_motion_m) {
          const Sequence queries = sequence_of(sequence, true);
          CompareOptions o;
          o.eval = eval_options(queries, recall_distance_m, recall_ns);
          o.online = online;
          o.top_n = top_n;
          for (const std::string& f : filters) o.filters.push_back(parse_sequence_filter(f));
          o.filter_motion_m = filter_motion_m;
          py::dict out;
          for (const auto& [name, result] : l.progress.run([&] { return compare_modes(*l.localizer, queries, o); }))
            out[py::str(name)] = to_dict(result);
          return out;
        },
        py::arg("localizer"), py::arg("sequence"), py::kw_only(), py::arg("online") = false, py::arg("top_n") = py::none(),
        py::arg("recall_distance") = py::none(), py::arg("recall_ns") = py::none(),
        py::arg("filters") = std::vector<std::string>{}, py::arg("filter_motion_m") = CompareOptions{}.filter_motion_m,
        "Every mode on the queries: {mode name: evaluate()'s dict}, as `fmloc eval --compare`; each of filters "
        "('hmm', 'hmm-smooth') adds every mode once more, filtered ('semantic+hmm', ...).");
  m.def("align_trajectories",
        [](const py::handle& reference, const py::handle& query, const py::handle& pairs, double inlier_distance_m,
           double inlier_angle_deg, const std::optional<std::array<double, 4>>& intrinsics, bool similarity,
           int min_inliers, int query_stride) {
          const Sequence ref = sequence_of(reference, true), qry = sequence_of(query, true);
          AlignOptions o{.inlier_distance_m = inlier_distance_m, .inlier_angle_deg = inlier_angle_deg,
                         .similarity = similarity, .min_inliers = min_inliers, .query_stride = query_stride};
          if (intrinsics) o.intrinsics = CameraIntrinsics{(*intrinsics)[0], (*intrinsics)[1], (*intrinsics)[2], (*intrinsics)[3]};
          std::vector<AlignPair> given;
          if (pairs.is_none()) {
            given = without_gil([&] { return find_align_pairs(ref, qry, o); });
          } else if (py::isinstance<py::list>(pairs) || py::isinstance<py::tuple>(pairs)) {
            for (const py::handle& p : pairs) {
              const auto t = p.cast<py::tuple>();
              if (t.size() != 2 && t.size() != 3)
                throw Error("align_trajectories: a pair is (query, reference) or (query, reference, relative pose [7])");
              AlignPair pair{t[0].cast<std::string>(), t[1].cast<std::string>(), std::nullopt};
              if (t.size() == 3) {
                const auto pose = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(t[2]);
                if (!pose || pose.size() != 7)
                  throw Error("align_trajectories: a relative pose is [tx, ty, tz, qx, qy, qz, qw]");
                const double* v = pose.data();
                pair.relative = Pose{{v[0], v[1], v[2]}, {v[3], v[4], v[5], v[6]}};
              }
              given.push_back(std::move(pair));
            }
          } else {
            given = read_align_pairs(as_path(pairs));
          }
          const Alignment a = without_gil([&] { return align_trajectories(ref, qry, given, o); });
          py::list residuals;
          for (const PairResidual& r : a.pairs) {
            py::dict d;
            d["query"] = r.query;
            d["reference"] = r.reference;
            d["distance_m"] = r.distance_m;
            d["angle_deg"] = r.angle_deg;
            d["inlier"] = r.inlier;
            d["matches"] = r.matches < 0 ? py::object(py::none()) : py::object(py::int_(r.matches));
            residuals.append(d);
          }
          py::dict out;
          out["transform"] = pose_array(a.transform);
          out["scale"] = a.scale;
          out["pairs"] = residuals;
          out["inliers"] = a.inliers;
          return out;
        },
        py::arg("reference"), py::arg("query"), py::arg("pairs") = py::none(), py::kw_only(),
        py::arg("inlier_distance_m") = AlignOptions{}.inlier_distance_m,
        py::arg("inlier_angle_deg") = AlignOptions{}.inlier_angle_deg, py::arg("intrinsics") = py::none(),
        py::arg("similarity") = false, py::arg("min_inliers") = AlignOptions{}.min_inliers,
        py::arg("query_stride") = AlignOptions{}.query_stride,
        R"(The query recording's frame in the reference's, as `fmloc align`: pairs is a pairs CSV, a list of
(query name, reference name[, relative pose [7]]) (without a pose it comes from the images and needs
intrinsics (fx, fy, cx, cy)), or None: found from the images. similarity estimates a scale too.
-> {'transform': [7] (query world in the reference world), 'scale', 'pairs': [{query, reference,
distance_m, angle_deg, inlier, matches}], 'inliers'}.)");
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

  const auto landmark_options = [](const std::string& search, double min_gain, double holdout, double exclude_radius) {
    return LandmarkOptions{.search = parse_landmark_search(search), .min_gain = min_gain, .holdout = holdout,
                           .exclude_radius = exclude_radius};
  };
  const LandmarkOptions landmark_defaults;
  m.def("learn_landmarks",
        [landmark_options](const PythonLocalizer& l, const py::handle& sequence, const std::string& search,
                           double min_gain, double holdout) {
          const Sequence queries = sequence_of(sequence, true);
          const LandmarkOptions o = landmark_options(search, min_gain, holdout, LandmarkOptions{}.exclude_radius);
          return to_dict(l.progress.run([&] { return learn_landmarks(*l.localizer, queries, o); }));
        },
        py::arg("localizer"), py::arg("sequence"), py::kw_only(), py::arg("search") = "leave-one-out",
        py::arg("min_gain") = landmark_defaults.min_gain, py::arg("holdout") = landmark_defaults.holdout,
        R"(The landmark study over posed queries, as `fmloc landmarks learn`, with the localizer's landmark_rule
and landmark_empty. search: 'leave-one-out' (the paper's) or 'greedy'; holdout: the share of the queries,
the last ones, held out to test the landmarks on. A dict: labels, rule, empty, search, min_gain,
baseline_error_m, error_without_m, steps [(removed, error_m)], landmarks, learning and held_out (test dicts).)");
  m.def("learn_landmarks_from_map",
        [landmark_options](const PythonLocalizer& l, const std::string& search, double min_gain, double holdout,
                           double exclude_radius) {
          const LandmarkOptions o = landmark_options(search, min_gain, holdout, exclude_radius);
          return to_dict(l.progress.run([&] { return learn_landmarks_from_map(*l.localizer, o); }));
        },
        py::arg("localizer"), py::kw_only(), py::arg("search") = "leave-one-out",
        py::arg("min_gain") = landmark_defaults.min_gain, py::arg("holdout") = landmark_defaults.holdout,
        py::arg("exclude_radius") = landmark_defaults.exclude_radius,
        "The study with the map's references as the queries (`landmarks learn --from-map`): each matched "
        "against the references farther than exclude_radius metres.");
  m.def("test_landmarks",
        [](const PythonLocalizer& l, const py::handle& sequence, const std::vector<std::string>& landmarks) {
          const Sequence queries = sequence_of(sequence, true);
          return to_dict(l.progress.run([&] { return test_landmarks(*l.localizer, queries, landmarks); }));
        },
        py::arg("localizer"), py::arg("sequence"), py::arg("landmarks"),
        "The queries' mean error with every label and with the landmarks (the localizer's landmark_rule).");
  m.def("suggest_labels",
        [](const std::string& llm_url, const std::string& llm_model, const std::string& llm_api, int llm_samples,
           double llm_temperature, std::vector<std::string> rooms, int per_room, const std::string& prompt,
           std::vector<std::string> known_labels, std::optional<Path> answer_cache, double server_deadline_s) {
          LabelSuggestOptions o;
          o.llm = {llm_url, llm_model, llm_api, llm_samples, llm_temperature};
          o.rooms = std::move(rooms);
          o.per_room = per_room;
          o.prompt = prompt;
          o.known_labels = std::move(known_labels);
          if (answer_cache) o.answer_cache = *answer_cache;
          o.server_deadline_s = server_deadline_s;
          const LabelSuggestions found = without_gil([&] { return suggest_labels(o); });
          py::list per_room_list;
          for (const SuggestedRoom& r : found.rooms) {
            py::dict room;
            room["room"] = r.room;
            room["prompt"] = r.prompt;
            room["labels"] = r.labels;
            room["known"] = r.known;
            per_room_list.append(room);
          }
          py::dict out;
          out["rooms"] = per_room_list;
          out["labels"] = found.labels;
          out["server"] = found.server;
          out["text"] = label_suggestions_text(found);
          return out;
        },
        py::kw_only(), py::arg("llm_url"), py::arg("llm_model"), py::arg("llm_api") = "completions",
        py::arg("llm_samples") = LlmOptions{}.samples, py::arg("llm_temperature") = LlmOptions{}.temperature,
        py::arg("rooms") = std::vector<std::string>{}, py::arg("per_room") = LabelSuggestOptions{}.per_room,
        py::arg("prompt") = std::string(kDefaultSuggestPrompt), py::arg("known_labels") = std::vector<std::string>{},
        py::arg("answer_cache") = py::none(), py::arg("server_deadline_s") = kDefaultServerDeadline,
        R"(Candidate labels from a language model, as `fmloc labels suggest`: {'rooms': [{room, prompt, labels,
known}], 'labels', 'server', 'text' (the label file)}. Candidates, not landmarks: study them with learn_landmarks.)");
  m.def("read_landmark_file",
        [](const py::handle& file) {
          const LandmarkFile read = read_landmark_file(as_path(file));
          return py::make_tuple(read.landmarks, std::string(landmark_rule_name(read.rule)));
        },
        py::arg("file"), "A landmark file (`landmarks learn --out`) -> (landmarks, rule).");
}
