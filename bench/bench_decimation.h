#pragma once
// Shared by the suites that reduce or resample a dense cloud (reduction, floaters): every dense
// point projected onto the surface of the reduced samples, and PCL's decimation filters tuned
// to a target count.
#include <pss/surface/pss_projection.h>

#include <pcl/common/common.h>
#include <pcl/filters/uniform_sampling.h>
#include <pcl/filters/voxel_grid.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <limits>
#include <type_traits>
#include <vector>

#include "bench_common.h"

namespace pss {
namespace bench {

using DenseCloud = pcl::PointCloud<pcl::PointXYZ>;

// Distances of the dense points to their projections onto the surface of \a samples.
struct Delta {
  double avg = std::nan(""), max = std::nan(""), truth = std::nan(""), failed = 0.0;
  double median = std::nan(""), p99 = std::nan("");  ///< of the distances
  double top1_share = std::nan("");                   ///< share of the mean from the largest 1 %
};

template <typename PointT>
inline Delta projectDense(const typename pcl::PointCloud<PointT>::Ptr& samples, const DenseCloud::Ptr& dense, bool own_supports,
                   const std::function<double(const Eigen::Vector3d&)>& truth, bool bias_corrected = false) {
  Delta d;
  pss::PSSProjection<PointT> proj;
  proj.setInputCloud(samples);
  if (!own_supports) proj.setKSearch(16);
  pss::PSSProjectionOptions o;
  o.bias_correction = bias_corrected;  // false: the surface f = 0 itself
  o.projection.compute_curvature = false;
  proj.setOptions(o);
  proj.setQueryPoints(dense);
  pcl::PointCloud<pcl::PointNormal> out;
  try {
    proj.process(out);
  } catch (const std::exception& e) {
    std::printf("INFO projection failed: %s\n", e.what());
    d.failed = 1.0;
    return d;
  }
  double sum = 0.0, mx = 0.0, tsum = 0.0;
  std::size_t ok = 0;
  std::vector<double> all;
  all.reserve(out.size());
  for (std::size_t i = 0; i < out.size(); ++i) {
    if (!std::isfinite(out[i].x)) continue;
    const Eigen::Vector3d q(out[i].x, out[i].y, out[i].z), x((*dense)[i].x, (*dense)[i].y, (*dense)[i].z);
    const double m = (q - x).norm();
    sum += m;
    all.push_back(m);
    mx = std::max(mx, m);
    if (truth) tsum += truth(q);
    ++ok;
  }
  d.failed = 1.0 - double(ok) / double(std::max<std::size_t>(out.size(), 1));
  if (ok > 0) {
    d.avg = sum / ok;
    d.max = mx;
    std::sort(all.begin(), all.end());
    d.median = all[all.size() / 2];
    const std::size_t q = std::min(all.size() - 1, all.size() * 99 / 100);
    d.p99 = all[q];
    double top = 0.0;
    for (std::size_t k = q; k < all.size(); ++k) top += all[k];
    d.top1_share = sum > 0.0 ? top / sum : 0.0;
    if (truth) d.truth = tsum / ok;
  }
  return d;
}

// Leaf size of a PCL decimation filter giving about \a target points (bisection on log leaf).
template <typename Filter>
inline DenseCloud::Ptr decimateTo(const DenseCloud::Ptr& cloud, std::size_t target, double& leaf_out, double& seconds) {
  auto run = [&](double leaf) {
    DenseCloud::Ptr out(new DenseCloud);
    Filter f;
    f.setInputCloud(cloud);
    if constexpr (std::is_same<Filter, pcl::VoxelGrid<pcl::PointXYZ>>::value)
      f.setLeafSize(float(leaf), float(leaf), float(leaf));
    else
      f.setRadiusSearch(leaf);
    f.filter(*out);
    return out;
  };
  Eigen::Vector4f mn, mx;
  pcl::getMinMax3D(*cloud, mn, mx);
  double a = 1e-4 * (mx - mn).norm(), b = (mx - mn).norm();
  DenseCloud::Ptr best;
  std::size_t best_err = std::numeric_limits<std::size_t>::max();
  for (int it = 0; it < 40; ++it) {
    const double leaf = std::sqrt(a * b);
    DenseCloud::Ptr c = run(leaf);
    const std::size_t err = c->size() > target ? c->size() - target : target - c->size();
    if (err < best_err) best_err = err, best = c, leaf_out = leaf;
    if (err <= std::max<std::size_t>(1, target / 200)) break;
    (c->size() > target ? a : b) = leaf;
  }
  const double t0 = now();
  run(leaf_out);
  seconds = now() - t0;
  return best;
}

}  // namespace bench
}  // namespace pss
