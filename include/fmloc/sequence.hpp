#pragma once
// An image sequence: the reference map (images with camera poses) or the query trajectory (poses
// only for evaluation) of FM-Loc, with optional ground-truth room labels. A sequence is a folder in
// one of four layouts, tried in this order:
//  * poses.csv: an RFC-4180 header naming the columns image, tx, ty, tz, qx, qy, qz, qw and room in
//    any order (image required, the seven pose columns all or none, room optional), one row per
//    image. A UTF-8 BOM, CRLF line ends and blank lines are accepted; an empty room field means the
//    frame has no room label.
//  * TUM RGB-D: rgb.txt ("timestamp filename") and, optionally, groundtruth.txt ("timestamp tx ty tz
//    qx qy qz qw"); each image takes the pose with the nearest timestamp, which must be within 20 ms
//    (SequenceOptions may skip the others, or keep them without a pose; they are then listed once,
//    as a count and the first names, through the log callback).
//  * a folder of images alone: its .jpg, .jpeg and .png files (any case) and those of its subfolders
//    (not hidden ones), named by their paths relative to it with '/', sorted byte by byte, no poses:
//    the images VPR-methods-evaluation's glob("**/*.jpg", recursive=True) finds. When a file
//    {folder}_images_paths.txt lies beside the folder (database_images_paths.txt beside database/),
//    its lines name the images instead, relative to the folder and in its order, as
//    VPR-methods-evaluation reads it.
//  * VPR datasets (the layout of gmberton's VPR-datasets-downloader, e.g. pitts30k/images/test/
//    database/ or .../queries/): a folder of images alone whose names carry UTM coordinates,
//    @utm_east@utm_north@zone@letter@lat@lon@pano_id@...@.jpg (fields after north may be empty).
//    It is recognised by its image file names: once one starts with '@', every one must carry east and
//    north, or reading fails naming the image. The pose is (east, north, 0) in UTM metres with the
//    identity rotation: the names carry no orientation. The dataset root itself (database/ and
//    queries/, no images) is refused with a message saying which folder goes where.
// Poses are camera-to-world in metres; quaternions are Hamilton, stored x, y, z, w.
#include <array>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "fmloc/export.hpp"
#include "fmloc/image.hpp"
#include "fmloc/core.hpp"

namespace fmloc {

struct FMLOC_API Frame {
  std::string name;             // the image as written in poses.csv or rgb.txt, relative to the folder
  std::filesystem::path image;  // the folder joined with name
  std::optional<Pose> pose;
  std::optional<std::string> room;
  std::optional<std::int64_t> time_ns;  // when the image was taken, where the layout says (TUM)
};

struct FMLOC_API SequenceOptions {
  bool require_poses = false;              // a sequence without poses is an error (evaluation needs them)
  bool skip_unmatched_tum_frames = false;  // drop TUM images without a pose within 20 ms instead of failing
  bool keep_unmatched_tum_frames = false;  // keep them without a pose instead (localizing needs none)
  bool require_image_files = true;         // false: listed images need not exist (evaluation, the simulator)
};

// Which layout a folder had. VPR datasets are evaluated the way VPR papers do (Recall@N at 25 m).
enum class SequenceLayout { PosesCsv, TumRgbd, ImageFolder, VprDatasets };

struct FMLOC_API Sequence {
  std::filesystem::path dir;
  std::vector<Frame> frames;  // in file order
  SequenceLayout layout = SequenceLayout::PosesCsv;
  int image_folders = 0;  // a folder of images alone: the folders its images are in (0: poses.csv, TUM)

  bool has_poses() const;                          // every frame has a pose
  bool has_rooms() const;                          // some frame has a room label
  const Frame* find(std::string_view name) const;  // the frame with this name, or nullptr
};

// Reads the folder in whichever layout it has. Throws fmloc::Error naming the file and line for bad
// input: missing image files, duplicate images, unparsable or non-finite numbers, a wrong field
// count, a wrong header, a quaternion whose norm is off 1 by more than 1e-3 (smaller errors are
// normalised away), no images at all, an image of a VPR-datasets folder without UTM coordinates.
FMLOC_API Sequence read_sequence(const std::filesystem::path& dir, const SequenceOptions& options = {});

// The frames' indices in the order they were taken, for filtering along the path: TUM by
// timestamp (equal ones in file order), poses.csv in file order, an image folder by name. Throws
// fmloc::Error for a VPR-datasets folder, whose images are places, not a path in time.
FMLOC_API std::vector<std::size_t> time_order(const Sequence& sequence);

// Writes the frames as poses.csv (atomically): pose columns when the frames have poses (all or
// none), a room column when any frame has a room, names quoted where CSV needs it, numbers in the
// shortest form that reads back to the same double.
FMLOC_API void write_poses_csv(const std::filesystem::path& file, std::span<const Frame> frames);

// The frames as images to localize or encode: their files, named as in the sequence.
FMLOC_API std::vector<ImageInput> image_inputs(std::span<const Frame> frames);

// The Euclidean distance between the two camera positions, metres.
FMLOC_API double translation_distance(const Pose& a, const Pose& b);

}  // namespace fmloc
