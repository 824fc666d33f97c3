#include "cli/option_names.hpp"

#include <utility>

namespace fmloc::cli {
namespace {

// Longer names first, so that a name is never replaced inside a longer one.
constexpr std::pair<const char*, const char*> kFlags[] = {
    {"MapBuildOptions::engine.max_image_pixels", "--max-pixels"},
    {"MapBuildOptions::engine.precision", "--precision"},
    {"MapBuildOptions::engine.batch_size", "--batch-size"},
    {"MapBuildOptions::engine.threads", "--threads"},
    {"MapBuildOptions::embeddings.model", "--embed-model"},
    {"MapBuildOptions::embeddings.url", "--embed-url"},
    {"MapBuildOptions::llm.temperature", "--llm-temperature"},
    {"MapBuildOptions::llm.samples", "--llm-samples"},
    {"MapBuildOptions::llm.model", "--llm-model"},
    {"MapBuildOptions::llm.api", "--llm-api"},
    {"MapBuildOptions::llm.url", "--llm-url"},
    {"MapBuildOptions::server_deadline_s", "--server-deadline"},
    {"MapBuildOptions::room_candidates", "--room-candidates"},
    {"MapBuildOptions::room_labels", "--room-labels"},
    {"MapBuildOptions::room_prompt", "--room-prompt"},
    {"MapBuildOptions::local_features", "--no-local-features"},
    {"MapBuildOptions::rebuild", "--rebuild"},
    {"MapBuildOptions::prompt", "--prompt"},
    {"MapBuildOptions::labels", "--labels"},
    {"MapBuildOptions::top_k", "--top-k"},
    {"MapBuildOptions::theta", "--theta"},
    {"MapBuildOptions::model", "--model"},
    {"LocalizerOptions::allow_precision_mismatch", "--allow-precision-mismatch"},
    {"LocalizerOptions::engine.max_image_pixels", "--max-pixels"},
    {"LocalizerOptions::engine.precision", "--precision"},
    {"LocalizerOptions::engine.batch_size", "--batch-size"},
    {"LocalizerOptions::engine.threads", "--threads"},
    {"LocalizerOptions::local_scores.are_distances", "--local-scores-are-distances"},
    {"LocalizerOptions::local_scores.query_names", "the query sequence's names"},
    {"LocalizerOptions::local_scores.matrix", "--local-scores"},
    {"LocalizerOptions::local_scores.file", "--local-scores"},
    {"LocalizerOptions::local_scores", "--local-scores"},
    {"LocalizerOptions::server_deadline_s", "--server-deadline"},
    {"LocalizerOptions::local_candidates", "--local-candidates"},
    {"LocalizerOptions::embedding_url", "--embed-url"},
    {"LocalizerOptions::answer_cache", "--answer-cache"},
    {"LocalizerOptions::landmarks", "--landmarks"},
    {"LocalizerOptions::min_score", "--min-score"},
    {"LocalizerOptions::llm_url", "--llm-url"},
    {"LocalizerOptions::top_n", "--top-n"},
    {"LocalizerOptions::top_k", "--top-k"},
    {"LocalizerOptions::theta", "--theta"},
    {"LocalizerOptions::model", "--model"},
    {"LocalizerOptions::mode", "--mode"},
    {"LocalizerOptions::landmark_empty", "--landmark-empty"},
    {"LocalizerOptions::landmark_rule", "--landmark-rule"},
    {"AlignOptions::inlier_distance_m", "--inlier-distance"},
    {"AlignOptions::inlier_angle_deg", "--inlier-angle"},
    {"AlignOptions::query_stride", "--query-stride"},
    {"AlignOptions::min_inliers", "--min-inliers"},
    {"AlignOptions::intrinsics", "--intrinsics"},
    {"LandmarkOptions::exclude_radius", "--exclude-radius"},
    {"LandmarkOptions::min_gain", "--min-gain"},
    {"LandmarkOptions::holdout", "--holdout"},
    {"LandmarkOptions::search", "--search"},
    {"LabelSuggestOptions::server_deadline_s", "--server-deadline"},
    {"LabelSuggestOptions::llm.temperature", "--llm-temperature"},
    {"LabelSuggestOptions::llm.samples", "--llm-samples"},
    {"LabelSuggestOptions::llm.model", "--llm-model"},
    {"LabelSuggestOptions::llm.api", "--llm-api"},
    {"LabelSuggestOptions::llm.url", "--llm-url"},
    {"LabelSuggestOptions::answer_cache", "--answer-cache"},
    {"LabelSuggestOptions::per_room", "--per-room"},
    {"LabelSuggestOptions::prompt", "--prompt"},
    {"LabelSuggestOptions::rooms", "--rooms"},
    {"TrajectoryOptions::filter_motion_m", "--filter-motion"},
    {"TrajectoryOptions::filter_temperature", "--filter-temperature"},
    {"TrajectoryOptions::filter", "--filter"},
    {"CompareOptions::filter_motion_m", "--filter-motion"},
    {"CompareOptions::filters", "--filter"},
    {"AddLabelsOptions::allow_precision_mismatch", "--allow-precision-mismatch"},
    {"AddLabelsOptions::engine.precision", "--precision"},
    {"AddLabelsOptions::engine.threads", "--threads"},
    {"AddLabelsOptions::engine.batch_size", "--batch-size"},
    {"AddLabelsOptions::model", "--model"},
    {"PullOptions::local_dir", "--dir"},
    {"ClipOptions::precision", "--precision"},
};

}  // namespace

std::string with_flag_names(std::string message) {
  for (const auto& [api, flag] : kFlags) {
    const std::string name = api;
    for (std::size_t at = message.find(name); at != std::string::npos; at = message.find(name, at + 1))
      message.replace(at, name.size(), flag);
  }
  return message;
}

}  // namespace fmloc::cli
