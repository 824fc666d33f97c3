#include "fmloc/sequence.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <map>
#include <set>
#include <system_error>

#include "fmloc/core.hpp"
#include "io/csv.hpp"
#include "io/log.hpp"

namespace fmloc {

namespace fs = std::filesystem;

bool Sequence::has_poses() const {
  return !frames.empty() && std::ranges::all_of(frames, [](const Frame& f) { return f.pose.has_value(); });
}

bool Sequence::has_rooms() const {
  return std::ranges::any_of(frames, [](const Frame& f) { return f.room.has_value(); });
}

const Frame* Sequence::find(std::string_view name) const {
  const auto it = std::ranges::find(frames, name, &Frame::name);
  return it == frames.end() ? nullptr : &*it;
}

double translation_distance(const Pose& a, const Pose& b) {
  return std::hypot(a.t[0] - b.t[0], a.t[1] - b.t[1], a.t[2] - b.t[2]);
}

namespace {

constexpr std::string_view kPosesFile = "poses.csv";
constexpr std::string_view kTumImagesFile = "rgb.txt";
constexpr std::string_view kTumPosesFile = "groundtruth.txt";
constexpr std::array<std::string_view, 7> kPoseColumns = {"tx", "ty", "tz", "qx", "qy", "qz", "qw"};
constexpr double kMaxQuaternionNormError = 1e-3;
// Quaternions this close to unit are kept as written: dividing by a norm that is 1 up to rounding
// would change their last bits, and then writing and reading back would not give the same numbers.
constexpr double kUnitNormTolerance = 1e-12;
constexpr std::int64_t kTumMaxGapNs = 20'000'000;

// tx ty tz qx qy qz qw; the quaternion must be unit up to kMaxQuaternionNormError and is made unit.
Pose make_pose(const std::array<double, 7>& v, const Location& where) {
  Pose pose{{v[0], v[1], v[2]}, {v[3], v[4], v[5], v[6]}};
  const double norm = std::sqrt(v[3] * v[3] + v[4] * v[4] + v[5] * v[5] + v[6] * v[6]);
  if (!(std::abs(norm - 1) <= kMaxQuaternionNormError))
    where.fail(
        fmt::format("quaternion (qx, qy, qz, qw) = ({}, {}, {}, {}) has norm {}, not 1", v[3], v[4], v[5], v[6], norm));
  if (std::abs(norm - 1) > kUnitNormTolerance)
    for (double& c : pose.q) c /= norm;
  return pose;
}

// TUM timestamps are decimal seconds; they are kept as integer nanoseconds so that the 20 ms limit
// and ties between two poses are decided exactly. Digits past nanoseconds are ignored.
std::int64_t parse_timestamp(std::string_view text, const Location& where) {
  constexpr std::int64_t kMaxSeconds = 9'000'000'000;  // keeps nanoseconds within int64
  const auto is_digits = [](std::string_view s) {
    return std::ranges::all_of(s, [](char c) { return c >= '0' && c <= '9'; });
  };
  const std::size_t dot = text.find('.');
  const std::string_view whole = text.substr(0, dot);
  const std::string_view fraction = dot == std::string_view::npos ? "" : text.substr(dot + 1);
  std::int64_t seconds = 0;
  if (whole.empty() || !is_digits(whole) || !is_digits(fraction) ||
      std::from_chars(whole.data(), whole.data() + whole.size(), seconds).ec != std::errc() || seconds > kMaxSeconds)
    where.fail("timestamp " + as_quoted(text) + " is not a time in seconds");
  std::int64_t nanoseconds = 0;
  for (std::size_t k = 0; k < 9; ++k) nanoseconds = nanoseconds * 10 + (k < fraction.size() ? fraction[k] - '0' : 0);
  return seconds * 1'000'000'000 + nanoseconds;
}

// Collects the frames of a listing, checking that each image is listed once and, unless told not
// to, exists.
class FrameList {
 public:
  FrameList(const fs::path& dir, bool require_image_files) : dir_(dir), require_image_files_(require_image_files) {}

  void add(const Location& where, const std::string& name, std::optional<Pose> pose, std::optional<std::string> room,
           std::optional<std::int64_t> time_ns = std::nullopt) {
    if (name.empty()) where.fail("empty image name");
    const fs::path relative(name);
    if (relative.is_absolute()) where.fail("image " + as_quoted(name) + " is not a path relative to the folder");
    // A listing from someone else must not reach files outside its folder.
    for (const fs::path& part : relative)
      if (part == "..") where.fail("image " + as_quoted(name) + " climbs out of the folder (\"..\")");
    // "a.jpg" and "./a.jpg" are the same image.
    const auto [first, fresh] = first_line_.try_emplace(relative.lexically_normal().string(), where.line);
    if (!fresh) where.fail(fmt::format("image {} is listed twice (first on line {})", as_quoted(name), first->second));
    Frame frame{name, dir_ / relative, std::move(pose), std::move(room), time_ns};
    std::error_code ec;
    if (require_image_files_ && !fs::is_regular_file(frame.image, ec)) where.fail("image " + as_quoted(name) + " does not exist");
    frames_.push_back(std::move(frame));
  }

  std::vector<Frame> take() { return std::move(frames_); }

 private:
  const fs::path& dir_;
  bool require_image_files_;
  std::map<std::string, int> first_line_;  // normalised name -> line
  std::vector<Frame> frames_;
};

// Where each column of poses.csv is.
struct CsvColumns {
  std::size_t count;
  std::size_t image;
  std::optional<std::array<std::size_t, 7>> pose;  // in the order of kPoseColumns
  std::optional<std::size_t> room;
};

CsvColumns parse_header(const Record& header, const fs::path& file) {
  const Location where{file, header.line};
  std::map<std::string_view, std::size_t> index;
  std::vector<std::string> unknown;
  for (std::size_t c = 0; c < header.fields.size(); ++c) {
    const std::string& name = header.fields[c];
    if (name != "image" && name != "room" && std::ranges::find(kPoseColumns, name) == kPoseColumns.end())
      unknown.push_back(as_quoted(name));
    else if (!index.emplace(name, c).second)
      where.fail("header names column " + name + " twice");
  }
  if (!unknown.empty())
    where.fail(fmt::format("header has unknown columns {} (known: image, tx, ty, tz, qx, qy, qz, qw, room)",
                           fmt::join(unknown, ", ")));
  if (!index.contains("image")) where.fail("header has no image column");
  CsvColumns columns{header.fields.size(), index.at("image"), std::nullopt, std::nullopt};
  std::array<std::size_t, 7> pose{};
  std::vector<std::string_view> missing;
  for (std::size_t k = 0; k < kPoseColumns.size(); ++k) {
    const auto it = index.find(kPoseColumns[k]);
    if (it == index.end())
      missing.push_back(kPoseColumns[k]);
    else
      pose[k] = it->second;
  }
  if (missing.empty())
    columns.pose = pose;
  else if (missing.size() < kPoseColumns.size())
    where.fail(fmt::format("header lacks the pose columns {} (tx, ty, tz, qx, qy, qz, qw go together)",
                           fmt::join(missing, ", ")));
  if (index.contains("room")) columns.room = index.at("room");
  return columns;
}

std::vector<Frame> read_poses_csv(const fs::path& dir, const SequenceOptions& options) {
  const fs::path file = dir / kPosesFile;
  const std::vector<Record> records = parse_csv(read_file(file), file);
  if (records.empty()) throw Error(file.string() + ": empty (expected the header image,tx,ty,tz,qx,qy,qz,qw)");
  const CsvColumns columns = parse_header(records.front(), file);
  if (records.size() == 1) throw Error(file.string() + ": lists no images");
  FrameList frames(dir, options.require_image_files);
  for (const Record& record : std::span(records).subspan(1)) {
    const Location where{file, record.line};
    if (record.fields.size() != columns.count)
      where.fail(fmt::format("{} fields, the header has {}", record.fields.size(), columns.count));
    std::optional<Pose> pose;
    if (columns.pose) {
      std::array<double, 7> values;
      for (std::size_t k = 0; k < values.size(); ++k)
        values[k] = parse_number(record.fields[(*columns.pose)[k]], kPoseColumns[k], where);
      pose = make_pose(values, where);
    }
    std::optional<std::string> room;
    if (columns.room && !record.fields[*columns.room].empty()) room = record.fields[*columns.room];
    frames.add(where, record.fields[columns.image], pose, std::move(room));
  }
  return frames.take();
}

struct StampedPose {
  std::int64_t time_ns;
  Pose pose;
};

// The poses of groundtruth.txt, sorted by time.
std::vector<StampedPose> read_tum_poses(const fs::path& file) {
  std::vector<StampedPose> poses;
  for (const Record& record : parse_words(read_file(file))) {
    const Location where{file, record.line};
    if (record.fields.size() != 8)
      where.fail(fmt::format("{} fields, expected 8 (timestamp tx ty tz qx qy qz qw)", record.fields.size()));
    std::array<double, 7> values;
    for (std::size_t k = 0; k < values.size(); ++k)
      values[k] = parse_number(record.fields[k + 1], kPoseColumns[k], where);
    poses.push_back({parse_timestamp(record.fields[0], where), make_pose(values, where)});
  }
  if (poses.empty()) throw Error(file.string() + ": lists no poses");
  std::ranges::stable_sort(poses, {}, &StampedPose::time_ns);
  return poses;
}

struct NearestPose {
  const Pose& pose;
  std::int64_t gap_ns;
};

// The pose nearest in time; of two equally near, the earlier.
NearestPose nearest_pose(const std::vector<StampedPose>& poses, std::int64_t time_ns) {
  const auto after = std::ranges::lower_bound(poses, time_ns, {}, &StampedPose::time_ns);
  if (after != poses.begin()) {
    const auto before = std::prev(after);
    if (after == poses.end() || time_ns - before->time_ns <= after->time_ns - time_ns)
      return {before->pose, time_ns - before->time_ns};
  }
  return {after->pose, after->time_ns - time_ns};
}

// The first few names, quoted, and how many more there are: a long list stays one line.
std::string first_names(std::span<const std::string> names) {
  constexpr std::size_t kShown = 5;
  std::vector<std::string> shown;
  for (const std::string& name : names.first(std::min(names.size(), kShown))) shown.push_back(as_quoted(name));
  std::string text = fmt::format("{}", fmt::join(shown, ", "));
  if (names.size() > kShown) text += fmt::format(" and {} more", names.size() - kShown);
  return text;
}

std::vector<Frame> read_tum(const fs::path& dir, const SequenceOptions& options) {
  const fs::path images_file = dir / kTumImagesFile, poses_file = dir / kTumPosesFile;
  std::optional<std::vector<StampedPose>> poses;
  std::error_code ec;
  if (fs::exists(poses_file, ec)) poses = read_tum_poses(poses_file);
  const std::vector<Record> records = parse_words(read_file(images_file));
  if (records.empty()) throw Error(images_file.string() + ": lists no images");
  FrameList frames(dir, options.require_image_files);
  std::vector<std::string> unmatched;  // images without a pose within 20 ms
  for (const Record& record : records) {
    const Location where{images_file, record.line};
    if (record.fields.size() != 2)
      where.fail(fmt::format("{} fields, expected 2 (timestamp filename)", record.fields.size()));
    const std::string& name = record.fields[1];
    const std::int64_t time_ns = parse_timestamp(record.fields[0], where);
    std::optional<Pose> pose;
    if (poses) {
      const NearestPose nearest = nearest_pose(*poses, time_ns);
      if (nearest.gap_ns <= kTumMaxGapNs) {
        pose = nearest.pose;
      } else {
        if (!options.skip_unmatched_tum_frames && !options.keep_unmatched_tum_frames)
          where.fail(fmt::format("image {} has no pose in {} within 20 ms (the nearest is {:.3f} ms away)",
                                 as_quoted(name), poses_file.string(), nearest.gap_ns / 1e6));
        unmatched.push_back(name);
        if (options.skip_unmatched_tum_frames) continue;
      }
    }
    frames.add(where, name, pose, std::nullopt, time_ns);
  }
  // Once per reading, so that a recording with many gaps gives one line, not one per frame.
  if (!unmatched.empty())
    log_warning(fmt::format("{}: {} of {} images have no pose in {} within 20 ms, {}: {}", images_file.string(),
                            unmatched.size(), records.size(), poses_file.string(),
                            options.skip_unmatched_tum_frames
                                ? "skipped (SequenceOptions::skip_unmatched_tum_frames)"
                                : "kept without a pose (SequenceOptions::skip_unmatched_tum_frames drops them)",
                            first_names(unmatched)));
  std::vector<Frame> result = frames.take();
  if (result.empty())
    throw Error(fmt::format("{}: no image has a pose in {} within 20 ms", images_file.string(), poses_file.string()));
  return result;
}

bool is_image_name(const fs::path& path) {
  std::string extension = path.extension().string();
  std::ranges::transform(extension, extension.begin(), [](char c) { return c >= 'A' && c <= 'Z' ? c - 'A' + 'a' : c; });
  return extension == ".jpg" || extension == ".jpeg" || extension == ".png";
}

// The images of a folder of images alone, relative to it, as VPR-methods-evaluation finds a
// dataset's (test_dataset.py, read_images_paths): those that {folder}_images_paths.txt beside the
// folder lists, in its order, else the JPEG and PNG files of the folder and its subfolders, sorted
// by path byte by byte. As glob's "**", it skips hidden folders and those it may not read.
std::vector<std::string> list_images(const fs::path& dir, const SequenceOptions& options) {
  std::error_code ec;
  const fs::path folder = dir.has_filename() ? dir : dir.parent_path();  // "database/" is "database"
  const fs::path listing = folder.string() + "_images_paths.txt";
  if (fs::exists(listing, ec)) {
    FrameList frames(dir, options.require_image_files);
    const std::string content = read_file(listing);
    int line = 0;
    for (std::string_view text = without_bom(content); !text.empty();) {
      const std::size_t end = std::min(text.find('\n'), text.size());
      std::string_view name = text.substr(0, end);
      text.remove_prefix(std::min(end + 1, text.size()));
      ++line;
      if (name.ends_with('\r')) name.remove_suffix(1);
      if (!name.empty()) frames.add({listing, line}, std::string(name), std::nullopt, std::nullopt);
    }
    std::vector<std::string> names;
    for (Frame& frame : frames.take()) names.push_back(std::move(frame.name));
    if (names.empty()) throw Error(listing.string() + ": lists no images");
    return names;
  }
  std::vector<std::string> names;
  for (fs::recursive_directory_iterator it(dir, fs::directory_options::skip_permission_denied, ec), end;
       !ec && it != end; it.increment(ec)) {
    if (it->is_directory(ec) && it->path().filename().string().starts_with('.')) it.disable_recursion_pending();
    else if (it->is_regular_file(ec) && is_image_name(it->path()))
      names.push_back(it->path().lexically_relative(dir).generic_string());
  }
  if (ec) throw Error(dir.string() + ": cannot list: " + ec.message());
  const bool in_subfolders = std::ranges::all_of(names, [](const std::string& n) { return n.find('/') != n.npos; });
  if (in_subfolders && fs::is_directory(dir / "database", ec) && fs::is_directory(dir / "queries", ec))
    throw Error(fmt::format("{}: a VPR dataset's root (database/ and queries/, no images): pass {} to map build and "
                            "{} to localize and eval",
                            dir.string(), (dir / "database").string(), (dir / "queries").string()));
  if (names.empty()) throw Error(dir.string() + ": no poses.csv, no rgb.txt and no .jpg, .jpeg or .png images");
  std::ranges::sort(names);
  return names;
}

constexpr std::string_view kVprNameForm = "@utm_east@utm_north@...@.jpg";

// By its file name: the folders above it may be named anything.
bool is_vpr_name(std::string_view name) { return fs::path(name).filename().string().starts_with('@'); }

// A VPR-datasets image at (east, north, 0) with the identity rotation; its file name is
// @utm_east@utm_north@... and the fields after north are not needed.
Frame vpr_frame(const fs::path& dir, const std::string& name) {
  const fs::path image = dir / name;
  const std::string file_name = image.filename().string();
  std::string_view rest = std::string_view(file_name).substr(1);
  std::array<double, 2> position{};
  for (std::size_t k = 0; k < position.size(); ++k) {
    const std::string_view axis = k == 0 ? "utm_east" : "utm_north";
    const std::size_t end = rest.find('@');
    if (end == std::string_view::npos)
      throw Error(fmt::format("{}: the name has no {} field (VPR-datasets names are {})", image.string(), axis,
                              kVprNameForm));
    const std::string_view text = rest.substr(0, end);
    const auto [stop, ec] = std::from_chars(text.data(), text.data() + text.size(), position[k]);
    if (ec != std::errc() || stop != text.data() + text.size() || text.empty() || !std::isfinite(position[k]))
      throw Error(fmt::format("{}: {} {} is not a number (VPR-datasets names are {})", image.string(), axis,
                              as_quoted(text), kVprNameForm));
    rest.remove_prefix(end + 1);
  }
  return {name, image, Pose{{position[0], position[1], 0}, {0, 0, 0, 1}}, std::nullopt};
}

std::vector<Frame> read_vpr_folder(const fs::path& dir, const std::vector<std::string>& names) {
  const auto vpr = std::ranges::find_if(names, is_vpr_name);
  std::vector<Frame> frames;
  for (const std::string& name : names) {
    if (!is_vpr_name(name))
      throw Error(fmt::format("{}: no UTM coordinates in the name ({}), unlike {} (a VPR-datasets folder holds only "
                              "such images)",
                              (dir / name).string(), kVprNameForm, as_quoted(*vpr)));
    frames.push_back(vpr_frame(dir, name));
  }
  return frames;
}

}  // namespace

Sequence read_sequence(const fs::path& dir, const SequenceOptions& options) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) throw Error(dir.string() + ": not a folder");
  Sequence sequence{dir, {}};
  if (fs::exists(dir / kPosesFile, ec)) {
    sequence.frames = read_poses_csv(dir, options);
  } else if (fs::exists(dir / kTumImagesFile, ec)) {
    sequence.layout = SequenceLayout::TumRgbd;
    sequence.frames = read_tum(dir, options);
  } else if (const std::vector<std::string> names = list_images(dir, options); std::ranges::any_of(names, is_vpr_name)) {
    sequence.layout = SequenceLayout::VprDatasets;
    sequence.frames = read_vpr_folder(dir, names);
  } else {
    sequence.layout = SequenceLayout::ImageFolder;
    for (const std::string& name : names) sequence.frames.push_back({name, dir / name, std::nullopt, std::nullopt});
  }
  if (sequence.layout == SequenceLayout::ImageFolder || sequence.layout == SequenceLayout::VprDatasets) {
    std::set<fs::path> folders;
    for (const Frame& frame : sequence.frames) folders.insert(fs::path(frame.name).parent_path());
    sequence.image_folders = static_cast<int>(folders.size());
  }
  if (options.require_poses && !sequence.has_poses())
    throw Error(dir.string() + ": no poses (poses.csv with tx..qw columns or TUM groundtruth.txt); eval needs them");
  return sequence;
}

std::vector<std::size_t> time_order(const Sequence& sequence) {
  if (sequence.layout == SequenceLayout::VprDatasets)
    throw Error(fmt::format("{}: a VPR-datasets folder has no frame order (its images are places, not a path in time); "
                            "filtering along a path needs frames in time order: poses.csv, TUM rgb.txt, or images "
                            "named in order",
                            sequence.dir.string()));
  std::vector<std::size_t> order(sequence.frames.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::ranges::stable_sort(order, [&](std::size_t a, std::size_t b) {
    return sequence.frames[a].time_ns.value_or(0) < sequence.frames[b].time_ns.value_or(0);
  });
  return order;
}

void write_poses_csv(const fs::path& file, std::span<const Frame> frames) {
  const bool with_poses = std::ranges::any_of(frames, [](const Frame& f) { return f.pose.has_value(); });
  const bool with_rooms = std::ranges::any_of(frames, [](const Frame& f) { return f.room.has_value(); });
  std::string text = with_poses ? "image,tx,ty,tz,qx,qy,qz,qw" : "image";
  if (with_rooms) text += ",room";
  text += '\n';
  for (const Frame& frame : frames) {
    text += csv_field(frame.name);
    if (with_poses) {
      if (!frame.pose)
        throw Error(file.string() + ": frame " + as_quoted(frame.name) +
                    " has no pose while others have (poses.csv has poses for all frames or none)");
      // fmt's {} is the shortest text that reads back as the same double.
      for (double v : frame.pose->t) text += fmt::format(",{}", v);
      for (double v : frame.pose->q) text += fmt::format(",{}", v);
    }
    if (with_rooms) text += ',' + csv_field(frame.room.value_or(""));
    text += '\n';
  }
  write_file_atomic(file, text);
}

std::vector<ImageInput> image_inputs(std::span<const Frame> frames) {
  std::vector<ImageInput> inputs;
  inputs.reserve(frames.size());
  for (const Frame& frame : frames) inputs.emplace_back(frame.image, frame.name);
  return inputs;
}

}  // namespace fmloc
