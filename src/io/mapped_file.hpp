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
  // Drops the pages wholly inside [offset, offset + length) from the process's resident memory
  // once they are read: touched again, they come back from the page cache. A 600 MB checkpoint
  // converted tensor by tensor then never counts in full against the process.
  void release(std::size_t offset, std::size_t length) const;

 private:
  const std::uint8_t* data_ = nullptr;
  std::size_t size_ = 0;
};

}  // namespace fmloc
