#pragma once
/** \file neighborhood.h
 *  \brief Neighbourhood gathering over any pcl::search::Search (kNN lists, k-th neighbour
 *  distances, radius neighbours, spacing): what setSearchMethod and the per-point radii need.
 *  The kNN graph on plain data, and its symmetrisation, are in pss/common/neighbor_graph.h. */
#include <pcl/point_cloud.h>
#include <pcl/search/search.h>

#include <vector>

namespace pss {

/** \brief Distance from every point to its k-th nearest neighbour (the point itself not
 *  counted). Runs in parallel over the points; the result does not depend on the thread count.
 *  \param[in] cloud   the points (all finite)
 *  \param[in] k       neighbour rank, k >= 1 and k < cloud.size()
 *  \param[in] search  search method; a KdTree is built when null
 *  \param[in] threads OpenMP threads, 0 = all
 *  \throws InvalidInputError on an empty cloud or a bad k */
template <typename PointT>
std::vector<double> kthNeighborDistances(const pcl::PointCloud<PointT>& cloud, int k,
                                         typename pcl::search::Search<PointT>::Ptr search = nullptr,
                                         int threads = 0);

/** \brief k nearest neighbours of every point (self excluded), one list per point, in the
 *  order of \a search (nearest first). The kNN graph on plain data is kNearestNeighborGraph
 *  (pss/common/neighbor_graph.h); this one serves search methods set by the caller and the PCA
 *  normals of pss::estimateNormals, whose sums follow this order (equal distances are ordered
 *  as the search orders them).
 *  \throws InvalidInputError on an empty cloud or a bad k */
template <typename PointT>
std::vector<std::vector<int>> kNearestNeighbors(const pcl::PointCloud<PointT>& cloud, int k,
                                                typename pcl::search::Search<PointT>::Ptr search = nullptr,
                                                int threads = 0);

/** \brief Neighbours within \a radius of every point (self excluded), sorted by index. */
template <typename PointT>
std::vector<std::vector<int>> radiusNeighbors(const pcl::PointCloud<PointT>& cloud, double radius,
                                              typename pcl::search::Search<PointT>::Ptr search = nullptr,
                                              int threads = 0);

/** \brief Median distance to the nearest neighbour over a deterministic subsample of at
 *  most \a max_samples points: a robust sample spacing for default radii. */
template <typename PointT>
double medianSpacing(const pcl::PointCloud<PointT>& cloud, int max_samples = 2000,
                     typename pcl::search::Search<PointT>::Ptr search = nullptr);

}  // namespace pss
