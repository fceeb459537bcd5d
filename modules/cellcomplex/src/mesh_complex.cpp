// A cell complex from a triangle mesh with sharp edges (mesh_complex.h, math.md section 10).
#include <pss/cellcomplex/mesh_complex.h>
#include <pss/common/exceptions.h>

#include "complex_assembly.h"

#include <algorithm>
#include <array>
#include <cstdint>
#include <cmath>
#include <map>
#include <set>
#include <string>
#include <unordered_map>
#include <utility>

namespace pss {
namespace {

const double kPi = 3.14159265358979323846;

[[noreturn]] void fail(const std::string& what) { throw InvalidInputError("complexFromMesh: " + what); }

struct Edge {
  int a = 0, b = 0;               // a < b
  std::vector<int> faces;         // incident triangles
  std::vector<bool> forward;      // per incident face: it runs a -> b
  bool sharp = false;
  int curve = -1;                 // index into the chain list
};

struct Chain {
  std::vector<int> vertices;  // in order; for an open chain first and last are the corners
  std::vector<int> edges;
  bool closed = false;
};

class Builder {
public:
  Builder(const Eigen::Ref<const Eigen::Matrix3Xd>& v, const Eigen::Ref<const Eigen::Matrix3Xi>& t,
          const MeshComplexOptions& o)
      : V(v), T(t), opt(o) {
    if (!(o.sharp_angle_deg > 0.0 && o.sharp_angle_deg < 180.0))
      fail("sharp_angle_deg must be in (0, 180), got " + std::to_string(o.sharp_angle_deg));
    if (!(o.corner_angle_deg > 0.0 && o.corner_angle_deg <= 180.0))
      fail("corner_angle_deg must be in (0, 180], got " + std::to_string(o.corner_angle_deg));
    if (!(o.h_factor > 0.0 && std::isfinite(o.h_factor))) fail("h_factor must be positive and finite");
    if (V.cols() == 0 || T.cols() == 0) fail("the mesh has no vertices or no triangles");
    for (Eigen::Index i = 0; i < V.cols(); ++i)
      if (!V.col(i).allFinite()) fail("vertex " + std::to_string(i) + " is not finite");
    for (Eigen::Index f = 0; f < T.cols(); ++f) {
      for (int k = 0; k < 3; ++k)
        if (T(k, f) < 0 || T(k, f) >= V.cols())
          fail("triangle " + std::to_string(f) + " has vertex index " + std::to_string(T(k, f)) + " out of range [0, " +
               std::to_string(V.cols()) + ")");
      if (T(0, f) == T(1, f) || T(1, f) == T(2, f) || T(0, f) == T(2, f))
        fail("triangle " + std::to_string(f) + " repeats a vertex");
    }
    buildEdges();
  }

  void tagByAngle() {
    const double cos_limit = std::cos(opt.sharp_angle_deg * kPi / 180.0);
    for (Edge& e : edges) {
      if (e.faces.size() != 2) continue;
      Eigen::Vector3d n0 = fn[std::size_t(e.faces[0])], n1 = fn[std::size_t(e.faces[1])];
      if (n0.norm() == 0.0 || n1.norm() == 0.0) continue;  // a degenerate face: no angle
      if (e.forward[0] == e.forward[1]) n1 = -n1;          // inconsistent orientation across the edge
      if (n0.normalized().dot(n1.normalized()) < cos_limit) e.sharp = true;
    }
  }

  void tagGiven(const Eigen::Ref<const Eigen::Matrix2Xi>& s) {
    for (Eigen::Index k = 0; k < s.cols(); ++k) {
      const int a = std::min(s(0, k), s(1, k)), b = std::max(s(0, k), s(1, k));
      auto it = edge_index.find(key(a, b));
      if (a < 0 || b >= V.cols() || it == edge_index.end())
        fail("tagged edge " + std::to_string(k) + " (" + std::to_string(s(0, k)) + ", " + std::to_string(s(1, k)) +
             ") is not an edge of the mesh");
      edges[std::size_t(it->second)].sharp = true;
    }
  }

  CellComplex build(MeshComplexInfo* info) {
    for (Edge& e : edges)
      if (e.faces.size() != 2) e.sharp = true;  // open boundary or non-manifold
    floodFill();
    // Drop sharp edges with one patch on all sides (creases fading out inside a patch).
    for (Edge& e : edges) {
      if (!e.sharp || e.faces.size() == 1) continue;
      bool same = true;
      for (int f : e.faces) same = same && face_patch[std::size_t(f)] == face_patch[std::size_t(e.faces[0])];
      if (same) e.sharp = false;
    }
    sharpAdjacency();
    findCorners();
    extractChains();
    return assemble(info);
  }

private:
  static std::uint64_t key(int a, int b) { return (std::uint64_t(std::uint32_t(a)) << 32) | std::uint32_t(b); }

  void buildEdges() {
    fn.resize(std::size_t(T.cols()));
    face_edges.resize(std::size_t(T.cols()));
    for (Eigen::Index f = 0; f < T.cols(); ++f) {
      const Eigen::Vector3d p0 = V.col(T(0, f)), p1 = V.col(T(1, f)), p2 = V.col(T(2, f));
      fn[std::size_t(f)] = (p1 - p0).cross(p2 - p0);
      for (int k = 0; k < 3; ++k) {
        const int u = T(k, f), w = T((k + 1) % 3, f);
        const int a = std::min(u, w), b = std::max(u, w);
        auto [it, inserted] = edge_index.emplace(key(a, b), int(edges.size()));
        if (inserted) {
          Edge e;
          e.a = a;
          e.b = b;
          edges.push_back(e);
        }
        Edge& e = edges[std::size_t(it->second)];
        e.faces.push_back(int(f));
        e.forward.push_back(u == a);
        face_edges[std::size_t(f)][std::size_t(k)] = it->second;
      }
    }
  }

  void floodFill() {
    face_patch.assign(std::size_t(T.cols()), -1);
    std::vector<int> stack;
    for (Eigen::Index f0 = 0; f0 < T.cols(); ++f0) {
      if (face_patch[std::size_t(f0)] >= 0) continue;
      const int id = n_patches++;
      face_patch[std::size_t(f0)] = id;
      stack.assign(1, int(f0));
      while (!stack.empty()) {
        const int f = stack.back();
        stack.pop_back();
        for (int ei : face_edges[std::size_t(f)]) {
          const Edge& e = edges[std::size_t(ei)];
          if (e.sharp) continue;
          for (int g : e.faces)
            if (face_patch[std::size_t(g)] < 0) {
              face_patch[std::size_t(g)] = id;
              stack.push_back(g);
            }
        }
      }
    }
  }

  void sharpAdjacency() {
    vertex_sharp.assign(std::size_t(V.cols()), {});
    for (std::size_t i = 0; i < edges.size(); ++i)
      if (edges[i].sharp) {
        vertex_sharp[std::size_t(edges[i].a)].push_back(int(i));
        vertex_sharp[std::size_t(edges[i].b)].push_back(int(i));
      }
  }

  int other(int ei, int v) const {
    const Edge& e = edges[std::size_t(ei)];
    return e.a == v ? e.b : e.a;
  }

  void findCorners() {
    corner.assign(std::size_t(V.cols()), false);
    const double cos_turn = std::cos(opt.corner_angle_deg * kPi / 180.0);
    for (Eigen::Index v = 0; v < V.cols(); ++v) {
      const auto& s = vertex_sharp[std::size_t(v)];
      if (s.empty()) continue;
      if (s.size() != 2) {
        corner[std::size_t(v)] = true;
        continue;
      }
      const Eigen::Vector3d d_in = V.col(v) - V.col(other(s[0], int(v)));
      const Eigen::Vector3d d_out = V.col(other(s[1], int(v))) - V.col(v);
      const double c = d_in.normalized().dot(d_out.normalized());
      if (d_in.norm() == 0.0 || d_out.norm() == 0.0 || c < cos_turn) corner[std::size_t(v)] = true;
    }
  }

  // Walks from corner v along edge ei to the next corner.
  Chain walk(int v, int ei, std::vector<bool>& visited) const {
    Chain c;
    c.vertices.push_back(v);
    int cur = v, e = ei;
    while (true) {
      visited[std::size_t(e)] = true;
      c.edges.push_back(e);
      const int next = other(e, cur);
      c.vertices.push_back(next);
      if (corner[std::size_t(next)]) break;
      const auto& s = vertex_sharp[std::size_t(next)];  // exactly two
      const int ne = s[0] == e ? s[1] : s[0];
      if (visited[std::size_t(ne)]) break;  // cannot happen for non-corners; guard
      cur = next;
      e = ne;
    }
    return c;
  }

  void extractChains() {
    for (int round = 0; round < 2; ++round) {
      chains.clear();
      std::vector<bool> visited(edges.size(), false);
      bool split = false;
      for (Eigen::Index v = 0; v < V.cols(); ++v) {
        if (!corner[std::size_t(v)]) continue;
        for (int ei : vertex_sharp[std::size_t(v)]) {
          if (visited[std::size_t(ei)]) continue;
          Chain c = walk(int(v), ei, visited);
          if (c.vertices.front() == c.vertices.back()) {
            // A loop through one corner: its middle vertex becomes a corner too.
            corner[std::size_t(c.vertices[c.vertices.size() / 2])] = true;
            split = true;
          }
          chains.push_back(std::move(c));
        }
      }
      if (split) continue;  // redo with the new corners (one more round suffices)
      // Loops without a corner.
      for (std::size_t i = 0; i < edges.size(); ++i) {
        if (!edges[i].sharp || visited[i]) continue;
        Chain c;
        const int start = edges[i].a;
        int cur = start, e = int(i);
        c.vertices.push_back(start);
        while (true) {
          visited[std::size_t(e)] = true;
          c.edges.push_back(e);
          const int next = other(e, cur);
          if (next == start) break;
          c.vertices.push_back(next);
          const auto& s = vertex_sharp[std::size_t(next)];
          const int ne = s[0] == e ? s[1] : s[0];
          if (visited[std::size_t(ne)]) break;
          cur = next;
          e = ne;
        }
        c.closed = true;
        chains.push_back(std::move(c));
      }
      break;
    }
    for (std::size_t k = 0; k < chains.size(); ++k)
      for (int e : chains[k].edges) edges[std::size_t(e)].curve = int(k);
  }

  double edgeLength(int ei) const {
    const Edge& e = edges[std::size_t(ei)];
    return (V.col(e.a) - V.col(e.b)).norm();
  }

  CellComplex assemble(MeshComplexInfo* info) {
    // Cell ids: 0-cells, then 1-cells, then 2-cells.
    std::vector<int> point_id(std::size_t(V.cols()), -1);
    std::vector<int> point_vertex;
    for (Eigen::Index v = 0; v < V.cols(); ++v)
      if (corner[std::size_t(v)]) {
        point_id[std::size_t(v)] = int(point_vertex.size());
        point_vertex.push_back(int(v));
      }
    const int n0 = int(point_vertex.size());
    const int n1 = int(chains.size());
    const int n2 = n_patches;
    std::vector<Cell> cells(std::size_t(n0 + n1 + n2));

    // Patches: samples, normals, h from their own faces.
    std::vector<double> patch_len(std::size_t(n2), 0.0), patch_max(std::size_t(n2), 0.0);
    std::vector<int> patch_count(std::size_t(n2), 0);
    std::vector<std::set<int>> patch_bound(static_cast<std::size_t>(n2));
    std::vector<Eigen::Vector3d> vnormal(std::size_t(V.cols()), Eigen::Vector3d::Zero());
    std::vector<int> vpatch(std::size_t(V.cols()), -1);
    std::vector<bool> on_sharp(std::size_t(V.cols()), false);
    for (const Edge& e : edges)
      if (e.sharp) on_sharp[std::size_t(e.a)] = on_sharp[std::size_t(e.b)] = true;
    for (Eigen::Index f = 0; f < T.cols(); ++f) {
      const int p = face_patch[std::size_t(f)];
      for (int k = 0; k < 3; ++k) {
        const int ei = face_edges[std::size_t(f)][std::size_t(k)];
        const double l = edgeLength(ei);
        patch_len[std::size_t(p)] += l;
        patch_max[std::size_t(p)] = std::max(patch_max[std::size_t(p)], l);
        ++patch_count[std::size_t(p)];
        if (edges[std::size_t(ei)].sharp) patch_bound[std::size_t(p)].insert(n0 + edges[std::size_t(ei)].curve);
        const int v = T(k, f);
        vnormal[std::size_t(v)] += fn[std::size_t(f)];  // area weighted: |fn| = 2 area
        vpatch[std::size_t(v)] = p;
      }
    }
    std::vector<std::vector<int>> patch_vertices(static_cast<std::size_t>(n2));
    for (Eigen::Index v = 0; v < V.cols(); ++v)
      if (vpatch[std::size_t(v)] >= 0 && !on_sharp[std::size_t(v)]) patch_vertices[std::size_t(vpatch[std::size_t(v)])].push_back(int(v));
    for (int p = 0; p < n2; ++p) {
      Cell& c = cells[std::size_t(n0 + n1 + p)];
      c.dim = 2;
      for (int v : patch_vertices[std::size_t(p)]) {
        const Eigen::Vector3d& n = vnormal[std::size_t(v)];
        c.samples.emplace_back(Eigen::Vector3d(V.col(v)), n.norm() > 0.0 ? Eigen::Vector3d(n.normalized()) : Eigen::Vector3d::Zero());
      }
      if (c.samples.size() < 3)
        for (Eigen::Index f = 0; f < T.cols(); ++f)
          if (face_patch[std::size_t(f)] == p) {
            const Eigen::Vector3d m = (V.col(T(0, f)) + V.col(T(1, f)) + V.col(T(2, f))) / 3.0;
            const Eigen::Vector3d& n = fn[std::size_t(f)];
            c.samples.emplace_back(m, n.norm() > 0.0 ? Eigen::Vector3d(n.normalized()) : Eigen::Vector3d::Zero());
          }
      const double mean = patch_len[std::size_t(p)] / std::max(1, patch_count[std::size_t(p)]);
      c.h = std::max(opt.h_factor * mean, 1.5 * patch_max[std::size_t(p)]);
      c.boundary.assign(patch_bound[std::size_t(p)].begin(), patch_bound[std::size_t(p)].end());
      c.closed = c.boundary.empty();
    }

    // Curves: samples and h; then at least the h of the patches they bound.
    std::vector<double> curve_h(std::size_t(n1), 0.0);
    for (int k = 0; k < n1; ++k) {
      const Chain& ch = chains[std::size_t(k)];
      Cell& c = cells[std::size_t(n0 + k)];
      c.dim = 1;
      double len = 0.0;
      for (int e : ch.edges) len += edgeLength(e);
      c.h = opt.h_factor * len / double(ch.edges.size());
      if (ch.closed) {
        c.closed = true;
        for (int v : ch.vertices) c.samples.emplace_back(Eigen::Vector3d(V.col(v)));
      } else {
        for (std::size_t i = 1; i + 1 < ch.vertices.size(); ++i) c.samples.emplace_back(Eigen::Vector3d(V.col(ch.vertices[i])));
        if (c.samples.empty())
          for (int e : ch.edges)
            c.samples.emplace_back(Eigen::Vector3d(0.5 * (V.col(edges[std::size_t(e)].a) + V.col(edges[std::size_t(e)].b))));
        const int a = point_id[std::size_t(ch.vertices.front())], b = point_id[std::size_t(ch.vertices.back())];
        c.boundary = {a, b};
      }
    }
    for (int p = 0; p < n2; ++p)
      for (int b : cells[std::size_t(n0 + n1 + p)].boundary)
        cells[std::size_t(b)].h = std::max(cells[std::size_t(b)].h, cells[std::size_t(n0 + n1 + p)].h);

    // Points: h from the incident sharp edges, then at least the h of their curves.
    for (int i = 0; i < n0; ++i) {
      const int v = point_vertex[std::size_t(i)];
      Cell& c = cells[std::size_t(i)];
      c.dim = 0;
      c.samples.emplace_back(Eigen::Vector3d(V.col(v)));
      double len = 0.0;
      for (int e : vertex_sharp[std::size_t(v)]) len += edgeLength(e);
      c.h = opt.h_factor * len / double(std::max<std::size_t>(1, vertex_sharp[std::size_t(v)].size()));
    }
    CellComplex cc = detail::assembleComplex(cells, n0, n1);

    if (info) {
      info->points = n0;
      info->curves = n1;
      info->patches = n2;
      info->face_cell.resize(std::size_t(T.cols()));
      for (Eigen::Index f = 0; f < T.cols(); ++f) info->face_cell[std::size_t(f)] = n0 + n1 + face_patch[std::size_t(f)];
      info->vertex_cell.assign(std::size_t(V.cols()), -1);
      for (Eigen::Index v = 0; v < V.cols(); ++v)
        if (vpatch[std::size_t(v)] >= 0) info->vertex_cell[std::size_t(v)] = n0 + n1 + vpatch[std::size_t(v)];
      for (int k = 0; k < n1; ++k)
        for (int v : chains[std::size_t(k)].vertices) info->vertex_cell[std::size_t(v)] = n0 + k;
      for (int i = 0; i < n0; ++i) info->vertex_cell[std::size_t(point_vertex[std::size_t(i)])] = i;
      info->sharp_edges.clear();
      for (const Edge& e : edges)
        if (e.sharp) info->sharp_edges.push_back({e.a, e.b});
    }
    return cc;
  }

  const Eigen::Ref<const Eigen::Matrix3Xd>& V;
  const Eigen::Ref<const Eigen::Matrix3Xi>& T;
  MeshComplexOptions opt;
  std::vector<Edge> edges;
  std::unordered_map<std::uint64_t, int> edge_index;
  std::vector<Eigen::Vector3d> fn;
  std::vector<std::array<int, 3>> face_edges;
  std::vector<int> face_patch;
  int n_patches = 0;
  std::vector<std::vector<int>> vertex_sharp;
  std::vector<bool> corner;
  std::vector<Chain> chains;
};

}  // namespace

CellComplex complexFromMesh(const Eigen::Ref<const Eigen::Matrix3Xd>& vertices,
                            const Eigen::Ref<const Eigen::Matrix3Xi>& triangles, const MeshComplexOptions& options,
                            MeshComplexInfo* info) {
  Builder b(vertices, triangles, options);
  b.tagByAngle();
  return b.build(info);
}

CellComplex complexFromMesh(const Eigen::Ref<const Eigen::Matrix3Xd>& vertices,
                            const Eigen::Ref<const Eigen::Matrix3Xi>& triangles,
                            const Eigen::Ref<const Eigen::Matrix2Xi>& sharp_edges, const MeshComplexOptions& options,
                            MeshComplexInfo* info) {
  Builder b(vertices, triangles, options);
  b.tagGiven(sharp_edges);
  return b.build(info);
}

}  // namespace pss
