#pragma once
// Which frame a path in another tool's file names. Tools write paths as they found the images
// (absolute, or relative to their own root), fmloc names frames relative to the sequence folder:
// a path names the frame whose name is its last components, else the frame whose file name is its
// file name.
#include <cstddef>
#include <optional>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

namespace fmloc {

class FrameNames {
 public:
  // The frames' names (unique, '/'-separated relative paths); `what` names them in messages
  // ("query", "reference").
  FrameNames(std::vector<std::string> names, std::string what);

  // The index of the frame `path` names: the longest name that its last components equal, else
  // the one name with its file name; nullopt when none. Throws fmloc::Error starting with `source`
  // and listing the frames when the file name is that of several and no name is a suffix.
  std::optional<std::size_t> find(std::string_view path, std::string_view source) const;

  const std::string& name(std::size_t index) const { return names_[index]; }

 private:
  std::vector<std::string> names_;
  std::string what_;
  std::unordered_map<std::string_view, std::vector<std::size_t>> by_file_name_;
};

}  // namespace fmloc
