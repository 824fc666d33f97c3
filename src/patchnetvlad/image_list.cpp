// --images DIR_OR_LIST as the official code takes images: a folder as gen_image_file_list.py lists
// it, a list file as PlaceDataset.parse_text_file reads it.
#include <fmt/format.h>

#include <algorithm>
#include <map>

#include "fmloc/core.hpp"
#include "fmloc/patchnetvlad.hpp"
#include "io/ini.hpp"

namespace fmloc {
namespace {

// gen_image_file_list.py's IMG_EXTENSIONS, compared with the lower-cased name.
constexpr std::string_view kExtensions[] = {".jpg", ".jpeg", ".png", ".ppm", ".bmp", ".pgm", ".tif"};

bool is_digit(char c) { return c >= '0' && c <= '9'; }

// natsort's natsorted (its default, ns.INT): names split into text and unsigned integers, the text
// compared by code point, the numbers by value. Names natsort ties ("a01", "a1") fall back to plain
// order, where glob's order (the folder's) would decide.
bool natural_less(std::string_view a, std::string_view b) {
  std::size_t i = 0, j = 0;
  while (i < a.size() && j < b.size()) {
    if (is_digit(a[i]) && is_digit(b[j])) {
      const std::size_t a_end = std::find_if_not(a.begin() + i, a.end(), is_digit) - a.begin();
      const std::size_t b_end = std::find_if_not(b.begin() + j, b.end(), is_digit) - b.begin();
      std::string_view x = a.substr(i, a_end - i), y = b.substr(j, b_end - j);
      x.remove_prefix(std::min(x.find_first_not_of('0'), x.size()));
      y.remove_prefix(std::min(y.find_first_not_of('0'), y.size()));
      if (x.size() != y.size()) return x.size() < y.size();
      if (x != y) return x < y;
      i = a_end;
      j = b_end;
    } else if (is_digit(a[i]) != is_digit(b[j])) {
      return is_digit(a[i]);  // natsort: a number sorts before text at the same place
    } else {
      if (a[i] != b[j]) return static_cast<unsigned char>(a[i]) < static_cast<unsigned char>(b[j]);
      ++i;
      ++j;
    }
  }
  if ((i == a.size()) != (j == b.size())) return i == a.size();
  return a < b;
}

std::vector<std::filesystem::path> folder_images(const std::filesystem::path& folder) {
  std::vector<std::filesystem::path> images;
  std::error_code ec;
  for (const auto& entry : std::filesystem::directory_iterator(folder, ec)) {
    // glob('DIR/*.*'): a dot in the name, and no hidden files.
    const std::string name = entry.path().filename().string();
    if (name.starts_with('.') || name.find('.') == std::string::npos) continue;
    const std::string lower = ascii_lower(name);
    if (std::ranges::none_of(kExtensions, [&](std::string_view ext) { return lower.ends_with(ext); })) continue;
    std::error_code file_ec;
    if (entry.is_regular_file(file_ec)) images.push_back(entry.path());
  }
  if (ec) throw Error(fmt::format("{}: cannot list the folder: {}", folder.string(), ec.message()));
  std::ranges::sort(images, [](const auto& a, const auto& b) { return natural_less(a.string(), b.string()); });
  return images;
}

// Lines as Python's str.splitlines() gives them for \n, \r\n and \r, each a path as it stands:
// parse_text_file strips nothing. A blank line would be the folder itself, so it is an error.
std::vector<std::filesystem::path> listed_images(const std::filesystem::path& list) {
  const std::string text = read_file(list);
  std::vector<std::filesystem::path> images;
  for (std::size_t begin = 0, number = 1; begin < text.size(); ++number) {
    std::size_t end = text.find_first_of("\r\n", begin);
    if (end == std::string::npos) end = text.size();
    if (end == begin) throw Error(fmt::format("{}: line {} is empty, not the path of an image", list.string(), number));
    images.emplace_back(text.substr(begin, end - begin));
    begin = end + (text.compare(end, 2, "\r\n") == 0 ? 2 : 1);
  }
  if (images.empty()) throw Error(list.string() + ": lists no image");
  return images;
}

}  // namespace

std::vector<std::filesystem::path> patchnetvlad_image_list(const std::filesystem::path& folder_or_list) {
  std::error_code ec;
  const bool folder = std::filesystem::is_directory(folder_or_list, ec);
  std::vector<std::filesystem::path> images = folder ? folder_images(folder_or_list) : listed_images(folder_or_list);
  if (images.empty())
    throw Error(fmt::format("{}: no image files ({}) in the folder", folder_or_list.string(),
                            ".jpg, .jpeg, .png, .ppm, .bmp, .pgm, .tif"));
  // feature_extract.py names patch files after os.path.splitext(os.path.basename(path))[0].
  std::map<std::string, const std::filesystem::path*> stems;
  for (const auto& image : images) {
    const auto [it, fresh] = stems.try_emplace(image.filename().stem().string(), &image);
    if (!fresh)
      throw Error(fmt::format("{}: {} and {} have the same name '{}', and their patch feature files would too",
                              folder_or_list.string(), printable(it->second->string()), printable(image.string()),
                              printable(it->first)));
  }
  return images;
}

}  // namespace fmloc
