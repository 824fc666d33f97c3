#include "io/data_files.hpp"

#include <dlfcn.h>

#include <cstdlib>
#include <vector>

#include "fmloc/core.hpp"

namespace fmloc {

std::filesystem::path find_data_file(const std::string& name) {
  std::vector<std::filesystem::path> dirs;
  if (const char* env = std::getenv("FMLOC_DATA_DIR")) dirs.emplace_back(env);
  std::error_code ec;
  const auto exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (!ec) dirs.push_back(exe.parent_path().parent_path() / "share" / "fmloc");
  // The Python package carries its data beside the extension module fmloc is linked into.
  if (Dl_info library{}; ::dladdr(reinterpret_cast<void*>(&find_data_file), &library) && library.dli_fname)
    dirs.push_back(std::filesystem::path(library.dli_fname).parent_path() / "data");
  dirs.emplace_back(FMLOC_INSTALLED_DATA_DIR);
  dirs.emplace_back(FMLOC_DATA_DIR);
  for (const auto& dir : dirs)
    if (std::filesystem::exists(dir / name)) return dir / name;
  std::string searched;
  for (const auto& dir : dirs) searched += (searched.empty() ? "" : ", ") + dir.string();
  throw Error(name + ": data file not found (searched " + searched + "; set FMLOC_DATA_DIR)");
}

}  // namespace fmloc
