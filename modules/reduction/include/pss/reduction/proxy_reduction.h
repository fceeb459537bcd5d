#pragma once
/** \file proxy_reduction.h
 *  \brief PCL adapter of the variational proxy reduction (seed 8.3.2, math.md section 8):
 *  a dense, noisy cloud in, a few ellipsoidal supports (pss::PointEllipsoid) out.
 *
 *  Used like PCL's filters:
 *  \code
 *  pss::ProxyReduction<pcl::PointXYZ> red;
 *  red.setInputCloud(scan);
 *  pss::ProxyReductionOptions o;
 *  o.target_count = scan->size() / 100;          // or o.target_error = 0.001 (model units)
 *  red.setOptions(o);
 *  pcl::PointCloud<pss::PointEllipsoid> proxies;
 *  red.process(proxies);                          // ready for pss::PSSProjection<pss::PointEllipsoid>
 *  const std::vector<int>& region = red.getLabels();   // proxy of every input point
 *  \endcode
 *  Indices select the points to reduce; points with a non-finite coordinate are left out
 *  (label -1). Inputs without (usable) normals get PCA normals oriented by the shared
 *  orientation (pss::propagateNormalOrientation).
 *  The kNN graph comes from the search method when one is set, else from
 *  pss::kNearestNeighborGraph. Results are identical for any thread count. */
#include <pss/common/point_types.h>
#include <pss/reduction/variational_reduction.h>

#include <pcl/point_cloud.h>
#include <pcl/search/search.h>
#include <pcl/surface/processing.h>

#include <memory>
#include <vector>

namespace pss {

template <typename PointInT>
class ProxyReduction : public pcl::CloudSurfaceProcessing<PointInT, PointEllipsoid> {
public:
  using Ptr = std::shared_ptr<ProxyReduction<PointInT>>;
  using ConstPtr = std::shared_ptr<const ProxyReduction<PointInT>>;
  using PointCloudOut = pcl::PointCloud<PointEllipsoid>;
  using SearchPtr = typename pcl::search::Search<PointInT>::Ptr;

  ProxyReduction() = default;
  ~ProxyReduction() override = default;

  /** \brief Search for the kNN graph (options.k neighbours); null: pss::kNearestNeighborGraph. */
  void setSearchMethod(const SearchPtr& search) { search_ = search; }
  SearchPtr getSearchMethod() const { return search_; }

  void setOptions(const ProxyReductionOptions& options) { options_ = options; }
  const ProxyReductionOptions& getOptions() const { return options_; }

  /** \brief Proxy (output index) of every input point of the last process() call; -1 for
   *  points outside the indices or with a non-finite coordinate. */
  const std::vector<int>& getLabels() const { return labels_; }
  /** \brief Iterations, energy per iteration, final L^{2,1} and L^2 errors and stop reason of
   *  the last call (its labels are those of getLabels()). */
  const ProxyReductionResult& getResult() const { return result_; }
  /** \brief Points of the last call left out because a coordinate was not finite. */
  std::size_t getSkippedCount() const { return skipped_; }

protected:
  void performProcessing(PointCloudOut& output) override;

private:
  SearchPtr search_;
  ProxyReductionOptions options_;
  ProxyReductionResult result_;
  std::vector<int> labels_;
  std::size_t skipped_ = 0;

  using pcl::PCLBase<PointInT>::input_;
  using pcl::PCLBase<PointInT>::indices_;
};

}  // namespace pss

#ifdef PSS_NO_PRECOMPILE
#include <pss/reduction/impl/proxy_reduction.hpp>
#endif
