#include "pss/common/eigen3.h"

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
