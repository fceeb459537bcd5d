#pragma once
/** \file orient_normals.h
 *  \brief Consistent global orientation of unoriented normals (Hoppe et al. 1992; math.md
 *  section 2, "Orientation issues"), and the plain PCA normals it is usually applied to.
 *
 *  The signed variants of the surface (OrientedAverage, or InputNormals oriented by
 *  sum w_i n_i) and everything that needs a signed f (marching cubes, sphere tracing) need
 *  normals whose sign agrees between neighbours. orientNormals builds the symmetrised kNN
 *  graph (pss/common/neighbor_graph.h) and runs propagateNormalOrientation
 *  (pss/common/normal_orientation.h) on it: a minimum spanning tree with edge weight
 *  1 - |n_i . n_j| (so orientation is passed along nearly parallel normals first), the sign
 *  propagated from one seed per connected component (OrientationSeed).
 *
 *  \code
 *  pcl::PointCloud<pcl::PointNormal> cloud = ...;   // normals from pcl::NormalEstimation
 *  pss::OrientNormalsOptions o;
 *  o.k = 12;
 *  const pss::OrientNormalsResult r = pss::orientNormals(cloud, o);   // in place
 *  \endcode */
#include <pss/common/normal_orientation.h>

#include <pcl/point_cloud.h>

#include <Eigen/Core>

#include <cstddef>
#include <vector>

namespace pss {

/** \brief Options of orientNormals. */
struct OrientNormalsOptions {
  int k = 10;  ///< neighbours per sample in the (symmetrised) kNN graph, k >= 1
  OrientationSeed seed = OrientationSeed::FarthestFromCentroid;  ///< sign of each component
  Eigen::Vector3d viewpoint = Eigen::Vector3d::Zero();  ///< used by OrientationSeed::Viewpoint
  int threads = 0;  ///< OpenMP threads of the kNN search, 0 = all; the result does not depend on it
};

/** \brief What orientNormals did. */
struct OrientNormalsResult {
  std::size_t flipped = 0;     ///< normals whose sign was changed
  std::size_t components = 0;  ///< connected components of the kNN graph (each seeded on its own)
  std::size_t skipped = 0;     ///< samples left alone: non-finite position or zero / non-finite normal
};

/** \brief Orients \a normals in place (Hoppe 1992): minimum spanning tree of the symmetrised
 *  kNN graph with weight 1 - |n_i . n_j|, sign propagated from the seed of every component
 *  (propagateNormalOrientation, on the usable samples in Morton order). Deterministic: the
 *  result does not depend on the thread count. Cost O(n k) plus the Morton sort.
 *  \param[in]     positions sample positions
 *  \param[in,out] normals   one normal per sample (need not be unit); only signs change
 *  \throws InvalidInputError when the sizes differ, k < 1, or fewer than 2 usable samples */
OrientNormalsResult orientNormals(const std::vector<Eigen::Vector3d>& positions, std::vector<Eigen::Vector3d>& normals,
                                  const OrientNormalsOptions& options = OrientNormalsOptions());

/** \brief The same on the normal fields of a cloud (pcl::PointNormal, pcl::PointXYZRGBNormal,
 *  pss::PointRadius, pss::PointEllipsoid; for an ellipsoid t2 is flipped with the normal so
 *  that its frame stays right-handed). Points with a non-finite position or normal are skipped. */
template <typename PointT>
OrientNormalsResult orientNormals(pcl::PointCloud<PointT>& cloud,
                                  const OrientNormalsOptions& options = OrientNormalsOptions());

/** \brief Unoriented PCA normals: the smallest eigenvector of the covariance of each sample
 *  and its k nearest neighbours (the plane fit of pcl::NormalEstimation). Zero where the
 *  neighbourhood is degenerate (all points coincide). Thread-count independent.
 *  \throws InvalidInputError when k < 2 or there are not more than k samples */
std::vector<Eigen::Vector3d> estimateNormals(const std::vector<Eigen::Vector3d>& positions, int k = 16,
                                             int threads = 0);

/** \brief Fraction of the edges (i, j) of the symmetrised kNN graph with n_i . n_j >= 0: 1 for a
 *  consistently oriented smooth surface. Samples with zero or non-finite normals are ignored. */
double orientationConsistency(const std::vector<Eigen::Vector3d>& positions, const std::vector<Eigen::Vector3d>& normals,
                              int k = 10, int threads = 0);

}  // namespace pss
