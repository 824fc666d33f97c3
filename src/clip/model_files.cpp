#include "clip/model_files.hpp"

#include "io/data_files.hpp"

namespace fmloc {

namespace fs = std::filesystem;

ClipModelInfo locate_model_files(const fs::path& dir, WeightLayout layout) {
  if (!fs::is_directory(dir)) throw Error(dir.string() + ": not a model directory");
  if (layout == WeightLayout::Auto) {
    const bool has_hf = fs::exists(dir / "config.json") && fs::exists(dir / "model.safetensors");
    const bool has_open_clip = fs::exists(dir / "open_clip_config.json") && fs::exists(dir / "open_clip_model.safetensors");
    if (has_hf) layout = WeightLayout::HuggingFace;
    else if (has_open_clip) layout = WeightLayout::OpenClip;
    else
      throw Error(dir.string() + ": no CLIP model found: expected config.json + model.safetensors (Hugging Face) "
                                 "or open_clip_config.json + open_clip_model.safetensors (OpenCLIP)");
  }
  const bool hf = layout == WeightLayout::HuggingFace;
  ClipModelInfo info{dir, layout, dir / (hf ? "model.safetensors" : "open_clip_model.safetensors"),
                     dir / (hf ? "config.json" : "open_clip_config.json"), {}};
  for (const auto& f : {info.config_file, info.weights_file})
    if (!fs::exists(f))
      throw Error(f.string() + ": missing (needed for the " + (hf ? "Hugging Face" : "OpenCLIP") + " layout)");
  return info;
}

Tokenizer load_model_tokenizer(const fs::path& dir, std::string& source) {
  if (fs::exists(dir / "vocab.json") || fs::exists(dir / "merges.txt")) {
    source = (dir / "vocab.json").string() + " + merges.txt";
    return Tokenizer::from_hf_files(dir / "vocab.json", dir / "merges.txt");
  }
  const fs::path bpe = find_data_file("bpe_simple_vocab_16e6.txt.gz");
  source = bpe.string();
  return Tokenizer::from_bpe_file(bpe);
}

}  // namespace fmloc
