#pragma once
// Landmark learning (paper, section IV-C, Table III): localize posed queries against the map with
// sets of object labels, filtered as LocalizerOptions::landmark_rule filters them, and keep the
// labels that matter. The paper's study removes one label at a time and keeps those whose removal
// raises the mean translation error by at least a threshold (0.1 m); a greedy backward elimination
// removes labels while that lowers the error. Landmarks are judged on queries they were not
// learned from: the last part of the queries (LandmarkOptions::holdout) or another sequence.
//
//   const fmloc::Localizer localizer(map);
//   const fmloc::LandmarkStudyResult study = fmloc::learn_landmarks(localizer, queries, {.holdout = 0.5});
//   fmloc::LocalizerOptions filtered{.landmarks = study.landmarks, .landmark_rule = study.rule};
//
// And candidate labels for the study from a language model (the paper's future work), which are
// not grounded in the place: suggest_labels, then map add-labels and learn_landmarks.
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "fmloc/export.hpp"
#include "fmloc/fmloc.hpp"

namespace fmloc {

// ---- Learning ----------------------------------------------------------------------------------

enum class LandmarkSearch {
  LeaveOneOut,  // the paper's: a landmark's removal alone raises the error by at least min_gain
  Greedy,       // backward elimination: remove the label whose removal lowers the error most, while
                // that lowers it by at least min_gain; the labels left are the landmarks
};
// "leave-one-out", "greedy".
FMLOC_API std::string_view landmark_search_name(LandmarkSearch search);
// Throws fmloc::Error for any other name.
FMLOC_API LandmarkSearch parse_landmark_search(std::string_view name);

struct FMLOC_API LandmarkOptions {
  LandmarkSearch search = LandmarkSearch::LeaveOneOut;
  double min_gain = 0.1;  // metres; 0.1 is the paper's threshold
  // The share of the queries held out of learning, the last ones (a contiguous split, so that
  // neighbouring frames do not leak), to test the landmarks on; 0: learn on every query.
  double holdout = 0;
  // learn_landmarks_from_map: a reference is not matched to the references within this many
  // metres of it (itself and its neighbours).
  double exclude_radius = 2;
  // Throws fmloc::Error naming the first option out of range as Struct::field (options.hpp's table).
  void check() const;
};

// How one set of landmarks does on a set of queries, against every label.
struct FMLOC_API LandmarkTest {
  double error_all_labels_m = 0, error_landmarks_m = 0;  // mean errors over the queries localized
  int queries = 0, references = 0;
  int unknown = 0;             // queries the landmarks left unknown (LandmarkEmpty::Unknown)
  int emptied_queries = 0;     // descriptors the landmarks left without an object
  int emptied_references = 0;
};

struct FMLOC_API LandmarkStep {
  std::string removed;  // the label the step removed
  double error_m;       // the mean error on the learning queries with the labels left
};

struct FMLOC_API LandmarkStudyResult {
  std::vector<std::string> labels;      // the map's object labels
  LandmarkRule rule = LandmarkRule::Intersect;
  LandmarkEmpty empty = LandmarkEmpty::Fallback;
  LandmarkSearch search = LandmarkSearch::LeaveOneOut;
  double min_gain = 0;
  double baseline_error_m = 0;          // on the learning queries, with every label
  std::vector<double> error_without_m;  // per label: with every label but that one
  std::vector<LandmarkStep> steps;      // greedy: the labels removed, in order
  std::vector<std::string> landmarks;   // in label order
  LandmarkTest learning;                // the landmarks on the queries they were learned from
  std::optional<LandmarkTest> held_out; // and on the held-out queries (LandmarkOptions::holdout)
  int queries = 0, references = 0;      // learning queries, references
};

// The study over the queries (poses required), with the localizer's top_k, theta, landmark_rule
// and landmark_empty; it starts from every label of the map. Room labels stay those chosen over
// the full label list. Throws fmloc::Error for a map frame or query without a pose, and for
// options out of range, naming them as LandmarkOptions::field.
FMLOC_API LandmarkStudyResult learn_landmarks(const Localizer& localizer, const Sequence& queries, const LandmarkOptions& options = {});

// The study with the map's own references as the queries, for a place with no posed query run:
// each reference is matched against the references farther than options.exclude_radius from it.
// With a holdout, the last references are the held-out queries.
FMLOC_API LandmarkStudyResult learn_landmarks_from_map(const Localizer& localizer, const LandmarkOptions& options = {});

// The queries' mean error with every label and with the landmarks (filtered by the localizer's
// landmark_rule and landmark_empty): how well landmarks learned elsewhere generalize.
FMLOC_API LandmarkTest test_landmarks(const Localizer& localizer, const Sequence& queries, const std::vector<std::string>& landmarks);

// ---- Landmark files ----------------------------------------------------------------------------

// LandmarkFile, read_landmark_file and write_landmark_file: fmloc/descriptor.hpp.

// ---- Candidate labels from a language model ----------------------------------------------------

// {room} is the room type, {n} the number of objects asked for.
inline constexpr std::string_view kDefaultSuggestPrompt =
    "List {n} static, distinctive objects that are typically found in a {room} and identify it: "
    "fixed furniture, appliances, fixtures and signs, not people and not small items that are "
    "carried around. Answer with the object names only, separated by commas.";

struct FMLOC_API LabelSuggestOptions {
  LlmOptions llm;  // the server (required), model, api, samples (per room) and temperature
  std::vector<std::string> rooms;  // the room types to ask about; empty: default_room_labels()
  int per_room = 10;               // objects asked for and kept per room
  std::string prompt = std::string(kDefaultSuggestPrompt);
  // Labels the suggestions must not repeat; empty: default_object_labels() (COCO and the indoor list).
  std::vector<std::string> known_labels;
  // Where answers are kept between runs (an SQLite file, created when missing; the command line's
  // is the localization answer cache); empty: in memory.
  std::filesystem::path answer_cache;
  double server_deadline_s = kDefaultServerDeadline;
  // Throws fmloc::Error naming the first option out of range as Struct::field (options.hpp's table).
  void check() const;
};

struct FMLOC_API SuggestedRoom {
  std::string room;
  std::string prompt;                   // as sent
  std::vector<std::string> labels;      // new candidates it gave, most often named first
  std::vector<std::string> known;       // what it named that known_labels already has
};

struct FMLOC_API LabelSuggestions {
  std::vector<SuggestedRoom> rooms;
  std::vector<std::string> labels;  // every new candidate once, in room order
  std::string server;               // "URL model NAME api completions samples 5 temperature 0.7"
};

// Asks the model, per room, for its static, distinctive objects; normalizes the answers (one
// object per item of a list, articles, numbering, case and punctuation removed) and drops those
// that known_labels has (also in the plural) or that an earlier room gave. The API key comes from
// FMLOC_LLM_API_KEY, else OPENAI_API_KEY, and goes only to options.llm.url. Throws fmloc::Error for
// options out of range (as LabelSuggestOptions::field) and for a server that fails.
FMLOC_API LabelSuggestions suggest_labels(const LabelSuggestOptions& options);

// The suggestions as a label file for --extra-labels or map add-labels: the server and every
// prompt in its header comments, then the labels, each room's under a comment naming it.
FMLOC_API std::string label_suggestions_text(const LabelSuggestions& suggestions);

}  // namespace fmloc
