#pragma once
/** \file neighbor_graph.h
 *  \brief The exact k-nearest-neighbour graph of a point set, its symmetrisation
 *  N_i = kNN(i) u { j : i in kNN(j) } (seed 8.3.1, math.md section 7), and the Morton order in
 *  which both are built. On Eigen data only; the k-d tree behind the search (nanoflann) is a
 *  private detail of the common module.
 *
 *  \code
 *  const pss::MortonOrder mo = pss::mortonOrder(positions);             // spatial working order
 *  pss::NeighborGraph knn = pss::kNearestNeighborGraph(mo, 16);         // in working indices
 *  const pss::SymmetricNeighborGraph g = pss::symmetricNeighborGraph(std::move(knn));
 *  g.forEach(w, [&](int j) { ... });                                    // every j in N_w
 *  \endcode */
#include <pss/common/large_buffer.h>

#include <Eigen/Core>
#include <Eigen/StdVector>

#include <cstddef>
#include <vector>

namespace pss {

/** \brief Neighbour lists in compressed form: the neighbours of sample i are
 *  indices[offsets[i] .. offsets[i + 1]). */
struct NeighborGraph {
  LargeVector<int> offsets{0};  ///< CSR offsets, size() + 1 entries, offsets[0] = 0
  LargeVector<int> indices;     ///< the lists one after the other
  std::size_t size() const { return offsets.size() - 1; }
  const int* begin(std::size_t i) const { return indices.data() + offsets[i]; }
  const int* end(std::size_t i) const { return indices.data() + offsets[i + 1]; }
  std::size_t degree(std::size_t i) const { return static_cast<std::size_t>(offsets[i + 1] - offsets[i]); }
  /** \brief The lists as one vector each. */
  std::vector<std::vector<int>> toLists() const;
  /** \brief The compressed form of \a lists (kept as they are). */
  static NeighborGraph fromLists(const std::vector<std::vector<int>>& lists);
  /** \brief The compressed form of rows of fixed room: row i is rows[i * width .. i * width +
   *  counts[i]) (for searches that may return fewer than the neighbours asked for). */
  static NeighborGraph fromRows(const LargeVector<int>& rows, int width, const std::vector<int>& counts);
};

/** \brief The symmetrised neighbour graph N_i = kNN(i) u { j : i in kNN(j) } in compact form:
 *  the kNN lists as they are, a flag per entry (self, repeats and out-of-range entries are
 *  dropped), and, per sample, the reverse edges that its own kNN list lacks. About a third of
 *  the memory of the materialised union, and nothing to merge: N_i is the kept entries of
 *  kNN(i) followed by extra(i). Indices are those of a working order (e.g. a MortonOrder);
 *  \a order maps them back to the caller's (empty = the same). */
struct SymmetricNeighborGraph {
  NeighborGraph knn;                     ///< the kNN lists, working indices
  LargeVector<unsigned char> keep;       ///< per entry of knn.indices: non-zero = part of N_i
  LargeVector<int> extra_offsets{0};     ///< CSR offsets of the extra reverse edges
  LargeVector<int> extra;                ///< extra(i) ascending
  LargeVector<int> order;                ///< working index -> caller index (empty: identity)

  std::size_t size() const { return knn.size(); }
  /** \brief Calls f(j) for every j in N_i (working indices): kNN order first, then extra(i). */
  template <class F>
  void forEach(std::size_t i, F&& f) const {
    const int o = knn.offsets[i], e = knn.offsets[i + 1];
    for (int a = o; a < e; ++a)
      if (keep[a]) f(knn.indices[a]);
    if (!extra.empty())
      for (int a = extra_offsets[i]; a < extra_offsets[i + 1]; ++a) f(extra[a]);
  }
  /** \brief The neighbour lists in the caller's indices, each sorted ascending. */
  std::vector<std::vector<int>> toLists() const;
};

/** \brief A spatial working order: samples sorted by mortonKey(x, lo, fine) (pss/common/morton.h)
 *  with lo the bounding-box corner and fine 2^-20 of its largest extent, ties by index.
 *  Applying it again to \a sorted gives the identity. */
struct MortonOrder {
  Eigen::Vector3d lo = Eigen::Vector3d::Zero();  ///< corner of the bounding box
  double fine = 1.0;                             ///< edge of the finest Morton cell
  LargeVector<int> order;                        ///< working index -> input index
  LargeVector<Eigen::Vector3d> sorted;           ///< positions in working order
};

/** \brief The Morton order of \a positions (empty input: empty order). Cost O(n log n). */
MortonOrder mortonOrder(const std::vector<Eigen::Vector3d>& positions);

/** \brief k nearest neighbours (self excluded) of every position: a uniform grid of Morton
 *  blocks with the cell edge near the typical k-th neighbour distance (exact; isolated queries,
 *  and those whose neighbours lie beyond three rings of cells, are answered by a scan of all
 *  samples when few, else by a k-d tree). The neighbours are the k smallest (squared distance
 *  rounded up to float, index in Morton order), so equal distances are broken the same way for
 *  any thread count. Every list holds exactly k entries, sorted by distance; indices are the
 *  caller's.
 *  \throws InvalidInputError when k < 1 or k >= positions.size(). */
NeighborGraph kNearestNeighborGraph(const std::vector<Eigen::Vector3d>& positions, int k, int threads = 0);

/** \brief The same graph in the working indices of \a order (no mapping back): the lists of
 *  order.sorted, equal distances to the lower working index.
 *  \throws InvalidInputError when k < 1 or k >= order.sorted.size(). */
NeighborGraph kNearestNeighborGraph(const MortonOrder& order, int k, int threads = 0);

/** \brief N_i = kNN(i) union { j : i in kNN(j) }, each list sorted ascending, materialised
 *  (through a CSR reverse index, in parallel); out-of-range entries are dropped. */
NeighborGraph symmetrizeNeighborGraph(const NeighborGraph& knn, int threads = 0);

/** \brief The compact symmetrised graph of \a knn (SymmetricNeighborGraph); with \a symmetrize
 *  false only the flags (N_i = kNN(i)). \a clean: the lists hold no self, repeat or
 *  out-of-range entry (those of kNearestNeighborGraph), so those checks are skipped. Parallel;
 *  the same for any thread count. The returned order is empty (working = caller indices). */
SymmetricNeighborGraph symmetricNeighborGraph(NeighborGraph knn, bool symmetrize = true, bool clean = false,
                                              int threads = 0);

}  // namespace pss
