#include "io/npy.hpp"

#include <fmt/format.h>

#include <bit>
#include <charconv>
#include <cstring>
#include <string_view>

#include "fmloc/core.hpp"
#include "io/csv.hpp"

namespace fmloc {

namespace {

static_assert(std::endian::native == std::endian::little, ".npy data is read and written in memory order");

constexpr std::string_view kMagic = "\x93NUMPY";

// The header of a .npy file is a Python dict literal such as
//   {'descr': '<f8', 'fortran_order': False, 'shape': (3, 4), }
// This reads exactly the literals NumPy writes there: strings, True/False and tuples of integers.
class NpyHeaderParser {
 public:
  NpyHeaderParser(std::string_view text, const std::string& source) : text_(text), source_(source) {}

  NpyHeader parse() {
    NpyHeader header;
    bool has_descr = false, has_order = false, has_shape = false;
    expect('{');
    while (!accept('}')) {
      const std::string key = string();
      expect(':');
      if (key == "descr") {
        header.dtype = dtype(string());
        has_descr = true;
      } else if (key == "fortran_order") {
        header.fortran_order = boolean();
        has_order = true;
      } else if (key == "shape") {
        header.shape = shape();
        has_shape = true;
      } else {
        fail("unknown key " + as_quoted(key));
      }
      if (!accept(',')) {
        expect('}');
        break;
      }
    }
    if (!has_descr || !has_order || !has_shape) fail("lacks one of 'descr', 'fortran_order', 'shape'");
    return header;
  }

 private:
  [[noreturn]] void fail(const std::string& problem) const {
    throw Error(fmt::format("{}: .npy header {}: {}", source_, as_quoted(text_), problem));
  }

  void skip_space() {
    while (pos_ < text_.size() && (text_[pos_] == ' ' || text_[pos_] == '\n')) ++pos_;
  }

  bool accept(char c) {
    skip_space();
    if (pos_ < text_.size() && text_[pos_] == c) {
      ++pos_;
      return true;
    }
    return false;
  }

  void expect(char c) {
    if (!accept(c)) fail(fmt::format("expected '{}' at offset {}", c, pos_));
  }

  std::string string() {
    skip_space();
    const char quote = pos_ < text_.size() ? text_[pos_] : '\0';
    if (quote != '\'' && quote != '"') fail(fmt::format("expected a string at offset {}", pos_));
    const std::size_t end = text_.find(quote, pos_ + 1);
    if (end == std::string_view::npos) fail("string never closed");
    std::string value(text_.substr(pos_ + 1, end - pos_ - 1));
    pos_ = end + 1;
    return value;
  }

  bool boolean() {
    skip_space();
    const std::string_view rest = text_.substr(pos_);
    if (rest.starts_with("True")) {
      pos_ += 4;
      return true;
    }
    if (rest.starts_with("False")) {
      pos_ += 5;
      return false;
    }
    fail(fmt::format("expected True or False at offset {}", pos_));
  }

  std::vector<std::uint64_t> shape() {
    std::vector<std::uint64_t> dims;
    expect('(');
    while (!accept(')')) {
      skip_space();
      std::uint64_t dim = 0;
      const auto [end, ec] = std::from_chars(text_.data() + pos_, text_.data() + text_.size(), dim);
      if (ec != std::errc()) fail(fmt::format("expected a dimension at offset {}", pos_));
      pos_ = end - text_.data();
      dims.push_back(dim);
      if (!accept(',')) {
        expect(')');
        break;
      }
    }
    return dims;
  }

  NpyDtype dtype(const std::string& descr) const {
    const std::string hint = "; save the array as float32 or float64, e.g. np.save(file, a.astype('<f4'))";
    if (descr.size() < 3) fail("dtype " + as_quoted(descr) + " is not supported" + hint);
    const char order = descr[0], kind = descr[1];
    int size = 0;
    const auto [end, ec] = std::from_chars(descr.data() + 2, descr.data() + descr.size(), size);
    const bool sized = ec == std::errc() && end == descr.data() + descr.size();
    if (order == '>' && sized && size > 1)
      fail("dtype " + as_quoted(descr) + " is big-endian, which fmloc does not read; save it little-endian: " +
           "np.save(file, a.astype(a.dtype.newbyteorder('<')))");
    const bool supported = sized && (order == '<' || order == '|' || (order == '>' && size == 1)) &&
                           ((kind == 'f' && (size == 4 || size == 8)) ||
                            ((kind == 'i' || kind == 'u') && (size == 1 || size == 2 || size == 4 || size == 8)));
    if (!supported) fail("dtype " + as_quoted(descr) + " is not supported" + hint);
    return {kind, size};
  }

  std::string_view text_;
  const std::string& source_;
  std::size_t pos_ = 0;
};

template <typename T>
double load(const std::uint8_t* p) {
  T value;
  std::memcpy(&value, p, sizeof value);
  return static_cast<double>(value);
}

double load_value(const std::uint8_t* p, NpyDtype dtype) {
  switch (dtype.kind) {
    case 'f':
      return dtype.size == 4 ? load<float>(p) : load<double>(p);
    case 'i':
      switch (dtype.size) {
        case 1: return load<std::int8_t>(p);
        case 2: return load<std::int16_t>(p);
        case 4: return load<std::int32_t>(p);
        default: return load<std::int64_t>(p);
      }
    default:
      switch (dtype.size) {
        case 1: return load<std::uint8_t>(p);
        case 2: return load<std::uint16_t>(p);
        case 4: return load<std::uint32_t>(p);
        default: return load<std::uint64_t>(p);
      }
  }
}

}  // namespace

std::string NpyDtype::descr() const { return fmt::format("{}{}{}", size == 1 ? '|' : '<', kind, size); }

std::uint64_t NpyHeader::elements() const {
  std::uint64_t count = 1;
  for (const std::uint64_t dim : shape) count *= dim;
  return count;
}

std::string NpyHeader::shape_text() const {
  std::string text = "(";
  for (std::size_t d = 0; d < shape.size(); ++d) text += fmt::format("{}{}", d ? ", " : "", shape[d]);
  return text + (shape.size() == 1 ? ",)" : ")");
}

NpyHeader parse_npy_header(std::span<const std::uint8_t> bytes, const std::string& source, std::size_t& data_offset) {
  const std::size_t size = bytes.size();
  if (size < kMagic.size() || std::memcmp(bytes.data(), kMagic.data(), kMagic.size()) != 0)
    throw Error(source + ": not a .npy file (no \\x93NUMPY magic)");
  if (size < 8) throw Error(source + ": truncated .npy header");
  const int major = bytes[6];
  if (major < 1 || major > 3)
    throw Error(fmt::format("{}: .npy format version {}.{} (fmloc reads 1.0, 2.0 and 3.0)", source, major, bytes[7]));
  // Version 1.0 stores the header length in 2 bytes, 2.0 and 3.0 in 4, little-endian.
  const std::size_t length_bytes = major == 1 ? 2 : 4;
  if (size < 8 + length_bytes) throw Error(source + ": truncated .npy header");
  std::size_t header_length = 0;
  for (std::size_t k = 0; k < length_bytes; ++k) header_length |= std::size_t(bytes[8 + k]) << (8 * k);
  data_offset = 8 + length_bytes + header_length;
  if (data_offset > size) throw Error(source + ": truncated .npy header");
  NpyHeader header =
      NpyHeaderParser({reinterpret_cast<const char*>(bytes.data()) + 8 + length_bytes, header_length}, source).parse();
  // The element count must fit in memory arithmetic: a hostile shape could overflow the product.
  std::uint64_t count = 1;
  for (const std::uint64_t dim : header.shape)
    if (dim != 0 && count > (std::uint64_t{1} << 62) / dim / header.dtype.size)
      throw Error(fmt::format("{}: shape {} is too large", source, header.shape_text()));
    else
      count *= dim;
  return header;
}

NpyFile::NpyFile(const std::filesystem::path& file) : path_(file), mapped_(file) {
  std::size_t data_offset = 0;
  header_ = parse_npy_header({mapped_.data(), mapped_.size()}, file.string(), data_offset);
  const std::uint64_t data_size = header_.elements() * header_.dtype.size;
  const std::size_t present = mapped_.size() - data_offset;
  if (present != data_size)
    throw Error(fmt::format("{}: {} bytes of data, a {} array of {}-byte values has {}{}", file.string(), present,
                            header_.shape_text(), header_.dtype.size, data_size,
                            present < data_size ? " (truncated)" : ""));
  data_ = mapped_.data() + data_offset;
}

double NpyFile::value(std::size_t i) const { return load_value(data_ + i * header_.dtype.size, header_.dtype); }

std::string npy_bytes(const NpyHeader& header, std::span<const std::uint8_t> data) {
  std::string dict = fmt::format("{{'descr': '{}', 'fortran_order': {}, 'shape': {}, }}", header.dtype.descr(),
                                 header.fortran_order ? "True" : "False", header.shape_text());
  // numpy.save pads magic (6) + version (2) + length (2) + dict + '\n' to a multiple of 64.
  const std::size_t unpadded = 10 + dict.size() + 1;
  dict.append((64 - unpadded % 64) % 64, ' ');
  dict += '\n';
  std::string bytes(kMagic);
  bytes += '\x01';
  bytes += '\x00';
  bytes += static_cast<char>(dict.size() & 0xff);
  bytes += static_cast<char>(dict.size() >> 8);
  bytes += dict;
  bytes.append(reinterpret_cast<const char*>(data.data()), data.size());
  return bytes;
}

void write_npy(const std::filesystem::path& file, const NpyHeader& header, std::span<const std::uint8_t> data) {
  if (data.size() != header.elements() * header.dtype.size)
    throw Error(fmt::format("{}: {} bytes for a {} array of {}-byte values", file.string(), data.size(),
                            header.shape_text(), header.dtype.size));
  write_file_atomic(file, npy_bytes(header, data));
}

}  // namespace fmloc
