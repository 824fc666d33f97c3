// Landmark files (fmloc localize --landmarks, written by fmloc landmarks learn). The first byte
// picks what the rest is:
//   f  a landmark file, read; what reads must write back to a file that reads the same
//   l  landmark labels separated by NUL bytes, written with rule intersect (L: restrict) and read
//      back: any list of distinct labels must come back exactly, in order
// (another first byte picks f or l by its parity).
#include <set>
#include <string>
#include <vector>

#include "fmloc/descriptor.hpp"
#include "fuzz_support.hpp"

namespace {

using namespace fmloc;

void check_round_trip(const LandmarkFile& landmarks) {
  const std::filesystem::path written = fuzz::scratch_dir() / "written.txt";
  write_landmark_file(written, landmarks, {"fuzz"});
  const LandmarkFile again = read_landmark_file(written);
  FUZZ_CHECK(again.landmarks == landmarks.landmarks);
  FUZZ_CHECK(again.rule == landmarks.rule);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  const std::string_view rest = fuzz::as_text(data + 1, size - 1);
  return fuzz::run([&] {
    if (data[0] == 'f' || (data[0] != 'l' && data[0] != 'L' && data[0] % 2 == 0)) {
      check_round_trip(read_landmark_file(fuzz::scratch_file("landmarks.txt", rest)));
      return;
    }
    LandmarkFile landmarks;
    landmarks.rule = data[0] == 'L' ? LandmarkRule::Restrict : LandmarkRule::Intersect;
    std::set<std::string> seen;
    for (std::size_t start = 0; start <= rest.size();) {
      const std::size_t end = std::min(rest.find('\0', start), rest.size());
      std::string label(rest.substr(start, end - start));
      if (seen.insert(label).second) landmarks.landmarks.push_back(std::move(label));
      start = end + 1;
    }
    check_round_trip(landmarks);
  });
}
