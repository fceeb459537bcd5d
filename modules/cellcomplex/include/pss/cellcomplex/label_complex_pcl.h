#pragma once
/** \file label_complex_pcl.h
 *  \brief complexFromLabels() on a PCL cloud with a \c label field (pcl::PointXYZL,
 *  pcl::PointXYZLNormal, pcl::PointXYZRGBL, ...), kept apart so that label_complex.h stays
 *  free of PCL.
 *
 *  \code
 *  pcl::PointCloud<pcl::PointXYZL> cloud;   // e.g. from a segmentation
 *  pss::LabelComplexInfo info;
 *  pss::CellComplex cc = pss::complexFromLabels(cloud, pss::LabelComplexOptions(), &info);
 *  cc.build();
 *  \endcode */
#include <pss/cellcomplex/label_complex.h>

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <type_traits>
#include <vector>

namespace pss {

/** \brief complexFromLabels() on \a cloud: its x y z and label fields, and its normals when
 *  the point type has them (else they are estimated). Every point is used: a non-finite
 *  point or normal is an InvalidInputError naming its index, as in the Eigen version (remove
 *  NaN points first, e.g. with pcl::removeNaNFromPointCloud). */
template <typename PointT>
CellComplex complexFromLabels(const pcl::PointCloud<PointT>& cloud,
                              const LabelComplexOptions& options = LabelComplexOptions(),
                              LabelComplexInfo* info = nullptr) {
  static_assert(pcl::traits::has_label_v<PointT>, "complexFromLabels needs a point type with a label field");
  const Eigen::Index n = Eigen::Index(cloud.size());
  Eigen::Matrix3Xd points(3, n), normals(3, 0);
  std::vector<int> labels(cloud.size());
  if constexpr (pcl::traits::has_normal_v<PointT>) normals.resize(3, n);
  for (Eigen::Index i = 0; i < n; ++i) {
    const PointT& p = cloud[std::size_t(i)];
    points.col(i) = Eigen::Vector3d(p.x, p.y, p.z);
    labels[std::size_t(i)] = static_cast<int>(p.label);
    if constexpr (pcl::traits::has_normal_v<PointT>)
      normals.col(i) = Eigen::Vector3d(p.normal_x, p.normal_y, p.normal_z);
  }
  return complexFromLabels(points, labels, normals, options, info);
}

}  // namespace pss
