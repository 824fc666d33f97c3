#include "descriptor/clip_scene_encoder.hpp"

#include <exception>
#include <stop_token>
#include <thread>
#include <utility>
#include <vector>

#include "clip/model_files.hpp"
#include "descriptor/label_list.hpp"
#include "image/preprocess.hpp"
#include "io/sha256.hpp"

namespace fmloc {
namespace {

std::string model_identity(const ClipModelInfo& info, const std::stop_token& stop) {
  std::vector<std::filesystem::path> files = {info.config_file, info.weights_file};
  for (const char* name : {"preprocessor_config.json", "vocab.json", "merges.txt"})
    if (std::filesystem::exists(info.directory / name)) files.push_back(info.directory / name);
  std::string digests;
  for (const auto& file : files) digests += file.filename().string() + ' ' + sha256_file_hex(file, stop) + '\n';
  return "clip sha256:" + sha256_hex(digests);
}

// The model loads while another thread hashes its files: loading leaves a core idle much of the
// time (copies, page faults), and hashing a ViT-B/32 takes about a third of a second. A load that
// fails stops the hashing.
std::pair<ClipModel, std::string> load_identified(const std::filesystem::path& dir, const ClipOptions& options) {
  const ClipModelInfo files = locate_model_files(dir, options.layout);
  std::string identity;
  std::exception_ptr hash_error;
  std::jthread hashing([&](std::stop_token stop) {
    try {
      identity = model_identity(files, stop);
    } catch (...) {
      hash_error = std::current_exception();
    }
  });
  ClipModel model = ClipModel::load(dir, options);
  hashing.join();
  if (hash_error) std::rethrow_exception(hash_error);
  return {std::move(model), std::move(identity)};
}

}  // namespace

ClipSceneEncoder::ClipSceneEncoder(const std::filesystem::path& model_dir, const ClipOptions& options)
    : ClipSceneEncoder(load_identified(model_dir, options), options) {}

ClipSceneEncoder::ClipSceneEncoder(std::pair<ClipModel, std::string> loaded, const ClipOptions& options)
    : model_(std::move(loaded.first)), batch_size_(options.batch_size), max_image_pixels_(options.max_image_pixels),
      identity_(std::move(loaded.second)) {}

Matrix ClipSceneEncoder::encode_labels(std::span<const std::string> labels, std::string_view prompt_template) {
  std::vector<std::string> prompts;
  prompts.reserve(labels.size());
  for (const std::string& label : labels) prompts.push_back(fill_prompt(prompt_template, label));
  return normalize_rows(model_.encode_texts(prompts).embeds);
}

Matrix ClipSceneEncoder::encode_frames(std::span<const ImageInput> frames) {
  return normalize_rows(model_.encode_images(frames).embeds);
}

int ClipSceneEncoder::input_floats() const {
  const int side = model_.geometry().image_size;
  return 3 * side * side;
}

// What ClipModel::preprocess does after decoding.
void ClipSceneEncoder::prepare_frame(const Image& decoded, float* input) const {
  preprocess_image(decoded, {model_.geometry().image_size, model_.normalization()}, input);
}

Matrix ClipSceneEncoder::encode_prepared(Matrix& inputs) {
  ImageEncoding encoded = model_.encode_pixels(std::move(inputs));
  inputs = std::move(encoded.pixel_values);
  return normalize_rows(encoded.embeds);
}

}  // namespace fmloc
