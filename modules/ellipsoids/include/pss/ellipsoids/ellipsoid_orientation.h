#pragma once
/** \file ellipsoid_orientation.h
 *  \brief Orientation of estimated ellipsoids: by reference normals, or by the propagation of
 *  pss/common/normal_orientation.h (Hoppe et al. 1992; math.md section 2). A flip negates n and
 *  t2 (Ellipsoid::flip), so that the frame stays right-handed. */
#include <pss/common/neighbor_graph.h>
#include <pss/ellipsoids/covariance_ellipsoid.h>

#include <Eigen/Core>
#include <Eigen/StdVector>

#include <vector>

namespace pss {

/** \brief Flips n (and t2, keeping the frame right-handed) of every estimate so that it
 *  agrees with the reference normal of the same sample (skipped where a reference is zero). */
void orientEllipsoidNormals(std::vector<EllipsoidEstimate>& estimates, const std::vector<Eigen::Vector3d>& reference);

/** \brief Consistent orientation without reference normals (Hoppe et al. 1992): the
 *  propagateNormalOrientation of pss/common/normal_orientation.h over \a graph (a minimum
 *  spanning tree of edge cost 1 - |n_i . n_j|, costs quantised to 1024 levels of the angle;
 *  Prim within blocks of 16384 samples, the blocks joined by Kruskal), and per connected
 *  component the sample with the largest z gets n_z >= 0 (OrientationSeed::MaxZ). Degenerate
 *  samples are skipped. Deterministic for any thread count; for up to 16384 samples a single
 *  serial walk. Cost O(E) (plus the sort of the edges between blocks). */
void propagateEllipsoidOrientation(std::vector<EllipsoidEstimate>& estimates, const std::vector<Eigen::Vector3d>& positions,
                                   const NeighborGraph& graph);

}  // namespace pss
