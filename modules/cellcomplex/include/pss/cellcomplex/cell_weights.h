#pragma once
/** \file cell_weights.h
 *  \brief The singular weight omega of the point-sampled cell complexes (seed eq. 9.3,
 *  math.md section 10). The regular weight theta of the cell samples is the surface's
 *  compactly supported profile (pss::WeightKernel, default poly4). */
#include <Eigen/Core>

namespace pss {

/** \brief omega(r) = ln(r/h)^2 - (r/h)^2 + 2 r/h - 1 for 0 <= r <= h, 0 beyond (eq. 9.3).
 *
 *  omega(h) = omega'(h) = 0 (C^1 at the edge of the support), decreasing, and infinite at
 *  r = 0 (the pole that makes a cell interpolate its boundary). Written as
 *  (l - e)(l + e) with u = r/h, e = u - 1, l = ln u, and l - e from its series near u = 1, so
 *  that it has full relative accuracy where it vanishes like (1 - u)^3 and never overflows
 *  (it grows like ln(u)^2 only: 763 at u = 1e-12). Returns +infinity at r = 0, 0 for r >= h
 *  and for h <= 0 or NaN arguments. Cost: one log. */
double singularWeight(double r, double h);

/** \brief The smoothed boundary behaviour S_M of eq. 9.6 for one boundary projection q_j:
 *  Q^inf where h_j >= 0, else g Q^inf + (1 - g) q_j with g = exp(-(h_j / h)^2), h the cell's
 *  support radius [recon: the seed writes exp(-h_j^2); dividing by h makes it scale
 *  invariant]. \param h_j signed distance b_j^T (Q^inf - q_j) of eq. 9.5. */
Eigen::Vector3d smoothBoundaryBlend(const Eigen::Vector3d& q_inf, const Eigen::Vector3d& q_j, double h_j, double h);

}  // namespace pss
