#pragma once
// A PyTorch checkpoint as torch.save writes it (zip format, torch >= 1.6): data.pkl, a pickle of
// dicts, lists, tuples, numbers, strings, OrderedDicts and tensors whose storages are the archive's
// data/N entries. Read with a restricted unpickler that knows only the opcodes and globals such
// files need (collections.OrderedDict, torch._utils._rebuild_tensor_v2 and _rebuild_parameter,
// torch.*Storage, numpy scalars and dtypes); anything else is refused, nothing is imported or run.
#include <cstdint>
#include <filesystem>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace fmloc {

// A float32 tensor of the checkpoint's state_dict, contiguous in C order.
struct CheckpointTensor {
  std::string name;  // the state_dict key, e.g. "encoder.0.weight"
  std::vector<std::int64_t> shape;
  std::vector<float> values;
};

// Caps on what a checkpoint may make fmloc read and build (the fuzz target sets small ones).
struct TorchCheckpointLimits {
  std::uint64_t max_entries = 1 << 16;                      // zip entries
  std::uint64_t max_pickle_bytes = std::uint64_t{64} << 20;  // data.pkl
  std::uint64_t max_objects = 1 << 20;  // objects the unpickler makes, and the items of its containers
  std::uint64_t max_tensors = 1 << 16;  // state_dict entries
  std::uint64_t max_tensor_bytes = std::uint64_t{16} << 30;  // the state_dict's storages together
};

class TorchCheckpoint {
 public:
  // Throws fmloc::Error naming the file: not a zip (the pre-1.6 format gets how to re-save it), an
  // opcode or global outside the allowed set, a tensor that is not float32 or exceeds its storage,
  // sizes past the caps.
  explicit TorchCheckpoint(const std::filesystem::path& file, const TorchCheckpointLimits& limits = {});

  // The tensors of the top-level "state_dict" (or of the top-level dict itself when it is one), in
  // the file's order.
  std::span<const CheckpointTensor> tensors() const { return tensors_; }
  // The tensor of that name; throws fmloc::Error naming the file and the key when it is absent.
  const CheckpointTensor& tensor(std::string_view name) const;
  const CheckpointTensor* find(std::string_view name) const;
  // A top-level integer entry such as "num_pcs" or "epoch", if present.
  std::optional<std::int64_t> integer(std::string_view key) const;

 private:
  std::filesystem::path file_;
  std::vector<CheckpointTensor> tensors_;
  std::vector<std::pair<std::string, std::int64_t>> integers_;
};

}  // namespace fmloc
