#pragma once
/** \file marching_cubes.h
 *  \brief Marching cubes on the point set surface over a sparse band of cells (math.md section 11).
 *
 *  The grid is examined only where the samples are: the cells holding a sample, dilated by
 *  `band` cells, found by sorting cell keys (no dense box). The signed-distance-like value
 *  g(x) = -f(x) is evaluated once per corner; a corner outside the domain, with a degenerate
 *  frame, or failing the off-center limit (eq. 8.10) is invalid and every cell touching it is
 *  skipped, so the mesh stays open where the samples end. A corner failing the limit is judged
 *  by its foot on its local plane, x + f(x) n(x): on the surface that is eq. 8.10 itself, while
 *  the raw ||c'(x)|| of a corner also grows with its distance from the surface and would cut
 *  holes into closed surfaces at cell sizes near h / 2. The surface of a cell is built face by face: each face
 *  cut by the surface gets one or two segments (a face with four crossings is resolved by the
 *  asymptotic decider on its own four values, so both cells sharing it agree); the segments
 *  close into loops around the cell. Every vertex lies on a grid edge (linear interpolation of
 *  g) and is shared by all cells around that edge, so the mesh is indexed and welded; every
 *  mesh edge lies in at most two triangles, and a closed surface inside the band gives a closed
 *  2-manifold. A loop whose fan triangulation would put a diagonal in a cell face (only after a
 *  four-crossing face) gets a centre vertex instead. Triangles are ordered counter-clockwise
 *  seen from outside (where g > iso), i.e. along the oriented normals.
 *
 *  Cost: one evaluation per corner of the band, O(N) in the cells near the samples, plus one
 *  gradient (or one projection) per vertex. */
#include <pss/surface/point_set_surface.h>
#include <pss/surface/projection.h>

#include <Eigen/Core>
#include <Eigen/StdVector>

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <vector>

namespace pss {

/** \brief Options of meshPointSetSurface. */
struct MarchingCubesOptions {
  double cell_size = 0.0;   ///< edge length of the cubic cells (> 0 required); math.md section 11 suggests h / 2
  double iso_level = 0.0;   ///< the mesh is g = -f = iso_level; negative values move it inwards (against the normals)
  int band = 1;             ///< cells within this many cells (plus ceil(|iso_level| / cell_size)) of an anchor's cell are examined, 0..8
  bool project_vertices = false;  ///< project every vertex onto f = 0 (section 3; needs iso_level 0)
  ProjectionOptions projection;   ///< operator and tolerance of that projection (curvature is never computed)
  int threads = 0;          ///< OpenMP threads, 0 = all; the mesh does not depend on it
  std::size_t max_cells = 200000000;  ///< refuse grids whose band has more cells than this (memory guard)
};

/** \brief An indexed triangle mesh with per-vertex unit normals (outward: along -grad f). */
struct IndexedMesh {
  std::vector<Eigen::Vector3d> vertices;
  std::vector<Eigen::Vector3d> normals;  ///< exact normals -grad f / |grad f| (frame normal n(x) where the gradient fails)
  std::vector<Eigen::Vector3i> triangles;  ///< counter-clockwise seen from outside
};

/** \brief What meshPointSetSurface examined. */
struct MarchingCubesStats {
  std::size_t cells = 0;            ///< cells in the band
  std::size_t corners = 0;          ///< corners evaluated
  std::size_t invalid_corners = 0;  ///< corners outside the domain or off center
  std::size_t skipped_cells = 0;    ///< cells with an invalid corner
  std::size_t centre_vertices = 0;  ///< loops triangulated around an added centre vertex
  std::size_t projection_failures = 0;  ///< vertices whose projection failed (left at the interpolated position)
};


/** \brief A part of a larger marching-cubes run (tiled meshing, pss::tiles): the lattice of the
 *  whole run (its anchors' box and count) and the cells of that lattice this part meshes.
 *  With it, meshPointSetSurface puts its grid at the whole run's origin, keeps the cells of
 *  its band whose centre \a owns accepts, and reports every vertex and triangle by its key in
 *  the whole run's lattice, so that parts which together own every cell merge into the whole
 *  run's mesh (same vertices, same triangles, same order: see MarchingCubesKeys). Every
 *  point where the surface is evaluated is passed to \a need with the distance its result
 *  may reach (0 for an evaluation, ProjectionResult::reach for a projection); the largest
 *  value it returns is stored in needed. */
struct MarchingCubesRegion {
  Eigen::Vector3d lo = Eigen::Vector3d::Zero();  ///< smallest finite anchor coordinates of the whole run
  Eigen::Vector3d hi = Eigen::Vector3d::Zero();  ///< largest finite anchor coordinates of the whole run
  std::size_t finite = 0;                         ///< finite anchors of the whole run (the max_cells check)
  std::function<bool(const Eigen::Vector3d& centre)> owns;  ///< the cells kept, by their centre (empty: all)
  /** A loose bound of owns, for speed: no cell whose centre has x or y outside
   *  [owned_lo, owned_hi] is owned (infinite: no bound). */
  Eigen::Vector2d owned_lo = Eigen::Vector2d::Constant(-HUGE_VAL);
  Eigen::Vector2d owned_hi = Eigen::Vector2d::Constant(HUGE_VAL);  ///< see owned_lo
  std::function<double(const Eigen::Vector3d& x, double reach)> need;  ///< called concurrently; may be empty
  double needed = 0.0;  ///< out: the largest value of need
};

/** \brief The keys of a part's mesh in the whole run's lattice (see MarchingCubesRegion).
 *  Vertex v lies on the grid edge from corner key[v] along axis sub[v] (sub < 3), or is the
 *  (sub - 3)-th centre vertex of cell key[v]. The whole run numbers the edge vertices by
 *  (key, sub), then the centre vertices by (cell key, sub); its triangles run by cell key,
 *  those of one cell in the order the part gives them. */
struct MarchingCubesKeys {
  std::vector<std::uint64_t> key;             ///< per vertex
  std::vector<std::uint32_t> sub;             ///< per vertex
  std::vector<std::uint64_t> triangle_cell;   ///< per triangle: the key of its cell
};

/** \brief The zero set (or the iso_level set) of g = -f as a welded triangle mesh.
 *  The surface must have a consistently signed f: NormalMethod::OrientedAverage, or
 *  InputNormals with oriented input normals.
 *  \param[in]  surface  the built surface
 *  \param[in]  anchors  points whose cells (dilated by band) are examined: usually the samples
 *  \param[in]  options  grid and output options
 *  \param[out] stats    when not null: counts of what was examined
 *  \throws InvalidInputError on a non-positive or non-finite cell size, negative band,
 *  projection with iso_level != 0, the covariance normal variant (unsigned f), no finite
 *  anchor, or a band beyond 2^20 cells per axis or max_cells */
IndexedMesh meshPointSetSurface(const PointSetSurface& surface, const std::vector<Eigen::Vector3d>& anchors,
                                const MarchingCubesOptions& options, MarchingCubesStats* stats = nullptr);

/** \brief meshPointSetSurface for a part of a larger run (tiled meshing): the cells of
 *  \a region only, keyed in \a keys. The surface must give the whole run's values at every
 *  point the part evaluates (region.need tells where). */
IndexedMesh meshPointSetSurfaceRegion(const PointSetSurface& surface, const std::vector<Eigen::Vector3d>& anchors,
                                      const MarchingCubesOptions& options, MarchingCubesRegion& region,
                                      MarchingCubesKeys& keys, MarchingCubesStats* stats = nullptr);

}  // namespace pss
