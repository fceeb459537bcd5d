#pragma once
#include <pss/common/detail/util.h>
#include <pss/ellipsoids/covariance_ellipsoid_estimation.h>
#include <pss/ellipsoids/covariance_ellipsoid_pipeline.h>

#include <pss/common/exceptions.h>

#include <pcl/common/point_tests.h>
#include <pcl/point_types.h>
#include <pcl/type_traits.h>

#include <omp.h>

#include <cmath>
#include <limits>
#include <string>

namespace pss {

template <typename PointInT>
bool CovarianceEllipsoidEstimation<PointInT>::initCompute() {
  const std::string fn = "CovarianceEllipsoidEstimation::compute: ";
  if (!input_) throw InvalidInputError(fn + "no input cloud (setInputCloud)");
  if (input_->empty()) throw InvalidInputError(fn + "the input cloud is empty");
  if (!pcl::PCLBase<PointInT>::initCompute()) throw InvalidInputError(fn + "invalid indices");
  if (search_radius_ != 0.0)
    throw InvalidInputError(fn + "radius search is not supported (search radius " + std::to_string(search_radius_) +
                            "); use setKSearch");
  if (k_ < 3) throw InvalidInputError(fn + "k = " + std::to_string(k_) + " must be at least 3");
  if (static_cast<std::size_t>(k_) >= input_->size())
    throw InvalidInputError(fn + "k = " + std::to_string(k_) + " needs more than k points, got " +
                            std::to_string(input_->size()));
  if (surface_ && surface_ != input_)
    throw InvalidInputError(fn + "a search surface other than the input is not supported");
  for (std::size_t i = 0; i < input_->size(); ++i)
    if (!pcl::isXYZFinite((*input_)[i]))
      throw InvalidInputError(fn + "point " + std::to_string(i) + " has a non-finite coordinate (remove NaN points first)");
  if (!surface_) {
    fake_surface_ = true;
    surface_ = input_;
  }
  return true;
}

template <typename PointInT>
void CovarianceEllipsoidEstimation<PointInT>::computeFeature(PointCloudOut& output) {
  const std::size_t n = input_->size();
  std::vector<Eigen::Vector3d> positions(n);
  for (std::size_t i = 0; i < n; ++i) {
    const auto& p = (*input_)[i];
    positions[i] = Eigen::Vector3d(p.x, p.y, p.z);
  }
  std::vector<Eigen::Vector3d> normals;
  used_input_normals_ = false;
  if constexpr (pcl::traits::has_normal_v<PointInT>) {
    normals.resize(n);
    bool usable = true;
    for (std::size_t i = 0; i < n && usable; ++i) {
      const auto& p = (*input_)[i];
      normals[i] = Eigen::Vector3d(p.normal_x, p.normal_y, p.normal_z);
      usable = normals[i].allFinite() && normals[i].squaredNorm() > 0.0;
    }
    if (!usable) normals.clear();
    used_input_normals_ = usable;
  }

  NeighborGraph knn;
  if (tree_) {
    // The caller's search method (e.g. pcl::search::Octree, OrganizedNeighbor): rows of room
    // k, compressed afterwards (a search may return fewer).
    tree_->setInputCloud(input_);
    const int k = k_;
    LargeVector<int> rows(n * static_cast<std::size_t>(k));
    std::vector<int> counts(n, 0);
#pragma omp parallel num_threads(detail::threadCount(options_.threads))
    {
      pcl::Indices idx;
      std::vector<float> d2;
#pragma omp for schedule(dynamic, 512)
      for (long i = 0; i < static_cast<long>(n); ++i) {
        tree_->nearestKSearch(static_cast<int>(i), k + 1, idx, d2);
        int* row = rows.data() + i * static_cast<std::size_t>(k);
        int& c = counts[i];
        for (auto j : idx)
          if (j != static_cast<int>(i) && c < k) row[c++] = j;
      }
    }
    knn = NeighborGraph::fromRows(rows, k, counts);
  }
  // Estimates go straight into the output cloud when it holds every input point in order
  // (the usual case): no intermediate array of estimates.
  const std::size_t m = indices_->size();
  bool identity = m == n;
  for (std::size_t o = 0; o < m && identity; ++o) identity = (*indices_)[o] == static_cast<pcl::index_t>(o);
  status_.assign(m, EllipsoidStatus::Degenerate);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  auto write = [nan](PointEllipsoid& q, const EllipsoidEstimate& e) {
    if (e.status == EllipsoidStatus::Degenerate) {
      q.x = q.y = q.z = nan;
      q.normal_x = q.normal_y = q.normal_z = nan;
      q.t1_x = q.t1_y = q.t1_z = q.t2_x = q.t2_y = q.t2_z = nan;
      q.a1 = q.a2 = q.a3 = nan;
    } else {
      q = toPointEllipsoid(e.ellipsoid);
    }
  };
  struct CloudSink : detail::EllipsoidSink {
    PointCloudOut& out;
    std::vector<EllipsoidStatus>& status;
    decltype(write)& put_one;
    CloudSink(PointCloudOut& o, std::vector<EllipsoidStatus>& s, decltype(write)& w) : out(o), status(s), put_one(w) {}
    void put(int i, const EllipsoidEstimate& e) override {
      status[i] = e.status;
      put_one(out[i], e);
    }
    void flip(int i) override { pss::flip(out[i]); }
  };
  if (identity) {
    CloudSink sink(output, status_, write);
    detail::estimateCovarianceEllipsoids(positions, normals, k_, options_, tree_ ? &knn : nullptr, sink, &graph_);
  } else {
    detail::EstimateVectorSink sink(n);
    detail::estimateCovarianceEllipsoids(positions, normals, k_, options_, tree_ ? &knn : nullptr, sink, &graph_);
    for (std::size_t o = 0; o < m; ++o) {
      const auto& e = sink.out[(*indices_)[o]];
      status_[o] = e.status;
      write(output[o], e);
    }
  }
  bool dense = true;
  for (const auto st : status_) dense = dense && st != EllipsoidStatus::Degenerate;
  output.is_dense = dense;
}

}  // namespace pss
