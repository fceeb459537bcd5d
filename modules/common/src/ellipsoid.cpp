#include "pss/common/ellipsoid.h"

#include "pss/common/point_types.h"

#include <Eigen/Geometry>

#include <cmath>

namespace pss {

Eigen::Matrix3d Ellipsoid::transform() const {
  Eigen::Matrix3d h;
  h.col(0) = t1 * a1;
  h.col(1) = t2 * a2;
  h.col(2) = normal * a3;
  return h;
}

Eigen::Matrix3d Ellipsoid::inverseTransform() const {
  Eigen::Matrix3d m;
  m.row(0) = t1.transpose() / a1;
  m.row(1) = t2.transpose() / a2;
  m.row(2) = normal.transpose() / a3;
  return m;
}

Eigen::Vector3d Ellipsoid::boundingHalfExtent() const {
  const Eigen::Matrix3d h = transform();
  return h.rowwise().norm();
}

bool Ellipsoid::isValid() const {
  auto finite_pos = [](double a) { return std::isfinite(a) && a > 0.0; };
  if (!finite_pos(a1) || !finite_pos(a2) || !finite_pos(a3)) return false;
  if (!center.allFinite()) return false;
  const double tol = 1e-3;
  if (std::abs(t1.norm() - 1.0) > tol || std::abs(t2.norm() - 1.0) > tol ||
      std::abs(normal.norm() - 1.0) > tol)
    return false;
  return std::abs(t1.dot(t2)) < tol && std::abs(t1.dot(normal)) < tol && std::abs(t2.dot(normal)) < tol;
}

Ellipsoid toEllipsoid(const PointEllipsoid& p) {
  Ellipsoid e;
  e.center = Eigen::Vector3d(p.x, p.y, p.z);
  Eigen::Vector3d n(p.normal_x, p.normal_y, p.normal_z);
  Eigen::Vector3d t1(p.t1_x, p.t1_y, p.t1_z);
  // Float storage: re-orthonormalise (Gram-Schmidt) so that H^{-1} is exact to double.
  const double nn = n.norm(), tn = t1.norm();
  if (nn > 0 && tn > 0 && std::isfinite(nn) && std::isfinite(tn)) {
    n /= nn;
    t1 = (t1 - n * n.dot(t1));
    if (t1.norm() > 0) t1.normalize();
    e.normal = n;
    e.t1 = t1;
    e.t2 = n.cross(t1);
    if (e.t2.dot(Eigen::Vector3d(p.t2_x, p.t2_y, p.t2_z)) < 0) e.t2 = -e.t2;
  } else {
    e.normal = n;
    e.t1 = t1;
    e.t2 = Eigen::Vector3d(p.t2_x, p.t2_y, p.t2_z);
  }
  e.a1 = p.a1;
  e.a2 = p.a2;
  e.a3 = p.a3;
  return e;
}

PointEllipsoid toPointEllipsoid(const Ellipsoid& e) {
  PointEllipsoid p;
  p.x = static_cast<float>(e.center.x());
  p.y = static_cast<float>(e.center.y());
  p.z = static_cast<float>(e.center.z());
  p.data[3] = 1.0f;
  p.normal_x = static_cast<float>(e.normal.x());
  p.normal_y = static_cast<float>(e.normal.y());
  p.normal_z = static_cast<float>(e.normal.z());
  p.data_n[3] = 0.0f;
  p.t1_x = static_cast<float>(e.t1.x());
  p.t1_y = static_cast<float>(e.t1.y());
  p.t1_z = static_cast<float>(e.t1.z());
  p.t2_x = static_cast<float>(e.t2.x());
  p.t2_y = static_cast<float>(e.t2.y());
  p.t2_z = static_cast<float>(e.t2.z());
  p.a1 = static_cast<float>(e.a1);
  p.a2 = static_cast<float>(e.a2);
  p.a3 = static_cast<float>(e.a3);
  return p;
}

void flip(PointEllipsoid& p) {
  p.normal_x = -p.normal_x;
  p.normal_y = -p.normal_y;
  p.normal_z = -p.normal_z;
  p.t2_x = -p.t2_x;  // keeps [t1 t2 n] right-handed
  p.t2_y = -p.t2_y;
  p.t2_z = -p.t2_z;
}

}  // namespace pss
