#pragma once
/** \file normal_orientation.h
 *  \brief Consistent orientation of unoriented normals over a neighbour graph (Hoppe et al.
 *  1992; math.md section 2, "Orientation issues"): a minimum spanning tree of edge cost
 *  1 - |n_i . n_j| passes the sign along nearly parallel normals first, so that sharp bends
 *  are crossed last; one seed per connected component fixes the global sign.
 *
 *  The tree is built in parallel and independently of the thread count: Prim's algorithm
 *  within fixed blocks of 16384 consecutive samples (over a bucket queue with costs quantised
 *  to 1024 levels of the angle, so each tree is minimal up to one level; or, with
 *  NormalOrientationOptions::exact_costs, over a heap of the exact costs), then the blocks'
 *  trees joined by Kruskal over the edges between blocks (cheapest first, signs by union-find
 *  with parity). The samples should be in a spatial order (e.g. pss::MortonOrder) so that the
 *  blocks are compact; any order gives a consistent result. On Eigen data only. */
#include <pss/common/large_buffer.h>
#include <pss/common/neighbor_graph.h>

#include <Eigen/Core>

#include <cstddef>
#include <vector>

namespace pss {

/** \brief How the sign of each connected component is fixed. */
enum class OrientationSeed {
  FarthestFromCentroid,  ///< the sample farthest from the component's centroid points away from it (outward on closed surfaces); near-tangent cases fall back to MaxZ
  MaxZ,                  ///< the sample of largest z gets n_z >= 0 (Hoppe's choice)
  Viewpoint              ///< the sample nearest to the viewpoint points towards it (scans)
};

/** \brief Options of propagateNormalOrientation. */
struct NormalOrientationOptions {
  OrientationSeed seed = OrientationSeed::MaxZ;         ///< sign of each component
  Eigen::Vector3d viewpoint = Eigen::Vector3d::Zero();  ///< used by OrientationSeed::Viewpoint
  /** false: costs quantised to 1024 levels of the angle, Prim over a bucket queue and the
   *  blocks' trees kept as they are (fast; the ellipsoid estimation). true: 1 - |n_i . n_j| in
   *  double, Prim over a binary heap, and the blocks' tree edges join the Kruskal order, so the
   *  forest is the exact minimum spanning forest (orientNormals of the surface module). */
  bool exact_costs = false;
  int threads = 0;  ///< OpenMP threads, 0 = all; the result does not depend on it
};

/** \brief What propagateNormalOrientation did. */
struct NormalOrientationResult {
  std::vector<char> flipped;   ///< per sample: 1 where the sign was changed
  std::size_t components = 0;  ///< connected components of the usable samples (each seeded on its own)
};

/** \brief Orients \a normals in place over \a graph (symmetrised compact form; working indices).
 *  \param[in,out] normals   unit normals; only signs change (unusable samples are left alone)
 *  \param[in]     usable    per sample: non-zero = takes part (edges to others are ignored)
 *  \param[in]     positions sample positions, ideally in a spatial order (see the file comment)
 *  Cost O(E log E) for the edges between blocks, O(E) for the rest. */
NormalOrientationResult propagateNormalOrientation(LargeVector<Eigen::Vector3d>& normals, const LargeVector<char>& usable,
                                                   const LargeVector<Eigen::Vector3d>& positions,
                                                   const SymmetricNeighborGraph& graph,
                                                   const NormalOrientationOptions& options = NormalOrientationOptions());

/** \brief The same over neighbour lists in CSR form (each edge listed from either end or both;
 *  out-of-range entries are ignored). */
NormalOrientationResult propagateNormalOrientation(LargeVector<Eigen::Vector3d>& normals, const LargeVector<char>& usable,
                                                   const LargeVector<Eigen::Vector3d>& positions,
                                                   const NeighborGraph& graph,
                                                   const NormalOrientationOptions& options = NormalOrientationOptions());

}  // namespace pss
