// Orientation of the estimated ellipsoids: by reference normals, or by propagation.
#include "orientation.h"

namespace pss {

using orientation::flip;
using orientation::propagateOrientation;

void orientEllipsoidNormals(std::vector<EllipsoidEstimate>& estimates, const std::vector<Eigen::Vector3d>& reference) {
  const std::size_t n = std::min(estimates.size(), reference.size());
  for (std::size_t i = 0; i < n; ++i)
    if (estimates[i].status != EllipsoidStatus::Degenerate && estimates[i].ellipsoid.normal.dot(reference[i]) < 0.0)
      flip(estimates[i].ellipsoid);
}

void propagateEllipsoidOrientation(std::vector<EllipsoidEstimate>& est, const std::vector<Eigen::Vector3d>& positions,
                                   const NeighborGraph& graph) {
  const int n = static_cast<int>(est.size());
  // The walk touches a normal per edge: keep them in one compact array (24 bytes a sample
  // instead of a whole estimate), NaN-free, with the sign applied so far.
  std::vector<Eigen::Vector3d> nrm(n);
  std::vector<char> usable(n);
  for (int i = 0; i < n; ++i) {
    usable[i] = est[i].status != EllipsoidStatus::Degenerate;
    nrm[i] = usable[i] ? est[i].ellipsoid.normal : Eigen::Vector3d::Zero();
  }
  std::vector<char> flipped(n, 0);
  std::vector<int> comp(n, -1);
  propagateOrientation(
      nrm, usable, positions,
      [&](int i, const auto& f) {
        for (const int* it = graph.begin(i); it != graph.end(i); ++it)
          if (*it >= 0 && *it < n) f(*it);
      },
      0, n, flipped, comp);
  for (int i = 0; i < n; ++i)
    if (flipped[i]) flip(est[i].ellipsoid);
}

}  // namespace pss
