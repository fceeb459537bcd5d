#include <pss/common/detail/util.h>
#include <pss/io/cloud_io.h>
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

std::size_t plyFaceCount(const std::string& path) {
  std::string ext = pss::detail::toLower(fs::path(path).extension().string());
  if (ext != ".ply") return 0;
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IOError("pss::io::plyFaceCount: cannot open " + quoted(path));
  std::string line;
  for (int k = 0; k < 10000 && std::getline(in, line); ++k) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line == "end_header") break;
    if (line.rfind("element face ", 0) == 0) {
      const std::string count = line.substr(13);
      char* end = nullptr;
      const unsigned long long n = std::strtoull(count.c_str(), &end, 10);
      return end != count.c_str() ? static_cast<std::size_t>(n) : 0;
    }
  }
  return 0;
}

void loadMesh(const std::string& path, pcl::PolygonMesh& mesh) {
  const std::string fn = "pss::io::loadMesh";
  pcl::PCLPointCloud2 vertices;
  loadCloud(path, vertices);  // the checks of the header and the vertex data
  pcl::PolygonMesh read;
  pcl::PLYReader reader;
  if (reader.read(path, read) < 0) throw IOError(fn + ": PCL's PLY reader failed on " + quoted(path));
  if (read.polygons.empty()) throw IOError(fn + ": " + quoted(path) + " has no faces");
  const std::size_t n = static_cast<std::size_t>(vertices.width) * vertices.height;
  for (std::size_t p = 0; p < read.polygons.size(); ++p)
    for (const auto v : read.polygons[p].vertices)
      if (static_cast<std::size_t>(v) >= n)
        throw IOError(fn + ": face " + std::to_string(p) + " of " + quoted(path) + " names vertex " +
                      std::to_string(v) + " (the file has " + std::to_string(n) + ")");
  mesh.cloud = std::move(vertices);
  mesh.polygons = std::move(read.polygons);
  mesh.header = read.header;
}

}  // namespace io
}  // namespace pss
