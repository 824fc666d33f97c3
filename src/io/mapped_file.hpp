#pragma once
// A read-only memory mapping of a whole file. Model weights are mapped, not read, so that loading a
// 600 MB checkpoint touches only the pages the converter reads.
#include <cstddef>
#include <cstdint>
#include <filesystem>

namespace fmloc {

class MappedFile {
 public:
  MappedFile() = default;
  explicit MappedFile(const std::filesystem::path& path);  // throws fmloc::Error
  ~MappedFile();
  MappedFile(MappedFile&& other) noexcept;
  MappedFile& operator=(MappedFile&& other) noexcept;
  MappedFile(const MappedFile&) = delete;
  MappedFile& operator=(const MappedFile&) = delete;

  const std::uint8_t* data() const { return data_; }
  std::size_t size() const { return size_; }

 private:
  const std::uint8_t* data_ = nullptr;
  std::size_t size_ = 0;
};

}  // namespace fmloc
