// Custom point types need PCL's template bodies for the search classes.
#define PCL_NO_PRECOMPILE
#include <pss/common/detail/util.h>
#include "pss/common/neighborhood.h"

#include "pss/common/exceptions.h"
#include "pss/common/point_types.h"

#include <pcl/search/kdtree.h>
#include <pcl/search/impl/kdtree.hpp>
#include <pcl/kdtree/impl/kdtree_flann.hpp>
#include <pcl/search/impl/search.hpp>

#include <omp.h>

#include <algorithm>
#include <cmath>
#include <string>

namespace pss {
namespace {

template <typename PointT>
typename pcl::search::Search<PointT>::Ptr prepareSearch(const pcl::PointCloud<PointT>& cloud,
                                                        typename pcl::search::Search<PointT>::Ptr search) {
  if (!search) search.reset(new pcl::search::KdTree<PointT>(false));
  // The search must see exactly this cloud; a shallow, non-owning pointer is enough.
  typename pcl::PointCloud<PointT>::ConstPtr ptr(&cloud, [](const pcl::PointCloud<PointT>*) {});
  search->setInputCloud(ptr);
  return search;
}

// One list per point i = 0..n-1, filled by query(i, idx, d2, list) in parallel; idx and d2 are
// per-thread scratch for the search.
template <typename Query>
std::vector<std::vector<int>> neighborLists(int n, int threads, Query&& query) {
  std::vector<std::vector<int>> out(n);
#pragma omp parallel num_threads(detail::threadCount(threads))
  {
    pcl::Indices idx;
    std::vector<float> d2;
#pragma omp for schedule(dynamic, 256)
    for (int i = 0; i < n; ++i) query(i, idx, d2, out[i]);
  }
  return out;
}

}  // namespace

template <typename PointT>
std::vector<std::vector<int>> kNearestNeighbors(const pcl::PointCloud<PointT>& cloud, int k,
                                                typename pcl::search::Search<PointT>::Ptr search,
                                                int threads) {
  const int n = static_cast<int>(cloud.size());
  if (n == 0) throw InvalidInputError("kNearestNeighbors: the cloud is empty");
  if (k < 1 || k >= n)
    throw InvalidInputError("kNearestNeighbors: k = " + std::to_string(k) + " must be in [1, " +
                            std::to_string(n - 1) + "] for a cloud of " + std::to_string(n) + " points");
  search = prepareSearch(cloud, search);
  return neighborLists(n, threads, [&](int i, pcl::Indices& idx, std::vector<float>& d2, std::vector<int>& list) {
    search->nearestKSearch(cloud[i], k + 1, idx, d2);
    list.reserve(k);
    for (auto j : idx)
      if (j != i && static_cast<int>(list.size()) < k) list.push_back(j);
  });
}

template <typename PointT>
std::vector<double> kthNeighborDistances(const pcl::PointCloud<PointT>& cloud, int k,
                                         typename pcl::search::Search<PointT>::Ptr search, int threads) {
  const auto knn = kNearestNeighbors(cloud, k, search, threads);
  std::vector<double> d(cloud.size(), 0.0);
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    if (knn[i].empty()) continue;
    const auto& q = cloud[knn[i].back()];
    const double dx = double(q.x) - cloud[i].x, dy = double(q.y) - cloud[i].y, dz = double(q.z) - cloud[i].z;
    d[i] = std::sqrt(dx * dx + dy * dy + dz * dz);
  }
  return d;
}

template <typename PointT>
std::vector<std::vector<int>> radiusNeighbors(const pcl::PointCloud<PointT>& cloud, double radius,
                                              typename pcl::search::Search<PointT>::Ptr search, int threads) {
  const int n = static_cast<int>(cloud.size());
  if (n == 0) throw InvalidInputError("radiusNeighbors: the cloud is empty");
  if (!(radius > 0.0) || !std::isfinite(radius))
    throw InvalidInputError("radiusNeighbors: radius = " + std::to_string(radius) + " must be positive");
  search = prepareSearch(cloud, search);
  return neighborLists(n, threads, [&](int i, pcl::Indices& idx, std::vector<float>& d2, std::vector<int>& list) {
    search->radiusSearch(cloud[i], radius, idx, d2);
    for (auto j : idx)
      if (j != i) list.push_back(j);
    std::sort(list.begin(), list.end());
  });
}

template <typename PointT>
double medianSpacing(const pcl::PointCloud<PointT>& cloud, int max_samples,
                     typename pcl::search::Search<PointT>::Ptr search) {
  const int n = static_cast<int>(cloud.size());
  if (n < 2) throw InvalidInputError("medianSpacing: need at least 2 points, got " + std::to_string(n));
  search = prepareSearch(cloud, search);
  const int step = std::max(1, n / std::max(1, max_samples));
  std::vector<double> d;
  pcl::Indices idx;
  std::vector<float> d2;
  for (int i = 0; i < n; i += step) {
    search->nearestKSearch(cloud[i], 2, idx, d2);
    for (std::size_t j = 0; j < idx.size(); ++j)
      if (idx[j] != i) {
        d.push_back(std::sqrt(double(d2[j])));
        break;
      }
  }
  if (d.empty()) return 0.0;
  std::nth_element(d.begin(), d.begin() + d.size() / 2, d.end());
  return d[d.size() / 2];
}

#define PSS_INSTANTIATE_NEIGHBORHOOD(T)                                                                  \
  template std::vector<double> kthNeighborDistances<T>(const pcl::PointCloud<T>&, int,                  \
                                                       pcl::search::Search<T>::Ptr, int);               \
  template std::vector<std::vector<int>> kNearestNeighbors<T>(const pcl::PointCloud<T>&, int,           \
                                                              pcl::search::Search<T>::Ptr, int);        \
  template std::vector<std::vector<int>> radiusNeighbors<T>(const pcl::PointCloud<T>&, double,          \
                                                            pcl::search::Search<T>::Ptr, int);          \
  template double medianSpacing<T>(const pcl::PointCloud<T>&, int, pcl::search::Search<T>::Ptr);

PSS_INSTANTIATE_NEIGHBORHOOD(pcl::PointXYZ)
PSS_INSTANTIATE_NEIGHBORHOOD(pcl::PointNormal)
PSS_INSTANTIATE_NEIGHBORHOOD(pcl::PointXYZI)
PSS_INSTANTIATE_NEIGHBORHOOD(pcl::PointXYZRGB)
PSS_INSTANTIATE_NEIGHBORHOOD(pss::PointRadius)
PSS_INSTANTIATE_NEIGHBORHOOD(pss::PointEllipsoid)

}  // namespace pss
