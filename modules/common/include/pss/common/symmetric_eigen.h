#pragma once
/** \file symmetric_eigen.h
 *  \brief 3x3 symmetric eigen decomposition and helpers (math.md sections 2 and 5). */
#include <Eigen/Core>

namespace pss {

/** \brief Eigen decomposition of a symmetric 3x3 matrix, eigenvalues ascending. */
struct SymmetricEigen3 {
  Eigen::Vector3d values;   ///< lambda_0 <= lambda_1 <= lambda_2
  Eigen::Matrix3d vectors;  ///< column k is the unit eigenvector of values(k)
};

/** \brief Decomposes a symmetric 3x3 matrix (only the lower triangle is read).
 *
 *  Closed form (Eigen's computeDirect: trigonometric roots, eigenvectors from cross products),
 *  about 0.05 us per call, several times faster than the iterative QR. Its eigenvector of an
 *  isolated eigenvalue (the normal of a surface covariance) is accurate to ~1e-15 relative to
 *  the eigen-gap; within a nearly repeated pair any orthonormal basis is returned, which is
 *  all the frame and its derivative need. */
SymmetricEigen3 eigenSymmetric3(const Eigen::Matrix3d& m);

/** \brief Smallest eigenpair of a symmetric positive semi-definite 3x3 matrix, without
 *  trigonometry: Newton on the characteristic polynomial from 0 (it is convex and decreasing
 *  left of the smallest root, so the iteration increases monotonically to it), the
 *  eigenvector as the longest cross product of two rows of m - lambda_0 I, and the next
 *  eigenvalue from the trace and the second invariant. About a fifth of the closed form.
 *  \param[out] lambda0 smallest eigenvalue
 *  \param[out] lambda1 middle eigenvalue
 *  \param[out] v unit eigenvector of lambda0 (sign arbitrary)
 *  Accuracy: eigenvalue and eigenvector to ~eps / gap (gap relative to the trace).
 *  \return false when the gap to the next eigenvalue is below 1e-7 of the trace (a nearly
 *  repeated smallest eigenvalue) or the matrix is not positive semi-definite within
 *  rounding; use eigenSymmetric3 then. */
bool smallestEigenpair(const Eigen::Matrix3d& m, double& lambda0, double& lambda1, Eigen::Vector3d& v);

/** \brief Derivative of eigenvector k of a symmetric matrix M along a perturbation dM:
 *  sum_{l != k} e_l e_l^T dM e_k / (lambda_k - lambda_l) (math.md section 5). */
Eigen::Vector3d eigenvectorDerivative(const SymmetricEigen3& eig, int k, const Eigen::Matrix3d& dM);

/** \brief Two unit vectors completing \a n (unit) to a right-handed orthonormal frame. */
void orthonormalFrame(const Eigen::Vector3d& n, Eigen::Vector3d& t1, Eigen::Vector3d& t2);

}  // namespace pss
