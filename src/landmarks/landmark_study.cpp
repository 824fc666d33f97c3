#include "landmarks/landmark_study.hpp"

#include <fmt/format.h>
#include <omp.h>

#include <algorithm>
#include <cmath>
#include <exception>
#include <functional>
#include <limits>
#include <numeric>

#include "fmloc/error.hpp"
#include "match/matcher.hpp"

namespace fmloc {
namespace {

void check_frames(std::span<const StudyFrame> frames, const char* kind, std::size_t label_count,
                  const RoomTable& rooms) {
  for (std::size_t f = 0; f < frames.size(); ++f) {
    const StudyFrame& frame = frames[f];
    if (frame.cosines.size() != label_count)
      throw Error(fmt::format("landmark study: {} {} has {} label cosines, reference 0 has {}", kind, f,
                              frame.cosines.size(), label_count));
    for (std::size_t l = 0; l < label_count; ++l)
      if (!std::isfinite(frame.cosines[l]))
        throw Error(fmt::format("landmark study: {} {}: the cosine of label {} is not finite", kind, f, l));
    if (frame.room < -1 || frame.room >= rooms.size())
      throw Error(fmt::format("landmark study: {} {}: room {} is not in the room table of {} rooms", kind, f,
                              frame.room, rooms.size()));
    if (!std::ranges::all_of(frame.position, [](double v) { return std::isfinite(v); }))
      throw Error(fmt::format("landmark study: {} {}: the position is not finite", kind, f));
  }
}

void check_study(std::span<const StudyFrame> references, std::span<const StudyFrame> queries, const RoomTable& rooms,
                 const StudySettings& settings) {
  if (references.empty()) throw Error("landmark study: there are no reference frames");
  if (queries.empty()) throw Error("landmark study: there are no query frames");
  const std::size_t label_count = references.front().cosines.size();
  check_frames(references, "reference", label_count, rooms);
  check_frames(queries, "query", label_count, rooms);
  if (!(std::isfinite(settings.logit_scale_exp) && settings.logit_scale_exp > 0))
    throw Error(fmt::format("landmark study: the logit scale must be positive and finite, not {}",
                            settings.logit_scale_exp));
  if (settings.k < 0) throw Error(fmt::format("landmark study: k must not be negative, not {}", settings.k));
  if (!std::isfinite(settings.theta))
    throw Error(fmt::format("landmark study: the room threshold θ must be finite, not {}", settings.theta));
}

// The mean over the queries of the distance to their matched reference, added in query order.
double mean_translation_error(std::span<const StudyFrame> references, std::span<const StudyFrame> queries,
                              std::span<const int> matched) {
  double sum = 0;
  for (std::size_t q = 0; q < queries.size(); ++q) {
    const auto& a = queries[q].position;
    const auto& b = references[matched[q]].position;
    const double dx = a[0] - b[0], dy = a[1] - b[1], dz = a[2] - b[2];
    sum += std::sqrt(dx * dx + dy * dy + dz * dz);
  }
  return sum / static_cast<double>(queries.size());
}

// What every pass reuses of a frame's softmax over all labels. Removing a label that is not the
// only one with the largest logit leaves every other term as it was; only the sum changes.
struct FrameSoftmax {
  std::vector<double> terms;  // per label: softmax_term against the largest logit
  std::vector<double> sums;   // per label l: the terms but l's, added in label order; last: all of them
  std::vector<int> by_term;   // the labels, larger term first, equal terms in label order
  int sole_top = -1;          // the label whose logit alone is the largest, else -1
};

FrameSoftmax frame_softmax(std::span<const float> cosines, float logit_scale_exp) {
  const int label_count = static_cast<int>(cosines.size());
  FrameSoftmax softmax;
  double max_logit = -std::numeric_limits<double>::infinity();
  int top_count = 0;
  for (int l = 0; l < label_count; ++l) {
    const double logit = softmax_logit(cosines[l], logit_scale_exp);
    if (logit > max_logit) {
      max_logit = logit;
      softmax.sole_top = l;
      top_count = 1;
    } else if (logit == max_logit) {
      ++top_count;
    }
  }
  if (top_count != 1) softmax.sole_top = -1;

  softmax.terms.resize(label_count);
  for (int l = 0; l < label_count; ++l) softmax.terms[l] = softmax_term(cosines[l], logit_scale_exp, max_logit);

  // Each sum without l is added as top_k_active adds it: the prefix before l, then the terms after
  // it one by one. The sums are independent of each other, so the inner loop vectorizes.
  softmax.sums.resize(label_count + 1);
  double prefix = 0;
  for (int l = 0; l < label_count; ++l) {
    softmax.sums[l] = prefix;
    prefix += softmax.terms[l];
  }
  softmax.sums[label_count] = prefix;
  for (int j = 1; j < label_count; ++j) {
    const double term = softmax.terms[j];
    for (int l = 0; l < j; ++l) softmax.sums[l] += term;
  }

  softmax.by_term.resize(label_count);
  std::iota(softmax.by_term.begin(), softmax.by_term.end(), 0);
  std::ranges::stable_sort(softmax.by_term, std::greater{}, [&](int l) { return softmax.terms[l]; });
  return softmax;
}

// top_k_active(frame.cosines, active, ...) where active is every label but `removed` (-1: none).
void study_objects(const StudyFrame& frame, const FrameSoftmax& softmax, int removed, std::span<const int> active,
                   const StudySettings& settings, std::vector<ObjectScore>& objects) {
  if (removed >= 0 && removed == softmax.sole_top) {
    // The largest logit leaves, so every term changes.
    objects = top_k_active(frame.cosines, active, settings.logit_scale_exp, settings.k);
    return;
  }
  const int label_count = static_cast<int>(softmax.terms.size());
  const double sum = softmax.sums[removed >= 0 ? removed : label_count];
  const std::size_t wanted = std::min(settings.k, label_count - (removed >= 0 ? 1 : 0));
  objects.clear();
  if (wanted == 0) return;
  // Scores never rise along the term order, so the k best are the first k in it plus those that
  // tie the k-th once rounded to float; ranks_before then orders them as top_k_active does.
  for (const int label : softmax.by_term) {
    if (label == removed) continue;
    const float score = softmax_score(softmax.terms[label], sum);
    if (objects.size() >= wanted && score < objects.back().score) break;
    objects.push_back({label, score});
  }
  std::ranges::sort(objects, ranks_before);
  objects.resize(wanted);
}

// The study's fixed parts: every frame's softmax, the references grouped by room, and eq. 4 per
// query room and reference group, which no label removal changes.
class FastStudy {
  struct Posting {
    int reference;
    float score;
  };

 public:
  // One thread's buffers, reused from pass to pass.
  struct Workspace {
    std::vector<int> active;                     // the labels in play
    std::vector<ObjectScore> objects;            // the current frame's
    std::vector<ObjectScore> reference_objects;  // reference r's: [r * stride, r * stride + object_count[r])
    std::vector<int> object_count;
    std::vector<int> posting_begin, next;  // label l's postings: [posting_begin[l], posting_begin[l + 1])
    std::vector<Posting> postings;
    std::vector<double> object;  // per reference: S_obj of the current query
    std::vector<int> touched;
    std::vector<int> matched;  // per query
  };

  FastStudy(std::span<const StudyFrame> references, std::span<const StudyFrame> queries, const RoomTable& rooms,
            const StudySettings& settings, int threads)
      : references_(references),
        queries_(queries),
        settings_(settings),
        label_count_(static_cast<int>(references.front().cosines.size())),
        softmax_(references.size() + queries.size()) {
    const int frame_count = static_cast<int>(softmax_.size());
#pragma omp parallel for schedule(dynamic, 16) num_threads(threads)
    for (int f = 0; f < frame_count; ++f)
      softmax_[f] = frame_softmax(frame(f).cosines, settings.logit_scale_exp);

    std::vector<int> group_of_room(rooms.size() + 1, -1);  // by room + 1
    std::vector<int> group_room;
    for (const StudyFrame& reference : references) {
      int& group = group_of_room[reference.room + 1];
      if (group < 0) {
        group = static_cast<int>(group_room.size());
        group_room.push_back(reference.room);
      }
      group_of_reference_.push_back(group);
    }
    group_first_.assign(group_room.size(), -1);
    for (int r = static_cast<int>(references.size()) - 1; r >= 0; --r) group_first_[group_of_reference_[r]] = r;

    room_terms_.resize(rooms.size() + 1);
    for (const StudyFrame& query : queries) {
      std::vector<double>& terms = room_terms_[query.room + 1];
      if (!terms.empty()) continue;
      for (const int room : group_room)
        terms.push_back(query.room < 0 || room < 0 ? 0
                                                   : room_similarity(rooms.embeddings[query.room],
                                                                     rooms.embeddings[room], settings.theta));
    }
  }

  int label_count() const { return label_count_; }

  // The mean error with label `removed` out of play (-1: none).
  double mean_error_without(int removed, Workspace& w) const {
    const int reference_count = static_cast<int>(references_.size());
    const int stride = std::min(settings_.k, label_count_);
    w.active.clear();
    for (int l = 0; l < label_count_; ++l)
      if (l != removed) w.active.push_back(l);

    // The references' descriptors as postings per label, references in order.
    w.reference_objects.resize(static_cast<std::size_t>(reference_count) * stride);
    w.object_count.resize(reference_count);
    w.posting_begin.assign(label_count_ + 1, 0);
    for (int r = 0; r < reference_count; ++r) {
      descriptor_objects(r, removed, w);
      std::ranges::copy(w.objects, w.reference_objects.begin() + r * stride);
      w.object_count[r] = static_cast<int>(w.objects.size());
      for (const ObjectScore& object : w.objects) ++w.posting_begin[object.label + 1];
    }
    std::partial_sum(w.posting_begin.begin(), w.posting_begin.end(), w.posting_begin.begin());
    w.postings.resize(w.posting_begin.back());
    w.next.assign(w.posting_begin.begin(), w.posting_begin.end() - 1);
    for (int r = 0; r < reference_count; ++r)
      for (int i = 0; i < w.object_count[r]; ++i) {
        const ObjectScore& object = w.reference_objects[r * stride + i];
        w.postings[w.next[object.label]++] = {r, object.score};
      }

    w.object.assign(reference_count, 0.0);
    w.matched.resize(queries_.size());
    for (int q = 0; q < static_cast<int>(queries_.size()); ++q) {
      descriptor_objects(reference_count + q, removed, w);
      w.matched[q] = best_reference(w, room_terms_[queries_[q].room + 1]);
    }
    return mean_translation_error(references_, queries_, w.matched);
  }

 private:
  const StudyFrame& frame(int f) const {
    const int reference_count = static_cast<int>(references_.size());
    return f < reference_count ? references_[f] : queries_[f - reference_count];
  }

  // Frame f's objects (references first, then queries) into w.objects.
  void descriptor_objects(int f, int removed, Workspace& w) const {
    study_objects(frame(f), softmax_[f], removed, w.active, settings_, w.objects);
    // A score that is 0 in float is no valid descriptor score (top_n_brute_force refuses it).
    if (!w.objects.empty() && !(w.objects.back().score > 0)) {
      const int reference_count = static_cast<int>(references_.size());
      throw Error(fmt::format("landmark study: {} {}: the score of label {} is 0 in float {}",
                              f < reference_count ? "reference" : "query",
                              f < reference_count ? f : f - reference_count, w.objects.back().label,
                              removed < 0 ? "with every label" : fmt::format("without label {}", removed)));
    }
  }

  // The rank-1 reference of the query in w.objects, as top_n_brute_force(..., 1) finds it.
  int best_reference(Workspace& w, const std::vector<double>& room) const {
    // S_obj added per reference in the order of the query's labels, as object_similarity does.
    // Every ratio is positive, so a sum that is still 0 marks a reference no posting touched.
    for (const ObjectScore& q : w.objects)
      for (int p = w.posting_begin[q.label]; p < w.posting_begin[q.label + 1]; ++p) {
        double& sum = w.object[w.postings[p].reference];
        if (sum == 0) w.touched.push_back(w.postings[p].reference);
        sum += score_ratio(q.score, w.postings[p].score);
      }

    int best = -1;
    double best_total = 0;
    const auto consider = [&](int r, double total) {
      if (best < 0 || total > best_total || (total == best_total && r < best)) {
        best = r;
        best_total = total;
      }
    };
    for (const int r : w.touched) consider(r, w.object[r] + room[group_of_reference_[r]]);
    // The untouched references of a group all score its room term alone, so the group's first
    // reference, touched or not, scores at least as much as each of them and wins their ties.
    for (std::size_t g = 0; g < group_first_.size(); ++g)
      consider(group_first_[g], w.object[group_first_[g]] + room[g]);

    for (const int r : w.touched) w.object[r] = 0;
    w.touched.clear();
    return best;
  }

  std::span<const StudyFrame> references_, queries_;
  StudySettings settings_;
  int label_count_;
  std::vector<FrameSoftmax> softmax_;  // per frame: references, then queries
  // The references grouped by room (no room is a group too), and each group's first reference.
  std::vector<int> group_of_reference_, group_first_;
  std::vector<std::vector<double>> room_terms_;  // by query room + 1: eq. 4 per reference group
};

}  // namespace

LandmarkStudy landmark_study(std::span<const StudyFrame> references, std::span<const StudyFrame> queries,
                             const RoomTable& rooms, const StudySettings& settings, int threads) {
  check_study(references, queries, rooms, settings);
  if (threads < 0) throw Error(fmt::format("landmark study: the thread count must not be negative, not {}", threads));
  const int thread_count = threads > 0 ? threads : omp_get_max_threads();
  const FastStudy study(references, queries, rooms, settings, thread_count);

  // Pass 0 keeps every label; pass l + 1 removes label l.
  const int passes = study.label_count() + 1;
  std::vector<double> errors(passes);
  std::vector<std::exception_ptr> failures(passes);
#pragma omp parallel num_threads(thread_count)
  {
    FastStudy::Workspace workspace;
#pragma omp for schedule(dynamic)
    for (int pass = 0; pass < passes; ++pass) {
      // An exception must not leave the parallel region; the first pass's is rethrown below.
      try {
        errors[pass] = study.mean_error_without(pass - 1, workspace);
      } catch (...) {
        failures[pass] = std::current_exception();
      }
    }
  }
  for (const std::exception_ptr& failure : failures)
    if (failure) std::rethrow_exception(failure);
  return {errors.front(), std::vector<double>(errors.begin() + 1, errors.end())};
}

LandmarkStudy landmark_study_naive(std::span<const StudyFrame> references, std::span<const StudyFrame> queries,
                                   const RoomTable& rooms, const StudySettings& settings) {
  check_study(references, queries, rooms, settings);
  const auto mean_error = [&](std::span<const int> active) {
    std::vector<Descriptor> descriptors;
    for (const StudyFrame& reference : references)
      descriptors.push_back(
          {top_k_active(reference.cosines, active, settings.logit_scale_exp, settings.k), reference.room});
    std::vector<int> matched;
    for (const StudyFrame& query : queries) {
      const Descriptor descriptor{top_k_active(query.cosines, active, settings.logit_scale_exp, settings.k),
                                  query.room};
      matched.push_back(top_n_brute_force(descriptors, descriptor, rooms, settings.theta, 1).front().reference);
    }
    return mean_translation_error(references, queries, matched);
  };

  const int label_count = static_cast<int>(references.front().cosines.size());
  std::vector<int> all(label_count);
  std::iota(all.begin(), all.end(), 0);
  LandmarkStudy study{mean_error(all), {}};
  for (int removed = 0; removed < label_count; ++removed) {
    std::vector<int> active;
    for (const int label : all)
      if (label != removed) active.push_back(label);
    study.error_without_m.push_back(mean_error(active));
  }
  return study;
}

std::vector<int> select_landmarks(const LandmarkStudy& study, double min_gain_m) {
  if (!std::isfinite(min_gain_m))
    throw Error(fmt::format("landmark selection: the minimum gain must be finite, not {} m", min_gain_m));
  std::vector<int> landmarks;
  for (std::size_t l = 0; l < study.error_without_m.size(); ++l)
    if (study.error_without_m[l] - study.baseline_error_m >= min_gain_m) landmarks.push_back(static_cast<int>(l));
  return landmarks;
}

}  // namespace fmloc
