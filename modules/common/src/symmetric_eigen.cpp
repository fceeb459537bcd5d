#include "pss/common/symmetric_eigen.h"

#include <Eigen/Eigenvalues>

#include <Eigen/Geometry>

#include <cmath>

namespace pss {

SymmetricEigen3 eigenSymmetric3(const Eigen::Matrix3d& m) {
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver;
  solver.computeDirect(m, Eigen::ComputeEigenvectors);
  SymmetricEigen3 out;
  out.values = solver.eigenvalues();
  out.vectors = solver.eigenvectors();
  return out;
}

bool smallestEigenpair(const Eigen::Matrix3d& m, double& lambda0, double& lambda1, Eigen::Vector3d& v) {
  const double a = m(0, 0), b = m(1, 1), c = m(2, 2), d = m(1, 0), e = m(2, 0), f = m(2, 1);
  // det(m - l I) = -l^3 + c2 l^2 - c1 l + c0
  const double c2 = a + b + c;
  const double c1 = a * b - d * d + a * c - e * e + b * c - f * f;
  const double c0 = a * (b * c - f * f) - d * (d * c - f * e) + e * (d * f - b * e);
  if (!(c2 > 0.0) || !std::isfinite(c2)) return false;
  double l = 0.0;
  bool converged = false;
  for (int it = 0; it < 40; ++it) {
    const double p = ((c2 - l) * l - c1) * l + c0;
    const double dp = (2.0 * c2 - 3.0 * l) * l - c1;
    if (!(dp < 0.0)) break;  // not left of a simple smallest root
    const double step = p / dp;
    l -= step;
    if (std::abs(step) <= 1e-15 * c2) {
      converged = true;
      break;
    }
  }
  if (!converged) return false;
  const double s = c2 - l, prod = c1 - l * s;  // lambda1 + lambda2, lambda1 * lambda2
  const double disc = std::max(s * s - 4.0 * prod, 0.0);
  lambda0 = l;
  lambda1 = 0.5 * (s - std::sqrt(disc));
  const Eigen::Vector3d r0(a - l, d, e), r1(d, b - l, f), r2(e, f, c - l);
  const Eigen::Vector3d x01 = r0.cross(r1), x02 = r0.cross(r2), x12 = r1.cross(r2);
  const double n01 = x01.squaredNorm(), n02 = x02.squaredNorm(), n12 = x12.squaredNorm();
  const double best = std::max(n01, std::max(n02, n12));
  // The rows span the complement of v; their cross products vanish only if lambda0 is repeated.
  // Newton stalls at ~sqrt(eps) from a double root, so a gap below 1e-7 tr is not resolved
  // (and the eigenvector error eps / gap would be large anyway): leave it to the full solver.
  const double gap = lambda1 - lambda0;
  if (!(best > 1e-20 * c2 * c2 * c2 * c2) || !(gap > 1e-7 * c2)) return false;
  v = (best == n01 ? x01 : best == n02 ? x02 : x12) / std::sqrt(best);
  return true;
}

Eigen::Vector3d eigenvectorDerivative(const SymmetricEigen3& eig, int k, const Eigen::Matrix3d& dM) {
  const Eigen::Vector3d ek = eig.vectors.col(k);
  const Eigen::Vector3d dMek = dM * ek;
  Eigen::Vector3d d = Eigen::Vector3d::Zero();
  for (int l = 0; l < 3; ++l) {
    if (l == k) continue;
    const double gap = eig.values(k) - eig.values(l);
    if (gap == 0.0) continue;  // callers check the gap before relying on the frame
    const Eigen::Vector3d el = eig.vectors.col(l);
    d += el * (el.dot(dMek) / gap);
  }
  return d;
}

void orthonormalFrame(const Eigen::Vector3d& n, Eigen::Vector3d& t1, Eigen::Vector3d& t2) {
  // The world axis least aligned with n gives a well-conditioned cross product.
  int axis = 0;
  if (std::abs(n.y()) < std::abs(n(axis))) axis = 1;
  if (std::abs(n.z()) < std::abs(n(axis))) axis = 2;
  const Eigen::Vector3d a = Eigen::Vector3d::Unit(axis);
  t1 = (a - n * n.dot(a)).normalized();
  t2 = n.cross(t1);
}

}  // namespace pss
