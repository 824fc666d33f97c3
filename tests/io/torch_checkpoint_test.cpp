#include "io/torch_checkpoint.hpp"

#include <gtest/gtest.h>
#include <zip.h>

#include <cstring>
#include <filesystem>

#include "fmloc/core.hpp"
#include "test_support.hpp"

namespace fmloc {
namespace {

namespace fs = std::filesystem;
using namespace std::string_literals;
using test::error_of;
using test::TempDir;

// Pickle opcodes as torch.save (protocol 2) writes them.
std::string le32(std::uint32_t n) {
  std::string s(4, '\0');
  std::memcpy(s.data(), &n, 4);
  return s;
}
std::string str(std::string_view s) { return std::string("X").append(le32(static_cast<std::uint32_t>(s.size()))).append(s); }
std::string global(std::string_view module, std::string_view name) {
  return std::string("c").append(module).append("\n").append(name).append("\n");
}
std::string small_int(int n) { return std::string("K").append(1, static_cast<char>(n)); }
std::string ints(std::initializer_list<int> values) {
  std::string s = "(";
  for (int v : values) s += small_int(v);
  return s + "t";
}
const std::string kOrderedDict = global("collections", "OrderedDict") + ")R";
// _rebuild_tensor_v2 of the storage KEY (of numel values of TYPE) at offset, size, stride.
std::string tensor(std::string_view key, int numel, int offset, std::initializer_list<int> size,
                   std::initializer_list<int> stride, std::string_view type = "FloatStorage") {
  return global("torch._utils", "_rebuild_tensor_v2") + "((" + str("storage") + global("torch", type) + str(key) +
         str("cpu") + small_int(numel) + "tQ" + small_int(offset) + ints(size) + ints(stride) + "\x89" + kOrderedDict +
         "tR";
}
// {'state_dict': OrderedDict(name: tensor)}
std::string state_dict(std::string_view name, const std::string& tensor_ops) {
  return "\x80\x02}(" + str("state_dict") + kOrderedDict + "(" + str(name) + tensor_ops + "uu.";
}
std::string floats(std::initializer_list<float> values) {
  std::string s(values.size() * 4, '\0');
  std::memcpy(s.data(), std::data(values), s.size());
  return s;
}

// A zip archive of (name, bytes) entries, stored, as torch.save writes them.
void write_zip(const fs::path& path, const std::vector<std::pair<std::string, std::string>>& entries) {
  int error = 0;
  zip_t* zip = zip_open(path.c_str(), ZIP_CREATE | ZIP_TRUNCATE, &error);
  ASSERT_NE(zip, nullptr);
  for (const auto& [name, bytes] : entries) {
    zip_source_t* source = zip_source_buffer(zip, bytes.data(), bytes.size(), 0);
    const zip_int64_t index = zip_file_add(zip, name.c_str(), source, ZIP_FL_ENC_UTF_8);
    ASSERT_GE(index, 0);
    zip_set_file_compression(zip, static_cast<zip_uint64_t>(index), ZIP_CM_STORE, 0);
  }
  ASSERT_EQ(zip_close(zip), 0);
}

// model.pth.tar: model.pth/data.pkl holding pickle, and model.pth/data/KEY for each storage.
fs::path write_checkpoint(const TempDir& dir, const std::string& pickle,
                          const std::vector<std::pair<std::string, std::string>>& storages = {}) {
  std::vector<std::pair<std::string, std::string>> entries = {{"model.pth/data.pkl", pickle}};
  for (const auto& [key, bytes] : storages) entries.emplace_back("model.pth/data/" + key, bytes);
  entries.emplace_back("model.pth/version", "3\n");
  const fs::path path = dir / "model.pth.tar";
  write_zip(path, entries);
  return path;
}

// The refusal: one line that names the file and contains `what`.
void expect_refused(const fs::path& file, const std::string& what, const TorchCheckpointLimits& limits = {}) {
  const std::string message = error_of([&] { TorchCheckpoint checkpoint(file, limits); });
  EXPECT_NE(message.find(file.string() + ":"), std::string::npos) << message;
  EXPECT_NE(message.find(what), std::string::npos) << what << " // " << message;
  EXPECT_EQ(message.find('\n'), std::string::npos) << message;
}

// The test data's checkpoint (torch 1.13's torch.save of {'epoch', 'num_pcs', 'state_dict'}). The values
// were read with Python's zipfile and struct from the raw data/N storages.
TEST(TorchCheckpoint, LoadsThePatchNetVladCheckpoint) {
  const TorchCheckpoint checkpoint(test::testdata("patchnetvlad") / "models/pnv_random_k16_WPCA128.pth.tar");
  ASSERT_EQ(checkpoint.tensors().size(), 30u);
  EXPECT_EQ(checkpoint.tensors()[0].name, "encoder.0.weight");
  EXPECT_EQ(checkpoint.tensors()[25].name, "encoder.28.bias");
  EXPECT_EQ(checkpoint.tensors()[29].name, "WPCA.0.bias");
  EXPECT_EQ(checkpoint.integer("num_pcs"), 128);
  EXPECT_EQ(checkpoint.integer("epoch"), 1);
  EXPECT_EQ(checkpoint.integer("best_score"), std::nullopt);
  EXPECT_EQ(checkpoint.find("pool.conv.bias"), nullptr);  // vladv2 = False

  const struct {
    const char* name;
    std::vector<std::int64_t> shape;
    std::size_t index;
    float value;
  } expected[] = {
      {"encoder.0.weight", {64, 3, 3, 3}, 0, 0.031875286251306534f},
      {"encoder.0.weight", {64, 3, 3, 3}, 1727, 0.04549810662865639f},
      {"encoder.28.bias", {512}, 511, -0.024831868708133698f},
      {"pool.centroids", {16, 512}, 3 * 512 + 7, -0.021817313507199287f},
      {"pool.conv.weight", {16, 512, 1, 1}, 15 * 512 + 511, -0.07164177298545837f},
      {"WPCA.0.weight", {128, 8192, 1, 1}, 128 * 8192 - 1, -0.020026016980409622f},
      {"WPCA.0.bias", {128}, 127, -0.0007626616861671209f},
  };
  for (const auto& e : expected) {
    SCOPED_TRACE(e.name);
    const CheckpointTensor& t = checkpoint.tensor(e.name);
    EXPECT_EQ(t.shape, e.shape);
    std::size_t numel = 1;
    for (auto d : e.shape) numel *= static_cast<std::size_t>(d);
    ASSERT_EQ(t.values.size(), numel);
    EXPECT_EQ(t.values[e.index], e.value);
  }
  EXPECT_NE(error_of([&] { checkpoint.tensor("pool.conv.bias"); }).find("no tensor 'pool.conv.bias'"), std::string::npos);
}

// A checkpoint as train.py saves it (tests/data/torch_checkpoint/make_checkpoints.py): epoch,
// recalls and best_score as numpy float64 scalars, not_improved, the optimizer's state and parallel
// are all accepted as data; a parameter, a transposed view and a storage offset come out in C order.
TEST(TorchCheckpoint, LoadsATrainPyCheckpoint) {
  const TorchCheckpoint checkpoint(test::repo_data_dir().parent_path() / "tests/data/torch_checkpoint/train_kind.pth.tar");
  ASSERT_EQ(checkpoint.tensors().size(), 4u);
  EXPECT_EQ(checkpoint.integer("epoch"), 3);
  EXPECT_EQ(checkpoint.integer("not_improved"), 2);
  EXPECT_EQ(checkpoint.integer("parallel"), std::nullopt);  // a bool
  EXPECT_EQ(checkpoint.tensor("encoder.0.weight").shape, (std::vector<std::int64_t>{2, 3}));
  EXPECT_EQ(checkpoint.tensor("encoder.0.weight").values, (std::vector<float>{0, 1, 2, 3, 4, 5}));
  EXPECT_EQ(checkpoint.tensor("encoder.0.bias").values, (std::vector<float>{10, 11, 12}));
  EXPECT_EQ(checkpoint.tensor("pool.centroids").shape, (std::vector<std::int64_t>{3, 2}));
  EXPECT_EQ(checkpoint.tensor("pool.centroids").values, (std::vector<float>{0, 3, 1, 4, 2, 5}));
  EXPECT_EQ(checkpoint.tensor("WPCA.0.bias").values, (std::vector<float>{-1.5f, 2.25f}));
}

// The top folder is whatever the file was named when saved; the state_dict may be the top level.
TEST(TorchCheckpoint, FindsDataPklUnderAnyTopFolderAndABareStateDict) {
  const TempDir dir;
  const std::string pickle = "\x80\x02" + kOrderedDict + "(" + str("w") + tensor("0", 2, 0, {2}, {1}) + "u.";
  write_zip(dir / "renamed.pt", {{"archive/data.pkl", pickle}, {"archive/data/0", floats({1.5f, -2})}});
  const TorchCheckpoint checkpoint(dir / "renamed.pt");
  EXPECT_EQ(checkpoint.tensor("w").values, (std::vector<float>{1.5f, -2}));
}

// Files that would import or call something, and opcodes outside plain data: one line each.
TEST(TorchCheckpoint, RefusesWhatWouldImportOrCall) {
  const TempDir dir;
  const struct {
    std::string pickle, refusal;
  } cases[] = {
      {"\x80\x02" + global("os", "system") + str("touch /tmp/pwned") + "\x85R.", "global os.system is not allowed"},
      {"\x80\x02" + global("builtins", "eval") + str("1") + "\x85R.", "global builtins.eval is not allowed"},
      {"\x80\x02" + global("__builtin__", "getattr") + ".", "global __builtin__.getattr is not allowed"},
      {"\x80\x04\x8c\x0asubprocess\x8c\x05Popen\x93.", "global subprocess.Popen is not allowed"},
      {"\x80\x02(" + str("ls") + "ios\nsystem\n.", "opcode INST (0x69) is not allowed"},
      {"\x80\x02" + global("collections", "OrderedDict") + ")\x81.", "opcode NEWOBJ (0x81) is not allowed"},
      {"\x80\x02\x82\x01.", "opcode EXT1 (0x82) is not allowed"},
      {"\x80\x02P0\n.", "opcode PERSID (0x50) is not allowed"},
      {"\x80\x02" + global("torch", "FloatStorage") + ")R.", "calling torch.FloatStorage is not allowed"},
      {"\x80\x02}" + str("x") + "}b.", "BUILD of a str is not allowed"},
      {"\x80\x02}}b.", "BUILD of a dict is not allowed"},
      {"\x80\x02" + global("numpy", "dtype") + "(" + str("O") + "tR.", "numpy dtype 'O' is not a plain number's"},
      {"\x80\x02" + global("_codecs", "encode") + str("x") + str("utf-8") + "\x86R.", "_codecs.encode other than latin1"},
      {"\x80\x02" + global("os\x1b[2J", "system") + ".", "global os\\x1b[2J.system is not allowed"},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.refusal);
    expect_refused(write_checkpoint(dir, c.pickle), c.refusal);
  }
}

// Broken or hostile structure: storages, shapes, truncation, caps.
TEST(TorchCheckpoint, RefusesBrokenTensorsAndInputsPastTheCaps) {
  const TempDir dir;
  const auto one = [&](const std::string& tensor_ops, const std::string& storage) {
    return write_checkpoint(dir, state_dict("w", tensor_ops), {{"0", storage}});
  };
  expect_refused(one(tensor("0", 2, 0, {2}, {1}, "LongStorage"), std::string(16, '\0')),
                 "tensor 'w' is stored as torch.LongStorage; fmloc reads float32 tensors (torch.FloatStorage) only");
  expect_refused(one(tensor("0", 2, 1, {2}, {1}), floats({1, 2})), "needs more than the 2 values of its storage");
  expect_refused(one(tensor("0", 4, 0, {2, 2}, {3, 1}), floats({1, 2, 3, 4})), "its strides go past its storage");
  expect_refused(one(tensor("0", 3, 0, {3}, {1}), floats({1, 2})), "its storage holds 8 bytes, not the 3 float32");
  expect_refused(one(tensor("1", 2, 0, {2}, {1}), floats({1, 2})), "its storage model.pth/data/1 is missing");
  expect_refused(one(str("not a tensor"), ""), "state_dict entry 'w' is a str, not a tensor");
  expect_refused(write_checkpoint(dir, state_dict("w", tensor("0", 2, 0, {2}, {1})).substr(0, 40)), "truncated");
  expect_refused(write_checkpoint(dir, "\x80\x02]q\x00h\x00" "a."s), "data.pkl holds a list, not a dict");  // a cycle
  expect_refused(write_checkpoint(dir, "\x80\x02\x8a\x09" + std::string(9, '\x01') + "."), "an integer of 9 bytes");
  expect_refused(write_checkpoint(dir, "\x80\x02h\x05."), "memo 5 was never stored");
  expect_refused(write_checkpoint(dir, "\x80\x02}(0."), "stack underflow");

  const fs::path good = one(tensor("0", 2, 0, {2}, {1}), floats({1, 2}));
  EXPECT_EQ(TorchCheckpoint(good).tensor("w").values, (std::vector<float>{1, 2}));
  expect_refused(good, "more than 10 objects", {.max_objects = 10});
  expect_refused(good, "more than the 64 bytes fmloc reads", {.max_pickle_bytes = 64});
  expect_refused(good, "3 zip entries, more than the 2", {.max_entries = 2});
  expect_refused(good, "a storage of 2 values, more than the 4 bytes of tensors", {.max_tensor_bytes = 4});
  // Two tensors: {'state_dict': {'a': storage 0, 'b': storage KEY of numel values}}.
  const auto two = [&](const std::string& key, int numel) {
    const std::string pickle = "\x80\x02}(" + str("state_dict") + kOrderedDict + "(" + str("a") +
                               tensor("0", 2, 0, {2}, {1}) + str("b") + tensor(key, numel, 0, {1}, {1}) + "uu.";
    return write_checkpoint(dir, pickle, {{"0", floats({1, 2})}, {"1", floats({3, 4})}});
  };
  expect_refused(two("1", 2), "tensors of more than 12 bytes in all", {.max_tensor_bytes = 12});
  expect_refused(two("0", 4), "tensor 'b': its storage 0 is declared with 4 values and with 2");
  const TorchCheckpoint shared(two("0", 2));  // two tensors over one storage
  EXPECT_EQ(shared.tensor("a").values, (std::vector<float>{1, 2}));
  EXPECT_EQ(shared.tensor("b").values, (std::vector<float>{1}));
  expect_refused(write_checkpoint(dir, state_dict("w", tensor("0", 2, 0, {2}, {1})), {{"0", floats({1, 2})}}),
                 "1 tensors, more than the 0", {.max_tensors = 0});
}

TEST(TorchCheckpoint, SaysHowToResaveTheLegacyFormatAndRefusesOtherFiles) {
  const TempDir dir;
  test::write_bytes(dir / "old.pth.tar", std::string("\x80\x02\x8a\x0a\x6c\xfc\x9c\x46\xf9\x20\x6a\xa8\x50\x19.", 15));
  expect_refused(dir / "old.pth.tar", "torch.save(torch.load(f), f, _use_new_zipfile_serialization=True)");
  test::write_bytes(dir / "text.pth", "not a checkpoint");
  expect_refused(dir / "text.pth", "not a PyTorch checkpoint (the zip archive torch.save writes)");
  expect_refused(dir.path(), "a folder, not a regular file");
  write_zip(dir / "empty.pth", {{"model/weights.bin", "x"}});
  expect_refused(dir / "empty.pth", "no FOLDER/data.pkl entry");
  write_zip(dir / "two.pth", {{"a/data.pkl", "\x80\x02}."}, {"b/data.pkl", "\x80\x02}."}});
  expect_refused(dir / "two.pth", "two data.pkl entries");
  write_zip(dir / "big.pth", {{"a/data.pkl", "\x80\x02}."}, {"a/byteorder", "big"}});
  expect_refused(dir / "big.pth", "a big-endian checkpoint");
}

}  // namespace
}  // namespace fmloc
