// PyTorch checkpoints (io/torch_checkpoint.hpp), under small caps. An input that starts with "PK"
// is the whole file; any other input is data.pkl, which the target puts into an archive as
// torch.save does, beside the storages data/0 to data/3 of train_kind.pth.tar (6, 3, 3 and 4 float32
// values), so that the unpickler is reached without the fuzzer keeping zip checksums right. Every
// tensor of a checkpoint that loads holds as many values as its shape says, under a unique name.
#include <zip.h>

#include <set>
#include <string>

#include "fuzz_support.hpp"
#include "io/torch_checkpoint.hpp"

namespace {

std::filesystem::path archive_of(std::string_view pickle) {
  const std::filesystem::path path = fmloc::fuzz::scratch_file("model.pth.tar", "");
  int error = 0;
  zip_t* zip = zip_open(path.c_str(), ZIP_TRUNCATE, &error);
  if (zip == nullptr) fmloc::fuzz::finding("cannot write the archive");
  static const std::string storages[] = {std::string(24, '\1'), std::string(12, '\2'), std::string(12, '\3'),
                                         std::string(16, '\4')};
  const auto add = [&](const std::string& name, std::string_view bytes) {
    zip_source_t* source = zip_source_buffer(zip, bytes.data(), bytes.size(), 0);
    if (source == nullptr || zip_file_add(zip, name.c_str(), source, 0) < 0) fmloc::fuzz::finding("cannot add " + name);
  };
  add("model.pth/data.pkl", pickle);
  for (int i = 0; i < 4; ++i) add("model.pth/data/" + std::to_string(i), storages[i]);
  if (zip_close(zip) != 0) fmloc::fuzz::finding("cannot close the archive");
  return path;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace fmloc;
  const std::string_view input = fuzz::as_text(data, size);
  const std::filesystem::path path =
      input.starts_with("PK") ? fuzz::scratch_file("model.pth.tar", input) : archive_of(input);
  const TorchCheckpointLimits limits{.max_entries = 64, .max_pickle_bytes = 1 << 16, .max_objects = 1 << 14,
                                     .max_tensors = 256, .max_tensor_bytes = 1 << 20};
  return fuzz::run([&] {
    const TorchCheckpoint checkpoint(path, limits);
    std::set<std::string> names;
    for (const CheckpointTensor& tensor : checkpoint.tensors()) {
      std::uint64_t numel = 1;
      for (const std::int64_t d : tensor.shape) {
        FUZZ_CHECK(d >= 0);
        numel *= static_cast<std::uint64_t>(d);
      }
      FUZZ_CHECK(tensor.values.size() == numel);
      FUZZ_CHECK(names.insert(tensor.name).second);
      FUZZ_CHECK(checkpoint.find(tensor.name) == &tensor);
    }
    checkpoint.integer("num_pcs");
  });
}
