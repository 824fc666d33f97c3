// fmloc align's pairs file (--pairs, read_align_pairs): any bytes read as a CSV of image pairs
// either give pairs (every relative pose finite, its quaternion of unit norm) or one fmloc::Error.
#include <cmath>
#include <string>

#include "fmloc/align.hpp"
#include "fuzz_support.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text = fmloc::fuzz::as_text(data, size);
  return fmloc::fuzz::run([&] {
    const std::vector<fmloc::AlignPair> pairs = fmloc::read_align_pairs(fmloc::fuzz::scratch_file("pairs.csv", text));
    FUZZ_CHECK(!pairs.empty());
    for (const fmloc::AlignPair& p : pairs) {
      if (!p.relative) continue;
      double norm = 0;
      for (const double q : p.relative->q) norm += q * q;
      FUZZ_CHECK(std::abs(std::sqrt(norm) - 1) < 1e-9);
      for (const double t : p.relative->t) FUZZ_CHECK(std::isfinite(t));
    }
  });
}
