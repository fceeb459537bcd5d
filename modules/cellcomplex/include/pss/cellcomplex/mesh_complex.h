#pragma once
/** \file mesh_complex.h
 *  \brief A cell complex from a triangle mesh with sharp edges (seed Fig. 9.9, math.md
 *  section 10 "Mesh with tagged sharp edges -> complex").
 *
 *  Steps (all [recon]):
 *  1. sharp edges: the given tagged edges, or those whose dihedral angle (angle between the two
 *     face normals, orientation made consistent per edge) exceeds sharp_angle_deg; open
 *     boundary edges and non-manifold edges (one or more than two faces) are always sharp;
 *  2. patches = 2-cells: faces flood-filled across non-sharp edges. A sharp edge with the same
 *     patch on both sides (a crease that fades out inside a smooth region) is dropped again,
 *     so every remaining sharp edge separates two patches or is an open boundary;
 *  3. 0-cells: vertices with sharp valence other than 2, or with a turning angle of the sharp
 *     polyline above corner_angle_deg;
 *  4. 1-cells: the maximal sharp chains between 0-cells (samples = the chain's interior
 *     vertices, or the midpoints of its edges when it has no interior vertex); a loop without
 *     a 0-cell is a closed 1-cell; a chain that starts and ends at the same 0-cell is split at
 *     its middle vertex (a new 0-cell), so that every curve has two distinct end points;
 *  5. patch samples: the vertices of the patch not on a sharp edge, normals the area-weighted
 *     normals of the patch's own faces; a patch with fewer than three such vertices gets its
 *     face centroids as well;
 *  6. support radii: h_face = max(h_factor x mean edge length of its faces, 1.5 x longest
 *     edge), h_curve = max(h_factor x mean chain edge length, h of the faces it bounds),
 *     h_point = max(h_factor x mean incident sharp edge length, h of the curves it bounds):
 *     the support of a boundary cell never ends inside the support of a cell it bounds.
 *  The result validates. */
#include <pss/cellcomplex/cell_complex.h>

#include <Eigen/Core>

#include <array>
#include <vector>

namespace pss {

/** \brief Options of complexFromMesh(). */
struct MeshComplexOptions {
  double sharp_angle_deg = 30.0;   ///< dihedral angle above which an edge is sharp, in (0, 180)
  double corner_angle_deg = 60.0;  ///< turning angle of a sharp polyline above which its vertex is a 0-cell, in (0, 180]
  double h_factor = 2.5;           ///< h = h_factor x mean edge length of the cell (> 0)
};

/** \brief What complexFromMesh() found, per mesh element. */
struct MeshComplexInfo {
  int points = 0, curves = 0, patches = 0;  ///< cell counts n0 / n1 / n2
  std::vector<int> face_cell;               ///< per triangle: its 2-cell
  std::vector<int> vertex_cell;             ///< per vertex: its 0-cell, else its curve, else its patch, -1 if unused
  std::vector<std::array<int, 2>> sharp_edges;  ///< the sharp edges kept (vertex pairs, smaller id first)
};

/** \brief Builds a cell complex (validated, not built) from the mesh (\a vertices: 3 x V,
 *  \a triangles: 3 x F vertex ids), tagging edges by dihedral angle.
 *  \throws InvalidInputError on an empty mesh, a non-finite vertex, a triangle index out of
 *  range or repeated in a triangle, or bad options */
CellComplex complexFromMesh(const Eigen::Ref<const Eigen::Matrix3Xd>& vertices,
                            const Eigen::Ref<const Eigen::Matrix3Xi>& triangles,
                            const MeshComplexOptions& options = MeshComplexOptions(), MeshComplexInfo* info = nullptr);

/** \brief The same with the sharp edges given (2 x E vertex pairs; each must be an edge of
 *  the mesh); open boundary edges are added. The dihedral angle is not used. */
CellComplex complexFromMesh(const Eigen::Ref<const Eigen::Matrix3Xd>& vertices,
                            const Eigen::Ref<const Eigen::Matrix3Xi>& triangles,
                            const Eigen::Ref<const Eigen::Matrix2Xi>& sharp_edges,
                            const MeshComplexOptions& options = MeshComplexOptions(), MeshComplexInfo* info = nullptr);

}  // namespace pss
