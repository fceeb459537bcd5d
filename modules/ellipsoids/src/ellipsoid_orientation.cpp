// Orientation of the estimated ellipsoids: by reference normals, or by propagation.
#include "pss/ellipsoids/ellipsoid_orientation.h"

#include <pss/common/normal_orientation.h>

#include <algorithm>

namespace pss {

void orientEllipsoidNormals(std::vector<EllipsoidEstimate>& estimates, const std::vector<Eigen::Vector3d>& reference) {
  const std::size_t n = std::min(estimates.size(), reference.size());
  for (std::size_t i = 0; i < n; ++i)
    if (estimates[i].status != EllipsoidStatus::Degenerate && estimates[i].ellipsoid.normal.dot(reference[i]) < 0.0)
      estimates[i].ellipsoid.flip();
}

void propagateEllipsoidOrientation(std::vector<EllipsoidEstimate>& est, const std::vector<Eigen::Vector3d>& positions,
                                   const NeighborGraph& graph) {
  const std::size_t n = est.size();
  // The walk touches a normal per edge: keep them in one compact array (24 bytes a sample
  // instead of a whole estimate), NaN-free.
  LargeVector<Eigen::Vector3d> nrm(n);
  LargeVector<char> usable(n);
  for (std::size_t i = 0; i < n; ++i) {
    usable[i] = est[i].status != EllipsoidStatus::Degenerate;
    nrm[i] = usable[i] ? est[i].ellipsoid.normal : Eigen::Vector3d::Zero();
  }
  const LargeVector<Eigen::Vector3d> pos(positions.begin(), positions.end());
  const NormalOrientationResult r = propagateNormalOrientation(nrm, usable, pos, graph);
  for (std::size_t i = 0; i < n; ++i)
    if (r.flipped[i]) est[i].ellipsoid.flip();
}

}  // namespace pss
