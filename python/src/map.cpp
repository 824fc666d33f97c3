// Sequences and maps: reading sequence folders, building maps (MapBuildOptions), merging map parts, adding labels,
// map information and export, and fmloc.Map.
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <fmt/format.h>

#include "common.hpp"
#include "options.hpp"
#include "results.hpp"

namespace fmloc::python {
namespace {

const char* layout_name(SequenceLayout layout) {
  switch (layout) {
    case SequenceLayout::PosesCsv: return "poses.csv";
    case SequenceLayout::TumRgbd: return "tum";
    case SequenceLayout::ImageFolder: return "images";
    case SequenceLayout::VprDatasets: return "vpr-datasets";
  }
  return "?";
}

void register_sequences(py::module_& m) {
  py::class_<Sequence>(m, "Sequence", "An image sequence folder (poses.csv, TUM RGB-D, images alone or VPR datasets).")
      .def_property_readonly("dir", [](const Sequence& s) { return s.dir.string(); })
      .def_property_readonly("layout", [](const Sequence& s) { return layout_name(s.layout); })
      .def_property_readonly("frames", [](const Sequence& s) { return frame_table(s.frames); })
      .def("has_poses", &Sequence::has_poses)
      .def("has_rooms", &Sequence::has_rooms)
      .def("__len__", [](const Sequence& s) { return s.frames.size(); });
  const Keywords<SequenceOptions> keywords("read_sequence");
  keywords.record(m);
  m.def("read_sequence",
        [keywords](const py::handle& dir, const py::kwargs& kwargs) {
          const Path folder = as_path(dir);
          const SequenceOptions o = keywords.from(kwargs);
          return without_gil([&] { return read_sequence(folder, o); });
        },
        py::arg("dir"), keywords.doc("Reads a sequence folder in whichever layout it has.").c_str());
  const Keywords<SequenceOptions> query_keywords("read_queries", {"require_image_files"});
  query_keywords.record(m);
  m.def("read_queries",
        [query_keywords](const py::handle& map, const py::handle& dir, const py::kwargs& kwargs) {
          const Map opened = map_of(map);
          const Path folder = as_path(dir);
          const SequenceOptions o = query_keywords.from(kwargs);
          return without_gil([&] { return read_queries(opened, folder, o); });
        },
        py::arg("map"), py::arg("dir"),
        query_keywords
            .doc("The frames to localize against the map (a Map or its file): read_sequence with their image files "
                 "required where the map's model reads images.")
            .c_str());

  m.def("default_object_labels", &default_object_labels, "The 80 COCO classes, then the indoor objects fmloc ships.");
  m.def("default_room_labels", &default_room_labels, "The built-in room proposer's vocabulary.");
  m.def("read_label_file", [](const py::handle& file) { return read_label_file(as_path(file)); }, py::arg("file"),
        "One label per line; blank lines and lines starting with '#' are skipped.");
}

void register_building(py::module_& m) {
  const Keywords<MapBuildOptions> build("build_map");
  build.record(m);
  m.def("build_map",
        [build](const py::handle& sequence, const py::handle& out, const py::object& model, py::object progress,
                const py::kwargs& kwargs) {
          MapBuildOptions o = build.from(kwargs);
          build.set(o, "model", model);
          const PythonProgress reporter(std::move(progress));
          o.on_progress = reporter.callback();
          const Path dir = as_path(sequence), file = as_path(out);
          return to_dict(reporter.run([&] { return build_map(dir, file, o); }));
        },
        py::arg("sequence"), py::arg("out"), py::kw_only(), py::arg("model"), py::arg("progress") = py::none(),
        build.doc(R"(Describes every image of the sequence folder into the map file (MapBuildOptions). Resumable: an
interrupted build (Ctrl-C, a killed process, progress returning False) continues when called again with
the same options. progress: a callable taking an fmloc.Progress, or True for a bar on stderr.
Returns {frames, encoded, already_described, featured, profile}, profile being where the time went
(MapBuildProfile, as `fmloc map build --profile` prints it).)").c_str());

  const Keywords<AddLabelsOptions> add("add_labels");
  add.record(m);
  m.def("add_labels",
        [add](const py::handle& map_file, const std::vector<std::string>& labels, const py::kwargs& kwargs) {
          const Path file = as_path(map_file);
          const AddLabelsOptions o = add.from(kwargs);
          without_gil([&] {
            add_labels(file, labels, o);
            return 0;
          });
        },
        py::arg("map"), py::arg("labels"),
        add.doc("Adds labels to the map's object list (one transaction), encoding only the new label texts.").c_str());

  const Keywords<MapMergeOptions> merge("merge_maps");
  merge.record(m);
  m.def("merge_maps",
        [merge](const std::vector<py::handle>& part_files, const py::handle& out, const py::kwargs& kwargs) {
          std::vector<std::filesystem::path> parts;
          for (const py::handle& part : part_files) parts.push_back(as_path(part));
          const Path file = as_path(out);
          const MapMergeOptions o = merge.from(kwargs);
          const MapMergeSummary merged = without_gil([&] { return merge_maps(parts, file, o); });
          py::dict summary;
          summary["parts"] = merged.parts;
          summary["shards"] = merged.shards;
          summary["frames"] = merged.frames;
          summary["missing_shards"] = merged.missing_shards;
          return summary;
        },
        py::arg("parts"), py::arg("out"),
        merge.doc("Joins the map parts of a sharded build (build_map's shard) into the map one build of the whole\n"
                  "sequence gives, written atomically; refuses parts of different builds, overlapping parts and\n"
                  "missing shards (unless allow_missing). Returns {parts, shards, frames, missing_shards}.")
            .c_str());

  const Keywords<GlobalIndexOptions> index("index_map", {"kind", "exact_below", "nprobe"});  // as fmloc map index
  index.record(m);
  m.def("index_map",
        [index](const py::handle& map_file, const py::kwargs& kwargs) {
          const Path file = as_path(map_file);
          const GlobalIndexOptions o = index.from(kwargs);
          const MapIndexSummary indexed = without_gil([&] { return index_map(file, o); });
          py::dict summary;
          summary["references"] = indexed.references;
          summary["lists"] = indexed.lists;
          summary["bytes"] = indexed.bytes;
          return summary;
        },
        py::arg("map"),
        index.doc("What `fmloc map index` does: builds the map's global index over its reference image embeddings\n"
                  "and stores it, with the sequence filter's transitions. Returns {references, lists, bytes}.")
            .c_str());
}

void register_map(py::module_& m) {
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
      .def("search",
           [](const Map& map, const py::handle& texts, const py::kwargs& kwargs) {
             return search([&](std::span<const std::string> t, const SearchOptions& o) { return map.search(t, o); },
                           texts, kwargs);
           },
           py::arg("texts"), (search_doc() + "\n\nLoads the map's model for the call; a Localizer keeps it loaded.").c_str())
      .def("__repr__", [](const Map& map) { return fmt::format("fmloc.Map('{}', {} frames)", map.file().string(), map.size()); });
}

}  // namespace

void register_maps(py::module_& m) {
  register_sequences(m);
  register_building(m);
  register_map(m);
}

}  // namespace fmloc::python
