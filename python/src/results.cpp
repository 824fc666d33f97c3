#include "results.hpp"

#include <pybind11/stl.h>

#include <cmath>
#include <limits>

namespace fmloc::python {
namespace {

py::object number_or_none(double value) { return std::isnan(value) ? py::none() : py::object(py::float_(value)); }
double number_of(const py::handle& value) {
  return value.is_none() ? std::numeric_limits<double>::quiet_NaN() : value.cast<double>();
}

py::dict row_dict(const RoomRow& row, const EvalOptions& options) {
  py::dict d;
  d["room"] = row.room;
  d["queries"] = row.queries;
  d["localized"] = row.localized;
  d["unlabelled"] = row.unlabelled;
  d["mean_error_m"] = number_or_none(row.mean_error_m);
  d["median_error_m"] = number_or_none(row.median_error_m);
  d["room_detection_pct"] = number_or_none(row.room_detection_pct);
  py::dict recall;
  for (std::size_t i = 0; i < row.recall_pct.size() && i < options.recall_ns.size(); ++i)
    recall[py::int_(options.recall_ns[i])] = number_or_none(row.recall_pct[i]);
  d["recall_pct"] = recall;
  return d;
}

RoomRow row_of(const py::handle& h, const EvalOptions& options) {
  const py::dict d = py::reinterpret_borrow<py::dict>(h);
  RoomRow row;
  row.room = d["room"].cast<std::string>();
  row.queries = d["queries"].cast<int>();
  row.localized = d["localized"].cast<int>();
  row.unlabelled = d["unlabelled"].cast<int>();
  row.mean_error_m = number_of(d["mean_error_m"]);
  row.median_error_m = number_of(d["median_error_m"]);
  row.room_detection_pct = number_of(d["room_detection_pct"]);
  const py::dict recall = d["recall_pct"];
  for (const int n : options.recall_ns) row.recall_pct.push_back(number_of(recall[py::int_(n)]));
  return row;
}

}  // namespace

FrameTable frame_table(std::span<const Frame> frames) {
  FrameTable t;
  t.poses = py::array_t<double>({static_cast<py::ssize_t>(frames.size()), py::ssize_t{7}});
  auto poses = t.poses.mutable_unchecked<2>();
  for (std::size_t i = 0; i < frames.size(); ++i) {
    const Frame& f = frames[i];
    t.names.push_back(f.name);
    t.images.push_back(f.image.string());
    t.rooms.push_back(f.room);
    t.times_ns.push_back(f.time_ns);
    for (int c = 0; c < 7; ++c)
      poses(i, c) = !f.pose ? std::numeric_limits<double>::quiet_NaN() : c < 3 ? f.pose->t[c] : f.pose->q[c - 3];
  }
  return t;
}

py::array_t<float> to_array(const Matrix& m) {
  py::array_t<float> a({static_cast<py::ssize_t>(m.rows), static_cast<py::ssize_t>(m.cols)});
  std::copy(m.data.begin(), m.data.end(), a.mutable_data());
  return a;
}

py::object pose_array(const std::optional<Pose>& pose) {
  if (!pose) return py::none();
  py::array_t<double> a(7);
  double* p = a.mutable_data();
  std::copy(pose->t.begin(), pose->t.end(), p);
  std::copy(pose->q.begin(), pose->q.end(), p + 3);
  return a;
}

py::dict to_dict(const EvalResult& result) {
  py::dict d;
  py::list rooms;
  for (const RoomRow& row : result.rooms) rooms.append(row_dict(row, result.options));
  d["rooms"] = rooms;
  d["total"] = row_dict(result.total, result.options);
  d["recall_distance_m"] = result.options.recall_distance_m;
  d["recall_ns"] = result.options.recall_ns;
  return d;
}

EvalResult eval_result_of(const py::handle& h) {
  const py::dict d = py::reinterpret_borrow<py::dict>(h);
  EvalResult result;
  result.options.recall_distance_m = d["recall_distance_m"].cast<double>();
  result.options.recall_ns = d["recall_ns"].cast<std::vector<int>>();
  for (const py::handle row : py::list(d["rooms"])) result.rooms.push_back(row_of(row, result.options));
  result.total = row_of(d["total"], result.options);
  return result;
}

py::dict to_dict(const MapInfo& info) {
  py::dict d;
  d["file"] = info.file.string();
  d["frames"] = info.frames;
  d["described"] = info.described;
  d["posed"] = info.posed;
  d["with_local_features"] = info.with_local_features;
  d["model"] = info.model;
  d["model_identity"] = info.model_identity;
  d["synthetic"] = info.synthetic;
  d["embedding_dim"] = info.embedding_dim;
  d["logit_scale_exp"] = info.logit_scale_exp;
  d["labels"] = info.labels;
  d["prompt"] = info.prompt;
  d["room_prompt"] = info.room_prompt;
  d["top_k"] = info.top_k;
  d["room_proposer"] = info.room_proposer;
  d["room_embeddings"] = info.room_embeddings;
  d["theta"] = info.theta;
  d["local_feature_extractor"] = info.local_feature_extractor;
  d["true_rooms"] = info.true_rooms;
  d["rooms_found"] = info.rooms_found;
  return d;
}

py::dict to_dict(const LandmarkTest& test) {
  py::dict d;
  d["error_all_labels_m"] = test.error_all_labels_m;
  d["error_landmarks_m"] = test.error_landmarks_m;
  d["queries"] = test.queries;
  d["references"] = test.references;
  d["unknown"] = test.unknown;
  d["emptied_queries"] = test.emptied_queries;
  d["emptied_references"] = test.emptied_references;
  return d;
}

py::dict to_dict(const LandmarkStudyResult& study) {
  py::dict d;
  d["labels"] = study.labels;
  d["rule"] = std::string(landmark_rule_name(study.rule));
  d["empty"] = std::string(landmark_empty_name(study.empty));
  d["search"] = std::string(landmark_search_name(study.search));
  d["min_gain"] = study.min_gain;
  d["baseline_error_m"] = study.baseline_error_m;
  d["error_without_m"] = study.error_without_m;
  py::list steps;
  for (const LandmarkStep& step : study.steps) steps.append(py::make_tuple(step.removed, step.error_m));
  d["steps"] = steps;
  d["landmarks"] = study.landmarks;
  d["learning"] = to_dict(study.learning);
  d["held_out"] = study.held_out ? py::object(to_dict(*study.held_out)) : py::none();
  d["queries"] = study.queries;
  d["references"] = study.references;
  return d;
}

}  // namespace fmloc::python
