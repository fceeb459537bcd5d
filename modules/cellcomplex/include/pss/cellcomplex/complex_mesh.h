#pragma once
/** \file complex_mesh.h
 *  \brief A triangle mesh of a built cell complex in which the sharp edges survive: every
 *  curve is a polyline of mesh edges shared by the patches it bounds [recon].
 *
 *  Per patch: the samples of its boundary curves (projected onto the curve) and its corner
 *  points are boundary vertices, shared by all patches bounded by that curve; the patch's own
 *  samples projected onto the patch (landing on it, not within 0.2 h of a boundary vertex)
 *  are interior vertices. They are triangulated by a 2-D Delaunay triangulation in the plane
 *  of their principal axes, and a triangle is kept when its centroid projects onto the patch
 *  itself (not onto its boundary) and its longest edge is below 2 h. So a patch must be a
 *  height field over its principal plane (a cube face, a fandisk patch; not a whole
 *  cylinder side), and convex or with its concave corners sampled densely. Triangles are
 *  oriented consistently within a patch, not across patches. */
#include <pss/cellcomplex/cell_complex.h>

#include <Eigen/Core>

#include <vector>

namespace pss {

/** \brief The mesh of a cell complex. */
struct ComplexMesh {
  Eigen::Matrix3Xd vertices;
  Eigen::Matrix3Xi triangles;
  std::vector<int> triangle_cell;  ///< per triangle: its 2-cell
  std::vector<int> vertex_cell;    ///< per vertex: the cell it was projected onto
};

/** \brief Meshes the built complex \a complex (see the file comment).
 *  \throws InvalidInputError when \a complex is not built */
ComplexMesh meshCellComplex(const CellComplex& complex);

}  // namespace pss
