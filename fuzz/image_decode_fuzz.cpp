// Image decoding (image/decode.hpp): any bytes, as a file given to fmloc would be, then CLIP's
// preprocessing of whatever decoded. A decoded image must be consistent with its size and mode.
#include <vector>

#include "fuzz_support.hpp"
#include "image/decode.hpp"
#include "image/preprocess.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace fmloc;
  return fuzz::run([&] {
    const Image image = decode_image({data, size}, "input");
    FUZZ_CHECK(image.consistent());
    // The smallest input side of the reference models: a full resize path at little cost.
    const PreprocessSpec spec{.size = 48};
    std::vector<float> chw(3 * spec.size * spec.size);
    preprocess_image(image, spec, chw.data());
  });
}
