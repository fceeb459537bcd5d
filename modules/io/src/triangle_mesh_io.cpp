// Reading triangle meshes (triangle_mesh_io.h): OFF by hand, PLY through pcl::io.
#include <pss/io/triangle_mesh_io.h>

#include <pss/common/detail/util.h>
#include <pss/common/exceptions.h>

#include "file_checks.h"

#include <pcl/PolygonMesh.h>
#include <pcl/conversions.h>
#include <pcl/io/ply_io.h>
#include <pcl/point_types.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <vector>

namespace pss {
namespace io {
namespace {

class OffReader {
public:
  explicit OffReader(const std::string& path) : path_(path), in_(path) {
    if (!in_) throw IOError("cannot read '" + path + "': no such file or not readable");
  }

  [[noreturn]] void fail(const std::string& what) const {
    throw IOError("'" + path_ + "' line " + std::to_string(line_) + ": " + what);
  }

  /** The next non-blank line without its comment, split into tokens; false at the end. */
  bool next(std::vector<std::string>& tokens) {
    std::string s;
    while (std::getline(in_, s)) {
      ++line_;
      const std::size_t hash = s.find('#');
      if (hash != std::string::npos) s.erase(hash);
      std::istringstream ss(s);
      tokens.clear();
      std::string t;
      while (ss >> t) tokens.push_back(t);
      if (!tokens.empty()) return true;
    }
    return false;
  }

  void need(std::vector<std::string>& tokens, const char* what) {
    if (!next(tokens)) {
      ++line_;
      fail(std::string("unexpected end of file, expected ") + what);
    }
  }

  double number(const std::string& t) const {
    char* end = nullptr;
    errno = 0;
    const double v = std::strtod(t.c_str(), &end);
    if (end != t.c_str() + t.size() || errno == ERANGE || !std::isfinite(v))
      fail("'" + t + "' is not a finite number");
    return v;
  }

  long integer(const std::string& t, long min, long max, const char* what) const {
    char* end = nullptr;
    errno = 0;
    const long v = std::strtol(t.c_str(), &end, 10);
    if (end != t.c_str() + t.size() || errno == ERANGE) fail(std::string(what) + " '" + t + "' is not an integer");
    if (v < min || v > max)
      fail(std::string(what) + " " + t + " is out of range [" + std::to_string(min) + ", " + std::to_string(max) + "]");
    return v;
  }

  TriangleMesh read() {
    std::vector<std::string> tok;
    need(tok, "the keyword OFF");
    if (tok[0] != "OFF") fail("not an OFF file (expected the keyword OFF, found '" + tok[0] + "')");
    tok.erase(tok.begin());
    if (tok.empty()) need(tok, "the counts V F E");
    if (tok.size() < 2) fail("expected the counts V F E");
    const long limit = 100000000;  // 1e8 vertices or faces
    const long nv = integer(tok[0], 0, limit, "vertex count");
    const long nf = integer(tok[1], 0, limit, "face count");
    TriangleMesh m;
    m.vertices.resize(3, nv);
    for (long i = 0; i < nv; ++i) {
      need(tok, "a vertex line");
      if (tok.size() < 3) fail("a vertex needs x y z, found " + std::to_string(tok.size()) + " values");
      for (int k = 0; k < 3; ++k) m.vertices(k, i) = number(tok[std::size_t(k)]);
    }
    std::vector<int> tri;
    tri.reserve(std::size_t(nf) * 3);
    for (long f = 0; f < nf; ++f) {
      need(tok, "a face line");
      const long k = integer(tok[0], 0, 1000000, "corner count");
      if (k < 3) fail("a face needs at least 3 corners, found " + std::to_string(k));
      if (long(tok.size()) < k + 1) fail("the face lists " + std::to_string(tok.size() - 1) + " of its " + std::to_string(k) + " corners");
      std::vector<int> ids(static_cast<std::size_t>(k));
      for (long j = 0; j < k; ++j) ids[std::size_t(j)] = int(integer(tok[std::size_t(j + 1)], 0, nv - 1, "vertex index"));
      for (long j = 1; j + 1 < k; ++j) {
        tri.push_back(ids[0]);
        tri.push_back(ids[std::size_t(j)]);
        tri.push_back(ids[std::size_t(j + 1)]);
      }
    }
    m.triangles = Eigen::Map<const Eigen::Matrix3Xi>(tri.data(), 3, Eigen::Index(tri.size() / 3));
    return m;
  }

private:
  std::string path_;
  std::ifstream in_;
  long line_ = 0;
};

TriangleMesh loadPlyMesh(const std::string& path) {
  {
    std::ifstream probe(path);
    if (!probe) throw IOError("cannot read '" + path + "': no such file or not readable");
  }
  std::uint64_t declared = 0, grid = 0;
  detail::checkPlyFile(path, declared, grid);
  pcl::PolygonMesh mesh;
  if (pcl::io::loadPLYFile(path, mesh) < 0) throw IOError("cannot read the PLY mesh '" + path + "'");
  pcl::PointCloud<pcl::PointXYZ> cloud;
  pcl::fromPCLPointCloud2(mesh.cloud, cloud);
  TriangleMesh m;
  m.vertices.resize(3, Eigen::Index(cloud.size()));
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const pcl::PointXYZ& p = cloud[i];
    if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z))
      throw IOError("'" + path + "': vertex " + std::to_string(i) + " is not finite");
    m.vertices.col(Eigen::Index(i)) = Eigen::Vector3d(p.x, p.y, p.z);
  }
  std::vector<int> tri;
  for (std::size_t f = 0; f < mesh.polygons.size(); ++f) {
    const auto& ids = mesh.polygons[f].vertices;
    if (ids.size() < 3) throw IOError("'" + path + "': face " + std::to_string(f) + " has fewer than 3 corners");
    for (std::uint32_t id : ids)
      if (id >= cloud.size())
        throw IOError("'" + path + "': face " + std::to_string(f) + " has vertex index " + std::to_string(id) +
                      " out of range [0, " + std::to_string(cloud.size()) + ")");
    for (std::size_t j = 1; j + 1 < ids.size(); ++j) {
      tri.push_back(int(ids[0]));
      tri.push_back(int(ids[j]));
      tri.push_back(int(ids[j + 1]));
    }
  }
  if (tri.empty()) throw IOError("'" + path + "' has no faces (element face with vertex_indices)");
  m.triangles = Eigen::Map<const Eigen::Matrix3Xi>(tri.data(), 3, Eigen::Index(tri.size() / 3));
  return m;
}

}  // namespace

TriangleMesh loadOff(const std::string& path) { return OffReader(path).read(); }

TriangleMesh loadTriangleMesh(const std::string& path) {
  const std::string e = pss::detail::lowerExtension(path);
  if (e == ".off") return loadOff(path);
  if (e == ".ply") return loadPlyMesh(path);
  throw IOError("cannot read the mesh '" + path + "': unknown extension (expected .off or .ply)");
}

}  // namespace io
}  // namespace pss
