// Patch-NetVLAD as its official code runs it: the features feature_extract.py computes
// (PatchNetVladExtractOptions) and the reranking of feature_match.py (PatchNetVladMatchOptions).
#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include <fmt/format.h>

#include <optional>

#include "common.hpp"
#include "fmloc/patchnetvlad.hpp"
#include "images.hpp"
#include "options.hpp"

namespace fmloc::python {
namespace {

namespace fs = std::filesystem;
using Floats = py::array_t<float, py::array::c_style | py::array::forcecast>;

// One image's features: a [dim, patches] array per patch size, as patchfeats_psize{P}_{stem}.npy.
std::vector<Floats> arrays_of(const py::handle& features, const char* what) {
  std::vector<Floats> arrays;
  for (const py::handle& f : features) {
    Floats a = Floats::ensure(f);
    if (!a || a.ndim() != 2)
      throw Error(fmt::format("score_patchnetvlad_candidates: {} features are one [dim, patches] array per patch size",
                              what));
    arrays.push_back(std::move(a));
  }
  return arrays;
}

void add_views(const std::vector<Floats>& arrays, std::vector<PatchFeatures>& views) {
  for (const Floats& a : arrays) views.push_back({a.data(), static_cast<int>(a.shape(0)), static_cast<int>(a.shape(1))});
}

py::list scores_list(const std::vector<PatchNetVladScore>& scores) {
  py::list out;
  for (const PatchNetVladScore& s : scores) {
    py::dict d;
    d["mutuals"] = s.mutuals;
    d["inliers"] = s.inliers;
    d["raw"] = s.raw;
    d["weighted"] = s.weighted;
    d["normalized"] = s.normalized;
    out.append(d);
  }
  return out;
}

// A folder or list file (as --images takes it), or the paths themselves.
std::vector<fs::path> images_of(const py::handle& images) {
  if (py::isinstance<py::list>(images) || py::isinstance<py::tuple>(images)) {
    std::vector<fs::path> paths;
    for (const py::handle& p : images) paths.push_back(as_path(p));
    return paths;
  }
  return patchnetvlad_image_list(as_path(images));
}

// A float32 array of the shape given, holding a copy of the values.
py::array_t<float> array_of(const std::vector<float>& values, std::vector<py::ssize_t> shape) {
  py::array_t<float> a(shape);
  std::copy(values.begin(), values.end(), a.mutable_data());
  return a;
}

}  // namespace

void register_patchnetvlad(py::module_& m) {
  const Keywords<PatchNetVladExtractOptions> extract_keywords("PatchNetVladExtractor");
  extract_keywords.record(m);
  py::class_<PatchNetVladExtractor>(m, "PatchNetVladExtractor", extract_keywords.doc(R"(A Patch-NetVLAD model from an official
checkpoint (*.pth.tar, loaded unchanged): the features feature_extract.py computes. config: performance,
speed, storage or an .ini file.)").c_str())
      .def(py::init([extract_keywords](const py::handle& checkpoint, const std::string& config, const py::kwargs& kwargs) {
             const PatchNetVladConfig c = patchnetvlad_config(config);
             const PatchNetVladExtractOptions o = extract_keywords.from(kwargs);
             const fs::path file = as_path(checkpoint);
             return without_gil([&] { return std::make_unique<PatchNetVladExtractor>(file, c, o); });
           }),
           py::arg("checkpoint"), py::arg("config"))
      .def(
          "extract",
          [](const PatchNetVladExtractor& e, const py::handle& image, const std::string& format) {
            const ImageBatch batch = one_image(image, format, py::none());
            const PatchNetVladFeatures f = without_gil([&] { return e.extract(batch.inputs.front()); });
            const py::ssize_t dim = static_cast<py::ssize_t>(f.global.size());
            py::list patches;
            for (const std::vector<float>& p : f.patches)
              patches.append(array_of(p, {dim, dim ? static_cast<py::ssize_t>(p.size()) / dim : 0}));
            py::dict out;
            out["global"] = array_of(f.global, {dim});
            out["patches"] = patches;
            return out;
          },
          py::arg("image"), py::arg("format") = "RGB",
          R"(One image (a path, bytes or a uint8 array in `format`) -> {'global': float32 [num_pcs], 'patches': one
float32 [num_pcs, patches] array per patch size}, as the official patchfeats files hold them.)")
      .def(
          "write_features",
          [](const PatchNetVladExtractor& e, const py::handle& images, const py::handle& out, const py::object& progress) {
            const std::vector<fs::path> files = images_of(images);
            const fs::path folder = as_path(out);
            const PythonProgress reporter(progress);
            reporter.run([&] {
              write_patchnetvlad_features(e, files, folder, reporter.callback());
              return true;
            });
          },
          py::arg("images"), py::arg("out"), py::kw_only(), py::arg("progress") = py::none(),
          "`fmloc patchnetvlad extract`: writes globalfeats.npy and patchfeats_psize{P}_{stem}.npy into out.");

  m.def(
      "score_patchnetvlad_candidates",
      [](const std::string& config, const py::handle& query, const py::handle& candidates, int threads) {
        const PatchNetVladConfig c = patchnetvlad_config(config);
        const std::vector<Floats> q = arrays_of(query, "query");
        std::vector<std::vector<Floats>> cands;
        for (const py::handle& candidate : candidates) cands.push_back(arrays_of(candidate, "candidate"));
        std::vector<PatchFeatures> query_views, candidate_views;
        add_views(q, query_views);
        for (const auto& arrays : cands) add_views(arrays, candidate_views);
        const auto scores =
            without_gil([&] { return score_patchnetvlad_candidates(c, query_views, candidate_views, threads); });
        py::dict out;
        out["scores"] = scores_list(scores);
        out["order"] = patchnetvlad_order(scores);
        return out;
      },
      py::arg("config"), py::arg("query"), py::arg("candidates"), py::kw_only(), py::arg("threads") = 0,
      R"(Scores a query's candidates as Patch-NetVLAD's feature_match.py: config is performance, speed,
storage or an .ini file; query one float32 [dim, patches] array per patch size; candidates a list of
such lists, in NetVLAD order. -> {'scores': [{mutuals, inliers, raw, weighted, normalized}] per
candidate, 'order': candidate positions, best first}.)");

  const Keywords<PatchNetVladMatchOptions> keywords("match_patchnetvlad");
  keywords.record(m);
  m.def(
      "match_patchnetvlad",
      [keywords](const std::string& config, const py::handle& query_images, const py::handle& index_images,
                 const py::handle& query_features, const py::handle& index_features, const py::handle& out,
                 const py::object& progress, const py::kwargs& kwargs) {
        const PatchNetVladConfig c = patchnetvlad_config(config);
        const std::vector<fs::path> queries = images_of(query_images), index = images_of(index_images);
        const fs::path qf = as_path(query_features), xf = as_path(index_features);
        const std::optional<fs::path> out_dir = out.is_none() ? std::nullopt : std::optional(as_path(out));
        PatchNetVladMatchOptions o = keywords.from(kwargs);
        const PythonProgress reporter(progress);
        o.on_progress = reporter.callback();
        const auto matches = reporter.run([&] {
          auto found = match_patchnetvlad(c, queries, index, qf, xf, o);
          if (out_dir) write_patchnetvlad_matches(*out_dir, c, queries, index, found);
          return found;
        });
        py::list result;
        for (const PatchNetVladQueryMatch& match : matches) {
          py::dict d;
          d["netvlad"] = match.netvlad;
          d["netvlad_l2sq"] = match.netvlad_l2sq;
          d["scores"] = scores_list(match.scores);
          d["reranked"] = match.reranked;
          result.append(d);
        }
        return result;
      },
      py::arg("config"), py::arg("query_images"), py::arg("index_images"), py::arg("query_features"),
      py::arg("index_features"), py::kw_only(), py::arg("out") = py::none(), py::arg("progress") = py::none(),
      keywords.doc(R"(`fmloc patchnetvlad match`: feature_match.py on feature_extract.py's .npy files. Images are a
folder, a list file or a list of paths; with out, writes the predictions files and
PatchNetVLAD_scores.csv there. -> per query {'netvlad': index rows nearest first, 'netvlad_l2sq',
'scores': per candidate in NetVLAD order, 'reranked': index rows best first}.)")
          .c_str());
}

}  // namespace fmloc::python
