#pragma once
/** \file tile_scales.h
 *  \brief The support radii chosen from the data (pss::selectScales, math.md section 2b) of
 *  the interior points of one tile (tiling.h), equal to those of the whole cloud bit for bit
 *  (issue 16), up to the median that duplicated points get (a statistic of all tiles: the
 *  caller's, over every tile's radii).
 *
 *  What a radius h_i depends on (scale_selection_graph.h): the whole cloud's K list of i, in
 *  the search's order (squared distance rounded up to float, then Morton order in the whole
 *  cloud's box, then input index; K = min(neighbors, finite points - 1)); the estimates of the
 *  first Kn of that list, each from its own K list; then up to kScaleRateLimitPasses Jacobi
 *  passes of the rate limit over the K lists. The rate limit's reach is bounded by the
 *  radius itself, not by the passes: every radius is >= 0 and h_i <= max_scale d_K(i), so a
 *  point whose every chain of K-list edges to i is longer than max_scale d_K(i) / lipschitz
 *  cannot change h_i (its term through the chain is at least lipschitz x the chain's length),
 *  whatever its data, after any number of passes. So h_i depends on the lists of the points
 *  within max_scale d_K(i) / lipschitz of i and of their first Kn neighbours: a halo of
 *  about (max_scale + 2) d_K (4 d_64 with the defaults), not (passes + 2) d_K.
 *
 *  The tile's lists are the whole cloud's wherever the halo reaches d_K past the point (a
 *  longer search re-ranked in the whole cloud's order, a scan where a list is cut inside a
 *  tie). needed_halo is the largest such reach over those points of every interior point
 *  (found over the tile's own lists, which are the whole cloud's wherever the check passes):
 *  a tile whose needed_halo exceeds its halo is not exact, cut it again (no radius is
 *  computed then). The selection itself is pss::scaleRadiiOnGraph, the whole cloud's code. */
#include <pss/tiles/tiling.h>

#include <pss/surface/scale_selection.h>

#include <cstdint>
#include <vector>

namespace pss {
namespace tiles {

/** \brief scalesOfTile's result: one entry per interior point, in input order. */
struct TileScales {
  std::vector<std::uint64_t> index;  ///< input index
  /** h_i before the median step: the whole cloud's radius where positive and finite, else
   *  (duplicated points) the median of all positive finite radii of the cloud replaces it. */
  std::vector<double> radii;
  double needed_halo = 0.0;  ///< the smallest halo with which every radius is exact
};

/** \brief The radii chosen from the data of the interior points of a tile of halo \a halo
 *  (plain halos: the points within \a halo of its cell), with \a options as the whole run
 *  (its kernel set from the surface's). \a summary gives the whole cloud's box, first point
 *  (the origin of the coordinates the selection works in) and finite count (K).
 *  \throws InvalidInputError on bad options or fewer than kScaleSelectionMinPoints finite
 *  points (selectScales' checks), or a tile covering the whole box with too few points */
TileScales scalesOfTile(const std::vector<TilePoint>& points, const TileGrid& grid, int tile, double halo,
                        const ScaleSelectionOptions& options, const CloudSummary& summary, int threads = 0);

}  // namespace tiles
}  // namespace pss
