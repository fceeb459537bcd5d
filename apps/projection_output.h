#pragma once
// What pss_project and pss_tiles share (app layer only): the output record of a projection
// (the PointNormal fields, then the principal curvatures, packed) and the spread check of the
// input. pss_tiles writes the same bytes as pss_project, so both take them from here.
#include <pss/common/exceptions.h>
#include <pss/common/symmetric_eigen.h>

#include <pcl/PCLPointCloud2.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <Eigen/Core>

#include <cmath>
#include <cstddef>
#include <string>

namespace pss {
namespace tools {

/** A packed blob without the field \a name. */
pcl::PCLPointCloud2 withoutField(const pcl::PCLPointCloud2& in, const std::string& name);

/** The output blob: the PointNormal fields, then the principal curvatures, packed. Without
 *  curvature the (all NaN) curvature field is left out. */
pcl::PCLPointCloud2 outputBlob(const pcl::PointCloud<pcl::PointNormal>& points,
                               const pcl::PointCloud<pcl::PrincipalCurvatures>& curvatures, bool with_curvature);

/** The spread check of checkSpread from sums over the finite points: \a sum = sum d and
 *  \a sum_outer = sum d d^T with d = p - (the first finite point). */
void checkSpreadFromSums(std::size_t finite, const Eigen::Vector3d& sum, const Eigen::Matrix3d& sum_outer,
                         const std::string& input);

/** Refuses a cloud whose finite points are all identical or collinear: a point set surface
 *  needs a two-dimensional spread. Checked with a tolerance that suits float coordinates, so
 *  a rounded line is still a line. */
template <typename PointT>
void checkSpread(const pcl::PointCloud<PointT>& cloud, std::size_t finite, const std::string& input) {
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  const PointT* first = nullptr;
  for (const PointT& p : cloud)
    if (std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z)) {
      if (!first) first = &p;
      mean += Eigen::Vector3d(p.x - first->x, p.y - first->y, p.z - first->z);
    }
  mean /= static_cast<double>(finite);
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const PointT& p : cloud)
    if (std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z)) {
      const Eigen::Vector3d d = Eigen::Vector3d(p.x - first->x, p.y - first->y, p.z - first->z) - mean;
      cov += d * d.transpose();
    }
  cov /= static_cast<double>(finite);
  if (finite > 1 && !(cov.trace() > 0.0))
    throw pss::InvalidInputError("'" + input + "': all " + std::to_string(finite) + " finite points are identical");
  // Spread off the main axis, measured directly (the small eigenvalues of a nearly rank-one
  // matrix are not accurate enough to decide this).
  const Eigen::Vector3d axis = pss::eigenSymmetric3(cov).vectors.col(2);
  double off_axis = 0.0;
  for (const PointT& p : cloud)
    if (std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z)) {
      const Eigen::Vector3d d = Eigen::Vector3d(p.x - first->x, p.y - first->y, p.z - first->z) - mean;
      off_axis += (d - d.dot(axis) * axis).squaredNorm();
    }
  off_axis /= static_cast<double>(finite);
  if (finite > 2 && !(off_axis > 1e-10 * cov.trace()))
    throw pss::InvalidInputError("'" + input + "': the " + std::to_string(finite) +
                                 " finite points are collinear; a surface needs a two-dimensional spread");
}

}  // namespace tools
}  // namespace pss
