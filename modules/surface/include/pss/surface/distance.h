#pragma once
/** \file distance.h
 *  \brief "How far did it move?": the distance of every point of a compared cloud to a
 *  reference, which is a cloud (nearest point), a triangle mesh (nearest triangle, exact
 *  point-triangle distance) or a point set surface (projection distance); and the statistics
 *  of a list of distances.
 *
 *  Math layer: Eigen data in, one double per compared point out, in the order of the compared
 *  points; NaN where a point gets no distance (non-finite coordinates, a failed projection).
 *  Cloud and mesh queries descend a pss::BoundingVolumeHierarchy over the reference points
 *  (or the triangles' bounding boxes), nearer child first, skipping every box no nearer than
 *  the best found: the distances are exact (the minimum over all points or triangles, bit for
 *  bit) and the cost stays logarithmic for any spread, stray far points included.
 *  Every function runs in parallel over the compared points (OpenMP); each point is computed
 *  on its own, so the result does not depend on the thread count.
 *
 *  \code
 *  const std::vector<double> d = pss::distance::cloudToMesh(vertices, triangles, moved);
 *  const pss::distance::DistanceStatistics s = pss::distance::summarize(d);
 *  \endcode */
#include <pss/surface/point_set_surface.h>
#include <pss/surface/projection.h>

#include <pcl/PolygonMesh.h>
#include <pcl/point_cloud.h>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <atomic>
#include <cstddef>
#include <vector>

namespace pss {
namespace distance {

/** \brief Options shared by the distance queries. */
struct DistanceOptions {
  int threads = 0;  ///< OpenMP threads, 0 = all (omp_get_max_threads(), which honours OMP_NUM_THREADS)
  /** When not null: incremented by the number of compared points done, as they finish (for a
   *  progress display; read it from another thread). */
  std::atomic<std::size_t>* progress = nullptr;
};

/** \brief The closest point of a triangle to a query. */
struct TriangleClosestPoint {
  Eigen::Vector3d point = Eigen::Vector3d::Zero();  ///< closest point on the (closed) triangle
  double squared_distance = 0.0;                    ///< |query - point|^2
};

/** \brief Exact closest point of the triangle (a, b, c) to \a p.
 *
 *  The foot point of \a p on the triangle's plane when its barycentric coordinates are all
 *  non-negative, else the nearest of the closest points on the three edges (the triangle is
 *  convex, so the nearest point of the plane outside it is on its boundary). Degenerate
 *  triangles (collinear or coincident corners) are handled as their edges. O(1). */
TriangleClosestPoint closestPointOnTriangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                            const Eigen::Vector3d& b, const Eigen::Vector3d& c);

/** \brief Distance from \a p to the triangle (a, b, c): sqrt of closestPointOnTriangle's. */
double pointTriangleDistance(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                             const Eigen::Vector3d& c);

/** \brief Distance from each compared point to the nearest reference point.
 *  Reference points with non-finite coordinates are ignored; a non-finite compared point
 *  gets NaN. Cost: O(n log n) to build the hierarchy, then about O(log n) per query.
 *  \throws InvalidInputError when \a reference has no finite point */
std::vector<double> cloudToCloud(const Eigen::Ref<const Eigen::Matrix3Xd>& reference,
                                 const Eigen::Ref<const Eigen::Matrix3Xd>& compared,
                                 const DistanceOptions& options = DistanceOptions());

/** \brief Distance from each compared point to the nearest triangle of the mesh
 *  (\a vertices, \a triangles: three vertex indices per column), exact point-triangle
 *  distance (closestPointOnTriangle). Triangles with a non-finite corner are ignored; a
 *  non-finite compared point gets NaN.
 *  \throws InvalidInputError when there is no triangle with finite corners or an index is out
 *  of range (naming the triangle and the index) */
std::vector<double> cloudToMesh(const Eigen::Ref<const Eigen::Matrix3Xd>& vertices,
                                const Eigen::Ref<const Eigen::Matrix3Xi>& triangles,
                                const Eigen::Ref<const Eigen::Matrix3Xd>& compared,
                                const DistanceOptions& options = DistanceOptions());

/** \brief The triangles of \a mesh (polygons with more corners as fans from their first
 *  corner; fewer than three corners are skipped) and its vertex positions, for cloudToMesh.
 *  \throws InvalidInputError when the mesh's cloud has no x y z or a polygon index is out of range */
void meshTriangles(const pcl::PolygonMesh& mesh, Eigen::Matrix3Xd& vertices, Eigen::Matrix3Xi& triangles);

/** \brief cloudToMesh on a pcl::PolygonMesh (meshTriangles). */
std::vector<double> cloudToMesh(const pcl::PolygonMesh& mesh, const Eigen::Ref<const Eigen::Matrix3Xd>& compared,
                                const DistanceOptions& options = DistanceOptions());

/** \brief The x y z of \a cloud as a 3 x n matrix (NaN kept), the input of the queries. */
template <typename PointT>
Eigen::Matrix3Xd positionsOf(const pcl::PointCloud<PointT>& cloud) {
  Eigen::Matrix3Xd m(3, cloud.size());
  for (std::size_t i = 0; i < cloud.size(); ++i)
    m.col(static_cast<Eigen::Index>(i)) = Eigen::Vector3d(cloud[i].x, cloud[i].y, cloud[i].z);
  return m;
}

/** \brief Distance from each compared point to its projection onto \a surface
 *  (PointSetSurface::project with \a projection): |x - P(x)|, the distance to the surface
 *  along the operator's path (the orthogonal foot point for the orthogonal operators). NaN
 *  where the projection fails (out of the surface's domain, no convergence); the statuses go
 *  to \a status when not null. Points are projected in fixed blocks, each with a fresh
 *  workspace, so the result does not depend on the thread count. */
std::vector<double> cloudToSurface(const PointSetSurface& surface, const Eigen::Ref<const Eigen::Matrix3Xd>& compared,
                                   const ProjectionOptions& projection = ProjectionOptions(),
                                   const DistanceOptions& options = DistanceOptions(),
                                   std::vector<PointStatus>* status = nullptr);

/** \brief Summary of a list of distances; NaN entries are counted, not used. */
struct DistanceStatistics {
  std::size_t count = 0;    ///< entries in the list
  std::size_t invalid = 0;  ///< NaN (or otherwise non-finite) entries
  double mean = 0.0;        ///< mean of the finite entries (0 when there are none)
  double rms = 0.0;         ///< root mean square of the finite entries
  double min = 0.0;         ///< smallest finite entry
  double max = 0.0;         ///< largest finite entry
  double p50 = 0.0;         ///< percentiles of the finite entries, linear between order statistics
  double p90 = 0.0;
  double p95 = 0.0;
  double p99 = 0.0;
  std::size_t valid() const { return count - invalid; }
};

/** \brief Percentile \a q in [0, 100] of \a sorted (ascending, finite): linear interpolation
 *  between the order statistics at rank q / 100 x (n - 1). 0 for an empty list. */
double percentileOfSorted(const std::vector<double>& sorted, double q);

/** \brief Mean, RMS, extremes and percentiles of \a distances (summed in order, so the result
 *  is the same on every run). O(n log n). */
DistanceStatistics summarize(const std::vector<double>& distances);

/** \brief Counts of values in equal bins over [lo, hi] (see histogram()). */
struct Histogram {
  double lo = 0.0;                  ///< low end of the first bin
  double hi = 1.0;                  ///< high end of the last bin
  std::vector<std::size_t> counts;  ///< one per bin
  std::size_t below = 0;            ///< finite values < lo
  std::size_t above = 0;            ///< finite values > hi
};
/** \brief Counts of \a values in \a bins equal bins over [lo, hi]; a value equal to hi goes to
 *  the last bin. Non-finite values are skipped; values outside [lo, hi] are counted in
 *  \a below and \a above.
 *  \throws InvalidInputError unless bins >= 1 and lo < hi (finite) */
Histogram histogram(const std::vector<double>& values, double lo, double hi, int bins);

}  // namespace distance
}  // namespace pss
