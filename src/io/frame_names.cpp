#include "io/frame_names.hpp"

#include <fmt/format.h>

#include "fmloc/core.hpp"
#include "io/csv.hpp"

namespace fmloc {
namespace {

std::string_view file_name(std::string_view path) {
  const std::size_t slash = path.rfind('/');
  return slash == std::string_view::npos ? path : path.substr(slash + 1);
}

bool ends_with_components(std::string_view path, std::string_view name) {
  return path == name || (path.ends_with(name) && path[path.size() - name.size() - 1] == '/');
}

}  // namespace

FrameNames::FrameNames(std::vector<std::string> names, std::string what) : names_(std::move(names)), what_(std::move(what)) {
  for (std::size_t i = 0; i < names_.size(); ++i) by_file_name_[file_name(names_[i])].push_back(i);
}

std::optional<std::size_t> FrameNames::find(std::string_view path, std::string_view source) const {
  const auto it = by_file_name_.find(file_name(path));
  if (it == by_file_name_.end()) return std::nullopt;
  const std::vector<std::size_t>& candidates = it->second;
  std::optional<std::size_t> best;
  for (const std::size_t c : candidates)
    if (ends_with_components(path, names_[c]) && (!best || names_[c].size() > names_[*best].size())) best = c;
  if (best || candidates.size() == 1) return best ? best : candidates.front();
  std::string listed;
  for (const std::size_t c : candidates) listed += fmt::format("{}{}", listed.empty() ? "" : " and ", as_quoted(names_[c]));
  throw Error(fmt::format("{}: {} is ambiguous: by its file name it is any of the {} frames {}", source,
                          as_quoted(path), what_, listed));
}

}  // namespace fmloc
