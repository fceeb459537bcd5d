#include <pss/common/detail/util.h>
#include <pss/io/mesh_io.h>

#include "atomic_file.h"

#include <pss/common/exceptions.h>

#include <pcl/io/obj_io.h>
#include <pcl/io/ply_io.h>
#include <pcl/io/vtk_io.h>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>

namespace pss {
namespace io {
namespace {

namespace fs = std::filesystem;

using detail::quoted;

}  // namespace

MeshFormat meshFormatFromPath(const std::string& path) {
  std::string ext = fs::path(path).extension().string();
  ext = pss::detail::toLower(ext);
  if (ext == ".ply") return MeshFormat::Ply;
  if (ext == ".vtk") return MeshFormat::Vtk;
  if (ext == ".obj") return MeshFormat::Obj;
  throw InvalidInputError("pss::io::meshFormatFromPath: " + quoted(path) + " has the extension " +
                          quoted(ext.empty() ? std::string("(none)") : ext) + "; expected .ply, .vtk or .obj");
}

void saveMesh(const std::string& path, const pcl::PolygonMesh& mesh, const SaveMeshOptions& options) {
  const std::string fn = "pss::io::saveMesh";
  const MeshFormat format = meshFormatFromPath(path);
  const std::size_t n = static_cast<std::size_t>(mesh.cloud.width) * mesh.cloud.height;
  if (n == 0 || mesh.polygons.empty())
    throw InvalidInputError(fn + ": refusing to write an empty mesh (" + std::to_string(n) + " vertices, " +
                            std::to_string(mesh.polygons.size()) + " polygons) to " + quoted(path));
  if (mesh.cloud.data.size() < n * mesh.cloud.point_step)
    throw InvalidInputError(fn + ": the mesh cloud for " + quoted(path) + " has less data than width x height points");
  for (const char* name : {"x", "y", "z"}) {
    bool found = false;
    for (const auto& f : mesh.cloud.fields) found = found || f.name == name;
    if (!found) throw InvalidInputError(fn + ": the mesh cloud for " + quoted(path) + " has no field " + name);
  }
  for (std::size_t p = 0; p < mesh.polygons.size(); ++p)
    for (const auto v : mesh.polygons[p].vertices)
      if (v < 0 || static_cast<std::size_t>(v) >= n)
        throw InvalidInputError(fn + ": polygon " + std::to_string(p) + " refers to vertex " + std::to_string(v) +
                                " of " + std::to_string(n));

  detail::writeAtomically(fn, path, [&](const std::string& tmp) -> std::string {
    int rc = -1;
    switch (format) {
      case MeshFormat::Ply:
        rc = options.binary ? pcl::io::savePLYFileBinary(tmp, mesh) : pcl::io::savePLYFile(tmp, mesh, options.precision);
        break;
      case MeshFormat::Vtk:
        rc = pcl::io::saveVTKFile(tmp, mesh, options.precision);
        break;
      case MeshFormat::Obj:
        rc = pcl::io::saveOBJFile(tmp, mesh, options.precision);
        break;
    }
    if (rc < 0) return "PCL's writer failed (disk full or not writable?)";
    // PCL's writers report some failures only on the console: an empty file is one.
    struct stat written;
    if (::stat(tmp.c_str(), &written) != 0 || written.st_size == 0) return "PCL's writer produced no data";
    return "";
  });
}

}  // namespace io
}  // namespace pss
