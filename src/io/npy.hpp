#pragma once
// NumPy's .npy format, versions 1.0 to 3.0: little-endian float32/float64 and integers of 1 to 8
// bytes, C or Fortran order, any number of dimensions. Score matrices, Patch-NetVLAD's features and
// the reference data of tests are such files.
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <vector>

#include "io/mapped_file.hpp"

namespace fmloc {

struct NpyDtype {
  char kind = 'f';  // 'f' (IEEE float), 'i' (signed) or 'u' (unsigned integer)
  int size = 4;     // bytes

  std::string descr() const;  // as NumPy writes it: "<f4", "|u1", ...
  bool operator==(const NpyDtype&) const = default;
};

struct NpyHeader {
  NpyDtype dtype;
  bool fortran_order = false;
  std::vector<std::uint64_t> shape;

  std::uint64_t elements() const;
  std::string shape_text() const;  // as Python prints the tuple: "(3,)", "(3, 4)"
};

// A .npy file, mapped. Throws fmloc::Error naming the file for a missing magic, an unsupported
// version or dtype, a header that is not the dict NumPy writes, and data of the wrong size.
class NpyFile {
 public:
  explicit NpyFile(const std::filesystem::path& file);

  const NpyHeader& header() const { return header_; }
  const std::filesystem::path& path() const { return path_; }
  const std::uint8_t* data() const { return data_; }
  // Element i in memory order, converted to double.
  double value(std::size_t i) const;

 private:
  std::filesystem::path path_;
  MappedFile mapped_;
  NpyHeader header_;
  const std::uint8_t* data_ = nullptr;
};

// Parses the header of a .npy file's bytes; `source` names it in errors. Returns the header and the
// offset of the data.
NpyHeader parse_npy_header(std::span<const std::uint8_t> bytes, const std::string& source, std::size_t& data_offset);

// The bytes of a C-order .npy file exactly as numpy.save (format 1.0) writes it, header padded with
// spaces to a multiple of 64 bytes.
std::string npy_bytes(const NpyHeader& header, std::span<const std::uint8_t> data);
// Writes npy_bytes atomically (write_file_atomic).
void write_npy(const std::filesystem::path& file, const NpyHeader& header, std::span<const std::uint8_t> data);

template <typename T>
void write_npy(const std::filesystem::path& file, NpyDtype dtype, std::vector<std::uint64_t> shape,
               std::span<const T> values) {
  write_npy(file, NpyHeader{dtype, false, std::move(shape)},
            {reinterpret_cast<const std::uint8_t*>(values.data()), values.size_bytes()});
}

}  // namespace fmloc
