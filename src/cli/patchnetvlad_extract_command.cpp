// fmloc patchnetvlad extract: feature_extract.py's files (globalfeats.npy, patchfeats_psize*_*.npy)
// from an official checkpoint and configuration.
#include <string>
#include <vector>

#include "cli/command_options.hpp"
#include "cli/commands.hpp"
#include "cli/progress.hpp"
#include "fmloc/patchnetvlad.hpp"
#include "fmloc/core.hpp"

namespace fmloc::cli {
namespace {

Flags flags() {
  Flags flags;
  flags.own("checkpoint", "FILE", "the official checkpoint (.pth.tar, torch.save's zip format)")
      .own("patchnetvlad-config", "PRESET|FILE", "performance, speed, storage, or an official-style .ini file")
      .own("images", "DIR|LIST", "a folder of images, or a text file of image paths one per line")
      .own("out", "DIR", "the folder the .npy files are written to (created if missing)")
      .rows<PatchNetVladExtractOptions>();
  return flags;
}

}  // namespace

std::string patchnetvlad_extract_help() {
  return std::string(R"(usage: fmloc patchnetvlad extract --checkpoint FILE.pth.tar --patchnetvlad-config PRESET|FILE.ini
                                --images DIR|LIST --out DIR

Writes what Patch-NetVLAD's feature_extract.py writes: DIR/globalfeats.npy, float32 [images, num_pcs]
in the images' order, and per image and patch size P DIR/patchfeats_psize{P}_{stem}.npy, float32
[num_pcs, patches]. A folder's images are its top-level files as gen_image_file_list.py lists them,
in natural order; a list holds paths relative to the current directory. JPEG and PNG are decoded;
grey, palette and RGBA images are converted to RGB (the official code cannot read them), with a
warning.

options:
)") + flags().help();
}

int run_patchnetvlad_extract(const std::vector<std::string>& argv) {
  const Args args("fmloc patchnetvlad extract", argv, flags().specs());
  if (print_help_if_asked(args, patchnetvlad_extract_help())) return 0;
  if (!args.positionals().empty()) throw Error("unexpected argument '" + printable(args.positionals()[0]) + "'");
  PatchNetVladExtractOptions options;
  apply(args, options);
  const PatchNetVladConfig config = patchnetvlad_config(args.required("patchnetvlad-config"));
  const std::vector<std::filesystem::path> images = patchnetvlad_image_list(args.required("images"));
  const std::string out = args.required("out");
  const PatchNetVladExtractor extractor(args.required("checkpoint"), config, options);
  write_patchnetvlad_features(extractor, images, out, progress_lines("patchnetvlad extract"));
  return 0;
}

}  // namespace fmloc::cli
