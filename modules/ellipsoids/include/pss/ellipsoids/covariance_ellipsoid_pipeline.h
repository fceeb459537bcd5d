#pragma once
/** \file covariance_ellipsoid_pipeline.h
 *  \brief The covariance ellipsoids of a whole point set on plain data (seed 8.3.1): kNN graph,
 *  symmetrisation (pss/common/neighbor_graph.h), the per-sample estimates of
 *  covariance_ellipsoid.h, and their orientation (pss/common/normal_orientation.h). */
#include <pss/common/neighbor_graph.h>
#include <pss/ellipsoids/covariance_ellipsoid.h>
#include <pss/ellipsoids/ellipsoid_sink.h>

#include <Eigen/Core>
#include <Eigen/StdVector>

#include <vector>

namespace pss {

namespace detail {
/** \brief estimateCovarianceEllipsoids into a sink, with the caller's kNN lists (if any) in
 *  compressed form; the graph, when asked for, is moved out in compact form (working indices,
 *  SymmetricNeighborGraph::order mapping them to the caller's). Same checks and exceptions. */
void estimateCovarianceEllipsoids(const std::vector<Eigen::Vector3d>& positions, const std::vector<Eigen::Vector3d>& normals,
                                  int k, const CovarianceEllipsoidOptions& options, const NeighborGraph* knn,
                                  EllipsoidSink& sink, SymmetricNeighborGraph* graph_out);
}  // namespace detail

/** \brief The whole pipeline on plain data: kNN graph (or the given one), symmetrisation,
 *  per-sample estimates in parallel, orientation from \a normals (when not empty) or by
 *  propagation (options.orient). The work runs in Morton order of the samples (unless \a knn
 *  is given); the propagation there is propagateNormalOrientation (pss/common/normal_orientation.h,
 *  OrientationSeed::MaxZ: the highest sample of each connected component pointing up) over the
 *  symmetrised graph. Results do not depend on the thread count.
 *  \param[in] positions samples (finite)
 *  \param[in] normals   reference normals, one per sample, or empty
 *  \param[in] k         neighbours per sample (>= 3)
 *  \param[in] knn       precomputed kNN lists (one per sample, self excluded) or null
 *  \throws InvalidInputError on an empty set, k < 3, k >= size, non-finite positions or a
 *  normals/knn size mismatch. */
std::vector<EllipsoidEstimate> estimateCovarianceEllipsoids(const std::vector<Eigen::Vector3d>& positions,
                                                            const std::vector<Eigen::Vector3d>& normals, int k,
                                                            const CovarianceEllipsoidOptions& options = CovarianceEllipsoidOptions(),
                                                            const std::vector<std::vector<int>>* knn = nullptr,
                                                            NeighborGraph* graph_out = nullptr);

}  // namespace pss
