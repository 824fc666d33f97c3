#include "cli/pipeline_options.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cstdio>

#include "cli/progress.hpp"
#include "descriptor/label_list.hpp"
#include "descriptor/room_proposer.hpp"
#include "localize/local_score_sources.hpp"
#include "map/map_builder.hpp"
#include "map/room_embeddings.hpp"
#include "map/room_proposers.hpp"
#include "descriptor/scene_encoders.hpp"

namespace fmloc::cli {

std::vector<OptionSpec> with_llm_url(std::vector<OptionSpec> options) {
  options.push_back({"llm-url", true});
  options.push_back({"embed-url", true});
  options.push_back({"config", true});
  return options;
}

std::vector<OptionSpec> with_encoder_options(std::vector<OptionSpec> options) {
  return with_model_options(std::move(options));
}

std::vector<OptionSpec> with_descriptor_options(std::vector<OptionSpec> options) {
  for (const char* name : {"labels", "extra-labels", "prompt", "top-k", "room-labels", "room-prompt", "room-candidates",
                           "theta", "llm-model", "llm-api", "llm-samples", "llm-temperature", "embed-model"})
    options.push_back({name, true});
  return with_llm_url(std::move(options));
}

std::unique_ptr<SceneEncoder> open_encoder(const std::string& model, const Args& args) {
  return open_scene_encoder(model, clip_options(args));
}

std::vector<std::string> object_labels(const Args& args) {
  std::vector<std::string> labels = args.last("labels") ? read_label_file(*args.last("labels")) : default_object_labels();
  for (const std::string& file : args.all("extra-labels"))
    labels = extend_labels(std::move(labels), read_label_file(file), file);
  return labels;
}

MapSettings descriptor_settings(const Args& args) {
  MapSettings s = default_map_settings(args.required("model"));
  s.prompt_template = args.last("prompt").value_or(s.prompt_template);
  fill_prompt(s.prompt_template, "");  // a template without {} fails here
  s.room_prompt_template = args.last("room-prompt").value_or(s.room_prompt_template);
  s.top_k = args.positive_int("top-k", s.top_k);
  fill_room_prompt(s.room_prompt_template, std::vector<std::string>(s.top_k));  // asks for no more than top-k objects
  s.theta = args.number("theta", s.theta);
  set_vocabulary_proposer(s, args.last("room-labels") ? read_label_file(*args.last("room-labels")) : s.room_vocabulary,
                          args.positive_int("room-candidates", s.room_candidates));
  if (const auto url = args.last("llm-url")) {
    LlmRoomProposerOptions llm;
    llm.base_url = *url;
    llm.model = args.required("llm-model");
    llm.api = parse_llm_api(args.last("llm-api").value_or("completions"));
    llm.samples = args.positive_int("llm-samples", llm.samples);
    llm.temperature = args.number("llm-temperature", llm.temperature);
    set_llm_proposer(s, llm);
  } else if (args.last("llm-model")) {
    throw Error("--llm-model needs --llm-url (the server's base URL)");
  }
  if (const auto url = args.last("embed-url"))
    set_embedding_server(s, *url, args.required("embed-model"));
  else if (args.last("embed-model"))
    throw Error("--embed-model needs --embed-url (the server's base URL)");
  return s;
}

MatchOptions match_options(const MapSettings& settings, const Args& args) {
  MatchOptions o;
  o.top_k = args.positive_int("top-k", settings.top_k);
  o.theta = args.number("theta", settings.theta);
  o.top_n = args.positive_int("top-n", o.top_n);
  o.min_score = args.number("min-score", o.min_score);
  return o;
}

std::vector<OptionSpec> with_ranking_options(std::vector<OptionSpec> options) {
  for (const char* name : {"top-n", "min-score", "top-k", "theta", "local-candidates", "local-scores"})
    options.push_back({name, true});
  options.push_back({"online", false});
  options.push_back({"local-scores-are-distances", false});
  return options;
}

RankingOptions ranking_options(const MatchOptions& match, const Args& args) {
  RankingOptions o;
  o.top_n = match.top_n;
  o.min_score = match.min_score;
  o.local_candidates = args.positive_int("local-candidates", o.local_candidates);
  o.normalization = args.flag("online") ? LocalNormalization::Online : LocalNormalization::Trajectory;
  return o;
}

std::unique_ptr<LocalScores> local_scores_for(const LoadedMap& map, const Sequence& queries, const Args& args) {
  const LocalScoreSource source{args.last("local-scores"), args.flag("local-scores-are-distances")};
  const auto start = std::chrono::steady_clock::now();
  ProgressLine line;
  return open_local_scores(map, queries, source, [&](int done, int total) {
    line.images("local features", done, total, done,
                std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
  });
}

std::function<void(int, int)> verification_progress(const char* what) {
  const auto start = std::chrono::steady_clock::now();
  return [what = std::string(what) + " verify", start, line = std::make_shared<ProgressLine>()](int done, int total) {
    line->images(what, done, total, done, std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
  };
}

MapQueries open_map_for_queries(const std::string& map_file, const Args& args) {
  return MapQueries::open(LoadedMap::load(map_file), args.last("model"), clip_options(args), args.last("llm-url"),
                          args.last("embed-url"));
}

std::vector<FrameDescription> describe_with_progress(MapQueries& queries, const Sequence& sequence, const char* what) {
  ProgressLine line;
  return queries.describe(sequence.frames, [&](int done, int total, double seconds) {
    line.images(what, done, total, done, seconds);
  });
}

}  // namespace fmloc::cli
