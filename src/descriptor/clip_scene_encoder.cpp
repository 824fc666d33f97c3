#include "descriptor/clip_scene_encoder.hpp"

#include <vector>

#include "descriptor/label_list.hpp"
#include "io/sha256.hpp"

namespace fmloc {
namespace {

std::string model_identity(const ClipModelInfo& info) {
  std::vector<std::filesystem::path> files = {info.config_file, info.weights_file};
  for (const char* name : {"preprocessor_config.json", "vocab.json", "merges.txt"})
    if (std::filesystem::exists(info.directory / name)) files.push_back(info.directory / name);
  std::string digests;
  for (const auto& file : files) digests += file.filename().string() + ' ' + sha256_file_hex(file) + '\n';
  return "clip sha256:" + sha256_hex(digests);
}

}  // namespace

ClipSceneEncoder::ClipSceneEncoder(const std::filesystem::path& model_dir, const ClipOptions& options)
    : model_(ClipModel::load(model_dir, options)), batch_size_(options.batch_size), identity_(model_identity(model_.info())) {}

Matrix ClipSceneEncoder::encode_labels(std::span<const std::string> labels, std::string_view prompt_template) {
  std::vector<std::string> prompts;
  prompts.reserve(labels.size());
  for (const std::string& label : labels) prompts.push_back(fill_prompt(prompt_template, label));
  return normalize_rows(model_.encode_texts(prompts).embeds);
}

Matrix ClipSceneEncoder::encode_frames(std::span<const ImageInput> frames) {
  return normalize_rows(model_.encode_images(frames).embeds);
}

}  // namespace fmloc
