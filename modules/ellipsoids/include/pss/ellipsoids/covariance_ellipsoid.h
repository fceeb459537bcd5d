#pragma once
/** \file covariance_ellipsoid.h
 *  \brief Math layer of the covariance ellipsoids of clean samples (seed 8.3.1, math.md section 7).
 *
 *  One ellipsoid per sample p_i from its symmetrised k-nearest-neighbour set N_i:
 *    Sigma_i = |N_i|^{-1} sum_{j in N_i} (p_j - p_i)(p_j - p_i)^T        (8.11, about p_i)
 *    gamma_k = (2 + sqrt(k)) / (3 sqrt(k)), k = |N_i|                     (8.13)
 *    H_i = gamma_k^{-1/2} R_i Lambda_i^{1/2},  Sigma_i = R_i Lambda_i R_i^T  (8.14)
 *  so the half-axes are a_j = s sqrt(lambda_j / gamma_k) (s the global overlap scale).
 *  The normal axis is the smallest eigenvector; its half-axis is clamped (math.md section 7)
 *    a3 = max(s sqrt(lambda_3 / gamma_k), eta a2, c_s sagitta)
 *  because lambda_3 is only noise and a zero-thickness support gives no weight off the surface.
 *  The sagitta is the largest height of the surface over the tangential ellipse, from a
 *  least-squares osculating quadric h = (A u^2 + 2 B uv + C v^2) / 2 of the neighbours:
 *  max |eig(D Q D)| / 2 with Q = [A B; B C], D = diag(a1, a2). For a1 = a2 this is the
 *  a1^2 k_max / 2 of math.md; for a cylinder ellipse long along the axis it is a2^2 / (2R),
 *  not a1^2 / (2R), which would make the ellipsoid needlessly thick.
 *  Then, where fewer than min_coverage of N_i lie inside, the ellipsoid is enlarged uniformly
 *  until they do (see CovarianceEllipsoidOptions::min_coverage).
 *  Ellipsoids with a2 / a1 >= sphere_ratio become spheres of radius a1 (conservative).
 *  With CovarianceEllipsoidOptions::sectors, all of the above runs on the sector neighbourhood. */
#include <pss/common/ellipsoid.h>
#include <pss/ellipsoids/covariance_ellipsoid_options.h>

#include <Eigen/Core>

namespace pss {

/** \brief Outcome of one estimate. */
enum class EllipsoidStatus {
  Ok,          ///< anisotropic ellipsoid
  Sphere,      ///< replaced by a sphere (a2 / a1 >= sphere_ratio)
  Degenerate   ///< fewer than 3 neighbours, or neighbours (nearly) collinear or identical
};

/** \brief One estimated ellipsoid and what was learnt on the way. */
struct EllipsoidEstimate {
  Ellipsoid ellipsoid;                        ///< centre p_i, frame [t1 t2 n], a1 >= a2, a3
  EllipsoidStatus status = EllipsoidStatus::Degenerate;
  int neighbors = 0;                          ///< k = |N_i|
  double sagitta = 0.0;                       ///< height of the surface over the tangential ellipse
  double k_max = 0.0;                         ///< largest |principal curvature| of the fitted quadric
  double coverage_scale = 1.0;                ///< enlargement applied for min_coverage (1 = none)
};

/** \brief gamma_k of eq. 8.13 (gamma_1 = 1, gamma_inf = 1/3). */
double covarianceGamma(int k);

/** \brief Estimates the ellipsoid of one sample (eq. 8.11-8.14 and the clamps above).
 *  \param[in] p          the sample p_i (the centre; Sigma is taken about it, not the mean)
 *  \param[in] neighbors  the positions p_j of N_i, one per column (p_i itself excluded)
 *  \param[in] options    clamps, sphere threshold and scale
 *  The normal sign is arbitrary (see ellipsoid_orientation.h). Cost O(|N_i|). */
EllipsoidEstimate estimateCovarianceEllipsoid(const Eigen::Vector3d& p, const Eigen::Ref<const Eigen::Matrix3Xd>& neighbors,
                                              const CovarianceEllipsoidOptions& options = CovarianceEllipsoidOptions());

}  // namespace pss
