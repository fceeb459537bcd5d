#pragma once
// Exact distances of points to a triangle mesh (suite fidelity): the closest point on every
// candidate triangle by the Voronoi-region test of the triangle (vertices, edges, face),
// candidates from a uniform grid of the triangles' bounding boxes searched in expanding rings
// until no unvisited cell can hold a closer triangle.
#include <Eigen/Core>

#include <cstddef>
#include <vector>

namespace pss {
namespace bench {

/** The point of triangle (a, b, c) closest to p (exact; degenerate triangles are handled as their
 *  longest edge or a point). */
Eigen::Vector3d closestPointOnTriangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                       const Eigen::Vector3d& c);

class MeshDistance {
public:
  /** Indexes the triangles \a f of vertices \a v (copied). Triangles with an index out of range or
   *  a non-finite vertex are left out. */
  MeshDistance(const std::vector<Eigen::Vector3d>& v, const std::vector<Eigen::Vector3i>& f);

  /** Unsigned distance of \a p to the mesh (+inf for an empty mesh, NaN for a non-finite p);
   *  \a triangle (optional) gets the index of the closest triangle in f, -1 if none. */
  double distance(const Eigen::Vector3d& p, int* triangle = nullptr) const;

  /** distance() of every point, on \a threads OpenMP threads. */
  std::vector<double> distances(const std::vector<Eigen::Vector3d>& points, int threads) const;

  std::size_t triangles() const { return tri_.size(); }
  /** Cells of the grid along x, y, z and its cell edge. */
  Eigen::Vector3i gridSize() const { return dims_; }
  double cellSize() const { return h_; }

private:
  struct Tri {
    Eigen::Vector3d a, b, c, lo, hi;
    int id;
  };
  std::vector<Tri> tri_;
  Eigen::Vector3d origin_ = Eigen::Vector3d::Zero();
  Eigen::Vector3i dims_ = Eigen::Vector3i::Ones();
  double h_ = 1.0;
  std::vector<std::size_t> start_;  // CSR: triangles of cell i are items_[start_[i] .. start_[i + 1])
  std::vector<int> items_;
};

/** Mean, 99th percentile and maximum of distances, over the finite ones; failed = the fraction
 *  that is not finite. */
struct DistanceStats {
  double mean = 0.0, p99 = 0.0, max = 0.0, failed = 0.0;
  std::size_t count = 0;  ///< finite values
};
DistanceStats distanceStats(const std::vector<double>& d);

}  // namespace bench
}  // namespace pss
