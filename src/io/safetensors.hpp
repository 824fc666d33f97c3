#pragma once
// The safetensors format (an 8-byte little-endian header length, a JSON header, one byte buffer),
// read through a memory mapping and validated in full on open, and written atomically.
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <map>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "io/mapped_file.hpp"

namespace fmloc {

enum class DType { F64, F32, F16, BF16, I64, I32, I16, I8, U8, BOOL };

std::string_view dtype_name(DType dtype);
std::size_t dtype_size(DType dtype);

struct TensorInfo {
  std::string name;
  DType dtype;
  std::vector<std::int64_t> shape;
  const std::uint8_t* data;  // into the mapping; not aligned in general
  std::size_t nbytes;

  std::int64_t numel() const;
  std::string shape_string() const;  // "[3, 64, 64]"
};

class SafetensorsFile {
 public:
  // Maps the file and checks the header length, the JSON, every dtype, shape and offset, that
  // tensors neither overlap nor leave holes, and that nothing trails the last tensor.
  explicit SafetensorsFile(const std::filesystem::path& path);

  const std::filesystem::path& path() const { return path_; }
  const std::vector<TensorInfo>& tensors() const { return tensors_; }  // in file order
  const std::map<std::string, std::string>& metadata() const { return metadata_; }
  const TensorInfo* find(std::string_view name) const;  // nullptr when absent
  const TensorInfo& at(std::string_view name) const;    // throws naming file and tensor

  // Copies a floating-point tensor (F32, F16, BF16, F64) to float32; throws for other dtypes.
  std::vector<float> to_f32(const TensorInfo& tensor) const;
  // The same into out, which must hold numel() values.
  void to_f32(const TensorInfo& tensor, std::span<float> out) const;
  // Drops the tensor's pages from resident memory once it is converted (see MappedFile::release).
  void release(const TensorInfo& tensor) const;
  // Copies an integer tensor (I64, I32, I16, I8, U8) to int64; throws for other dtypes.
  std::vector<std::int64_t> to_i64(const TensorInfo& tensor) const;

 private:
  std::filesystem::path path_;
  MappedFile file_;
  std::vector<TensorInfo> tensors_;
  std::map<std::string, std::string> metadata_;
};

// Collects tensors in order and writes them as one safetensors file (header padded with spaces to a
// multiple of 8, tensors contiguous in the order added).
class SafetensorsWriter {
 public:
  void add(std::string name, DType dtype, std::vector<std::int64_t> shape,
           std::span<const std::uint8_t> bytes);
  void add_f32(std::string name, std::vector<std::int64_t> shape, std::span<const float> values);
  void add_i32(std::string name, std::vector<std::int64_t> shape,
               std::span<const std::int32_t> values);
  void set_metadata(std::string key, std::string value);
  std::string serialize() const;  // the whole file
  std::string header() const;     // length and JSON header, without the tensor data
  void write(const std::filesystem::path& path) const;  // atomic: temporary file, then rename

 private:
  struct Entry {
    std::string name;
    DType dtype;
    std::vector<std::int64_t> shape;
    std::size_t offset, nbytes;
  };
  std::vector<Entry> entries_;
  std::string data_;
  std::map<std::string, std::string> metadata_;
};

// "[3, 64, 64]", for messages about shapes.
std::string shape_string(std::span<const std::int64_t> shape);

float f16_to_f32(std::uint16_t h);
float bf16_to_f32(std::uint16_t b);

}  // namespace fmloc
