#include "pss/surface/support_setup.h"

#include <pss/common/exceptions.h>
#include <pss/common/neighbor_graph.h>
#include <pss/common/neighborhood.h>
#include <pss/common/point_types.h>

#include <pcl/point_types.h>

#include <algorithm>
#include <cmath>

namespace pss {
namespace {

/** d_k of every sample among the samples: the exact k-nearest-neighbour graph on the common
 *  module's grid (pss::kNearestNeighborGraph; with a FLANN tree through pcl::search instead,
 *  pss_resample on the 167 198-point cturtle took 0.95 s instead of 0.66 s), distances in
 *  double, relative to \a origin. */
std::vector<double> kthDistancesOfPositions(const std::vector<Eigen::Vector3d>& positions, const Eigen::Vector3d& origin,
                                            int k, int threads) {
  std::vector<Eigen::Vector3d> p(positions.size());
  for (std::size_t i = 0; i < positions.size(); ++i) p[i] = positions[i] - origin;
  const NeighborGraph g = kNearestNeighborGraph(p, k, threads);
  std::vector<double> d(p.size(), 0.0);
  for (std::size_t i = 0; i < p.size(); ++i)
    for (const int* j = g.begin(i); j != g.end(i); ++j) d[i] = std::max(d[i], (p[*j] - p[i]).norm());
  return d;
}

/** The body of both setupSupports: \a kth(samples) gives the distances to the k-th neighbour. */
template <typename PointT, typename KthDistances>
SurfaceSamples setupWith(const pcl::PointCloud<PointT>& cloud, const pcl::Indices* indices, const SupportSetup& setup,
                         SampleExtraction& ex, KthDistances kth) {
  const std::string& fn = setup.caller;
  const bool own = usesOwnSupports<PointT>(setup);
  SurfaceSamples samples = samplesFromCloud(cloud, indices, ex, own);
  const std::size_t n = samples.positions.size();
  if (n < std::max<std::size_t>(setup.min_samples, 1)) {
    if (setup.min_samples <= 1)
      throw InvalidInputError(fn + ": the input cloud has no finite point (" + std::to_string(cloud.size()) + " points)");
    throw InvalidInputError(fn + ": the input has " + std::to_string(n) + " finite points; a surface needs at least " +
                            std::to_string(setup.min_samples));
  }
  if (own) return samples;
  const int k = setup.k;
  if (setup.radius > 0.0 && std::isfinite(setup.radius)) {
    samples.mode = SupportMode::Global;
    samples.radius = setup.radius;
    return samples;
  }
  if (k <= 0 && setup.radius == 0.0 && !setup.requested && setup.options.select_scale) {
    // Radii chosen from the data (math.md section 2b), in coordinates relative to the first sample.
    const Eigen::Vector3d origin = samples.positions.front();
    std::vector<Eigen::Vector3d> p(n);
    for (std::size_t i = 0; i < n; ++i) p[i] = samples.positions[i] - origin;
    samples.radii = selectScales(p, setup.options.scale, setup.threads, fn).radii;
    samples.mode = SupportMode::PerPoint;
    return samples;
  }
  if (k <= 0)
    throw InvalidInputError(fn + ": search radius = " + std::to_string(setup.radius) + " and k = " + std::to_string(k) +
                            "; set a positive radius or k >= 3 (or SupportOptions::select_scale)");
  if (k < 3) throw InvalidInputError(fn + ": k = " + std::to_string(k) + " must be at least 3");
  if (!(setup.options.radius_scale > 0.0)) throw InvalidInputError(fn + ": radius_scale must be positive");
  if (static_cast<int>(n) <= k)
    throw InvalidInputError(fn + ": k = " + std::to_string(k) + " needs more than k finite points, got " +
                            std::to_string(n));
  samples.radii = perPointRadii(kth(samples, ex), k, setup.options.radius_scale, fn);
  samples.mode = SupportMode::PerPoint;
  return samples;
}

}  // namespace

std::vector<double> perPointRadii(const std::vector<double>& kth_distances, int k, double radius_scale,
                                  const std::string& caller) {
  if (!(radius_scale > 0.0) || !std::isfinite(radius_scale))
    throw InvalidInputError(caller + ": radius_scale must be positive");
  if (kth_distances.empty()) throw InvalidInputError(caller + ": no distances");
  std::vector<double> radii(kth_distances.size());
  for (std::size_t i = 0; i < radii.size(); ++i) radii[i] = radius_scale * kth_distances[i];
  // Duplicated points give d_k = 0: they get the median radius (of the finite ones).
  std::vector<double> sorted;
  sorted.reserve(radii.size());
  for (double r : radii)
    if (std::isfinite(r)) sorted.push_back(r);
  const double med = sorted.empty() ? 0.0 : [&] {
    std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
    return sorted[sorted.size() / 2];
  }();
  if (!(med > 0.0))
    throw InvalidInputError(caller + ": more than half of the points coincide with their k = " + std::to_string(k) +
                            " nearest neighbours");
  for (double& r : radii)
    if (!(r > 0.0) || !std::isfinite(r)) r = med;
  return radii;
}

template <typename PointT>
SurfaceSamples setupSupports(const pcl::PointCloud<PointT>& cloud, const pcl::Indices* indices,
                             const SupportSetup& setup, SampleExtraction& extraction) {
  return setupWith(cloud, indices, setup, extraction, [&](const SurfaceSamples& s, const SampleExtraction&) {
    const Eigen::Vector3d origin = setup.relative_coordinates ? s.positions.front() : Eigen::Vector3d::Zero();
    return kthDistancesOfPositions(s.positions, origin, setup.k, setup.threads);
  });
}

template <typename PointT>
SurfaceSamples setupSupports(const pcl::PointCloud<PointT>& cloud, const pcl::Indices* indices,
                             const SupportSetup& setup, const typename pcl::search::Search<PointT>::Ptr& search,
                             SampleExtraction& extraction) {
  if (!search || setup.relative_coordinates) return setupSupports(cloud, indices, setup, extraction);
  return setupWith(cloud, indices, setup, extraction, [&](const SurfaceSamples&, const SampleExtraction& ex) {
    // The search is for PointT: give it the samples' own points.
    pcl::PointCloud<PointT> points;
    points.reserve(ex.kept.size());
    for (int i : ex.kept) points.push_back(cloud[i]);
    return kthNeighborDistances(points, setup.k, search, setup.threads);
  });
}

#define PSS_INSTANTIATE_SUPPORT_SETUP(T) \
  template SurfaceSamples setupSupports<T>(const pcl::PointCloud<T>&, const pcl::Indices*, const SupportSetup&, \
                                           SampleExtraction&);
// With a search: the point types pss::kthNeighborDistances is built for.
#define PSS_INSTANTIATE_SUPPORT_SETUP_SEARCH(T)                                                                 \
  template SurfaceSamples setupSupports<T>(const pcl::PointCloud<T>&, const pcl::Indices*, const SupportSetup&, \
                                           const pcl::search::Search<T>::Ptr&, SampleExtraction&);

PSS_INSTANTIATE_SUPPORT_SETUP(pcl::PointXYZ)
PSS_INSTANTIATE_SUPPORT_SETUP(pcl::PointXYZI)
PSS_INSTANTIATE_SUPPORT_SETUP(pcl::PointXYZRGB)
PSS_INSTANTIATE_SUPPORT_SETUP(pcl::PointXYZRGBA)
PSS_INSTANTIATE_SUPPORT_SETUP(pcl::PointNormal)
PSS_INSTANTIATE_SUPPORT_SETUP(pcl::PointXYZRGBNormal)
PSS_INSTANTIATE_SUPPORT_SETUP(pss::PointRadius)
PSS_INSTANTIATE_SUPPORT_SETUP(pss::PointEllipsoid)
PSS_INSTANTIATE_SUPPORT_SETUP_SEARCH(pcl::PointXYZ)
PSS_INSTANTIATE_SUPPORT_SETUP_SEARCH(pcl::PointXYZI)
PSS_INSTANTIATE_SUPPORT_SETUP_SEARCH(pcl::PointXYZRGB)
PSS_INSTANTIATE_SUPPORT_SETUP_SEARCH(pcl::PointNormal)
PSS_INSTANTIATE_SUPPORT_SETUP_SEARCH(pss::PointRadius)
PSS_INSTANTIATE_SUPPORT_SETUP_SEARCH(pss::PointEllipsoid)

}  // namespace pss
