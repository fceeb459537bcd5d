#pragma once
/** \file mesh_io.h
 *  \brief Atomic writing of triangle meshes (pcl::PolygonMesh) as PLY, VTK or OBJ; reading PLY meshes.
 *
 *  Like saveCloud: the format comes from the extension, the mesh is written to a temporary
 *  file beside the target, flushed and renamed onto it, so the target is either the old file
 *  or the complete new one. This header needs pcl_common only; pcl_io stays in the .cpp.
 *
 *  \code
 *  pcl::PolygonMesh mesh;
 *  mesher.reconstruct(mesh);
 *  pss::io::saveMesh("bunny.ply", mesh);   // binary PLY; ".vtk" legacy VTK, ".obj" Wavefront
 *  \endcode */
#include <pcl/PolygonMesh.h>

#include <cstddef>
#include <string>

namespace pss {
namespace io {

/** \brief Mesh file formats, chosen by the (case-insensitive) extension of the path. */
enum class MeshFormat {
  Ply,  ///< ".ply": Stanford polygon format (pcl::io::savePLYFile*), vertex properties from the cloud's fields
  Vtk,  ///< ".vtk": legacy VTK polydata (pcl::io::saveVTKFile), ascii
  Obj   ///< ".obj": Wavefront OBJ (pcl::io::saveOBJFile), ascii; normals as vn when the cloud has them
};

/** \brief The mesh format named by the extension of \a path.
 *  \throws InvalidInputError when the extension is not .ply, .vtk or .obj */
MeshFormat meshFormatFromPath(const std::string& path);

/** \brief How saveMesh writes. */
struct SaveMeshOptions {
  bool binary = true;       ///< PLY only: binary_little_endian (else ascii); VTK and OBJ are always ascii
  unsigned precision = 8;   ///< significant digits of the ascii formats
};

/** \brief Writes \a mesh to \a path (format by extension), atomically: temporary file in the
 *  same directory, fsync, rename; on failure the temporary file is removed and \a path is left
 *  as it was. A new file gets 0666 minus the umask; a replaced one keeps its mode.
 *  \throws InvalidInputError on an unknown extension, a mesh without vertices or polygons, a
 *  cloud without x y z fields, or a polygon index out of range
 *  \throws IOError when the directory does not exist or the file cannot be written */
void saveMesh(const std::string& path, const pcl::PolygonMesh& mesh, const SaveMeshOptions& options = SaveMeshOptions());

/** \brief The number of faces the header of the PLY file \a path declares ("element face N");
 *  0 for a file that is not .ply or has no face element. Reads the header only.
 *  \throws IOError when the file cannot be opened */
std::size_t plyFaceCount(const std::string& path);

/** \brief Reads a PLY mesh: its vertices, checked as loadCloud checks a cloud, into
 *  mesh.cloud, and its faces into mesh.polygons.
 *  \throws IOError when the file is missing, malformed, has no faces, or a face names a vertex
 *  that does not exist */
void loadMesh(const std::string& path, pcl::PolygonMesh& mesh);

}  // namespace io
}  // namespace pss
