#pragma once
// fmloc report's page: one self-contained HTML file (inline CSS, images as data: URIs, no script,
// nothing loaded from anywhere else) with the per-room table of the evaluation, a plot of the
// reference and query poses in the floor plane with each query joined to its match, and a gallery
// of the queries beside their matched references, worst first, like the paper's Fig. 4.
#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "fmloc/export.hpp"
#include "fmloc/results.hpp"
#include "fmloc/sequence.hpp"

namespace fmloc {

class Map;

inline constexpr int kThumbnailHeight = 160;  // pixels

// The plane the poses are projected onto, named by its axes: the first points right, the second up.
enum class PlotPlane { XY, XZ, YZ };
// "xy", "xz", "yz"; parse_plot_plane throws fmloc::Error for any other name.
FMLOC_API std::string_view plot_plane_name(PlotPlane plane);
FMLOC_API PlotPlane parse_plot_plane(std::string_view name);

struct FMLOC_API ReportOptions {
  PlotPlane plane = PlotPlane::XY;
  std::optional<int> gallery_size;  // the worst N queries; all when absent
  int thumbnail_height = kThumbnailHeight;
  // The folders whose images the page may embed, besides the query sequence's: the map stores the
  // paths its reference images had, and a map from someone else may point anywhere. Pass the
  // reference sequence's folder to show the matched references; other images are shown as boxes.
  std::vector<std::filesystem::path> image_folders;
  // Called after each thumbnail is made: done, total, seconds since the first began.
  std::function<void(int, int, double)> on_thumbnail;
};

struct FMLOC_API HtmlReport {
  std::string html;
  int queries = 0, refused = 0;
  int gallery_entries = 0;
  int thumbnails = 0;      // images decoded and embedded (each image once, however often shown)
  int missing_images = 0;  // images not on disk or outside the folders given, shown as a box with the name
};

// The page for the results of `queries` against `map`. Throws fmloc::Error naming results_source
// for results that do not fit the map or the queries (see evaluate), and naming the image for one
// that exists but cannot be decoded.
FMLOC_API HtmlReport html_report(const Map& map, std::span<const ResultRow> results, const Sequence& queries,
                       const std::string& results_source, const ReportOptions& options = {});

// The rule for the images a page may show (report's, and fmloc serve's thumbnails): the file, its
// symlinks resolved, lies inside one of the folders. A folder that is empty (""), missing or not a
// folder holds nothing.
FMLOC_API bool image_inside(const std::filesystem::path& file, std::span<const std::filesystem::path> folders);

// A thumbnail as the page embeds it: the image (JPEG or PNG bytes) in RGB, `height` pixels high
// with its aspect kept, as a baseline JPEG. Throws fmloc::Error starting with `name` for bytes
// that do not decode or have more than max_pixels.
FMLOC_API std::string thumbnail_jpeg(std::span<const std::uint8_t> encoded, const std::string& name,
                                     int height = kThumbnailHeight, std::uint64_t max_pixels = 89478485);

}  // namespace fmloc
