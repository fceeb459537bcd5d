#pragma once
/** \file tile_ellipsoids.h
 *  \brief The covariance ellipsoids of one tile (tiling.h) whose interior results equal those
 *  of pss::CovarianceEllipsoidEstimation on the whole cloud bit for bit (issue 16).
 *
 *  What an ellipsoid depends on (covariance_ellipsoid_pipeline.cpp): the point and its
 *  neighbour set N_i in the order the whole cloud's estimation sums it: kNN(i) sorted by
 *  (squared distance rounded up to float, place in the whole cloud's Morton order), then, when
 *  symmetrised, the points j with i in kNN(j) that kNN(i) lacks, in Morton order. Nothing
 *  global but that order (the whole cloud's box) and, for the orientation, the input normal of
 *  the point. MST propagation of the normals is a walk over the whole cloud: not here.
 *
 *  Two passes:
 *  - knnRanksOfTile: per interior point, the distance d_k to its k-th neighbour and the whole
 *    cloud's rank of that neighbour (NeighborRank). Exact when every point within d_k is
 *    loaded: checked per point (needed_halo), like kthDistancesOfTile.
 *  - ellipsoidsOfTile on a tile cut with support halos (BucketOptions::support_halo, per-point
 *    radii = the d_k of pass 1, margin 0) and given the rank of every loaded point's k-th
 *    neighbour: then every point j whose kNN can hold an interior point (|p_j - p_i| <= d_k(j))
 *    is loaded, whatever its d_k, and i in kNN(j) is decided exactly from j's rank alone. kNN(i)
 *    is exact when the halo reaches d_k(i) past i: checked per point (needed_halo).
 *  A tile whose needed_halo exceeds its halo is not exact: cut it again, never use it. */
#include <pss/tiles/tiling.h>

#include <pss/common/point_types.h>
#include <pss/ellipsoids/covariance_ellipsoid.h>
#include <pss/ellipsoids/covariance_ellipsoid_options.h>

#include <cstdint>
#include <vector>

namespace pss {
namespace tiles {

/** \brief Where a neighbour j of a point i comes in the whole cloud's kNN order of i: the key
 *  of the squared distance (rounded up to float, as the neighbour search), then j's Morton key
 *  in the whole cloud's box and its input index (the whole cloud's working order). */
struct NeighborRank {
  std::uint64_t morton = 0;
  std::uint64_t index = 0;
  std::uint32_t key = 0;
  std::uint32_t pad = 0;
  bool operator<(const NeighborRank& o) const {
    return key != o.key ? key < o.key : morton != o.morton ? morton < o.morton : index < o.index;
  }
  bool operator<=(const NeighborRank& o) const { return !(o < *this); }
};
static_assert(sizeof(NeighborRank) == 24, "NeighborRank is stored in files");

/** \brief knnRanksOfTile's result. */
struct TileKnnRanks {
  std::vector<std::uint64_t> index;  ///< interior points (input order)
  std::vector<double> kth;           ///< distance to the farthest of its k nearest (as pss::setupSupports)
  std::vector<NeighborRank> last;    ///< rank of its k-th nearest: kNN(i) = { j : rank(i, j) <= last }
  double needed_halo = 0.0;          ///< the smallest halo with which every entry is exact
};

/** \brief Pass 1: d_k and the rank of the k-th neighbour of every interior point of a tile
 *  of halo \a halo (the points within the halo of its cell), exact when needed_halo <= halo.
 *  Ties of the tile's own search are resolved by a longer search, never reported.
 *  \throws InvalidInputError when k < 1, or when the tile holds the whole cloud and k or more
 *  of its points */
TileKnnRanks knnRanksOfTile(const std::vector<TilePoint>& points, const TileGrid& grid, int tile, double halo, int k,
                            const CloudSummary& summary, int threads = 0);

/** \brief How ellipsoidsOfTile estimates. */
struct TileEllipsoidSettings {
  int k = 16;                                  ///< neighbours (>= 3)
  CovarianceEllipsoidOptions options;          ///< the estimation's (orient is ignored: no propagation)
  /** Orient by the points' input normals (TilePoint::nx..nz), as the estimation does when
   *  every input point has a finite, non-zero normal; else the normal signs are left as
   *  estimated (the estimation with orient = false). */
  bool reference_normals = false;
};

/** \brief ellipsoidsOfTile's result: one entry per interior point, in input order. */
struct TileEllipsoids {
  std::vector<std::uint64_t> index;     ///< input index
  std::vector<PointEllipsoid> points;   ///< as CovarianceEllipsoidEstimation writes them (NaN: degenerate)
  std::vector<EllipsoidStatus> status;  ///< per point
  double needed_halo = 0.0;             ///< the smallest halo with which every result is exact
};

/** \brief Pass 2: the ellipsoids of the interior points of a tile cut with support halos of
 *  \a halo from the radii TilePoint::radius = d_k (pass 1), given \a ranks, the NeighborRank
 *  of the k-th neighbour of every point of \a points (pass 1, same order). Exact when
 *  needed_halo <= halo; when it is not, no estimate is made (the vectors hold the indices only).
 *  \throws InvalidInputError on a ranks size mismatch, bad options, or ranks that do not fit
 *  the points (not those of the whole cloud) */
TileEllipsoids ellipsoidsOfTile(const std::vector<TilePoint>& points, const std::vector<NeighborRank>& ranks,
                                const TileGrid& grid, int tile, double halo, const TileEllipsoidSettings& settings,
                                const CloudSummary& summary);

}  // namespace tiles
}  // namespace pss
