// fmloc.Clip: the CLIP engine on its own (fmloc/clip.hpp), with ClipOptions' keywords.
#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include "common.hpp"
#include "fmloc/clip.hpp"
#include "fmloc/hub.hpp"
#include "images.hpp"
#include "options.hpp"
#include "results.hpp"

namespace fmloc::python {
namespace {

class Clip {
 public:
  Clip(const std::string& model, const ClipOptions& options)
      : model_(without_gil([&] { return ClipModel::load(resolve_model_dir(model), options); })) {}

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

}  // namespace

void register_clip(py::module_& m) {
  // threads is positional too: Clip(model, threads).
  const Keywords<ClipOptions> keywords("Clip", {"threads"});
  keywords.record(m);
  py::class_<Clip>(m, "Clip", keywords.doc(R"(The CLIP engine on its own: a model folder (Hugging Face or OpenCLIP layout) or a
pulled hub repository id. Encodings are float32 arrays, one row per input.
threads: compute threads, 0 for all cores (or OMP_NUM_THREADS).)").c_str())
      .def(py::init([keywords](const std::string& model, const py::object& threads, const py::kwargs& kwargs) {
             ClipOptions o = keywords.from(kwargs);
             keywords.set(o, "threads", threads);
             return Clip(model, o);
           }),
           py::arg("model"), py::arg("threads") = ClipOptions{}.threads)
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
}

}  // namespace fmloc::python
