#pragma once
// Images from Python as fmloc::ImageInput: paths, encoded bytes and uint8 numpy arrays.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <string>
#include <vector>

#include "fmloc/image.hpp"
#include "fmloc/sequence.hpp"

namespace fmloc::python {

namespace py = pybind11;

// The inputs refer to the Python objects' memory, which `keep` holds for as long as the batch
// lives; build it with the GIL held, use it without.
struct ImageBatch {
  std::vector<ImageInput> inputs;
  std::vector<py::object> keep;
};

// One image: a str or os.PathLike (a file), bytes or bytearray (a JPEG or PNG file's bytes), or
// a uint8 array HxW (gray) or HxWxC in `format` ("RGB", "BGR", "RGBA" or "GRAY"). `name` names it
// in results and errors (default: the file's name, else "frame").
ImageBatch one_image(const py::handle& image, const std::string& format, const py::object& name);
// Several: a list or tuple of images, an NxHxWxC array, or an fmloc.Sequence (its frames, named
// as in the sequence); `names`, when not None, names them in order.
ImageBatch image_batch(const py::handle& images, const std::string& format, const py::object& names);
// Either: a single image gives a batch of one and sets `single`.
ImageBatch images(const py::handle& x, const std::string& format, const py::object& names, bool& single);

}  // namespace fmloc::python
