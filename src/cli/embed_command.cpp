// fmloc embed: CLIP embeddings of images and texts, written as safetensors with the tensor names
// of the reference outputs (text.input_ids, text.embeds, image.pixel_values, logits_per_image, ...).
#include <string>
#include <vector>

#include "cli/commands.hpp"
#include "cli/model_options.hpp"
#include "io/safetensors.hpp"

namespace fmloc::cli {
namespace {

const std::string kHelp = std::string(R"(usage: fmloc embed --model DIR [--image PATH]... [--text STRING]... --out FILE.safetensors

Encodes every --image and --text, in the order given, and writes float32 tensors:
  text.input_ids [T,77] (I32), text.pooled, text.embeds, text.embeds_norm,
  image.pixel_values [N,3,S,S], image.pooled, image.embeds, image.embeds_norm,
  logits_per_image [N,T] and logits_per_text [T,N] (when both are given), logit_scale, logit_scale_exp.
--text=VALUE takes VALUE literally (also empty or starting with '-').

options:
  --image PATH       an image file (JPEG or PNG); repeatable
  --text STRING      a text; repeatable
  --out FILE         the output .safetensors file (written atomically)
)") + kModelOptionsHelp;

void add_matrix(SafetensorsWriter& w, const std::string& name, const Matrix& m) {
  w.add_f32(name, {m.rows, m.cols}, m.data);
}

}  // namespace

int run_embed(const std::vector<std::string>& argv) {
  const Args args("fmloc embed", argv, with_model_options({{"image", true}, {"text", true}, {"out", true}}));
  if (print_help_if_asked(args, kHelp.c_str())) return 0;
  if (!args.positionals().empty()) throw Error("unexpected argument '" + args.positionals()[0] + "' (texts go after --text)");
  const auto& texts = args.all("text");
  const std::vector<std::filesystem::path> images(args.all("image").begin(), args.all("image").end());
  const std::string out = args.required("out");
  if (texts.empty() && images.empty()) throw Error("nothing to encode: give at least one --image or --text");

  ClipModel model = load_model(args);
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
  writer.write(out);
  return 0;
}

}  // namespace fmloc::cli
