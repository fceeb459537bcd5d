#pragma once
/** \file scale_selection_graph.h
 *  \brief The steps of pss::selectScales on a given K-nearest-neighbour graph, for callers
 *  that build the graph themselves (the tiles of issue 16, whose graph holds the whole cloud's
 *  lists for the points they need). selectScales is scaleNeighborCounts, the graph,
 *  scaleRadiiOnGraph and the median of the positive radii for the zero ones.
 *
 *  What a radius depends on (for halos): the point's K list (its estimates, d_Km, d_K); the
 *  estimates of the first Kn of that list (the averages); then kScaleRateLimitPasses Jacobi
 *  passes of the rate limit over the K lists (a pass that changes nothing ends them: the
 *  radii are then a fixed point, so further passes would give the same bits). Nothing global
 *  but K (from the number of points) and, for duplicated points only, the median. */
#include <pss/common/neighbor_graph.h>
#include <pss/surface/scale_selection.h>

#include <Eigen/Core>

#include <cstddef>
#include <string>
#include <vector>

namespace pss {

/** \brief The largest number of rate-limit passes of selectScales. */
constexpr int kScaleRateLimitPasses = 32;

/** \brief The neighbourhood sizes selectScales uses on \a n points. */
struct ScaleNeighborCounts {
  int K = 0;   ///< the curvature fit and the rate limit's graph
  int Kn = 0;  ///< the noise fit and the averages
  int Km = 0;  ///< the smallest support
};

/** \brief Validates \a options as selectScales does and returns the sizes for \a n points.
 *  \throws InvalidInputError (messages starting with \a caller) as selectScales */
ScaleNeighborCounts scaleNeighborCounts(const ScaleSelectionOptions& options, std::size_t n,
                                        const std::string& caller = "pss::selectScales");

/** \brief selectScales on \a graph (exactly counts.K entries a point, in the search's order)
 *  up to the median step: s.radii may hold zeros (duplicated points),
 *  s.median, min, max are not set. Parallel; the result does not depend on \a threads. */
void scaleRadiiOnGraph(const std::vector<Eigen::Vector3d>& positions, const NeighborGraph& graph,
                       const ScaleNeighborCounts& counts, const ScaleSelectionOptions& options, int threads,
                       ScaleSelection& s);

}  // namespace pss
