#pragma once
/** \file estimate_fixtures.h
 *  \brief Checks shared by the tests of the ellipsoid pipeline, orientation and sink
 *  (test/ellipsoids): bitwise equality of estimates and the outward count on a sphere. */
#include <pss/ellipsoids/covariance_ellipsoid.h>

#include "support/ellipsoid_fixtures.h"

#include <cstring>
#include <vector>

namespace pss {
namespace test {

/** \brief Bitwise equality of two estimates: the ellipsoid and every scalar. */
inline bool sameBits(const EllipsoidEstimate& a, const EllipsoidEstimate& b) {
  const double sa[] = {a.sagitta, a.k_max, a.coverage_scale}, sb[] = {b.sagitta, b.k_max, b.coverage_scale};
  return sameBits(a.ellipsoid, b.ellipsoid) && a.status == b.status && a.neighbors == b.neighbors &&
         std::memcmp(sa, sb, sizeof(sa)) == 0;
}

/** \brief How many non-degenerate estimates have their normal pointing away from \a center
 *  (the outward orientation of a sphere about it). */
inline int outwardCount(const std::vector<EllipsoidEstimate>& estimates,
                        const Eigen::Vector3d& center = Eigen::Vector3d::Zero()) {
  int n = 0;
  for (const auto& e : estimates)
    if (e.status != EllipsoidStatus::Degenerate && e.ellipsoid.normal.dot(e.ellipsoid.center - center) > 0) ++n;
  return n;
}

}  // namespace test
}  // namespace pss
