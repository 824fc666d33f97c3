#pragma once
// FM-Loc's semantic image descriptor (paper, section III-A): the top-k object labels CLIP detects
// in an image, with their scores s_i(l), and the image's room label.
#include <span>
#include <string>
#include <vector>

#include "fmloc/descriptor.hpp"

namespace fmloc {

struct ObjectScore {
  int label;    // index into the label list the scores were computed over
  float score;  // s_i(l) > 0
  bool operator==(const ObjectScore&) const = default;
};

// s_i(l) for every label: the softmax of exp(logit_scale) * cosine over the list, computed in
// double and numerically stable. Softmax keeps every score positive, which eq. 3's min/max needs.
std::vector<float> label_scores(std::span<const float> cosines, float logit_scale_exp);

// The k best scores, best first; equal scores in label order. A k beyond the list gives all of it.
std::vector<ObjectScore> top_k(std::span<const float> scores, int k);

// The order of top_k: the higher score first, equal scores by the lower label.
bool ranks_before(const ObjectScore& a, const ObjectScore& b);

// The softmax of label_scores and top_k_active in its parts, for code that varies the active list
// and must reproduce their floats exactly (the landmark study). Over a list of labels whose largest
// softmax_logit is max_logit, a label's term is softmax_term, the sum adds the terms in list order
// starting from 0, and a label's score is softmax_score(term, sum).
double softmax_logit(float cosine, float logit_scale_exp);
double softmax_term(float cosine, float logit_scale_exp, double max_logit);
inline float softmax_score(double term, double sum) { return static_cast<float>(term / sum); }

// top_k(label_scores(cosines of the active labels)) without gathering them: the softmax runs over
// the active labels only (a landmark list, a list with labels removed), so the remaining labels
// move up. active_labels must be strictly increasing indices into cosines; the result holds those
// original label ids.
std::vector<ObjectScore> top_k_active(std::span<const float> cosines, std::span<const int> active_labels,
                                      float logit_scale_exp, int k);

// The room embeddings of a map, one per distinct room label, shared by all descriptors with it.
struct RoomTable {
  std::vector<std::string> labels;
  std::vector<std::vector<float>> embeddings;  // unit vectors, all of one dimension

  // The index of `label`, adding it with the normalised embedding when it is new (an existing
  // label keeps its first embedding).
  int add(std::string label, std::vector<float> embedding);
  int size() const { return static_cast<int>(labels.size()); }
};

struct Descriptor {
  std::vector<ObjectScore> objects;  // distinct labels, positive finite scores
  int room = -1;                     // index into the map's RoomTable, -1 = none
};

// Why `descriptor` is not a valid descriptor over a table of room_count rooms, or "" when it is.
std::string descriptor_problem(const Descriptor& descriptor, int room_count);

// The objects a landmark list (strictly increasing label ids) leaves of a frame's descriptor under
// a rule: Intersect keeps the landmarks among `top` (the frame's top-k over every label, as
// top_k(label_scores(cosines), k) gives it), Restrict is top_k_active over the landmarks. Empty
// when the rule leaves none; what then happens is the caller's LandmarkEmpty.
std::vector<ObjectScore> landmark_objects(std::span<const float> cosines, std::span<const ObjectScore> top,
                                          std::span<const int> landmarks, LandmarkRule rule, float logit_scale_exp,
                                          int k);

}  // namespace fmloc
