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

#include <cstddef>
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

}  // namespace pss
