#pragma once
/** \file complex_mesh.h
 *  \brief A triangle mesh of a built cell complex in which the sharp edges survive: every
 *  curve is a polyline of mesh edges shared by the patches it bounds [recon].
 *
 *  Per patch: the samples of its boundary curves (projected onto the curve) and its corner points
 *  are boundary vertices, shared by all patches bounded by that curve; the patch's own samples
 *  projected onto the patch (landing on it, not within 0.2 h of a boundary vertex) are interior
 *  vertices. They are triangulated by a 2-D Delaunay triangulation in a plane: the principal
 *  plane of the vertices, or the plane normal to the mean of the interior normals when that one
 *  is less steep. A triangle is kept when its longest edge is below 2 h, its centroid projects
 *  onto the patch itself (not onto its boundary) and, when the boundary curves close up into
 *  loops (chained at their end points), its centroid lies inside them in that plane (even-odd): a
 *  Delaunay triangle across a concave stretch of the boundary is not on the patch even where its
 *  centroid projects onto it. A patch steeper than 70 degrees over the better plane (somewhere an
 *  interior normal more than 70 degrees from its axis) and bounded by one loop is triangulated
 *  instead in a meshless parametrisation [Floater and Reimers 2001]: the
 *  loop on the unit circle by chord length, every interior vertex the distance-weighted mean of
 *  its 8 nearest neighbours (a patch whose normals turn by more than 90 degrees, as one of the
 *  fandisk's), then edges flipped towards the Delaunay criterion measured on the surface. So a
 *  patch must be a height field over one of those planes or a disc. Triangles are oriented
 *  consistently within a patch, not across patches. */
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
