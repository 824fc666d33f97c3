// The field's results files (fmloc eval --results-format, read_results): the first byte picks the
// format (auto, fmloc, csv, patchnetvlad, kapture-pairs, hloc-pairs, hloc-poses, vpr-preds), the
// rest is the file (for vpr-preds the folder's 000.txt). Any bytes give rows, each query's ranks
// 1, 2, ... and every estimate finite with a unit quaternion, or one fmloc::Error.
#include <cmath>
#include <map>
#include <string>

#include "fmloc/results.hpp"
#include "fuzz_support.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  const auto format = static_cast<fmloc::ResultsFormat>(data[0] % 8);
  const std::string_view text = fmloc::fuzz::as_text(data + 1, size - 1);
  return fmloc::fuzz::run([&] {
    const std::filesystem::path path = format == fmloc::ResultsFormat::VprPreds
                                           ? fmloc::fuzz::scratch_file("preds/000.txt", text).parent_path()
                                           : fmloc::fuzz::scratch_file("results.txt", text);
    const fmloc::ResultsFile results = fmloc::read_results(path, format);
    FUZZ_CHECK(results.format != fmloc::ResultsFormat::Auto);
    FUZZ_CHECK(format == fmloc::ResultsFormat::Auto || results.format == format);
    std::map<std::string, int> last_rank;
    for (const fmloc::ResultRow& row : results.rows) {
      FUZZ_CHECK(row.rank >= 1);
      // Files that rank by their own order number each query's rows 1, 2, ...
      if (format != fmloc::ResultsFormat::Fmloc && format != fmloc::ResultsFormat::Csv &&
          format != fmloc::ResultsFormat::Auto)
        FUZZ_CHECK(row.rank == ++last_rank[row.query]);
      if (!row.estimate) continue;
      double norm = 0;
      for (const double q : row.estimate->q) norm += q * q;
      FUZZ_CHECK(std::abs(std::sqrt(norm) - 1) < 1e-9);
      for (const double t : row.estimate->t) FUZZ_CHECK(std::isfinite(t));
    }
  });
}
