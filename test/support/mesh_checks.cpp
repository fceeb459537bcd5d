#include "support/mesh_checks.h"

#include <Eigen/Geometry>

#include <algorithm>
#include <cstdio>
#include <map>
#include <utility>

namespace pss {
namespace test {

Mesh fromIndexedMesh(const pss::IndexedMesh& m) {
  Mesh out;
  out.v = m.vertices;
  out.n = m.normals;
  out.f.reserve(m.triangles.size());
  for (const Eigen::Vector3i& t : m.triangles)
    out.f.push_back({std::uint32_t(t[0]), std::uint32_t(t[1]), std::uint32_t(t[2])});
  return out;
}

void Topology::print(const char* what) const {
  std::printf(
      "[ measured ] %s: V=%zu E=%zu F=%zu chi=%ld boundary=%zu nonmanifold=%zu misoriented=%zu degenerate=%zu "
      "unused=%zu\n",
      what, V, E, F, euler(), boundary_edges, nonmanifold_edges, misoriented_edges, degenerate_faces, unused_vertices);
}

Topology topology(const Mesh& m) {
  Topology t;
  t.V = m.v.size();
  t.F = m.f.size();
  std::map<std::pair<std::uint32_t, std::uint32_t>, std::pair<int, int>> edges;  // (min,max) -> (forward, backward)
  std::vector<char> used(m.v.size(), 0);
  for (const auto& f : m.f) {
    if (f[0] == f[1] || f[1] == f[2] || f[0] == f[2]) ++t.degenerate_faces;
    for (int c = 0; c < 3; ++c) {
      const std::uint32_t a = f[c], b = f[(c + 1) % 3];
      used[a] = 1;
      auto& e = edges[{std::min(a, b), std::max(a, b)}];
      (a < b ? e.first : e.second)++;
    }
  }
  t.E = edges.size();
  for (const auto& [key, e] : edges) {
    const int total = e.first + e.second;
    if (total == 1) ++t.boundary_edges;
    if (total >= 3) ++t.nonmanifold_edges;
    if (total == 2 && e.first != 1) ++t.misoriented_edges;
  }
  for (char u : used)
    if (!u) ++t.unused_vertices;
  return t;
}

std::size_t inwardFaces(const Mesh& m, const std::function<Eigen::Vector3d(const Eigen::Vector3d&)>& outward) {
  std::size_t bad = 0;
  for (const auto& f : m.f) {
    const Eigen::Vector3d c = (m.v[f[0]] + m.v[f[1]] + m.v[f[2]]) / 3.0;
    const Eigen::Vector3d nf = (m.v[f[1]] - m.v[f[0]]).cross(m.v[f[2]] - m.v[f[0]]);
    if (nf.norm() > 0 && nf.dot(outward(c)) <= 0) ++bad;
  }
  return bad;
}

}  // namespace test
}  // namespace pss
