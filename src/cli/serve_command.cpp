// fmloc serve: the localization service (src/serve/, docs/serve.md) on one map.
#include <cstdio>

#include "cli/command_options.hpp"
#include "cli/commands.hpp"
#include "serve/server.hpp"

namespace fmloc::cli {
namespace {

Flags flags() {
  Flags flags;
  // The ranking rows of localize, but not the score files of a query sequence the server never sees.
  flags.own("map", "MAP", "the map (fmloc map build)")
      .rows<ServeOptions>()
      .rows<LocalizerOptions>({"top_n", "min_score", "top_k", "theta", "landmarks", "landmark_rule", "landmark_empty",
                               "mode", "local_candidates"});
  return engine_flags(server_flags(flags), kMapsModelHelp, true);
}

}  // namespace

std::string serve_help() {
  return R"(usage: fmloc serve --map MAP [--model DIR] [--listen 127.0.0.1:8470] [--token-file FILE] [options]

An HTTP/1.1 service that localizes frames against the map (docs/serve.md): POST /v1/localize
(one frame), /v1/trajectories (a robot's stream, filtered as localize --filter F --online),
GET /v1/map, /v1/events (Server-Sent Events of every localization), /metrics (Prometheus),
/v1/openapi.json, /healthz, and at / a page that draws the floor plan and the live trajectories
(open /?token=TOKEN once). The model is loaded once. The ranking options below are the defaults
of requests, whose query parameters mode, top_n, min_score, top_k, theta, landmark_rule and
landmark_empty may change them (each other set of them loads the model once more, up to
--localizer-variants). Every route but /healthz needs the token of --token-file; beyond
loopback it is required, and travels in clear: put a TLS proxy in front. SIGTERM or SIGINT
stop accepting, finish the requests in flight and exit 0.

options:
)" + flags().help();
}

int run_serve(const std::vector<std::string>& argv) {
  const Args args("fmloc serve", argv, flags().specs());
  if (print_help_if_asked(args, serve_help())) return 0;
  ServeOptions options;
  apply(args, options);
  serve::check_serve_options(options);  // before the map and the model are loaded
  LocalizerOptions localizer = localizer_options(args, "serve");
  localizer.on_progress = nullptr;  // requests run at once: progress lines would interleave
  // Before any thread starts, so that only run_until_signal sees them.
  serve::block_stop_signals();
  const Map map = Map::open(args.required("map"));
  serve::Server server(map, localizer, options);
  std::fprintf(stderr, "serve: %zu references, listening on http://%s:%d/\n", map.size(),
               options.listen.substr(0, options.listen.rfind(':')).c_str(), server.port());
  serve::run_until_signal(server);
  std::fprintf(stderr, "serve: stopped\n");
  return 0;
}

}  // namespace fmloc::cli
