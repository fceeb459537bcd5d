#pragma once
// Internal k-nearest-neighbour searches of the ellipsoid estimation.
#include "pss/ellipsoids/covariance_ellipsoid.h"

#include <pss/common/large_buffer.h>

#include <Eigen/Core>

#include <vector>

namespace pss {

/** The spatial working order of the estimation and of the grid kNN: samples sorted by
 *  mortonKey(x, lo, fine) with lo the bounding-box corner and fine 2^-20 of its extent. */
struct MortonOrder {
  Eigen::Vector3d lo = Eigen::Vector3d::Zero();
  double fine = 1.0;
  LargeVector<int> order;                ///< working index -> input index
  LargeVector<Eigen::Vector3d> sorted;   ///< positions in working order
};
MortonOrder mortonOrder(const std::vector<Eigen::Vector3d>& positions);

/** The k nearest neighbours (self excluded) of the samples \a queries (null: all) by a
 *  nanoflann k-d tree, written to the rows of \a out (each row holds room for k). */
void kNearestNeighborsByTree(const LargeVector<Eigen::Vector3d>& positions, int k, int threads,
                             const std::vector<int>* queries, NeighborGraph& out);

/** The kNN graph of positions sorted by mortonKey(x, lo, fine_cell), over a uniform grid whose
 *  cells are Morton blocks of that order (so the points of a cell are contiguous and no index
 *  is built but the cell table). Exact: the k smallest (squared distance rounded up to float,
 *  index) pairs in lexicographic order, so equal distances go to the lower index, for any
 *  thread count. Queries of isolated cells (fewer than k + 1 points in the 27 blocks around)
 *  and queries whose neighbours lie beyond three rings of blocks are answered by a scan of all
 *  samples when they are few, else by the k-d tree. Lists sorted by distance.
 *  \\throws InvalidInputError when k < 1 or k >= positions.size(). */
/** The compact symmetrised graph of \a knn (SymmetricNeighborGraph): with symmetrize false
 *  only the flags. \a clean: the lists hold no self, repeat or out-of-range entry (ours), so
 *  those checks are skipped. Parallel; the same for any thread count. */
SymmetricNeighborGraph symmetricGraph(NeighborGraph knn, bool symmetrize, bool clean, int threads);

NeighborGraph kNearestNeighborGraphOnGrid(const LargeVector<Eigen::Vector3d>& positions, int k, int threads,
                                          const Eigen::Vector3d& lo, double fine_cell);

}  // namespace pss
