#pragma once
// Internal k-nearest-neighbour searches behind pss/common/neighbor_graph.h.
#include "pss/common/neighbor_graph.h"

#include <pss/common/large_buffer.h>

#include <Eigen/Core>

#include <vector>

namespace pss {
namespace detail {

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
 *  \throws InvalidInputError when k < 1 or k >= positions.size(). */
NeighborGraph kNearestNeighborGraphOnGrid(const LargeVector<Eigen::Vector3d>& positions, int k, int threads,
                                          const Eigen::Vector3d& lo, double fine_cell);

}  // namespace detail
}  // namespace pss
