#pragma once
/** \file tile_mesh.h
 *  \brief Tiled marching cubes (issue 16): each tile meshes the cells it owns of the whole
 *  cloud's cell grid (pss::meshPointSetSurfaceRegion), and the tiles' meshes, welded by their
 *  grid-edge keys, are the whole cloud's mesh (pss::meshPointSetSurface): the same vertices
 *  bit for bit, the same triangles, in the same order.
 *  - The grid: origin at the whole cloud's smallest coordinates (CloudSummary::lo), the same
 *    cell size and band as the whole run. A cell belongs to the tile whose column holds its
 *    centre (TileGrid::tileOf).
 *  - The halo (tile_processing.h, support halos): a tile of halo h is exact when every sample
 *    within (band + 1) cells of its column is loaded (the band of its cells), and every point
 *    where it evaluates the surface (the corners of its cells, their feet on the local plane,
 *    the vertices, their projections' reach) lies within h of its column. meshTile reports the
 *    smallest such h (needed_halo); a tile whose needed_halo exceeds its halo must be cut
 *    again, its mesh never used.
 *  - The order of the whole mesh (mergeTileMeshes): vertices on grid edges by (lower corner's
 *    Morton key, axis), then the centre vertices by (cell key, rank in the cell); triangles by
 *    cell key, those of one cell in marching-cubes order. That is pss::meshPointSetSurface's
 *    own numbering, so the merged mesh equals it index for index. */
#include <pss/tiles/tile_processing.h>
#include <pss/tiles/tiling.h>

#include <pss/surface/marching_cubes.h>

#include <cstdint>
#include <vector>

namespace pss {
namespace tiles {

/** \brief How meshTile builds the surface and meshes. */
struct TileMeshSettings {
  /** The surface options, with frame enabled and set from the whole cloud (see
   *  TileProjectionSettings); bias_correction only with sample normals. */
  SurfaceOptions surface;
  /** The whole run's marching-cubes options: its cell size (> 0) and its band (as
   *  PSSReconstruction widens it), project_vertices as that run has it. */
  MarchingCubesOptions mesh;
  double radius = 0.0;   ///< > 0: one global radius; else TilePoint::radius per sample
  bool normals = false;  ///< the samples carry the points' normals (CloudSummary::all_normals)
};

/** \brief One tile's part of the mesh: its vertices and triangles with their keys in the whole
 *  grid (pss::MarchingCubesKeys). Seam vertices are in both tiles' parts. */
struct TileMesh {
  IndexedMesh mesh;         ///< the part (triangles index its vertices)
  MarchingCubesKeys keys;   ///< per vertex and per triangle
  MarchingCubesStats stats; ///< of the tile's cells
  double needed_halo = 0.0; ///< the smallest halo with which the part is exact
};

/** \brief Meshes the cells owned by tile \a tile of a tile cut with support halos of \a halo
 *  (exact when needed_halo <= halo). \a summary gives the whole cloud's box and finite count.
 *  \throws InvalidInputError from the surface or marching cubes (the whole run's checks:
 *  extent and max_cells from the whole cloud's box and count) */
TileMesh meshTile(const std::vector<TilePoint>& points, const TileGrid& grid, int tile, double halo,
                  const TileMeshSettings& settings, const CloudSummary& summary);

/** \brief A part as the merge reads it (vertices and normals as the output stores them). */
struct TileMeshPart {
  std::vector<std::uint64_t> key;            ///< per vertex
  std::vector<std::uint32_t> sub;            ///< per vertex
  std::vector<float> xyz;                    ///< per vertex: x y z normal_x normal_y normal_z
  std::vector<std::int32_t> triangles;       ///< three part vertex indices per triangle
  std::vector<std::uint64_t> triangle_cell;  ///< per triangle
};

/** \brief The part of \a t in float (the output's precision). */
TileMeshPart partOf(const TileMesh& t);

/** \brief The welded mesh of all parts, in the whole run's order: \a xyz six floats per vertex,
 *  \a triangles three indices per triangle. A vertex in several parts must be bit-equal in
 *  all, a cell's triangles must come from one part.
 *  \throws InvalidInputError when they are not (the tiles were not exact) */
void mergeTileMeshes(const std::vector<TileMeshPart>& parts, std::vector<float>& xyz,
                     std::vector<std::int32_t>& triangles);

}  // namespace tiles
}  // namespace pss
