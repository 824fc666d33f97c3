#include "results.hpp"

#include "common.hpp"
#include "options.hpp"

#include <pybind11/stl.h>

#include <cmath>
#include <functional>
#include <limits>

namespace fmloc::python {
namespace {

// ---- One table of keys per result struct -------------------------------------------------------

// A key of a result's dict: its name, its value, and (for dicts Python hands back, evaluate()'s)
// how the field is read from it.
template <class T>
struct Key {
  const char* name;
  std::function<py::object(const T&)> get;
  std::function<void(T&, const py::handle&)> set = nullptr;
};

// A field as pybind11 converts it, both ways.
template <class T, class V>
Key<T> key(const char* name, V T::*member) {
  return {name, [member](const T& t) { return py::cast(t.*member); },
          [member](T& t, const py::handle& h) { t.*member = h.cast<V>(); }};
}
// NaN (not measured) is None.
template <class T>
Key<T> number(const char* name, double T::*member) {
  return {name, [member](const T& t) { return std::isnan(t.*member) ? py::none() : py::object(py::float_(t.*member)); },
          [member](T& t, const py::handle& h) {
            t.*member = h.is_none() ? std::numeric_limits<double>::quiet_NaN() : h.cast<double>();
          }};
}
// Anything else: a value computed from the struct.
template <class T, class F>
Key<T> computed(const char* name, F f) {
  return {name, [f](const T& t) {
            auto value = f(t);
            if constexpr (std::is_base_of_v<py::handle, decltype(value)>) return py::object(std::move(value));
            else return py::cast(std::move(value));
          }};
}
template <class T, class E, class Name>
Key<T> named(const char* name, E T::*member, Name name_of) {
  return computed<T>(name, [member, name_of](const T& t) { return std::string(name_of(t.*member)); });
}

template <class T>
py::dict dict_of(const T& value, const std::vector<Key<T>>& keys) {
  py::dict d;
  for (const Key<T>& k : keys) d[k.name] = k.get(value);
  return d;
}
template <class T>
T from_dict(const py::dict& d, const std::vector<Key<T>>& keys) {
  T value;
  for (const Key<T>& k : keys)
    if (k.set) k.set(value, d[k.name]);
  return value;
}
template <class T>
py::list list_of(const std::vector<T>& values, const std::vector<Key<T>>& keys) {
  py::list list;
  for (const T& v : values) list.append(dict_of(v, keys));
  return list;
}

const std::vector<Key<MapBuildProfile>> kProfileKeys{
    key("model_load_s", &MapBuildProfile::model_load_s), key("setup_s", &MapBuildProfile::setup_s),
    key("hashing_s", &MapBuildProfile::hashing_s), key("label_encoding_s", &MapBuildProfile::label_encoding_s),
    key("decode_s", &MapBuildProfile::decode_s), key("preprocess_s", &MapBuildProfile::preprocess_s),
    key("local_features_s", &MapBuildProfile::local_features_s), key("encode_s", &MapBuildProfile::encode_s),
    key("describe_s", &MapBuildProfile::describe_s), key("wait_s", &MapBuildProfile::wait_s),
    key("writing_s", &MapBuildProfile::writing_s), key("total_s", &MapBuildProfile::total_s),
    key("steady_frames", &MapBuildProfile::steady_frames), key("steady_s", &MapBuildProfile::steady_s),
    computed<MapBuildProfile>("steady_images_per_s", [](const MapBuildProfile& t) { return t.steady_images_per_s(); }),
};

const std::vector<Key<MapBuildSummary>> kSummaryKeys{
    key("frames", &MapBuildSummary::frames), key("encoded", &MapBuildSummary::encoded),
    key("already_described", &MapBuildSummary::already_described), key("featured", &MapBuildSummary::featured),
    computed<MapBuildSummary>("profile", [](const MapBuildSummary& s) { return dict_of(s.profile, kProfileKeys); }),
};

// recall_pct is {N: %} by the evaluation's recall_ns: not a key of the row alone.
const std::vector<Key<RoomRow>> kRoomRowKeys{
    key("room", &RoomRow::room), key("queries", &RoomRow::queries), key("localized", &RoomRow::localized),
    key("unlabelled", &RoomRow::unlabelled), number("mean_error_m", &RoomRow::mean_error_m),
    number("median_error_m", &RoomRow::median_error_m), number("room_detection_pct", &RoomRow::room_detection_pct),
};

const std::vector<Key<MapInfo>> kMapInfoKeys{
    computed<MapInfo>("file", [](const MapInfo& i) { return i.file.string(); }),
    key("frames", &MapInfo::frames), key("described", &MapInfo::described), key("posed", &MapInfo::posed),
    key("with_local_features", &MapInfo::with_local_features), key("model", &MapInfo::model),
    key("model_identity", &MapInfo::model_identity),
    key("embedding_dim", &MapInfo::embedding_dim), key("logit_scale_exp", &MapInfo::logit_scale_exp),
    key("labels", &MapInfo::labels), key("prompt", &MapInfo::prompt), key("room_prompt", &MapInfo::room_prompt),
    key("top_k", &MapInfo::top_k), key("room_proposer", &MapInfo::room_proposer),
    key("room_embeddings", &MapInfo::room_embeddings), key("theta", &MapInfo::theta),
    key("local_feature_extractor", &MapInfo::local_feature_extractor), key("true_rooms", &MapInfo::true_rooms),
    key("rooms_found", &MapInfo::rooms_found), named("precision", &MapInfo::precision, precision_name),
    key("netvlad_checkpoint", &MapInfo::netvlad_checkpoint), key("netvlad_identity", &MapInfo::netvlad_identity),
    key("patchnetvlad_config", &MapInfo::patchnetvlad_config), key("with_netvlad", &MapInfo::with_netvlad),
    key("patch_descriptor_bytes", &MapInfo::patch_descriptor_bytes),
};

const std::vector<Key<LandmarkTest>> kLandmarkTestKeys{
    key("error_all_labels_m", &LandmarkTest::error_all_labels_m),
    key("error_landmarks_m", &LandmarkTest::error_landmarks_m), key("queries", &LandmarkTest::queries),
    key("references", &LandmarkTest::references), key("unknown", &LandmarkTest::unknown),
    key("emptied_queries", &LandmarkTest::emptied_queries), key("emptied_references", &LandmarkTest::emptied_references),
};

const std::vector<Key<LandmarkStudyResult>> kStudyKeys{
    key("labels", &LandmarkStudyResult::labels),
    named("rule", &LandmarkStudyResult::rule, landmark_rule_name),
    named("empty", &LandmarkStudyResult::empty, landmark_empty_name),
    named("search", &LandmarkStudyResult::search, landmark_search_name),
    key("min_gain", &LandmarkStudyResult::min_gain), key("baseline_error_m", &LandmarkStudyResult::baseline_error_m),
    key("error_without_m", &LandmarkStudyResult::error_without_m),
    computed<LandmarkStudyResult>("steps",
                                  [](const LandmarkStudyResult& s) {
                                    py::list steps;
                                    for (const LandmarkStep& step : s.steps) steps.append(py::make_tuple(step.removed, step.error_m));
                                    return steps;
                                  }),
    key("landmarks", &LandmarkStudyResult::landmarks),
    computed<LandmarkStudyResult>("learning", [](const LandmarkStudyResult& s) { return to_dict(s.learning); }),
    computed<LandmarkStudyResult>("held_out",
                                  [](const LandmarkStudyResult& s) {
                                    return s.held_out ? py::object(to_dict(*s.held_out)) : py::none();
                                  }),
    key("queries", &LandmarkStudyResult::queries), key("references", &LandmarkStudyResult::references),
};

const std::vector<Key<PairResidual>> kPairKeys{
    key("query", &PairResidual::query), key("reference", &PairResidual::reference),
    key("distance_m", &PairResidual::distance_m), key("angle_deg", &PairResidual::angle_deg),
    key("inlier", &PairResidual::inlier),
    computed<PairResidual>("matches", [](const PairResidual& r) {
      return r.matches < 0 ? py::object(py::none()) : py::object(py::int_(r.matches));
    }),
};

const std::vector<Key<Alignment>> kAlignmentKeys{
    computed<Alignment>("transform", [](const Alignment& a) { return pose_array(a.transform); }),
    key("scale", &Alignment::scale),
    computed<Alignment>("pairs", [](const Alignment& a) { return list_of(a.pairs, kPairKeys); }),
    key("inliers", &Alignment::inliers),
};

const std::vector<Key<SuggestedRoom>> kSuggestedRoomKeys{
    key("room", &SuggestedRoom::room), key("prompt", &SuggestedRoom::prompt), key("labels", &SuggestedRoom::labels),
    key("known", &SuggestedRoom::known),
};

const std::vector<Key<LabelSuggestions>> kSuggestionKeys{
    computed<LabelSuggestions>("rooms", [](const LabelSuggestions& s) { return list_of(s.rooms, kSuggestedRoomKeys); }),
    key("labels", &LabelSuggestions::labels), key("server", &LabelSuggestions::server),
    computed<LabelSuggestions>("text", [](const LabelSuggestions& s) { return label_suggestions_text(s); }),
};


py::object optional_number(double value) { return std::isnan(value) ? py::none() : py::object(py::float_(value)); }
double number_of(const py::handle& value) {
  return value.is_none() ? std::numeric_limits<double>::quiet_NaN() : value.cast<double>();
}

// The estimates' keys of a row, as eval.json has them: {mean, median} of each error and the pose
// recall per kPoseRecallThresholds; rotation only where evaluated.
void add_pose_keys(py::dict& d, const PoseErrors& pose, bool rotation_evaluated) {
  const auto mean_median = [](double mean, double median) {
    py::dict m;
    m["mean"] = optional_number(mean);
    m["median"] = optional_number(median);
    return m;
  };
  d["pose_estimated"] = pose.estimated;
  d["pose_translation_error_m"] = mean_median(pose.mean_translation_m, pose.median_translation_m);
  if (rotation_evaluated) d["pose_rotation_error_deg"] = mean_median(pose.mean_rotation_deg, pose.median_rotation_deg);
  py::list recall;
  for (double pct : pose.recall_pct) recall.append(optional_number(pct));
  d["pose_recall_pct"] = recall;
}

PoseErrors pose_of(const py::dict& d) {
  PoseErrors pose;
  pose.estimated = d["pose_estimated"].cast<int>();
  const py::dict translation = d["pose_translation_error_m"];
  pose.mean_translation_m = number_of(translation["mean"]);
  pose.median_translation_m = number_of(translation["median"]);
  pose.mean_rotation_deg = pose.median_rotation_deg = std::numeric_limits<double>::quiet_NaN();
  if (d.contains("pose_rotation_error_deg")) {
    const py::dict rotation = d["pose_rotation_error_deg"];
    pose.mean_rotation_deg = number_of(rotation["mean"]);
    pose.median_rotation_deg = number_of(rotation["median"]);
  }
  for (const py::handle pct : py::list(d["pose_recall_pct"])) pose.recall_pct.push_back(number_of(pct));
  return pose;
}

py::dict row_dict(const RoomRow& row, const EvalResult& result) {
  py::dict d = dict_of(row, kRoomRowKeys);
  py::dict recall;
  for (std::size_t i = 0; i < row.recall_pct.size() && i < result.options.recall_ns.size(); ++i)
    recall[py::int_(result.options.recall_ns[i])] = optional_number(row.recall_pct[i]);
  d["recall_pct"] = recall;
  if (row.pose) add_pose_keys(d, *row.pose, result.rotation_evaluated);
  return d;
}

RoomRow row_of(const py::handle& h, const EvalOptions& options) {
  const py::dict d = py::reinterpret_borrow<py::dict>(h);
  RoomRow row = from_dict(d, kRoomRowKeys);
  const py::dict recall = d["recall_pct"];
  for (const int n : options.recall_ns) row.recall_pct.push_back(number_of(recall[py::int_(n)]));
  if (d.contains("pose_estimated")) row.pose = pose_of(d);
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

py::dict to_dict(const MapBuildSummary& summary) { return dict_of(summary, kSummaryKeys); }

py::dict to_dict(const EvalResult& result) {
  py::dict d;
  py::list rooms;
  for (const RoomRow& row : result.rooms) rooms.append(row_dict(row, result));
  d["rooms"] = rooms;
  d["total"] = row_dict(result.total, result);
  d["recall_distance_m"] = result.options.recall_distance_m;
  d["recall_ns"] = result.options.recall_ns;
  if (result.total.pose) d["rotation_evaluated"] = result.rotation_evaluated;
  return d;
}

EvalResult eval_result_of(const py::handle& h) {
  const py::dict d = py::reinterpret_borrow<py::dict>(h);
  EvalResult result;
  result.options.recall_distance_m = d["recall_distance_m"].cast<double>();
  result.options.recall_ns = d["recall_ns"].cast<std::vector<int>>();
  for (const py::handle row : py::list(d["rooms"])) result.rooms.push_back(row_of(row, result.options));
  result.total = row_of(d["total"], result.options);
  result.rotation_evaluated = d.contains("rotation_evaluated") && d["rotation_evaluated"].cast<bool>();
  return result;
}

py::dict to_dict(const MapInfo& info) { return dict_of(info, kMapInfoKeys); }
py::dict to_dict(const LandmarkTest& test) { return dict_of(test, kLandmarkTestKeys); }
py::dict to_dict(const LandmarkStudyResult& study) { return dict_of(study, kStudyKeys); }
py::dict to_dict(const Alignment& alignment) { return dict_of(alignment, kAlignmentKeys); }
py::dict to_dict(const LabelSuggestions& suggestions) { return dict_of(suggestions, kSuggestionKeys); }

const Keywords<SearchOptions>& search_keywords() {
  static const Keywords<SearchOptions> keywords("search");
  return keywords;
}

py::object search(const Search& searcher, const py::handle& texts, const py::kwargs& kwargs) {
  const bool one = py::isinstance<py::str>(texts);
  const std::vector<std::string> list = one ? std::vector{texts.cast<std::string>()} : texts.cast<std::vector<std::string>>();
  const SearchOptions options = search_keywords().from(kwargs);
  const std::vector<SearchResult> results = without_gil([&] { return searcher(list, options); });
  // One JSON writer for the command line, a server and Python: the same fields, the same numbers.
  const py::list out = py::module_::import("json").attr("loads")(search_json(results));
  return one ? out[0] : py::object(out);
}

const std::string& search_doc() {
  static const std::string doc = search_keywords().doc(
      R"(Where is the coffee machine? Ranks the map's frames (by='frame') or rooms (by='room') for a text (str)
or each of a list of texts, best first, by the CLIP cosine of the prompt-filled text with each frame's
stored image embedding. Returns, per text, {text, by, frames: [{name, pose: {t, q} or None, room, score}]}
or {text, by, rooms: [{room, score, frames: [...], centroid: [x, y, z] or None}]}: what
`fmloc search --json` prints; a list of them for a list of texts.)");
  return doc;
}

}  // namespace fmloc::python
