#include "descriptor/descriptor.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <ranges>

#include "fmloc/core.hpp"
#include "io/best_k.hpp"
#include "io/names.hpp"

namespace fmloc {
namespace {

void check_logit_scale(float logit_scale_exp) {
  if (!(std::isfinite(logit_scale_exp) && logit_scale_exp > 0))
    throw Error(fmt::format("label scores: the logit scale must be positive and finite, not {}", logit_scale_exp));
}

void check_k(int k) {
  if (k < 0) throw Error(fmt::format("top-k labels: k must not be negative, not {}", k));
}

// The softmax of scale * cosine over one list of cosines, in double: its maximum logit and the sum
// of the shifted exponentials, so that a score can be computed for any cosine of the list.
class Softmax {
 public:
  template <std::ranges::input_range Cosines>
  Softmax(const Cosines& cosines, float logit_scale_exp) : scale_(logit_scale_exp) {
    for (const float cosine : cosines) max_logit_ = std::max(max_logit_, softmax_logit(cosine, scale_));
    for (const float cosine : cosines) sum_ += softmax_term(cosine, scale_, max_logit_);
  }

  float operator()(float cosine) const { return softmax_score(softmax_term(cosine, scale_, max_logit_), sum_); }

 private:
  float scale_;
  double max_logit_ = -std::numeric_limits<double>::infinity();
  double sum_ = 0;
};

using BestObjects = BestK<ObjectScore, bool (*)(const ObjectScore&, const ObjectScore&)>;

}  // namespace

bool ranks_before(const ObjectScore& a, const ObjectScore& b) {
  return a.score > b.score || (a.score == b.score && a.label < b.label);
}

// The product of two floats is exact in double, so the term is the same whether or not the
// compiler fuses the product and the subtraction.
double softmax_logit(float cosine, float logit_scale_exp) { return double(logit_scale_exp) * cosine; }

double softmax_term(float cosine, float logit_scale_exp, double max_logit) {
  return std::exp(softmax_logit(cosine, logit_scale_exp) - max_logit);
}

std::vector<float> label_scores(std::span<const float> cosines, float logit_scale_exp) {
  check_logit_scale(logit_scale_exp);
  for (std::size_t l = 0; l < cosines.size(); ++l)
    if (!std::isfinite(cosines[l])) throw Error(fmt::format("label scores: the cosine of label {} is not finite", l));
  const Softmax softmax(cosines, logit_scale_exp);
  std::vector<float> scores(cosines.size());
  std::ranges::transform(cosines, scores.begin(), softmax);
  return scores;
}

std::vector<ObjectScore> top_k(std::span<const float> scores, int k) {
  check_k(k);
  BestObjects best(k, scores.size(), ranks_before);
  for (std::size_t l = 0; l < scores.size(); ++l) {
    if (!std::isfinite(scores[l])) throw Error(fmt::format("top-k labels: the score of label {} is not finite", l));
    best.offer({static_cast<int>(l), scores[l]});
  }
  return std::move(best).best_first();
}

std::vector<ObjectScore> top_k_active(std::span<const float> cosines, std::span<const int> active_labels,
                                      float logit_scale_exp, int k) {
  check_logit_scale(logit_scale_exp);
  check_k(k);
  for (std::size_t i = 0; i < active_labels.size(); ++i) {
    const int label = active_labels[i];
    if (label < 0 || static_cast<std::size_t>(label) >= cosines.size())
      throw Error(fmt::format("top-k labels: active label {} is not one of the {} labels", label, cosines.size()));
    if (i > 0 && label <= active_labels[i - 1])
      throw Error(fmt::format("top-k labels: the active labels must be strictly increasing, but {} follows {}",
                              label, active_labels[i - 1]));
    if (!std::isfinite(cosines[label]))
      throw Error(fmt::format("top-k labels: the cosine of label {} is not finite", label));
  }
  // A copy rather than a transform view, which clang 14's ranges (the fuzz build) cannot compile.
  std::vector<float> active_cosines(active_labels.size());
  std::ranges::transform(active_labels, active_cosines.begin(), [&](int label) { return cosines[label]; });
  const Softmax softmax(active_cosines, logit_scale_exp);
  BestObjects best(k, active_labels.size(), ranks_before);
  for (const int label : active_labels) best.offer({label, softmax(cosines[label])});
  return std::move(best).best_first();
}

int RoomTable::add(std::string label, std::vector<float> embedding) {
  const auto known = std::ranges::find(labels, label);
  if (known != labels.end()) return static_cast<int>(known - labels.begin());

  if (embedding.empty()) throw Error(fmt::format("room table: the embedding of room '{}' is empty", label));
  if (!embeddings.empty() && embedding.size() != embeddings.front().size())
    throw Error(fmt::format("room table: the embedding of room '{}' has {} values, the others {}", label,
                            embedding.size(), embeddings.front().size()));
  double squares = 0;
  for (const float value : embedding) squares += double(value) * value;
  if (!(std::isfinite(squares) && squares > 0))
    throw Error(fmt::format("room table: the embedding of room '{}' is zero or not finite", label));
  const double norm = std::sqrt(squares);
  for (float& value : embedding) value = static_cast<float>(value / norm);

  labels.push_back(std::move(label));
  embeddings.push_back(std::move(embedding));
  return size() - 1;
}

std::string descriptor_problem(const Descriptor& descriptor, int room_count) {
  const auto& objects = descriptor.objects;
  for (std::size_t i = 0; i < objects.size(); ++i) {
    if (objects[i].label < 0) return fmt::format("object label {} is negative", objects[i].label);
    if (!(std::isfinite(objects[i].score) && objects[i].score > 0))
      return fmt::format("the score of object label {} is {}, not positive and finite", objects[i].label,
                         objects[i].score);
    for (std::size_t j = 0; j < i; ++j)
      if (objects[j].label == objects[i].label) return fmt::format("object label {} appears twice", objects[i].label);
  }
  if (descriptor.room < -1 || descriptor.room >= room_count)
    return fmt::format("room {} is not in the room table of {} rooms", descriptor.room, room_count);
  return "";
}

std::vector<ObjectScore> landmark_objects(std::span<const float> cosines, std::span<const ObjectScore> top,
                                          std::span<const int> landmarks, LandmarkRule rule, float logit_scale_exp,
                                          int k) {
  if (rule == LandmarkRule::Restrict) return top_k_active(cosines, landmarks, logit_scale_exp, k);
  std::vector<ObjectScore> kept;
  for (const ObjectScore& object : top)
    if (std::ranges::binary_search(landmarks, object.label)) kept.push_back(object);
  return kept;
}

std::string_view landmark_rule_name(LandmarkRule rule) {
  return rule == LandmarkRule::Restrict ? "restrict" : "intersect";
}

LandmarkRule parse_landmark_rule(std::string_view name) {
  return parse_name(name, {LandmarkRule::Intersect, LandmarkRule::Restrict}, landmark_rule_name, "landmark rule");
}

std::string_view landmark_empty_name(LandmarkEmpty empty) {
  switch (empty) {
    case LandmarkEmpty::Fallback: return "fallback";
    case LandmarkEmpty::Room: return "room";
    case LandmarkEmpty::Unknown: return "unknown";
  }
  throw Error("not a LandmarkEmpty");
}

LandmarkEmpty parse_landmark_empty(std::string_view name) {
  return parse_name(name, {LandmarkEmpty::Fallback, LandmarkEmpty::Room, LandmarkEmpty::Unknown}, landmark_empty_name,
                    "choice for empty descriptors");
}

}  // namespace fmloc
