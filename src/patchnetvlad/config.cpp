// The official .ini files (patchnetvlad/configs/*.ini) as feature_extract.py and feature_match.py
// read them: configparser (io/ini.hpp), then int() and float() of the values and of their
// comma-separated pieces.
#include <fmt/format.h>

#include <algorithm>
#include <charconv>
#include <cmath>

#include "fmloc/core.hpp"
#include "fmloc/patchnetvlad.hpp"
#include "io/ini.hpp"
#include "io/names.hpp"
#include "io/text.hpp"

namespace fmloc {
namespace {

std::string_view matcher_name(PatchMatcher matcher) {
  return matcher == PatchMatcher::ransac ? "RANSAC" : "spatialApproximator";
}

std::string_view trim(std::string_view s) { return trimmed(s, " \t"); }

// The comma-separated pieces of a value, each as Python's int() or float() takes it (surrounding
// blanks allowed, a + sign too).
template <typename T>
std::vector<T> numbers(std::string_view value, std::string_view what) {
  std::vector<T> out;
  for (std::size_t begin = 0;;) {
    const std::size_t comma = value.find(',', begin);
    std::string_view piece = trim(value.substr(begin, comma == std::string_view::npos ? value.npos : comma - begin));
    if (piece.starts_with('+')) piece.remove_prefix(1);
    T number{};
    const auto [end, ec] = std::from_chars(piece.data(), piece.data() + piece.size(), number);
    if (piece.empty() || ec != std::errc{} || end != piece.data() + piece.size() ||
        (std::is_floating_point_v<T> && !std::isfinite(static_cast<double>(number))))
      throw Error(fmt::format("{} = '{}': '{}' is not {}", what, printable(value), printable(piece),
                              std::is_integral_v<T> ? "an integer" : "a finite number"));
    out.push_back(number);
    if (comma == std::string_view::npos) return out;
    begin = comma + 1;
  }
}

// One section's values as the official code asks for them; an absent key is an error naming it.
struct Section {
  const IniFile& ini;
  std::string name;

  bool present() const { return ini.has_section(name); }
  std::string text(std::string_view key) const {
    const auto value = ini.get(name, key);
    if (!value) throw Error(fmt::format("{}: [{}] has no key '{}'", ini.source(), name, key));
    return *value;
  }
  std::string where(std::string_view key) const { return fmt::format("{}: [{}] {}", ini.source(), name, key); }
  template <typename T>
  std::vector<T> list(std::string_view key) const {
    return numbers<T>(text(key), where(key));
  }
  int integer(std::string_view key) const {
    const auto values = list<int>(key);
    if (values.size() != 1) throw Error(fmt::format("{} = '{}' is not one integer", where(key), printable(text(key))));
    return values[0];
  }
};

}  // namespace

int PatchNetVladConfig::candidates() const { return recall_ns.empty() ? 0 : *std::ranges::max_element(recall_ns); }

void PatchNetVladConfig::check() const {
  const auto fail = [](const std::string& problem) { throw Error("PatchNetVladConfig::" + problem); };
  constexpr int kMaxSize = 16384;  // pixels: far beyond any official size, and no product overflows
  for (const auto& [field, size] : {std::pair{"resize_width", resize_width}, {"resize_height", resize_height},
                                    {"match_resize_width", match_resize_width}, {"match_resize_height", match_resize_height}})
    if (size < 0 || size > kMaxSize) fail(fmt::format("{} is {}, not 0 to {}", field, size, kMaxSize));
  if ((resize_width == 0) != (resize_height == 0))
    fail(fmt::format("resize_width and resize_height are {} and {}: both 0 keep the images' sizes, or neither",
                     resize_width, resize_height));
  if (pooling != "patchnetvlad" && pooling != "netvlad")
    fail(fmt::format("pooling is '{}', not patchnetvlad or netvlad", printable(pooling)));
  if (num_pcs < 1 || num_pcs > 65536)
    fail(fmt::format("num_pcs is {}, not 1 to 65536 (the official feature_extract.py needs the WPCA layer)", num_pcs));
  if (recall_ns.empty() || std::ranges::any_of(recall_ns, [](int n) { return n < 1 || n > 100000; }))
    fail("recall_ns must be numbers of candidates from 1 to 100000");
  if (pooling != "patchnetvlad") return;
  if (resize_width != 0 && (match_resize_width != resize_width || match_resize_height != resize_height))
    fail(fmt::format("match_resize_width/height {}x{} differ from resize_width/height {}x{}: the keypoints would not "
                     "be the features' ([feature_match] and [feature_extract] imageresizew/h must agree)",
                     match_resize_width, match_resize_height, resize_width, resize_height));
  if (patch_sizes.empty()) fail("patch_sizes is empty");
  if (strides.size() != patch_sizes.size() || patch_weights.size() != patch_sizes.size())
    fail(fmt::format("patch_sizes, strides and patch_weights have {}, {} and {} values: one each per patch size",
                     patch_sizes.size(), strides.size(), patch_weights.size()));
  // The keypoint grid: int(H / 16) by int(W / 16) conv5_3 cells, as local_matcher.py computes it.
  const int grid_h = match_resize_height / 16, grid_w = match_resize_width / 16;
  for (std::size_t i = 0; i < patch_sizes.size(); ++i) {
    if (patch_sizes[i] < 1 || patch_sizes[i] > std::min(grid_h, grid_w))
      fail(fmt::format("patch_sizes has {}, not 1 to {} (the {}x{} cells of a {}x{} image)", patch_sizes[i],
                       std::min(grid_h, grid_w), grid_w, grid_h, match_resize_width, match_resize_height));
    if (strides[i] < 1 || strides[i] > patch_sizes[i])
      fail(fmt::format("strides has {} for patch size {}: 1 to the patch size", strides[i], patch_sizes[i]));
  }
}

PatchNetVladConfig patchnetvlad_preset(std::string_view name) {
  PatchNetVladConfig config;  // performance.ini
  if (name == "performance") return config;
  if (name != "speed" && name != "storage")
    throw Error(fmt::format("'{}' is not a Patch-NetVLAD preset (performance, speed or storage)", printable(name)));
  config.matcher = PatchMatcher::spatial_approximator;
  config.patch_weights = {1};
  config.patch_sizes = {5};
  config.strides = {1};
  config.num_pcs = name == "speed" ? 512 : 128;
  return config;
}

PatchNetVladConfig read_patchnetvlad_config(const std::filesystem::path& file) {
  const IniFile ini = IniFile::read(file);
  const Section extract{ini, "feature_extract"}, match{ini, "feature_match"}, global{ini, "global_params"};
  PatchNetVladConfig config;
  config.resize_width = extract.integer("imageresizew");
  config.resize_height = extract.integer("imageresizeh");
  config.pooling = ascii_lower(global.text("pooling"));
  config.num_pcs = global.integer("num_pcs");
  const bool patches = config.pooling == "patchnetvlad";
  // NetVLAD alone (netvlad_extract.ini) needs neither the patches nor [feature_match].
  if (patches || ini.get(global.name, "patch_sizes")) {
    config.patch_sizes = global.list<int>("patch_sizes");
    config.strides = global.list<int>("strides");
  }
  if (patches || match.present()) {
    config.match_resize_width = match.integer("imageresizew");
    config.match_resize_height = match.integer("imageresizeh");
    try {
      config.matcher = parse_name(match.text("matcher"), {PatchMatcher::ransac, PatchMatcher::spatial_approximator},
                                  matcher_name, "Patch-NetVLAD matcher");
    } catch (const Error& e) {
      throw Error(match.where("matcher") + ": " + e.what());
    }
    config.patch_weights = match.list<double>("patchweights2use");
    config.recall_ns = match.list<int>("n_values_all");
  } else {
    config.match_resize_width = config.resize_width;
    config.match_resize_height = config.resize_height;
  }
  try {
    config.check();
  } catch (const Error& e) {
    throw Error(file.string() + ": " + e.what());
  }
  return config;
}

PatchNetVladConfig patchnetvlad_config(const std::string& preset_or_file) {
  if (preset_or_file == "performance" || preset_or_file == "speed" || preset_or_file == "storage")
    return patchnetvlad_preset(preset_or_file);
  std::error_code ec;
  if (!std::filesystem::exists(preset_or_file, ec))
    throw Error(fmt::format("--patchnetvlad-config '{}' is neither a preset (performance, speed or storage) nor an "
                            ".ini file", printable(preset_or_file)));
  return read_patchnetvlad_config(preset_or_file);
}

}  // namespace fmloc
