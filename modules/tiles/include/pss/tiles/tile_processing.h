#pragma once
/** \file tile_processing.h
 *  \brief The work on one tile (tiling.h) whose interior results equal those of the whole
 *  cloud bit for bit, and the halo each needs (math.md section 1, issue 16):
 *  - kthDistancesOfTile: the distance of every interior point to its k-th neighbour (per-point
 *    radii, eq. 8.5). Exact when every point within that distance is loaded: the halo must
 *    reach d_k past the interior point, checked per point (needed_halo).
 *  - projectTile: the projection of every interior point onto the surface of the whole cloud,
 *    built from the tile's points in the whole cloud's frame (pss::SurfaceFrame). A result
 *    depends on the samples whose support (radius + PointSetSurface::neighborhoodMargin())
 *    contains a point where the surface was evaluated (the neighbourhood's filter); those
 *    points lie within ProjectionResult::reach of the start (the drift of the projection, with
 *    the curvature's difference steps). A tile cut with support halos (BucketOptions::
 *    support_halo) of halo h holds every sample whose support reaches within h of its cell, so
 *    it is exact for every interior point of reach <= h, checked per point (needed_halo).
 *  A tile whose needed_halo exceeds the halo it was built with is not exact: build it again
 *  with that halo (pss_tiles does), never use its results. */
#include <pss/tiles/tiling.h>

#include <pss/surface/point_set_surface.h>
#include <pss/surface/projection.h>

#include <pcl/point_types.h>

#include <cstdint>
#include <vector>

namespace pss {
namespace tiles {

/** \brief Relative safety added to every distance a halo check compares (rounding of the
 *  reach and of the coordinates), so that a check never passes by a rounding error. */
constexpr double kHaloSafety = 1e-6;

/** \brief kthDistancesOfTile's result. */
struct TileKnn {
  std::vector<std::uint64_t> index;  ///< interior points (input order)
  std::vector<double> kth;           ///< their distance to the k-th neighbour among all samples
  double needed_halo = 0.0;          ///< the smallest halo with which every distance is exact
  /** Interior points whose k-th neighbour is not unique among samples of (nearly) the same
   *  distance: the whole cloud's neighbour search breaks such ties by its own spatial order,
   *  which a tile cannot reproduce. Not exact when non-zero (reported, never used). */
  std::size_t ambiguous = 0;
};

/** \brief The k-th neighbour distance of every interior point of a tile of halo \a halo: the
 *  value pss::setupSupports derives per-point radii from (eq. 8.5), for the whole cloud, as
 *  long as needed_halo <= halo and ambiguous == 0. \a summary gives the whole cloud's box: a
 *  tile whose halo covers it holds every point and is always exact.
 *  \throws InvalidInputError when k < 1 */
TileKnn kthDistancesOfTile(const std::vector<TilePoint>& points, const TileGrid& grid, int tile, double halo, int k,
                           const CloudSummary& summary, int threads = 0);

/** \brief kthDistancesOfTile with the distances taken in coordinates relative to \a origin
 *  (p - origin in double, as pss::SupportSetup::relative_coordinates and
 *  pss::medianSampleSpacing search: PSSReconstruction's radii and cell size). With \a last,
 *  the distance to the k-th neighbour in the search's order (pss::medianSampleSpacing's d_8)
 *  instead of the largest of the k distances (pss::setupSupports' d_k). */
TileKnn kthDistancesOfTile(const std::vector<TilePoint>& points, const TileGrid& grid, int tile, double halo, int k,
                           const CloudSummary& summary, const Eigen::Vector3d& origin, bool last, int threads = 0);

/** \brief How projectTile builds the surface and projects. */
struct TileProjectionSettings {
  /** The surface options, with frame enabled and set from the whole cloud (its box, its
   *  radii); bias_correction only with sample normals (see pss::SurfaceFrame). */
  SurfaceOptions surface;
  ProjectionOptions projection;  ///< the projection
  double radius = 0.0;           ///< > 0: one global radius; else TilePoint::radius per sample
  bool normals = false;          ///< the samples carry the points' normals (CloudSummary::all_normals)
};

/** \brief projectTile's result: one entry per interior point, in input order. */
struct TileProjection {
  std::vector<std::uint64_t> index;              ///< input index
  std::vector<pcl::PointNormal> points;          ///< as pss::PSSProjection writes them
  std::vector<pcl::PrincipalCurvatures> curvatures;  ///< as pss::PSSProjection writes them
  std::vector<PointStatus> status;               ///< per point
  std::vector<int> iterations;                   ///< per point
  std::vector<unsigned char> fallback;           ///< finished by the simple operator (and ok)
  double needed_halo = 0.0;                      ///< the smallest halo with which every result is exact
};

/** \brief Projects the interior points of a tile cut with support halos of \a halo onto the
 *  surface of the whole cloud (exact when needed_halo <= halo). \a summary gives the whole cloud's box.
 *  \throws InvalidInputError from the surface (a sample outside the frame, say) */
TileProjection projectTile(const std::vector<TilePoint>& points, const TileGrid& grid, int tile, double halo,
                           const TileProjectionSettings& settings, const CloudSummary& summary);

}  // namespace tiles
}  // namespace pss
