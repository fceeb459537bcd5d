#pragma once
/** \file covariance_ellipsoid_estimation.h
 *  \brief PCL adapter: one covariance ellipsoid per point (seed 8.3.1, math.md section 7).
 *
 *  \code
 *  pss::CovarianceEllipsoidEstimation<pcl::PointNormal> est;
 *  est.setInputCloud(scan);
 *  est.setKSearch(16);                                   // the default
 *  pcl::PointCloud<pss::PointEllipsoid> ellipsoids;
 *  est.compute(ellipsoids);                              // ready for pss::PSSProjection<pss::PointEllipsoid>
 *  \endcode
 *  The k-nearest-neighbour graph of the whole input is built once (kNearestNeighborGraph of
 *  pss/common/neighbor_graph.h, or the pcl::search method given with setSearchMethod),
 *  symmetrised, and every point gets the ellipsoid of estimateCovarianceEllipsoid. Normals are
 *  oriented by the input normals when the point type has them (all finite and non-zero), else
 *  by MST propagation over the graph
 *  (CovarianceEllipsoidOptions::orient; propagateNormalOrientation of
 *  pss/common/normal_orientation.h). Indices select the output points; the neighbours come
 *  from the whole input. A point whose neighbours are (nearly) collinear is NaN in the output
 *  (is_dense = false, status Degenerate). Results are identical for any thread count. */
#include <pss/common/point_types.h>
#include <pss/common/neighbor_graph.h>
#include <pss/ellipsoids/covariance_ellipsoid.h>
#include <pss/ellipsoids/covariance_ellipsoid_options.h>

#include <pcl/features/feature.h>
#include <pcl/point_cloud.h>

#include <memory>
#include <vector>

namespace pss {

template <typename PointInT>
class CovarianceEllipsoidEstimation : public pcl::Feature<PointInT, PointEllipsoid> {
public:
  using Ptr = std::shared_ptr<CovarianceEllipsoidEstimation<PointInT>>;
  using ConstPtr = std::shared_ptr<const CovarianceEllipsoidEstimation<PointInT>>;
  using PointCloudOut = typename pcl::Feature<PointInT, PointEllipsoid>::PointCloudOut;

  CovarianceEllipsoidEstimation() {
    this->feature_name_ = "CovarianceEllipsoidEstimation";
    this->k_ = 16;
  }
  ~CovarianceEllipsoidEstimation() override = default;

  void setOptions(const CovarianceEllipsoidOptions& options) { options_ = options; }
  const CovarianceEllipsoidOptions& getOptions() const { return options_; }

  /** \brief Status of every output point of the last compute() call. */
  const std::vector<EllipsoidStatus>& getStatus() const { return status_; }
  /** \brief The symmetrised neighbour graph N_i of every input point in the last call, kept
   *  from the estimation (no copy). Its indices are those of the estimation's working order;
   *  SymmetricNeighborGraph::order maps them to input indices, and toLists() gives the lists
   *  in input indices, each sorted ascending. Valid until the next compute(). */
  const SymmetricNeighborGraph& getNeighborGraph() const { return graph_; }
  /** \brief How the normals were oriented in the last call: true = by the input normals. */
  bool usedInputNormals() const { return used_input_normals_; }

protected:
  /** Validates the input and k; throws InvalidInputError instead of PCL's silent return. */
  bool initCompute() override;
  void computeFeature(PointCloudOut& output) override;

private:
  CovarianceEllipsoidOptions options_;
  std::vector<EllipsoidStatus> status_;
  SymmetricNeighborGraph graph_;
  bool used_input_normals_ = false;

  using pcl::Feature<PointInT, PointEllipsoid>::input_;
  using pcl::Feature<PointInT, PointEllipsoid>::indices_;
  using pcl::Feature<PointInT, PointEllipsoid>::surface_;
  using pcl::Feature<PointInT, PointEllipsoid>::fake_surface_;
  using pcl::Feature<PointInT, PointEllipsoid>::tree_;
  using pcl::Feature<PointInT, PointEllipsoid>::k_;
  using pcl::Feature<PointInT, PointEllipsoid>::search_radius_;
};

}  // namespace pss

#ifdef PSS_NO_PRECOMPILE
#include <pss/ellipsoids/impl/covariance_ellipsoid_estimation.hpp>
#endif
