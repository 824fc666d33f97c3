#pragma once
// The options the FM-Loc commands (map, localize, landmarks, demo) share: which vision-language
// model, which labels and prompts, how descriptors are matched; and progress lines for long work.
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "cli/args.hpp"
#include "cli/model_options.hpp"
#include "descriptor/scene_encoder.hpp"
#include "localize/map_queries.hpp"
#include "localize/method_rankings.hpp"
#include "map/map_store.hpp"

namespace fmloc::cli {

inline const std::string kEncoderOptionsHelp =
    std::string("  --model DIR        CLIP model folder (Hugging Face or OpenCLIP layout), or synthetic:office-floor\n"
                "                     for the simulated sensor of the synthetic world (see fmloc demo)\n") +
    kModelTuningHelp;

constexpr const char* kDescriptorOptionsHelp = R"(  --labels FILE      the object label list, one per line (default: data/coco_labels.txt and
                     data/indoor_labels.txt)
  --extra-labels FILE  labels added to the list; repeatable
  --prompt TEXT      CLIP prompt of object and room labels, {} is the label (default "a photo of a {}")
  --top-k N          objects per descriptor (default 5)
  --room-labels FILE the built-in room proposer's vocabulary (default data/room_labels.txt)
  --room-prompt TEXT the room proposer's prompt, {l1}..{l9} or {objects} are the top objects
                     (default "I think I see a {l1}, {l2}, {l3}, {l4}, {l5} here. Therefore,
                     this place is most probably a ")
  --room-candidates N  room labels the proposer offers CLIP per image (default 5)
  --theta X          room similarity threshold θ of eq. 4 (default 0.75; 1 turns the room term off)
  --llm-url URL      propose rooms with a language model on this OpenAI-compatible server
                     (llama-server, Ollama, vLLM, OpenAI: http://127.0.0.1:8080, /v1 optional);
                     the API key comes from FMLOC_LLM_API_KEY (else OPENAI_API_KEY); answers are
                     cached in the map; the built-in proposer answers where the model names no room
  --llm-model NAME   the server's model (required with --llm-url)
  --llm-api NAME     completions (default) or chat
  --llm-samples N    completions per image (default 5)
  --llm-temperature T  sampling temperature (default 0.7)
  --embed-url URL    take e(room) of eq. 4 from this server's /v1/embeddings (as the paper took
                     GPT-3's) instead of CLIP's text encoder; cached in the map
  --embed-model NAME the embedding model (required with --embed-url)
  --config FILE      a TOML file of these options, keys named like the long flags
                     (llm-url = "http://..."); the command line wins
)";

std::vector<OptionSpec> with_encoder_options(std::vector<OptionSpec> options);
std::vector<OptionSpec> with_descriptor_options(std::vector<OptionSpec> options);
// --llm-url and --embed-url (a map's servers, when they moved) and --config.
std::vector<OptionSpec> with_llm_url(std::vector<OptionSpec> options);

// CLIP for a folder, the simulated sensor for "synthetic:...".
std::unique_ptr<SceneEncoder> open_encoder(const std::string& model, const Args& args);

// The object labels the options ask for.
std::vector<std::string> object_labels(const Args& args);
// The map settings the descriptor options ask for (the encoder's fields are left to map build).
MapSettings descriptor_settings(const Args& args);

// Matching options: the map's defaults, overridden by --top-k, --theta, --top-n, --min-score.
MatchOptions match_options(const MapSettings& settings, const Args& args);

// Those options and the local and joint ones: --online, --local-candidates, --local-scores,
// --local-scores-are-distances.
std::vector<OptionSpec> with_ranking_options(std::vector<OptionSpec> options);
RankingOptions ranking_options(const MatchOptions& match, const Args& args);
// S_pat for the queries (localize/local_score_sources.hpp), with progress on stderr.
std::unique_ptr<LocalScores> local_scores_for(const LoadedMap& map, const Sequence& queries, const Args& args);
// Progress of the verification of candidate sets, as `what`.
std::function<void(int, int)> verification_progress(const char* what);

// The map opened for new images with the command's --model and model options.
MapQueries open_map_for_queries(const std::string& map_file, const Args& args);
// Describes the frames, printing progress as `what`.
std::vector<FrameDescription> describe_with_progress(MapQueries& queries, const Sequence& sequence, const char* what);

}  // namespace fmloc::cli
