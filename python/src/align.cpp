// align_trajectories (AlignOptions): a query recording's frame in a reference recording's.
#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include <fmt/format.h>

#include <cmath>

#include "common.hpp"
#include "fmloc/align.hpp"
#include "options.hpp"
#include "results.hpp"

namespace fmloc::python {
namespace {

// A relative pose [tx, ty, tz, qx, qy, qz, qw] of a pair; its quaternion must be a unit one (a zero
// or unnormalized one is a mistake, not a rotation).
Pose relative_pose(const py::handle& value, std::size_t pair) {
  const auto pose = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(value);
  if (!pose || pose.size() != 7) throw Error("align_trajectories: a relative pose is [tx, ty, tz, qx, qy, qz, qw]");
  const double* v = pose.data();
  const double norm = std::sqrt(v[3] * v[3] + v[4] * v[4] + v[5] * v[5] + v[6] * v[6]);
  if (!(std::abs(norm - 1) <= 1e-3))
    throw Error(fmt::format("align_trajectories: pair {}: the relative pose's quaternion (qx, qy, qz, qw) = "
                            "({}, {}, {}, {}) has norm {}, not 1 (within 1e-3)",
                            pair, v[3], v[4], v[5], v[6], norm));
  return Pose{{v[0], v[1], v[2]}, {v[3], v[4], v[5], v[6]}};
}

std::vector<AlignPair> pairs_of(const py::handle& pairs) {
  std::vector<AlignPair> given;
  for (const py::handle& p : pairs) {
    const auto t = p.cast<py::tuple>();
    if (t.size() != 2 && t.size() != 3)
      throw Error("align_trajectories: a pair is (query, reference) or (query, reference, relative pose [7])");
    AlignPair pair{t[0].cast<std::string>(), t[1].cast<std::string>(), std::nullopt};
    if (t.size() == 3) pair.relative = relative_pose(t[2], given.size());
    given.push_back(std::move(pair));
  }
  return given;
}

}  // namespace

void register_align(py::module_& m) {
  const Keywords<AlignOptions> keywords("align_trajectories");
  keywords.record(m);
  m.def("align_trajectories",
        [keywords](const py::handle& reference, const py::handle& query, const py::handle& pairs,
                   const std::optional<std::array<double, 4>>& intrinsics, const py::kwargs& kwargs) {
          const Sequence ref = sequence_of(reference, true), qry = sequence_of(query, true);
          AlignOptions o = keywords.from(kwargs);
          if (intrinsics) o.intrinsics = CameraIntrinsics{(*intrinsics)[0], (*intrinsics)[1], (*intrinsics)[2], (*intrinsics)[3]};
          std::vector<AlignPair> given;
          if (pairs.is_none()) given = without_gil([&] { return find_align_pairs(ref, qry, o); });
          else if (py::isinstance<py::list>(pairs) || py::isinstance<py::tuple>(pairs)) given = pairs_of(pairs);
          else given = read_align_pairs(as_path(pairs));
          return to_dict(without_gil([&] { return align_trajectories(ref, qry, given, o); }));
        },
        py::arg("reference"), py::arg("query"), py::arg("pairs") = py::none(), py::kw_only(),
        py::arg("intrinsics") = py::none(),
        keywords.doc(R"(The query recording's frame in the reference's, as `fmloc align`: pairs is a pairs CSV, a list of
(query name, reference name[, relative pose [7]]) (without a pose it comes from the images and needs
intrinsics (fx, fy, cx, cy)), or None: found from the images. similarity estimates a scale too.
-> {'transform': [7] (query world in the reference world), 'scale', 'pairs': [{query, reference,
distance_m, angle_deg, inlier, matches}], 'inliers'}.)").c_str());
}

}  // namespace fmloc::python
