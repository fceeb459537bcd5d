#pragma once
/** \file ellipsoid.h
 *  \brief Per-sample support shapes: sphere of radius h_i (eq. 8.5) or ellipsoid H_i (eq. 8.6).
 *
 *  A support is stored as the inverse transform M_i = H_i^{-1}, so that the normalised
 *  distance is r_i(x) = ||M_i (x - p_i)|| and the off-center vector of eq. 8.9 sums
 *  M_i (x - p_i). For a sphere M_i = I / h_i. */
#include <Eigen/Core>

namespace pss {

struct PointEllipsoid;

/** \brief Ellipsoid H = [t1 t2 n] diag(a1, a2, a3) around a centre (seed eq. 8.14). */
struct Ellipsoid {
  Eigen::Vector3d center = Eigen::Vector3d::Zero();
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();  ///< third axis, unit
  Eigen::Vector3d t1 = Eigen::Vector3d::UnitX();      ///< first tangential axis, unit
  Eigen::Vector3d t2 = Eigen::Vector3d::UnitY();      ///< second tangential axis, unit
  double a1 = 1.0;  ///< half-axis along t1
  double a2 = 1.0;  ///< half-axis along t2
  double a3 = 1.0;  ///< half-axis along the normal

  /** H = R diag(a1, a2, a3) with R = [t1 t2 n]. */
  Eigen::Matrix3d transform() const;
  /** H^{-1} = diag(1/a) R^T (R orthonormal). */
  Eigen::Matrix3d inverseTransform() const;
  /** Half-extent of the axis-aligned bounding box: sqrt((H H^T)_kk) (math.md section 1). */
  Eigen::Vector3d boundingHalfExtent() const;
  /** \brief Reverses the normal, and t2 with it, so that [t1 t2 n] stays right-handed (the
   *  same ellipsoid, the other orientation). */
  void flip() {
    normal = -normal;
    t2 = -t2;
  }
  /** True when the axes are unit, mutually orthogonal (1e-3) and the half-axes positive and finite. */
  bool isValid() const;
};

/** \brief Reads an Ellipsoid from the PCL point type (axes re-orthonormalised). */
Ellipsoid toEllipsoid(const PointEllipsoid& p);
/** \brief Writes an Ellipsoid into the PCL point type. */
PointEllipsoid toPointEllipsoid(const Ellipsoid& e);
/** \brief Ellipsoid::flip on the PCL point type: normal_* and t2_* negated. */
void flip(PointEllipsoid& p);

}  // namespace pss
