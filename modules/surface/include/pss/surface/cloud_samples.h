#pragma once
/** \file cloud_samples.h
 *  \brief Conversion of pcl::PointCloud inputs into SurfaceSamples (NaN/Inf points skipped). */
#include <pss/surface/surface_samples.h>

#include <pcl/point_cloud.h>
#include <pcl/types.h>

#include <vector>

namespace pss {

/** \brief What samplesFromCloud kept and skipped. */
struct SampleExtraction {
  std::vector<int> kept;       ///< cloud index of every sample, in sample order
  std::size_t skipped = 0;     ///< points with a non-finite coordinate (or support)
  bool normals_used = false;   ///< normals were present, finite and non-zero for every kept point
};

/** \brief Copies the finite points of \a cloud (restricted to \a indices when not null) into
 *  samples. Types with normal fields contribute normals when every kept normal is usable.
 *  pss::PointRadius gives PerPoint supports and pss::PointEllipsoid Ellipsoid supports from
 *  their fields when \a use_point_supports is set; other types leave the support for the
 *  caller (mode Global, radius 0). Points whose own support is invalid are skipped. */
template <typename PointT>
SurfaceSamples samplesFromCloud(const pcl::PointCloud<PointT>& cloud, const pcl::Indices* indices,
                                SampleExtraction& extraction, bool use_point_supports = true);

/** \brief Whether the point type carries its own support (PointRadius, PointEllipsoid). */
template <typename PointT>
constexpr bool hasOwnSupport();

}  // namespace pss

#include <pss/common/point_types.h>
#include <type_traits>

namespace pss {
template <typename PointT>
constexpr bool hasOwnSupport() {
  return std::is_same<PointT, PointRadius>::value || std::is_same<PointT, PointEllipsoid>::value;
}
}  // namespace pss
