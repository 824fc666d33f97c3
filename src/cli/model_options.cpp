#include "cli/model_options.hpp"

#include <cstdio>

#include "hub/hub_client.hpp"

namespace fmloc::cli {

std::vector<OptionSpec> with_model_options(std::vector<OptionSpec> options) {
  for (const char* name : {"model", "layout", "threads", "batch-size", "max-pixels"}) options.push_back({name, true});
  options.push_back({"help", false});
  return options;
}

ClipOptions clip_options(const Args& args) {
  ClipOptions options;
  options.threads = args.non_negative_int("threads", 0);
  options.batch_size = args.positive_int("batch-size", options.batch_size);
  if (auto limit = args.last("max-pixels")) {
    std::size_t used = 0;
    unsigned long long value = 0;
    try {
      value = std::stoull(*limit, &used);
    } catch (const std::exception&) {
    }
    if (value == 0 || used != limit->size()) throw Error("--max-pixels expects a positive integer, got '" + *limit + "'");
    options.max_image_pixels = value;
  }
  const std::string layout = args.last("layout").value_or("auto");
  if (layout == "auto") options.layout = WeightLayout::Auto;
  else if (layout == "hf") options.layout = WeightLayout::HuggingFace;
  else if (layout == "open_clip") options.layout = WeightLayout::OpenClip;
  else throw Error("--layout must be auto, hf or open_clip, got '" + layout + "'");
  return options;
}

ClipModel load_model(const Args& args) {
  return ClipModel::load(resolve_model_dir(args.required("model")), clip_options(args));
}

bool print_help_if_asked(const Args& args, const char* help) {
  if (!args.flag("help")) return false;
  std::fputs(help, stdout);
  return true;
}

}  // namespace fmloc::cli
