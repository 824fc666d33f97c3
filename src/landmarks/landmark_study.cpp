#include "landmarks/landmark_study.hpp"

#include <fmt/format.h>
#include <omp.h>

#include <algorithm>
#include <cmath>
#include <exception>
#include <functional>
#include <limits>
#include <numeric>

#include "fmloc/core.hpp"
#include "match/matcher.hpp"

namespace fmloc {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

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

double distance(const std::array<double, 3>& a, const std::array<double, 3>& b) {
  const double dx = a[0] - b[0], dy = a[1] - b[1], dz = a[2] - b[2];
  return std::sqrt(dx * dx + dy * dy + dz * dz);
}

// Whether query q may be matched to reference r.
bool allowed(const StudyFrame& query, const StudyFrame& reference, const StudySettings& settings) {
  return settings.exclude_radius_m < 0 || distance(query.position, reference.position) > settings.exclude_radius_m;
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
  if (!std::isfinite(settings.exclude_radius_m))
    throw Error(fmt::format("landmark study: the exclusion radius must be finite, not {} m", settings.exclude_radius_m));
  for (std::size_t q = 0; q < queries.size(); ++q)
    if (std::ranges::none_of(references, [&](const StudyFrame& r) { return allowed(queries[q], r, settings); }))
      throw Error(fmt::format("landmark study: query {} has no reference farther than {} m from it", q,
                              settings.exclude_radius_m));
}

// The top-k over every label: the descriptor without landmarks, and the fallback of an empty one.
// Its scores must be valid descriptor scores (top_n_brute_force refuses a 0).
std::vector<ObjectScore> unfiltered_objects(const StudyFrame& frame, const StudySettings& settings, const char* kind,
                                            std::size_t index) {
  std::vector<ObjectScore> top = top_k(label_scores(frame.cosines, settings.logit_scale_exp), settings.k);
  if (!top.empty() && !(top.back().score > 0))
    throw Error(fmt::format("landmark study: {} {}: the score of label {} is 0 in float", kind, index,
                            top.back().label));
  return top;
}

// Accumulates the errors of the queries, in query order.
class ErrorSum {
 public:
  void add(const StudyFrame& query, const StudyFrame& matched) {
    sum_ += distance(query.position, matched.position);
    ++count_;
  }
  StudyError& counts() { return error_; }
  StudyError result() const {
    StudyError error = error_;
    error.mean_error_m = count_ > 0 ? sum_ / static_cast<double>(count_) : kNaN;
    return error;
  }

 private:
  double sum_ = 0;
  int count_ = 0;
  StudyError error_;
};

// A frame's objects under the settings' empty rule once the label set left none: the unfiltered
// ones (fallback) or none. Counts the case.
void settle_empty(std::vector<ObjectScore>& objects, const std::vector<ObjectScore>& unfiltered,
                  const StudySettings& settings, int& emptied) {
  if (!objects.empty()) return;
  ++emptied;
  if (settings.empty == LandmarkEmpty::Fallback) objects = unfiltered;
}

// The greedy search over any definition of the errors. errors(labels) gives the error with the
// labels and, per position i, without labels[i].
struct SetErrors {
  StudyError with;
  std::vector<StudyError> without;
};

Elimination greedy_search(int label_count, double min_gain_m, const std::function<SetErrors(const std::vector<int>&)>& errors) {
  if (!(std::isfinite(min_gain_m) && min_gain_m >= 0))
    throw Error(fmt::format("greedy elimination: the minimum gain must be 0 or more, not {} m", min_gain_m));
  Elimination search;
  std::vector<int> labels(label_count);
  std::iota(labels.begin(), labels.end(), 0);
  SetErrors current = errors(labels);
  search.baseline = current.with;
  search.first_pass = current.without;
  while (labels.size() > 1) {
    int best = -1;
    for (int i = 0; i < static_cast<int>(labels.size()); ++i)
      if (!std::isnan(current.without[i].mean_error_m) &&
          (best < 0 || current.without[i].mean_error_m < current.without[best].mean_error_m))
        best = i;
    if (best < 0 || !(current.with.mean_error_m - current.without[best].mean_error_m >= min_gain_m)) break;
    search.steps.push_back({labels[best], current.without[best]});
    labels.erase(labels.begin() + best);
    current = errors(labels);
  }
  search.kept = labels;
  return search;
}

// What every pass reuses of a frame's softmax over a label set. Removing a label that is not the
// only one with the largest logit leaves every other term as it was; only the sum changes.
struct FrameSoftmax {
  std::vector<double> terms;  // per position of the set: softmax_term against the set's largest logit
  std::vector<double> sums;   // per position i: the terms but i's, added in set order; last: all of them
  std::vector<int> by_term;   // the positions, larger term first, equal terms in set order
  int sole_top = -1;          // the position whose logit alone is the largest, else -1
};

FrameSoftmax frame_softmax(std::span<const float> cosines, std::span<const int> labels, float logit_scale_exp) {
  const int count = static_cast<int>(labels.size());
  FrameSoftmax softmax;
  double max_logit = -std::numeric_limits<double>::infinity();
  int top_count = 0;
  for (int i = 0; i < count; ++i) {
    const double logit = softmax_logit(cosines[labels[i]], logit_scale_exp);
    if (logit > max_logit) {
      max_logit = logit;
      softmax.sole_top = i;
      top_count = 1;
    } else if (logit == max_logit) {
      ++top_count;
    }
  }
  if (top_count != 1) softmax.sole_top = -1;

  softmax.terms.resize(count);
  for (int i = 0; i < count; ++i) softmax.terms[i] = softmax_term(cosines[labels[i]], logit_scale_exp, max_logit);

  // Each sum without i is added as top_k_active adds it: the prefix before i, then the terms after
  // it one by one. The sums are independent of each other, so the inner loop vectorizes.
  softmax.sums.resize(count + 1);
  double prefix = 0;
  for (int i = 0; i < count; ++i) {
    softmax.sums[i] = prefix;
    prefix += softmax.terms[i];
  }
  softmax.sums[count] = prefix;
  for (int j = 1; j < count; ++j) {
    const double term = softmax.terms[j];
    for (int i = 0; i < j; ++i) softmax.sums[i] += term;
  }

  softmax.by_term.resize(count);
  std::iota(softmax.by_term.begin(), softmax.by_term.end(), 0);
  std::ranges::stable_sort(softmax.by_term, std::greater{}, [&](int i) { return softmax.terms[i]; });
  return softmax;
}

// The study's fixed parts: every frame's unfiltered top-k, the references grouped by room, eq. 4
// per query room and reference group, and the references each query may not be matched to, which
// no label set changes.
class FastStudy {
  struct Posting {
    int reference;
    float score;
  };

 public:
  // The labels in play and, for Restrict, every frame's softmax over them.
  struct LabelSet {
    std::vector<int> labels;    // increasing
    std::vector<char> member;   // per label
    std::vector<FrameSoftmax> softmax;
  };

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
    std::vector<char> blocked;   // per reference: excluded for the current query
  };

  FastStudy(std::span<const StudyFrame> references, std::span<const StudyFrame> queries, const RoomTable& rooms,
            const StudySettings& settings, int threads)
      : references_(references),
        queries_(queries),
        settings_(settings),
        threads_(threads),
        label_count_(static_cast<int>(references.front().cosines.size())),
        unfiltered_(references.size() + queries.size()) {
    const int reference_count = static_cast<int>(references.size());
    const int frame_count = static_cast<int>(unfiltered_.size());
    std::vector<std::exception_ptr> failures(frame_count);
#pragma omp parallel for schedule(dynamic, 16) num_threads(threads)
    for (int f = 0; f < frame_count; ++f) {
      try {
        unfiltered_[f] = unfiltered_objects(frame(f), settings, f < reference_count ? "reference" : "query",
                                            f < reference_count ? f : f - reference_count);
      } catch (...) {
        failures[f] = std::current_exception();
      }
    }
    for (const std::exception_ptr& failure : failures)
      if (failure) std::rethrow_exception(failure);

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

    room_terms_.resize(rooms.size() + 1);
    for (const StudyFrame& query : queries) {
      std::vector<double>& terms = room_terms_[query.room + 1];
      if (!terms.empty()) continue;
      for (const int room : group_room)
        terms.push_back(query.room < 0 || room < 0 ? 0
                                                   : room_similarity(rooms.embeddings[query.room],
                                                                     rooms.embeddings[room], settings.theta));
    }

    // Per query the first reference of each group it may be matched to (-1: none), and the ones it
    // may not (only with an exclusion radius).
    excluded_.resize(settings.exclude_radius_m < 0 ? 0 : queries.size());
    group_first_.assign(settings.exclude_radius_m < 0 ? 1 : queries.size(), std::vector<int>(group_room.size(), -1));
    for (std::size_t q = 0; q < group_first_.size(); ++q)
      for (int r = reference_count - 1; r >= 0; --r) {
        if (settings.exclude_radius_m >= 0 && !allowed(queries[q], references[r], settings)) {
          excluded_[q].push_back(r);
          continue;
        }
        group_first_[q][group_of_reference_[r]] = r;
      }
  }

  int label_count() const { return label_count_; }

  LabelSet label_set(std::vector<int> labels) const {
    LabelSet set;
    set.member.assign(label_count_, 0);
    for (const int l : labels) set.member[l] = 1;
    if (settings_.rule == LandmarkRule::Restrict) {
      set.softmax.resize(unfiltered_.size());
      const int frame_count = static_cast<int>(unfiltered_.size());
#pragma omp parallel for schedule(dynamic, 16) num_threads(threads_)
      for (int f = 0; f < frame_count; ++f)
        set.softmax[f] = frame_softmax(frame(f).cosines, labels, settings_.logit_scale_exp);
    }
    set.labels = std::move(labels);
    return set;
  }

  // The error with the set's labels but the one at position `removed` (-1: none).
  StudyError error_without(const LabelSet& set, int removed, Workspace& w) const {
    const int reference_count = static_cast<int>(references_.size());
    const int stride = std::min(settings_.k, label_count_);
    w.active.clear();
    for (int i = 0; i < static_cast<int>(set.labels.size()); ++i)
      if (i != removed) w.active.push_back(set.labels[i]);
    ErrorSum errors;

    // The references' descriptors as postings per label, references in order.
    w.reference_objects.resize(static_cast<std::size_t>(reference_count) * stride);
    w.object_count.resize(reference_count);
    w.posting_begin.assign(label_count_ + 1, 0);
    for (int r = 0; r < reference_count; ++r) {
      descriptor_objects(r, set, removed, w);
      settle_empty(w.objects, unfiltered_[r], settings_, errors.counts().emptied_references);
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
    w.blocked.assign(reference_count, 0);
    for (int q = 0; q < static_cast<int>(queries_.size()); ++q) {
      descriptor_objects(reference_count + q, set, removed, w);
      if (w.objects.empty() && settings_.empty == LandmarkEmpty::Unknown) {
        ++errors.counts().emptied_queries;
        ++errors.counts().unknown;
        continue;
      }
      settle_empty(w.objects, unfiltered_[reference_count + q], settings_, errors.counts().emptied_queries);
      errors.add(queries_[q], references_[best_reference(q, w, room_terms_[queries_[q].room + 1])]);
    }
    return errors.result();
  }

 private:
  const StudyFrame& frame(int f) const {
    const int reference_count = static_cast<int>(references_.size());
    return f < reference_count ? references_[f] : queries_[f - reference_count];
  }

  // Frame f's objects (references first, then queries) under the set without position `removed`,
  // into w.objects: empty when the set leaves none.
  void descriptor_objects(int f, const LabelSet& set, int removed, Workspace& w) const {
    if (settings_.rule == LandmarkRule::Intersect) {
      const int removed_label = removed >= 0 ? set.labels[removed] : -1;
      w.objects.clear();
      for (const ObjectScore& object : unfiltered_[f])
        if (set.member[object.label] && object.label != removed_label) w.objects.push_back(object);
      return;
    }
    restricted_objects(f, set, removed, w);
    // A score that is 0 in float is no valid descriptor score (top_n_brute_force refuses it).
    if (!w.objects.empty() && !(w.objects.back().score > 0)) {
      const int reference_count = static_cast<int>(references_.size());
      throw Error(fmt::format("landmark study: {} {}: the score of label {} is 0 in float over {} labels",
                              f < reference_count ? "reference" : "query",
                              f < reference_count ? f : f - reference_count, w.objects.back().label,
                              w.active.size()));
    }
  }

  // top_k_active(cosines, w.active, ...) from the frame's softmax over the set.
  void restricted_objects(int f, const LabelSet& set, int removed, Workspace& w) const {
    const FrameSoftmax& softmax = set.softmax[f];
    std::vector<ObjectScore>& objects = w.objects;
    if (removed >= 0 && removed == softmax.sole_top) {
      // The largest logit leaves, so every term changes.
      objects = top_k_active(frame(f).cosines, w.active, settings_.logit_scale_exp, settings_.k);
      return;
    }
    const int count = static_cast<int>(set.labels.size());
    const double sum = softmax.sums[removed >= 0 ? removed : count];
    const std::size_t wanted = std::min<std::size_t>(settings_.k, w.active.size());
    objects.clear();
    if (wanted == 0) return;
    // Scores never rise along the term order, so the k best are the first k in it plus those that
    // tie the k-th once rounded to float; ranks_before then orders them as top_k_active does.
    for (const int i : softmax.by_term) {
      if (i == removed) continue;
      const float score = softmax_score(softmax.terms[i], sum);
      if (objects.size() >= wanted && score < objects.back().score) break;
      objects.push_back({set.labels[i], score});
    }
    std::ranges::sort(objects, ranks_before);
    objects.resize(wanted);
  }

  // The rank-1 reference of query q with the objects in w.objects, as top_n_brute_force(..., 1)
  // finds it among the references q may be matched to.
  int best_reference(int q, Workspace& w, const std::vector<double>& room) const {
    const bool excluding = !excluded_.empty();
    if (excluding)
      for (const int r : excluded_[q]) w.blocked[r] = 1;
    // S_obj added per reference in the order of the query's labels, as object_similarity does.
    // Every ratio is positive, so a sum that is still 0 marks a reference no posting touched.
    for (const ObjectScore& o : w.objects)
      for (int p = w.posting_begin[o.label]; p < w.posting_begin[o.label + 1]; ++p) {
        const int r = w.postings[p].reference;
        if (w.blocked[r]) continue;
        double& sum = w.object[r];
        if (sum == 0) w.touched.push_back(r);
        sum += score_ratio(o.score, w.postings[p].score);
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
    const std::vector<int>& first = group_first_[excluding ? q : 0];
    for (std::size_t g = 0; g < first.size(); ++g)
      if (first[g] >= 0) consider(first[g], w.object[first[g]] + room[g]);

    for (const int r : w.touched) w.object[r] = 0;
    w.touched.clear();
    if (excluding)
      for (const int r : excluded_[q]) w.blocked[r] = 0;
    return best;
  }

  std::span<const StudyFrame> references_, queries_;
  StudySettings settings_;
  int threads_;
  int label_count_;
  std::vector<std::vector<ObjectScore>> unfiltered_;  // per frame: references, then queries
  std::vector<int> group_of_reference_;  // the references grouped by room (no room is a group too)
  // Per query (one row for all when nothing is excluded): the first reference of each group it
  // may be matched to.
  std::vector<std::vector<int>> group_first_;
  std::vector<std::vector<int>> excluded_;       // per query, when excluding: the references it may not be matched to
  std::vector<std::vector<double>> room_terms_;  // by query room + 1: eq. 4 per reference group
};

int thread_count(int threads) {
  if (threads < 0) throw Error(fmt::format("landmark study: the thread count must not be negative, not {}", threads));
  return threads > 0 ? threads : omp_get_max_threads();
}

// The error with the set and, per position, without it, the passes spread over the threads.
SetErrors fast_errors(const FastStudy& study, const std::vector<int>& labels, bool without, int threads) {
  const FastStudy::LabelSet set = study.label_set(labels);
  // Pass 0 keeps every label of the set; pass i + 1 removes position i.
  const int passes = without ? static_cast<int>(labels.size()) + 1 : 1;
  std::vector<StudyError> errors(passes);
  std::vector<std::exception_ptr> failures(passes);
#pragma omp parallel num_threads(threads)
  {
    FastStudy::Workspace workspace;
#pragma omp for schedule(dynamic)
    for (int pass = 0; pass < passes; ++pass) {
      // An exception must not leave the parallel region; the first pass's is rethrown below.
      try {
        errors[pass] = study.error_without(set, pass - 1, workspace);
      } catch (...) {
        failures[pass] = std::current_exception();
      }
    }
  }
  for (const std::exception_ptr& failure : failures)
    if (failure) std::rethrow_exception(failure);
  return {errors.front(), std::vector<StudyError>(errors.begin() + 1, errors.end())};
}

// The definition: every descriptor anew with landmark_objects, every query matched by brute force
// among the references it may be matched to.
StudyError naive_error(std::span<const StudyFrame> references, std::span<const StudyFrame> queries,
                       const RoomTable& rooms, const StudySettings& settings, std::span<const int> labels) {
  ErrorSum errors;
  StudyError& counts = errors.counts();
  const auto descriptor = [&](const StudyFrame& frame, const char* kind, std::size_t index, int& emptied) {
    const std::vector<ObjectScore> top = unfiltered_objects(frame, settings, kind, index);
    Descriptor d{landmark_objects(frame.cosines, top, labels, settings.rule, settings.logit_scale_exp, settings.k),
                 frame.room};
    settle_empty(d.objects, top, settings, emptied);
    return d;
  };
  std::vector<Descriptor> descriptors;
  for (std::size_t r = 0; r < references.size(); ++r)
    descriptors.push_back(descriptor(references[r], "reference", r, counts.emptied_references));
  for (std::size_t q = 0; q < queries.size(); ++q) {
    const int emptied_before = counts.emptied_queries;
    const Descriptor query = descriptor(queries[q], "query", q, counts.emptied_queries);
    if (counts.emptied_queries > emptied_before && settings.empty == LandmarkEmpty::Unknown) {
      ++counts.unknown;
      continue;
    }
    std::vector<Descriptor> candidates;
    std::vector<int> reference_of;
    for (std::size_t r = 0; r < references.size(); ++r)
      if (allowed(queries[q], references[r], settings)) {
        candidates.push_back(descriptors[r]);
        reference_of.push_back(static_cast<int>(r));
      }
    const int best = top_n_brute_force(candidates, query, rooms, settings.theta, 1).front().reference;
    errors.add(queries[q], references[reference_of[best]]);
  }
  return errors.result();
}

SetErrors naive_errors(std::span<const StudyFrame> references, std::span<const StudyFrame> queries,
                       const RoomTable& rooms, const StudySettings& settings, const std::vector<int>& labels) {
  SetErrors errors{naive_error(references, queries, rooms, settings, labels), {}};
  for (std::size_t i = 0; i < labels.size(); ++i) {
    std::vector<int> fewer = labels;
    fewer.erase(fewer.begin() + static_cast<std::ptrdiff_t>(i));
    errors.without.push_back(naive_error(references, queries, rooms, settings, fewer));
  }
  return errors;
}

std::vector<int> every_label(std::span<const StudyFrame> references) {
  std::vector<int> labels(references.front().cosines.size());
  std::iota(labels.begin(), labels.end(), 0);
  return labels;
}

}  // namespace

LandmarkStudy landmark_study(std::span<const StudyFrame> references, std::span<const StudyFrame> queries,
                             const RoomTable& rooms, const StudySettings& settings, int threads) {
  check_study(references, queries, rooms, settings);
  const int workers = thread_count(threads);
  const FastStudy study(references, queries, rooms, settings, workers);
  SetErrors errors = fast_errors(study, every_label(references), true, workers);
  return {errors.with, std::move(errors.without)};
}

LandmarkStudy landmark_study_naive(std::span<const StudyFrame> references, std::span<const StudyFrame> queries,
                                   const RoomTable& rooms, const StudySettings& settings) {
  check_study(references, queries, rooms, settings);
  SetErrors errors = naive_errors(references, queries, rooms, settings, every_label(references));
  return {errors.with, std::move(errors.without)};
}

StudyError study_error(std::span<const StudyFrame> references, std::span<const StudyFrame> queries,
                       const RoomTable& rooms, const StudySettings& settings, std::span<const int> labels,
                       int threads) {
  check_study(references, queries, rooms, settings);
  const int label_count = static_cast<int>(references.front().cosines.size());
  for (std::size_t i = 0; i < labels.size(); ++i)
    if (labels[i] < 0 || labels[i] >= label_count || (i > 0 && labels[i] <= labels[i - 1]))
      throw Error(fmt::format("landmark study: the labels must be increasing ids below {}, but {} is at position {}",
                              label_count, labels[i], i));
  const int workers = thread_count(threads);
  const FastStudy study(references, queries, rooms, settings, workers);
  return fast_errors(study, {labels.begin(), labels.end()}, false, workers).with;
}

std::vector<int> select_landmarks(const LandmarkStudy& study, double min_gain_m) {
  if (!std::isfinite(min_gain_m))
    throw Error(fmt::format("landmark selection: the minimum gain must be finite, not {} m", min_gain_m));
  std::vector<int> landmarks;
  for (std::size_t l = 0; l < study.without.size(); ++l)
    if (study.without[l].mean_error_m - study.baseline.mean_error_m >= min_gain_m)
      landmarks.push_back(static_cast<int>(l));
  return landmarks;
}

Elimination greedy_elimination(std::span<const StudyFrame> references, std::span<const StudyFrame> queries,
                                      const RoomTable& rooms, const StudySettings& settings, double min_gain_m,
                                      int threads) {
  check_study(references, queries, rooms, settings);
  const int workers = thread_count(threads);
  const FastStudy study(references, queries, rooms, settings, workers);
  return greedy_search(study.label_count(), min_gain_m,
                       [&](const std::vector<int>& labels) { return fast_errors(study, labels, true, workers); });
}

Elimination greedy_elimination_naive(std::span<const StudyFrame> references,
                                            std::span<const StudyFrame> queries, const RoomTable& rooms,
                                            const StudySettings& settings, double min_gain_m) {
  check_study(references, queries, rooms, settings);
  return greedy_search(static_cast<int>(references.front().cosines.size()), min_gain_m,
                       [&](const std::vector<int>& labels) {
                         return naive_errors(references, queries, rooms, settings, labels);
                       });
}

}  // namespace fmloc
