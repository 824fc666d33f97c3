// Localizes camera frames held in memory along the robot's path, as a robot program does: the
// program grabs and decodes its frames itself (here OpenCV reads them from files; a camera driver
// would hand over the same BGR buffers), and fmloc takes the pixels without a copy.
//
//   localize_frames MAP FRAME...
//
// prints, per frame, its room label and the pose of the best reference, online (each frame knows
// only the frames before it), and at the end the whole path decided once more over all its frames.
#include <fmloc/fmloc.hpp>
#include <opencv2/imgcodecs.hpp>

#include <cstdio>
#include <vector>

namespace {

void print(const char* name, const fmloc::Localization& where) {
  std::printf("%s: room \"%s\"", name, where.room.c_str());
  if (!where.known()) {
    std::printf(", unknown place\n");
    return;
  }
  const fmloc::ReferenceMatch& best = where.matches.front();
  std::printf(", best reference %s (score %.3f)", best.reference.c_str(), best.score);
  if (best.pose) std::printf(" at (%.2f, %.2f, %.2f)", best.pose->t[0], best.pose->t[1], best.pose->t[2]);
  std::printf("\n");
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: %s MAP FRAME...\n", argv[0]);
    return 2;
  }
  try {
    const fmloc::Map map = fmloc::Map::open(argv[1]);
    // The joint rule of the paper: semantic descriptors and ORB features, normalized along the path.
    const fmloc::Localizer localizer(map, {.mode = fmloc::MatchMode::Joint});
    fmloc::Trajectory path(localizer);
    for (int i = 2; i < argc; ++i) {
      const cv::Mat frame = cv::imread(argv[i], cv::IMREAD_COLOR);  // BGR, rows frame.step bytes apart
      if (frame.empty()) {
        std::fprintf(stderr, "%s: cannot read the image\n", argv[i]);
        return 1;
      }
      const fmloc::ImageView pixels{frame.data, frame.cols, frame.rows, frame.step, fmloc::PixelFormat::BGR8};
      print(argv[i], path.localize(fmloc::ImageInput(pixels, argv[i])));
    }
    std::printf("the whole path:\n");
    const std::vector<fmloc::Localization> whole = path.whole();
    for (std::size_t i = 0; i < whole.size(); ++i) print(argv[i + 2], whole[i]);
  } catch (const fmloc::Error& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
  return 0;
}
