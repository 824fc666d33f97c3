// fmloc/clip.hpp: write_embeddings, the file of fmloc embed, with the tensor names of the
// reference outputs (testdata/clip/README.md).
#include "fmloc/clip.hpp"
#include "io/safetensors.hpp"

namespace fmloc {
namespace {

void add_matrix(SafetensorsWriter& w, const std::string& name, const Matrix& m) { w.add_f32(name, {m.rows, m.cols}, m.data); }

}  // namespace

void write_embeddings(ClipModel& model, std::span<const ImageInput> images, std::span<const std::string> texts,
                      const std::filesystem::path& file) {
  if (texts.empty() && images.empty()) throw Error("nothing to encode: no image and no text");
  const ClipGeometry& g = model.geometry();
  SafetensorsWriter writer;
  Matrix text_embeds, image_embeds;
  if (!texts.empty()) {
    TextEncoding text = model.encode_texts(texts);
    std::vector<std::int32_t> ids;
    for (const auto& row : text.input_ids) ids.insert(ids.end(), row.begin(), row.end());
    writer.add_i32("text.input_ids", {static_cast<std::int64_t>(texts.size()), g.context_length}, ids);
    add_matrix(writer, "text.pooled", text.pooled);
    add_matrix(writer, "text.embeds", text.embeds);
    add_matrix(writer, "text.embeds_norm", normalize_rows(text.embeds));
    text_embeds = std::move(text.embeds);
  }
  if (!images.empty()) {
    ImageEncoding image = model.encode_images(images);
    writer.add_f32("image.pixel_values", {image.pixel_values.rows, 3, g.image_size, g.image_size}, image.pixel_values.data);
    add_matrix(writer, "image.pooled", image.pooled);
    add_matrix(writer, "image.embeds", image.embeds);
    add_matrix(writer, "image.embeds_norm", normalize_rows(image.embeds));
    image_embeds = std::move(image.embeds);
  }
  if (!texts.empty() && !images.empty()) {
    const Matrix logits = clip_logits(image_embeds, text_embeds, model.logit_scale_exp());
    add_matrix(writer, "logits_per_image", logits);
    Matrix transposed(logits.cols, logits.rows);
    for (int i = 0; i < logits.rows; ++i)
      for (int j = 0; j < logits.cols; ++j) transposed.row(j)[i] = logits.row(i)[j];
    add_matrix(writer, "logits_per_text", transposed);
  }
  const float scale[] = {model.logit_scale()}, scale_exp[] = {model.logit_scale_exp()};
  writer.add_f32("logit_scale", {}, scale);
  writer.add_f32("logit_scale_exp", {}, scale_exp);
  writer.write(file);
}

}  // namespace fmloc
