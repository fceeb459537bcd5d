#pragma once
/** \file point_types.h
 *  \brief Point types of the PSS library, registered with PCL so that they travel through
 *  pcl::PointCloud, pcl::io (PCD/PLY) and pcl::search like PCL's own types.
 */
#include <pcl/point_types.h>
#include <pcl/register_point_struct.h>

namespace pss {

/** \brief A sample with an (optional) normal and its own spherical support radius h_i
 *  (seed eq. 8.5). PCD fields: x y z normal_x normal_y normal_z radius. */
struct EIGEN_ALIGN16 PointRadius {
  PCL_ADD_POINT4D;
  PCL_ADD_NORMAL4D;
  float radius;  ///< support radius h_i (weights vanish at distance h_i)
  PCL_MAKE_ALIGNED_OPERATOR_NEW
};

/** \brief A sample with an ellipsoidal support (seed eq. 8.6, 8.14).
 *
 *  H_i = [t1 t2 n] diag(a1, a2, a3): the support is { x : ||H_i^{-1}(x - p_i)|| < 1 }.
 *  t1, t2 and the normal form a right-handed orthonormal frame; a1 >= a2 are the tangential
 *  half-axes and a3 the half-axis along the normal. PCD fields: x y z normal_x normal_y
 *  normal_z t1_x t1_y t1_z t2_x t2_y t2_z a1 a2 a3.
 */
struct EIGEN_ALIGN16 PointEllipsoid {
  PCL_ADD_POINT4D;
  PCL_ADD_NORMAL4D;
  float t1_x, t1_y, t1_z;
  float t2_x, t2_y, t2_z;
  float a1, a2, a3;
  PCL_MAKE_ALIGNED_OPERATOR_NEW
};

}  // namespace pss

POINT_CLOUD_REGISTER_POINT_STRUCT(pss::PointRadius,
  (float, x, x)(float, y, y)(float, z, z)
  (float, normal_x, normal_x)(float, normal_y, normal_y)(float, normal_z, normal_z)
  (float, radius, radius))

POINT_CLOUD_REGISTER_POINT_STRUCT(pss::PointEllipsoid,
  (float, x, x)(float, y, y)(float, z, z)
  (float, normal_x, normal_x)(float, normal_y, normal_y)(float, normal_z, normal_z)
  (float, t1_x, t1_x)(float, t1_y, t1_y)(float, t1_z, t1_z)
  (float, t2_x, t2_x)(float, t2_y, t2_y)(float, t2_z, t2_z)
  (float, a1, a1)(float, a2, a2)(float, a3, a3))
