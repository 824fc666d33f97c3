// fmloc embed: CLIP embeddings of images and texts, written as safetensors with the tensor names
// of the reference outputs (text.input_ids, text.embeds, image.pixel_values, logits_per_image, ...).
#include <string>
#include <vector>

#include "cli/command_options.hpp"
#include "cli/commands.hpp"
#include "fmloc/hub.hpp"

namespace fmloc::cli {
namespace {

Flags flags() {
  Flags flags;
  flags.own("image", "PATH", "an image file (JPEG or PNG); repeatable")
      .own("text", "STRING", "a text; repeatable")
      .own("out", "FILE", "the output .safetensors file (written atomically)");
  return engine_flags(flags, "CLIP model folder (Hugging Face or OpenCLIP layout)");
}

}  // namespace

std::string embed_help() {
  return std::string(R"(usage: fmloc embed --model DIR [--image PATH]... [--text STRING]... --out FILE.safetensors

Encodes every --image and --text, in the order given, and writes float32 tensors:
  text.input_ids [T,77] (I32), text.pooled, text.embeds, text.embeds_norm,
  image.pixel_values [N,3,S,S], image.pooled, image.embeds, image.embeds_norm,
  logits_per_image [N,T] and logits_per_text [T,N] (when both are given), logit_scale, logit_scale_exp.
--text=VALUE takes VALUE literally (also empty or starting with '-').

options:
)") + flags().help();
}

int run_embed(const std::vector<std::string>& argv) {
  const Args args("fmloc embed", argv, flags().specs());
  if (print_help_if_asked(args, embed_help())) return 0;
  if (!args.positionals().empty()) throw Error("unexpected argument '" + args.positionals()[0] + "' (texts go after --text)");
  const std::vector<std::string>& texts = args.all("text");
  const std::vector<ImageInput> images(args.all("image").begin(), args.all("image").end());
  const std::string out = args.required("out");
  if (texts.empty() && images.empty()) throw Error("nothing to encode: give at least one --image or --text");
  ClipModel model = ClipModel::load(resolve_model_dir(args.required("model")), engine_options(args));
  write_embeddings(model, images, texts, out);
  return 0;
}

}  // namespace fmloc::cli
