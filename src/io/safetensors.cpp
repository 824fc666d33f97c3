#include "io/safetensors.hpp"

#include <algorithm>
#include <cstring>
#include <limits>
#include <nlohmann/json.hpp>

#if defined(__x86_64__)
#include <immintrin.h>
#endif

#include "fmloc/core.hpp"
#include "io/json.hpp"

namespace fmloc {
namespace {

struct DTypeEntry {
  DType dtype;
  std::string_view name;
  std::size_t size;
};
constexpr DTypeEntry kDTypes[] = {
    {DType::F64, "F64", 8}, {DType::F32, "F32", 4}, {DType::F16, "F16", 2},
    {DType::BF16, "BF16", 2}, {DType::I64, "I64", 8}, {DType::I32, "I32", 4},
    {DType::I16, "I16", 2}, {DType::I8, "I8", 1},   {DType::U8, "U8", 1},
    {DType::BOOL, "BOOL", 1},
};

const DTypeEntry& entry_of(DType dtype) {
  for (const auto& e : kDTypes)
    if (e.dtype == dtype) return e;
  throw Error("unknown dtype");
}

template <typename T>
T load_le(const std::uint8_t* p) {
  T v;
  std::memcpy(&v, p, sizeof v);  // x86-64 and aarch64 are little-endian, as the format
  return v;
}

// F16 to float32 with the F16C instructions where the CPU has them (exact, as the scalar
// conversion): loading a 300 MB F16 checkpoint converts 150 M values.
void f16_to_f32_span(const std::uint8_t* p, float* out, std::size_t n);

}  // namespace

std::string_view dtype_name(DType dtype) { return entry_of(dtype).name; }
std::size_t dtype_size(DType dtype) { return entry_of(dtype).size; }

float f16_to_f32(std::uint16_t h) {
  std::uint32_t sign = (h & 0x8000u) << 16, exp = (h >> 10) & 0x1f, mant = h & 0x3ffu, bits;
  if (exp == 0x1f) {
    bits = sign | 0x7f800000u | (mant << 13);
  } else if (exp != 0) {
    bits = sign | ((exp + 112) << 23) | (mant << 13);
  } else if (mant == 0) {
    bits = sign;
  } else {  // subnormal: normalise
    int e = -1;
    do {
      ++e;
      mant <<= 1;
    } while ((mant & 0x400u) == 0);
    bits = sign | (static_cast<std::uint32_t>(112 - e) << 23) | ((mant & 0x3ffu) << 13);
  }
  float f;
  std::memcpy(&f, &bits, sizeof f);
  return f;
}

float bf16_to_f32(std::uint16_t b) {
  std::uint32_t bits = static_cast<std::uint32_t>(b) << 16;
  float f;
  std::memcpy(&f, &bits, sizeof f);
  return f;
}

namespace {

void f16_to_f32_scalar(const std::uint8_t* p, float* out, std::size_t n) {
  for (std::size_t i = 0; i < n; ++i) out[i] = f16_to_f32(load_le<std::uint16_t>(p + 2 * i));
}

#if defined(__x86_64__)
__attribute__((target("avx,f16c"))) void f16_to_f32_f16c(const std::uint8_t* p, float* out, std::size_t n) {
  std::size_t i = 0;
  for (; i + 8 <= n; i += 8)
    _mm256_storeu_ps(out + i, _mm256_cvtph_ps(_mm_loadu_si128(reinterpret_cast<const __m128i*>(p + 2 * i))));
  f16_to_f32_scalar(p + 2 * i, out + i, n - i);
}
#endif

void f16_to_f32_span(const std::uint8_t* p, float* out, std::size_t n) {
#if defined(__x86_64__)
  // Every CPU with AVX2 has F16C, and "avx2" is a feature name both GCC and clang's builtin know.
  static const bool has_f16c = __builtin_cpu_supports("avx2");
  if (has_f16c) return f16_to_f32_f16c(p, out, n);
#endif
  f16_to_f32_scalar(p, out, n);
}

}  // namespace

std::int64_t TensorInfo::numel() const {
  std::int64_t n = 1;
  for (auto d : shape) n *= d;
  return n;
}

std::string shape_string(std::span<const std::int64_t> shape) {
  std::string s = "[";
  for (std::size_t i = 0; i < shape.size(); ++i) s += (i ? ", " : "") + std::to_string(shape[i]);
  return s + "]";
}

std::string TensorInfo::shape_string() const { return fmloc::shape_string(shape); }

SafetensorsFile::SafetensorsFile(const std::filesystem::path& path) : path_(path), file_(path) {
  const std::string where = path.string() + ": ";
  const std::size_t size = file_.size();
  if (size < 8) throw Error(where + "not a safetensors file: " + std::to_string(size) + " bytes");
  const std::uint64_t header_len = load_le<std::uint64_t>(file_.data());
  if (header_len > size - 8)
    throw Error(where + "header length " + std::to_string(header_len) + " is beyond the file (" +
                std::to_string(size) + " bytes)");
  const char* header = reinterpret_cast<const char*>(file_.data() + 8);
  const nlohmann::json json = parse_json({header, header_len}, path.string() + ": header");
  if (!json.is_object()) throw Error(where + "header is not a JSON object");

  const std::uint8_t* buffer = file_.data() + 8 + header_len;
  const std::size_t buffer_size = size - 8 - header_len;
  for (auto it = json.begin(); it != json.end(); ++it) {
    const std::string& name = it.key();
    const auto& value = it.value();
    if (name == "__metadata__") {
      if (!value.is_object()) throw Error(where + "__metadata__ is not an object");
      for (auto m = value.begin(); m != value.end(); ++m) {
        if (!m.value().is_string())
          throw Error(where + "__metadata__ value of '" + m.key() + "' is not a string");
        metadata_[m.key()] = m.value().get<std::string>();
      }
      continue;
    }
    const std::string what = where + "tensor '" + name + "': ";
    if (!value.is_object() || !value.contains("dtype") || !value.contains("shape") ||
        !value.contains("data_offsets"))
      throw Error(what + "entry needs dtype, shape and data_offsets");
    const auto& jd = value["dtype"];
    const auto* known = jd.is_string() ? std::find_if(std::begin(kDTypes), std::end(kDTypes),
                                                      [&](const DTypeEntry& e) {
                                                        return e.name == jd.get<std::string>();
                                                      })
                                       : std::end(kDTypes);
    if (known == std::end(kDTypes)) throw Error(what + "unsupported dtype " + json_summary(jd));
    TensorInfo t{name, known->dtype, {}, nullptr, 0};
    const auto& js = value["shape"];
    if (!js.is_array()) throw Error(what + "shape is not an array");
    std::uint64_t numel = 1;
    for (const auto& d : js) {
      if (!d.is_number_unsigned()) throw Error(what + "shape is not a list of sizes");
      const auto dim = d.get<std::uint64_t>();
      if (dim != 0 && numel > std::numeric_limits<std::uint64_t>::max() / 16 / dim)
        throw Error(what + "shape is too large");
      numel *= dim;
      t.shape.push_back(static_cast<std::int64_t>(dim));
    }
    const auto& jo = value["data_offsets"];
    if (!jo.is_array() || jo.size() != 2 || !jo[0].is_number_unsigned() || !jo[1].is_number_unsigned())
      throw Error(what + "data_offsets is not a pair of offsets");
    const auto begin = jo[0].get<std::uint64_t>(), end = jo[1].get<std::uint64_t>();
    if (begin > end || end > buffer_size)
      throw Error(what + "data_offsets [" + std::to_string(begin) + ", " + std::to_string(end) +
                  "] out of range: the data buffer has " + std::to_string(buffer_size) + " bytes");
    if (end - begin != numel * known->size)
      throw Error(what + "holds " + std::to_string(end - begin) + " bytes, but " +
                  std::string(known->name) + " " + t.shape_string() + " needs " +
                  std::to_string(numel * known->size));
    t.data = buffer + begin;
    t.nbytes = end - begin;
    tensors_.push_back(std::move(t));
  }

  // Tensors must tile the buffer exactly: no overlap, no hole, nothing after the last one.
  std::vector<const TensorInfo*> by_offset;
  for (const auto& t : tensors_) by_offset.push_back(&t);
  std::stable_sort(by_offset.begin(), by_offset.end(),
                   [](auto* a, auto* b) { return a->data < b->data; });
  std::size_t expected = 0;
  const TensorInfo* previous = nullptr;
  for (const auto* t : by_offset) {
    const std::size_t begin = static_cast<std::size_t>(t->data - buffer);
    if (begin < expected)
      throw Error(where + "tensors '" + previous->name + "' and '" + t->name + "' overlap");
    if (begin > expected)
      throw Error(where + "unused bytes " + std::to_string(expected) + ".." + std::to_string(begin) +
                  " before tensor '" + t->name + "'");
    expected = begin + t->nbytes;
    previous = t;
  }
  if (expected != buffer_size)
    throw Error(where + std::to_string(buffer_size - expected) +
                " trailing bytes after the last tensor (file truncated or corrupt?)");
}

const TensorInfo* SafetensorsFile::find(std::string_view name) const {
  for (const auto& t : tensors_)
    if (t.name == name) return &t;
  return nullptr;
}

const TensorInfo& SafetensorsFile::at(std::string_view name) const {
  if (const auto* t = find(name)) return *t;
  throw Error(path_.string() + ": tensor '" + std::string(name) + "' is missing");
}

std::vector<float> SafetensorsFile::to_f32(const TensorInfo& t) const {
  std::vector<float> out(static_cast<std::size_t>(t.numel()));
  to_f32(t, out);
  return out;
}

void SafetensorsFile::to_f32(const TensorInfo& t, std::span<float> out) const {
  if (out.size() != static_cast<std::size_t>(t.numel()))
    throw Error(path_.string() + ": tensor '" + t.name + "' has " + std::to_string(t.numel()) + " values, not " +
                std::to_string(out.size()));
  const std::uint8_t* p = t.data;
  switch (t.dtype) {
    case DType::F32:
      std::memcpy(out.data(), p, t.nbytes);
      break;
    case DType::F16:
      f16_to_f32_span(p, out.data(), out.size());
      break;
    case DType::BF16:
      for (std::size_t i = 0; i < out.size(); ++i) out[i] = bf16_to_f32(load_le<std::uint16_t>(p + 2 * i));
      break;
    case DType::F64:
      for (std::size_t i = 0; i < out.size(); ++i) out[i] = static_cast<float>(load_le<double>(p + 8 * i));
      break;
    default:
      throw Error(path_.string() + ": tensor '" + t.name + "' is " + std::string(dtype_name(t.dtype)) +
                  ", expected a floating-point dtype (F32, F16 or BF16)");
  }
}

void SafetensorsFile::release(const TensorInfo& t) const {
  file_.release(static_cast<std::size_t>(t.data - file_.data()), t.nbytes);
}

std::vector<std::int64_t> SafetensorsFile::to_i64(const TensorInfo& t) const {
  std::vector<std::int64_t> out(static_cast<std::size_t>(t.numel()));
  const std::uint8_t* p = t.data;
  for (std::size_t i = 0; i < out.size(); ++i) {
    switch (t.dtype) {
      case DType::I64: out[i] = load_le<std::int64_t>(p + 8 * i); break;
      case DType::I32: out[i] = load_le<std::int32_t>(p + 4 * i); break;
      case DType::I16: out[i] = load_le<std::int16_t>(p + 2 * i); break;
      case DType::I8: out[i] = static_cast<std::int8_t>(p[i]); break;
      case DType::U8: out[i] = p[i]; break;
      default:
        throw Error(path_.string() + ": tensor '" + t.name + "' is " +
                    std::string(dtype_name(t.dtype)) + ", expected an integer dtype");
    }
  }
  return out;
}

void SafetensorsWriter::add(std::string name, DType dtype, std::vector<std::int64_t> shape,
                            std::span<const std::uint8_t> bytes) {
  std::size_t numel = 1;
  for (auto d : shape) numel *= static_cast<std::size_t>(d);
  if (numel * dtype_size(dtype) != bytes.size())
    throw Error("safetensors writer: tensor '" + name + "' has " + std::to_string(bytes.size()) +
                " bytes for its shape");
  entries_.push_back({std::move(name), dtype, std::move(shape), data_.size(), bytes.size()});
  data_.append(reinterpret_cast<const char*>(bytes.data()), bytes.size());
}

void SafetensorsWriter::add_f32(std::string name, std::vector<std::int64_t> shape,
                                std::span<const float> values) {
  add(std::move(name), DType::F32, std::move(shape),
      std::span<const std::uint8_t>(reinterpret_cast<const std::uint8_t*>(values.data()), values.size_bytes()));
}

void SafetensorsWriter::add_i32(std::string name, std::vector<std::int64_t> shape,
                                std::span<const std::int32_t> values) {
  add(std::move(name), DType::I32, std::move(shape),
      std::span<const std::uint8_t>(reinterpret_cast<const std::uint8_t*>(values.data()), values.size_bytes()));
}

void SafetensorsWriter::set_metadata(std::string key, std::string value) {
  metadata_[std::move(key)] = std::move(value);
}

std::string SafetensorsWriter::header() const {
  nlohmann::ordered_json json = nlohmann::ordered_json::object();
  if (!metadata_.empty()) json["__metadata__"] = metadata_;
  for (const auto& e : entries_)
    json[e.name] = {{"dtype", dtype_name(e.dtype)}, {"shape", e.shape}, {"data_offsets", {e.offset, e.offset + e.nbytes}}};
  std::string text = json.dump();
  text.append((8 - text.size() % 8) % 8, ' ');
  std::string out(8, '\0');
  const std::uint64_t len = text.size();
  std::memcpy(out.data(), &len, 8);
  return out + text;
}

std::string SafetensorsWriter::serialize() const { return header() + data_; }

void SafetensorsWriter::write(const std::filesystem::path& path) const { write_file_atomic(path, {header(), data_}); }

}  // namespace fmloc
