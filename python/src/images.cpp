#include "images.hpp"

#include <fmt/format.h>

#include <filesystem>

#include "common.hpp"
#include "fmloc/core.hpp"

namespace fmloc::python {
namespace {

PixelFormat parse_format(const std::string& format) {
  if (format == "RGB") return PixelFormat::RGB8;
  if (format == "BGR") return PixelFormat::BGR8;
  if (format == "RGBA") return PixelFormat::RGBA8;
  if (format == "GRAY") return PixelFormat::GRAY8;
  throw Error(fmt::format("format must be 'RGB', 'BGR', 'RGBA' or 'GRAY', not '{}'", format));
}

std::string shape_text(const py::array& a) {
  std::string text;
  for (py::ssize_t d = 0; d < a.ndim(); ++d) text += (d ? "x" : "") + std::to_string(a.shape(d));
  return text;
}

bool is_path(const py::handle& h) { return py::isinstance<py::str>(h) || py::hasattr(h, "__fspath__"); }

// The pixels of an HxW or HxWxC uint8 array whose rows are axis `axis` (1 for an image of a batch,
// `offset` bytes into the array).
ImageView view_of(const py::array& a, PixelFormat format, py::ssize_t offset, int axis) {
  std::vector<std::int64_t> shape, strides;
  for (py::ssize_t d = axis; d < a.ndim(); ++d) {
    shape.push_back(a.shape(d));
    strides.push_back(a.strides(d));
  }
  return strided_image_view(static_cast<const std::uint8_t*>(a.data()) + offset, shape, strides, format);
}

// What makes a dtype other than plain uint8, in words: its name, or what it adds to uint8.
std::string dtype_text(const py::dtype& dtype) {
  const auto name = dtype.attr("__str__")().cast<std::string>();
  if (name != "uint8") return name;
  const py::object metadata = dtype.attr("metadata");
  if (!metadata.is_none())
    return fmt::format("uint8 with metadata {} (pass image.view(numpy.uint8))", py::repr(py::dict(metadata)).cast<std::string>());
  return py::repr(dtype).cast<std::string>();
}

py::array uint8_array(const py::handle& h) {
  const py::array a = py::reinterpret_borrow<py::array>(h);
  if (!a.dtype().is(py::dtype::of<std::uint8_t>()))
    throw Error(fmt::format("an image array must have dtype uint8, not {} (shape {})", dtype_text(a.dtype()),
                            shape_text(a)));
  return a;
}

void append(ImageBatch& batch, const py::handle& image, PixelFormat format, std::string name) {
  if (is_path(image)) {
    const std::filesystem::path file = as_path(image);
    batch.inputs.emplace_back(file, name.empty() ? file.filename().string() : std::move(name));
  } else if (py::isinstance<py::bytes>(image) || py::isinstance<py::bytearray>(image)) {
    // A bytearray is copied once, into bytes.
    const auto bytes = py::reinterpret_steal<py::bytes>(PyBytes_FromObject(image.ptr()));
    if (!bytes) throw py::error_already_set();
    const std::string_view data(PyBytes_AS_STRING(bytes.ptr()), static_cast<std::size_t>(PyBytes_GET_SIZE(bytes.ptr())));
    batch.inputs.push_back(ImageInput::encoded({reinterpret_cast<const std::uint8_t*>(data.data()), data.size()},
                                               name.empty() ? "frame" : std::move(name)));
    batch.keep.push_back(bytes);
  } else if (py::isinstance<py::array>(image)) {
    const py::array a = uint8_array(image);
    if (a.ndim() != 2 && a.ndim() != 3)
      throw Error(fmt::format("an image array must be HxW or HxWxC, not of shape {}", shape_text(a)));
    batch.inputs.emplace_back(view_of(a, format, 0, 0), name.empty() ? "frame" : std::move(name));
    batch.keep.push_back(a);
  } else {
    throw Error(fmt::format("an image must be a path, bytes or a uint8 numpy array, not {}",
                            py::str(py::type::of(image).attr("__name__")).cast<std::string>()));
  }
}

std::string name_at(const py::object& names, std::size_t i, std::size_t count) {
  if (names.is_none()) return {};
  const py::sequence list = names;
  if (static_cast<std::size_t>(py::len(list)) != count)
    throw Error(fmt::format("names has {} entries for {} images", py::len(list), count));
  return list[i].cast<std::string>();
}

}  // namespace

ImageBatch one_image(const py::handle& image, const std::string& format, const py::object& name) {
  ImageBatch batch;
  append(batch, image, parse_format(format), name.is_none() ? std::string() : name.cast<std::string>());
  return batch;
}

ImageBatch image_batch(const py::handle& images, const std::string& format, const py::object& names) {
  const PixelFormat pixel_format = parse_format(format);
  ImageBatch batch;
  if (py::isinstance<Sequence>(images)) {
    const Sequence& sequence = images.cast<const Sequence&>();
    for (std::size_t i = 0; i < sequence.frames.size(); ++i) {
      const Frame& f = sequence.frames[i];
      const std::string name = name_at(names, i, sequence.frames.size());
      batch.inputs.emplace_back(f.image, name.empty() ? f.name : name);
    }
    batch.keep.push_back(py::reinterpret_borrow<py::object>(images));
  } else if (py::isinstance<py::array>(images)) {
    const py::array a = uint8_array(images);
    if (a.ndim() != 4) throw Error(fmt::format("a batch array must be NxHxWxC, not of shape {}", shape_text(a)));
    const auto count = static_cast<std::size_t>(a.shape(0));
    for (std::size_t i = 0; i < count; ++i) {
      const std::string name = name_at(names, i, count);
      batch.inputs.emplace_back(view_of(a, pixel_format, static_cast<py::ssize_t>(i) * a.strides(0), 1),
                                name.empty() ? fmt::format("frame{}", i) : name);
    }
    batch.keep.push_back(a);
  } else if (py::isinstance<py::list>(images) || py::isinstance<py::tuple>(images)) {
    const py::sequence list = py::reinterpret_borrow<py::sequence>(images);
    const auto count = static_cast<std::size_t>(py::len(list));
    for (std::size_t i = 0; i < count; ++i) append(batch, list[i], pixel_format, name_at(names, i, count));
  } else {
    throw Error(fmt::format("images must be a list of images (paths, bytes or uint8 arrays), an NxHxWxC uint8 array or an fmloc.Sequence, not {}",
                            py::str(py::type::of(images).attr("__name__")).cast<std::string>()));
  }
  return batch;
}

ImageBatch images(const py::handle& x, const std::string& format, const py::object& names, bool& single) {
  single = is_path(x) || py::isinstance<py::bytes>(x) || py::isinstance<py::bytearray>(x) ||
           (py::isinstance<py::array>(x) && py::reinterpret_borrow<py::array>(x).ndim() < 4);
  if (!single) return image_batch(x, format, names);
  py::object name = py::none();
  if (!names.is_none()) name = py::isinstance<py::str>(names) ? names : py::sequence(names)[0];
  return one_image(x, format, name);
}

}  // namespace fmloc::python
