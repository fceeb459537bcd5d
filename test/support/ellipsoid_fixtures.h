#pragma once
/** \file ellipsoid_fixtures.h
 *  \brief Small fixtures of the ellipsoid tests (test/common, test/ellipsoids): seeded random
 *  right-handed frames, the handedness det[t1 t2 n], bitwise comparison of ellipsoids (Eigen and
 *  PCL point type), and the positions and normals of a sampled cloud as Eigen vectors (the math
 *  layer's input). */
#include <pss/common/ellipsoid.h>
#include <pss/common/point_types.h>

#include "support/samplers.h"

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cstring>
#include <vector>

namespace pss {
namespace test {

/** \brief A seeded random ellipsoid: uniform random rotation as the frame [t1 t2 n] (det +1),
 *  half-axes in [0.1, 2), centre in [-5, 5)^3. */
inline Ellipsoid randomEllipsoid(Rng& rng) {
  const Eigen::Quaterniond q(rng.normal(), rng.normal(), rng.normal(), rng.normal());
  const Eigen::Matrix3d r = q.normalized().toRotationMatrix();
  Ellipsoid e;
  e.center = Eigen::Vector3d(rng.uniform(-5, 5), rng.uniform(-5, 5), rng.uniform(-5, 5));
  e.t1 = r.col(0);
  e.t2 = r.col(1);
  e.normal = r.col(2);
  e.a1 = rng.uniform(0.1, 2.0);
  e.a2 = rng.uniform(0.1, 2.0);
  e.a3 = rng.uniform(0.1, 2.0);
  return e;
}

/** \brief det[t1 t2 n] = (t1 x t2) . n: +1 for a right-handed orthonormal frame. */
inline double handedness(const Ellipsoid& e) { return e.t1.cross(e.t2).dot(e.normal); }

/** \brief Bitwise equality of every field of two ellipsoids. */
inline bool sameBits(const Ellipsoid& a, const Ellipsoid& b) {
  const double da[] = {a.center.x(), a.center.y(), a.center.z(), a.normal.x(), a.normal.y(),
                       a.normal.z(), a.t1.x(),     a.t1.y(),     a.t1.z(),     a.t2.x(),
                       a.t2.y(),     a.t2.z(),     a.a1,         a.a2,         a.a3};
  const double db[] = {b.center.x(), b.center.y(), b.center.z(), b.normal.x(), b.normal.y(),
                       b.normal.z(), b.t1.x(),     b.t1.y(),     b.t1.z(),     b.t2.x(),
                       b.t2.y(),     b.t2.z(),     b.a1,         b.a2,         b.a3};
  return std::memcmp(da, db, sizeof(da)) == 0;
}

/** \brief True when \a f is \a e flipped (Ellipsoid::flip): n and t2 negated, t1, centre and
 *  half-axes the same, bit for bit. */
inline bool isFlipOf(const Ellipsoid& f, const Ellipsoid& e) {
  Ellipsoid g = e;
  g.normal = -e.normal;
  g.t2 = -e.t2;
  return sameBits(f, g);
}

/** \brief Bitwise equality of every field of the PCL point type (the struct's padding is not part
 *  of the point). */
inline bool sameBits(const PointEllipsoid& a, const PointEllipsoid& b) {
  const float fa[] = {a.x,    a.y,    a.z,    a.normal_x, a.normal_y, a.normal_z, a.t1_x, a.t1_y,
                      a.t1_z, a.t2_x, a.t2_y, a.t2_z,     a.a1,       a.a2,       a.a3};
  const float fb[] = {b.x,    b.y,    b.z,    b.normal_x, b.normal_y, b.normal_z, b.t1_x, b.t1_y,
                      b.t1_z, b.t2_x, b.t2_y, b.t2_z,     b.a1,       b.a2,       b.a3};
  return std::memcmp(fa, fb, sizeof(fa)) == 0;
}

/** \brief The positions of \a cloud in double precision. */
inline std::vector<Eigen::Vector3d> positionsOf(const pcl::PointCloud<pcl::PointNormal>& cloud) {
  std::vector<Eigen::Vector3d> p;
  p.reserve(cloud.size());
  for (const auto& q : cloud) p.emplace_back(q.x, q.y, q.z);
  return p;
}

/** \brief The normals of \a cloud in double precision. */
inline std::vector<Eigen::Vector3d> normalsOf(const pcl::PointCloud<pcl::PointNormal>& cloud) {
  std::vector<Eigen::Vector3d> n;
  n.reserve(cloud.size());
  for (const auto& q : cloud) n.emplace_back(q.normal_x, q.normal_y, q.normal_z);
  return n;
}

}  // namespace test
}  // namespace pss
