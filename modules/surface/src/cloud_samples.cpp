#include "pss/surface/cloud_samples.h"

#include <pss/common/point_types.h>
#include <pss/common/ellipsoid.h>

#include <pcl/common/point_tests.h>
#include <pcl/point_types.h>
#include <pcl/type_traits.h>

#include <cmath>

namespace pss {
namespace {

template <typename PointT>
bool normalOf(const PointT& p, Eigen::Vector3d& n) {
  if constexpr (pcl::traits::has_normal<PointT>::value) {
    n = Eigen::Vector3d(p.normal_x, p.normal_y, p.normal_z);
    const double len = n.norm();
    if (!std::isfinite(len) || !(len > 1e-12)) return false;
    n /= len;
    return true;
  } else {
    return false;
  }
}

}  // namespace

template <typename PointT>
SurfaceSamples samplesFromCloud(const pcl::PointCloud<PointT>& cloud, const pcl::Indices* indices,
                                SampleExtraction& ex, bool use_point_supports) {
  SurfaceSamples s;
  ex = SampleExtraction();
  const std::size_t m = indices ? indices->size() : cloud.size();
  s.positions.reserve(m);
  std::vector<Eigen::Vector3d> normals;
  bool all_normals = pcl::traits::has_normal<PointT>::value;
  constexpr bool is_radius = std::is_same<PointT, PointRadius>::value;
  constexpr bool is_ellipsoid = std::is_same<PointT, PointEllipsoid>::value;
  if (use_point_supports && is_radius) s.mode = SupportMode::PerPoint;
  if (use_point_supports && is_ellipsoid) s.mode = SupportMode::Ellipsoid;
  for (std::size_t k = 0; k < m; ++k) {
    const int i = indices ? (*indices)[k] : static_cast<int>(k);
    if (i < 0 || static_cast<std::size_t>(i) >= cloud.size()) {
      ++ex.skipped;
      continue;
    }
    const PointT& p = cloud[i];
    if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z)) {
      ++ex.skipped;
      continue;
    }
    if constexpr (is_radius) {
      if (use_point_supports) {
        if (!(p.radius > 0.0f) || !std::isfinite(p.radius)) {
          ++ex.skipped;
          continue;
        }
        s.radii.push_back(p.radius);
      }
    }
    if constexpr (is_ellipsoid) {
      if (use_point_supports) {
        const Ellipsoid e = toEllipsoid(p);
        if (!e.isValid()) {
          ++ex.skipped;
          continue;
        }
        s.inverse_transforms.push_back(e.inverseTransform());
      }
    }
    s.positions.emplace_back(p.x, p.y, p.z);
    ex.kept.push_back(i);
    if (all_normals) {
      Eigen::Vector3d n;
      if (normalOf(p, n))
        normals.push_back(n);
      else
        all_normals = false;
    }
  }
  if (all_normals && !normals.empty()) {
    s.normals = std::move(normals);
    ex.normals_used = true;
  }
  return s;
}

#define PSS_INSTANTIATE_SAMPLES(T) \
  template SurfaceSamples samplesFromCloud<T>(const pcl::PointCloud<T>&, const pcl::Indices*, SampleExtraction&, bool);

PSS_INSTANTIATE_SAMPLES(pcl::PointXYZ)
PSS_INSTANTIATE_SAMPLES(pcl::PointXYZI)
PSS_INSTANTIATE_SAMPLES(pcl::PointXYZRGB)
PSS_INSTANTIATE_SAMPLES(pcl::PointXYZRGBA)
PSS_INSTANTIATE_SAMPLES(pcl::PointNormal)
PSS_INSTANTIATE_SAMPLES(pcl::PointXYZRGBNormal)
PSS_INSTANTIATE_SAMPLES(pss::PointRadius)
PSS_INSTANTIATE_SAMPLES(pss::PointEllipsoid)

}  // namespace pss
