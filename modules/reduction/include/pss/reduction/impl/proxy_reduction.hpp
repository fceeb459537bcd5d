#pragma once
#include <pss/reduction/proxy_reduction.h>

#include <pss/common/detail/util.h>
#include <pss/common/exceptions.h>

#include <pcl/common/point_tests.h>
#include <pcl/type_traits.h>

#include <omp.h>

#include <string>

namespace pss {

template <typename PointInT>
void ProxyReduction<PointInT>::performProcessing(PointCloudOut& output) {
  const std::string fn = "ProxyReduction::process: ";
  if (input_->empty()) throw InvalidInputError(fn + "the input cloud is empty");
  std::vector<int> kept;
  kept.reserve(indices_->size());
  for (const auto i : *indices_)
    if (pcl::isXYZFinite((*input_)[i])) kept.push_back(static_cast<int>(i));
  skipped_ = indices_->size() - kept.size();
  if (kept.size() <= static_cast<std::size_t>(std::max(3, options_.k)))
    throw InvalidInputError(fn + std::to_string(kept.size()) + " finite points; k = " + std::to_string(options_.k) +
                            " needs more than k");
  std::vector<Eigen::Vector3d> positions(kept.size()), normals;
  for (std::size_t a = 0; a < kept.size(); ++a) positions[a] = (*input_)[kept[a]].getVector3fMap().template cast<double>();
  if constexpr (pcl::traits::has_normal_v<PointInT>) {
    normals.resize(kept.size());
    bool usable = true;
    for (std::size_t a = 0; a < kept.size() && usable; ++a) {
      normals[a] = (*input_)[kept[a]].getNormalVector3fMap().template cast<double>();
      usable = normals[a].allFinite() && normals[a].squaredNorm() > 0.0;
    }
    if (!usable) normals.clear();
  }
  NeighborGraph knn;
  if (search_) {
    // The caller's search method, on the kept points only.
    typename pcl::PointCloud<PointInT>::Ptr work(new pcl::PointCloud<PointInT>);
    for (int i : kept) work->push_back((*input_)[i]);
    search_->setInputCloud(work);
    std::vector<std::vector<int>> lists(kept.size());
    const long count = static_cast<long>(kept.size());
#pragma omp parallel num_threads(detail::threadCount(options_.threads))
    {
      pcl::Indices idx;
      std::vector<float> d2;
#pragma omp for schedule(dynamic, 512)
      for (long a = 0; a < count; ++a) {
        search_->nearestKSearch((*work)[a], options_.k + 1, idx, d2);
        for (const auto j : idx)
          if (static_cast<long>(j) != a && lists[a].size() < static_cast<std::size_t>(options_.k))
            lists[a].push_back(static_cast<int>(j));
      }
    }
    knn = NeighborGraph::fromLists(lists);
  }
  const double t0 = omp_get_wtime();
  const ReductionPoints points = prepareReductionPoints(positions, normals, options_, search_ ? &knn : nullptr);
  const double t1 = omp_get_wtime();
  result_ = reduceProxies(points, options_);
  result_.prepare_seconds = t1 - t0;
  result_.estimated_normals = normals.empty();
  labels_.assign(input_->size(), -1);
  for (std::size_t a = 0; a < kept.size(); ++a) labels_[kept[a]] = result_.labels[a];
  result_.labels = labels_;
  output.clear();
  output.reserve(result_.proxies.size());
  for (const Ellipsoid& e : result_.proxies) output.push_back(toPointEllipsoid(e));
  output.width = static_cast<std::uint32_t>(output.size());
  output.height = 1;
  output.is_dense = true;
  output.header = input_->header;
  output.sensor_origin_ = input_->sensor_origin_;
  output.sensor_orientation_ = input_->sensor_orientation_;
}

}  // namespace pss
