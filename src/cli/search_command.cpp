// fmloc search: where in the map is what a text names, frames or rooms ranked best first.
#include <fmt/format.h>

#include <cstdio>

#include "cli/command_options.hpp"
#include "cli/commands.hpp"
#include "fmloc/core.hpp"

namespace fmloc::cli {
namespace {

Flags flags() {
  Flags flags;
  flags.own("map", "MAP", "the map (fmloc map build)")
      .rows<SearchOptions>()
      .own("json", "", "print a JSON array, one object per TEXT (docs/formats.md), instead of the table");
  return engine_flags(flags, kMapsModelHelp, true);
}

std::string position(const std::optional<std::array<double, 3>>& t) {
  return t ? fmt::format("({:.2f}, {:.2f}, {:.2f})", (*t)[0], (*t)[1], (*t)[2]) : "(no pose)";
}

std::string table(const SearchResult& result) {
  std::string out = fmt::format("{} by {}\n", printable(result.text), search_by_name(result.by));
  int rank = 0;
  for (const FrameHit& f : result.frames)
    out += fmt::format("  {:>3}  {:.4f}  {}  {}  {}\n", ++rank, f.score, printable(f.name),
                       f.room.empty() ? "(no room)" : printable(f.room),
                       position(f.pose ? std::optional(f.pose->t) : std::nullopt));
  for (const RoomHit& r : result.rooms) {
    std::string frames;
    for (const FrameHit& f : r.frames) frames += (frames.empty() ? "" : ", ") + printable(f.name);
    out += fmt::format("  {:>3}  {:.4f}  {}  {}  {}\n", ++rank, r.score, printable(r.room), position(r.centroid), frames);
  }
  return out;
}

}  // namespace

std::string search_help() {
  return R"(usage: fmloc search --map MAP [options] [--] TEXT...

Ranks the map's frames (--by frame) or rooms (--by room) for each TEXT, best first: by the CLIP
cosine of the prompt-filled text ("a photo of a {}", the map's --prompt) with each frame's
stored image embedding. A room scores the mean of its best --room-frames frames' cosines; a
frame's room is the one fmloc found in it when the map was built (the room it shows).
The table has per frame: rank, score, name, room, position; per room: rank, score, room, the
centroid of its posed frames and its best frames. Every argument after -- is a TEXT.

options:
)" + flags().help();
}

int run_search(const std::vector<std::string>& argv) {
  const Args args("fmloc search", argv, flags().specs());
  if (print_help_if_asked(args, search_help())) return 0;
  if (args.positionals().empty()) throw Error("expected at least one TEXT (see fmloc search --help)");
  SearchOptions options;
  apply(args, options);
  options.check();
  LocalizerOptions localizing;
  apply(args, localizing, {"model", "allow_precision_mismatch", "engine."});
  const Localizer localizer(Map::open(args.required("map")), localizing);
  const std::vector<SearchResult> results = localizer.search(args.positionals(), options);
  std::string out;
  if (args.flag("json"))
    out = search_json(results);
  else
    for (const SearchResult& r : results) out += table(r);
  std::fwrite(out.data(), 1, out.size(), stdout);
  return std::fflush(stdout) == 0 ? 0 : 1;
}

}  // namespace fmloc::cli
