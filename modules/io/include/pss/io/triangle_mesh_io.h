#pragma once
/** \file triangle_mesh_io.h
 *  \brief Reading triangle meshes into Eigen arrays: OFF (own reader) and PLY (PCL's reader,
 *  in the .cpp). Polygons with more than three corners are split into triangle fans.
 *
 *  \code
 *  const pss::io::TriangleMesh m = pss::io::loadTriangleMesh("fandisk.off");
 *  pss::CellComplex cc = pss::complexFromMesh(m.vertices, m.triangles);
 *  \endcode */
#include <Eigen/Core>

#include <string>

namespace pss {
namespace io {

/** \brief A triangle mesh: 3 x V positions and 3 x F vertex ids. */
struct TriangleMesh {
  Eigen::Matrix3Xd vertices;
  Eigen::Matrix3Xi triangles;
};

/** \brief Reads an OFF file: the keyword `OFF` (alone or followed by the counts on its line),
 *  the counts `V F E`, V lines `x y z` (extra values ignored), F lines `k i_1 .. i_k` (extra
 *  values, e.g. colours, ignored); `#` starts a comment, blank lines are skipped.
 *  \throws IOError naming the file and the line: missing file, no `OFF` keyword, bad or
 *  negative counts, a non-number or non-finite coordinate, a polygon with fewer than three
 *  corners or an index out of range, missing lines */
TriangleMesh loadOff(const std::string& path);

/** \brief loadOff() for ".off", PCL's PLY reader for ".ply" (element vertex x y z, element
 *  face vertex_indices), by the case-insensitive extension.
 *  \throws IOError on another extension or an unreadable file, naming it */
TriangleMesh loadTriangleMesh(const std::string& path);

}  // namespace io
}  // namespace pss
