// The safetensors format (io/safetensors.hpp): a whole file, or, for an input that starts with '{',
// a JSON header that the target completes into a file (its length before it, zero bytes after it
// up to the largest end offset it names), so that the header's own checks are reached without the
// fuzzer having to keep a length field right. Every tensor of a file that opens must lie inside it
// and convert.
#include <algorithm>
#include <cstring>
#include <string>
#include <vector>

#include "fuzz_support.hpp"
#include "io/json.hpp"
#include "io/safetensors.hpp"

namespace {

// Enough zero bytes for every data_offsets end the header names (capped: a huge one just fails).
std::string complete_header(std::string_view header) {
  std::uint64_t end = 0;
  const nlohmann::json json = fmloc::parse_json_or_discarded(header);
  if (json.is_object())
    for (const auto& [name, tensor] : json.items())
      if (tensor.is_object() && tensor.contains("data_offsets") && tensor["data_offsets"].is_array())
        for (const auto& offset : tensor["data_offsets"])
          if (offset.is_number_unsigned()) end = std::max(end, std::min<std::uint64_t>(offset.get<std::uint64_t>(), 1 << 20));
  std::string file(8, '\0');
  const std::uint64_t length = header.size();
  for (int i = 0; i < 8; ++i) file[i] = static_cast<char>((length >> (8 * i)) & 0xff);
  file.append(header);
  file.append(end, '\0');
  return file;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace fmloc;
  const std::string_view input = fuzz::as_text(data, size);
  const std::string bytes = input.starts_with('{') ? complete_header(input) : std::string(input);
  const auto path = fuzz::scratch_file("model.safetensors", bytes);
  return fuzz::run([&] {
    const SafetensorsFile file(path);
    std::uint64_t header_length = 0;
    std::memcpy(&header_length, bytes.data(), 8);
    std::vector<const TensorInfo*> by_offset;
    std::size_t total = 0;
    for (const TensorInfo& tensor : file.tensors()) {
      FUZZ_CHECK(file.find(tensor.name) == &tensor);
      FUZZ_CHECK(std::ranges::all_of(tensor.shape, [](std::int64_t d) { return d >= 0; }));
      FUZZ_CHECK(tensor.nbytes == static_cast<std::size_t>(tensor.numel()) * dtype_size(tensor.dtype));
      by_offset.push_back(&tensor);
      total += tensor.nbytes;
      switch (tensor.dtype) {
        case DType::F64: case DType::F32: case DType::F16: case DType::BF16:
          FUZZ_CHECK(file.to_f32(tensor).size() == static_cast<std::size_t>(tensor.numel()));
          break;
        case DType::BOOL: break;
        default: FUZZ_CHECK(file.to_i64(tensor).size() == static_cast<std::size_t>(tensor.numel()));
      }
    }
    // The tensors tile the data buffer: contiguous by offset, and as long as the buffer together.
    std::ranges::sort(by_offset, {}, &TensorInfo::data);
    for (std::size_t i = 1; i < by_offset.size(); ++i)
      FUZZ_CHECK(by_offset[i]->data == by_offset[i - 1]->data + by_offset[i - 1]->nbytes);
    FUZZ_CHECK(total == bytes.size() - 8 - header_length);
  });
}
