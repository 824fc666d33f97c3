// Localizes images against an fmloc map through the public API: what a robot program does.
//
//   localize_image MAP IMAGE...
//
// prints, per image, its room label, its objects and the pose of the best reference.
#include <fmloc/fmloc.hpp>

#include <cstdio>

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: %s MAP IMAGE...\n", argv[0]);
    return 2;
  }
  try {
    const fmloc::Map map = fmloc::Map::open(argv[1]);
    const fmloc::Localizer localizer(map);
    for (int i = 2; i < argc; ++i) {
      const fmloc::Localization where = localizer.localize(argv[i]);
      std::printf("%s: room \"%s\", objects", argv[i], where.room.c_str());
      for (const fmloc::DetectedObject& object : where.objects) std::printf(" %s:%.3f", object.label.c_str(), object.score);
      if (!where.known()) {
        std::printf("; unknown place\n");
        continue;
      }
      const fmloc::ReferenceMatch& best = where.matches.front();
      std::printf("; best reference %s (score %.3f)", best.reference.c_str(), best.score);
      if (best.pose) std::printf(" at (%.2f, %.2f, %.2f)", best.pose->t[0], best.pose->t[1], best.pose->t[2]);
      std::printf("\n");
    }
  } catch (const fmloc::Error& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
  return 0;
}
