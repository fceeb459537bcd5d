// Meshing a cell complex so that its curves stay mesh polylines (complex_mesh.h).
#include <pss/cellcomplex/complex_mesh.h>
#include <pss/common/exceptions.h>

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <vector>

namespace pss {
namespace {

struct Tri {
  std::array<int, 3> v;
  Eigen::Vector2d centre;
  double r2;
  bool alive = true;
};

bool circumcircle(const std::vector<Eigen::Vector2d>& p, const std::array<int, 3>& t, Eigen::Vector2d& c, double& r2) {
  const Eigen::Vector2d a = p[std::size_t(t[0])], b = p[std::size_t(t[1])], d = p[std::size_t(t[2])];
  const Eigen::Vector2d ab = b - a, ad = d - a;
  const double den = 2.0 * (ab.x() * ad.y() - ab.y() * ad.x());
  if (std::abs(den) < 1e-300) return false;
  const double b2 = ab.squaredNorm(), d2 = ad.squaredNorm();
  const Eigen::Vector2d off((ad.y() * b2 - ab.y() * d2) / den, (ab.x() * d2 - ad.x() * b2) / den);
  c = a + off;
  r2 = off.squaredNorm();
  return true;
}

/** Bowyer-Watson Delaunay triangulation of \a pts (counter-clockwise triangles). */
std::vector<std::array<int, 3>> delaunay(std::vector<Eigen::Vector2d> pts) {
  const int n = int(pts.size());
  std::vector<std::array<int, 3>> out;
  if (n < 3) return out;
  Eigen::Vector2d lo = pts[0], hi = pts[0];
  for (const auto& q : pts) {
    lo = lo.cwiseMin(q);
    hi = hi.cwiseMax(q);
  }
  const double span = std::max((hi - lo).maxCoeff(), 1e-12);
  const Eigen::Vector2d mid = 0.5 * (lo + hi);
  pts.push_back(mid + Eigen::Vector2d(-20 * span, -20 * span));
  pts.push_back(mid + Eigen::Vector2d(20 * span, -20 * span));
  pts.push_back(mid + Eigen::Vector2d(0, 20 * span));
  std::vector<Tri> tris;
  auto add = [&](int a, int b, int c) {
    Tri t;
    t.v = {a, b, c};
    const Eigen::Vector2d ab = pts[std::size_t(b)] - pts[std::size_t(a)], ac = pts[std::size_t(c)] - pts[std::size_t(a)];
    if (ab.x() * ac.y() - ab.y() * ac.x() < 0) std::swap(t.v[1], t.v[2]);
    if (!circumcircle(pts, t.v, t.centre, t.r2)) return;
    tris.push_back(t);
  };
  add(n, n + 1, n + 2);
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector2d& q = pts[std::size_t(i)];
    std::map<std::pair<int, int>, int> boundary;  // directed edges of the cavity
    for (Tri& t : tris) {
      if (!t.alive) continue;
      if ((q - t.centre).squaredNorm() < t.r2 * (1.0 - 1e-12)) {
        t.alive = false;
        for (int k = 0; k < 3; ++k) {
          const int a = t.v[std::size_t(k)], b = t.v[std::size_t((k + 1) % 3)];
          auto it = boundary.find({b, a});
          if (it != boundary.end()) boundary.erase(it);
          else boundary[{a, b}] = 1;
        }
      }
    }
    for (const auto& e : boundary) add(e.first.first, e.first.second, i);
    if (tris.size() > 4 * std::size_t(n) + 64) {  // compact
      std::vector<Tri> keep;
      for (const Tri& t : tris)
        if (t.alive) keep.push_back(t);
      tris.swap(keep);
    }
  }
  for (const Tri& t : tris)
    if (t.alive && t.v[0] < n && t.v[1] < n && t.v[2] < n) out.push_back(t.v);
  return out;
}

}  // namespace

ComplexMesh meshCellComplex(const CellComplex& cc) {
  if (!cc.built()) throw InvalidInputError("meshCellComplex: the complex is not built (call build() first)");
  std::vector<Eigen::Vector3d> verts;
  std::vector<int> vcell;
  std::vector<std::array<int, 3>> tris;
  std::vector<int> tcell;
  std::map<int, std::vector<int>> cell_vertices;  // a 0- or 1-cell's mesh vertices, made once
  auto boundaryVertices = [&](int id) -> const std::vector<int>& {
    auto it = cell_vertices.find(id);
    if (it != cell_vertices.end()) return it->second;
    std::vector<int> ids;
    const Cell& c = cc.cell(id);
    for (const CellSample& s : c.samples) {
      Eigen::Vector3d p = s.position;
      if (c.dim == 1) {
        const CellProjection r = cc.projectOntoCell(id, s.position);
        if (r.status == PointStatus::Ok && r.cell == id) p = r.point;
        else continue;  // lands on an end point: that point is a vertex already
      }
      ids.push_back(int(verts.size()));
      verts.push_back(p);
      vcell.push_back(id);
    }
    return cell_vertices.emplace(id, std::move(ids)).first->second;
  };
  for (int id = 0; id < cc.size(); ++id) {
    const Cell& patch = cc.cell(id);
    if (patch.dim != 2) continue;
    std::vector<int> ids;  // mesh vertices of this patch
    for (int b : patch.boundary) {
      for (int v : boundaryVertices(b)) ids.push_back(v);
      for (int p : cc.cell(b).boundary)
        for (int v : boundaryVertices(p)) ids.push_back(v);
    }
    std::sort(ids.begin(), ids.end());
    ids.erase(std::unique(ids.begin(), ids.end()), ids.end());
    const std::size_t n_boundary = ids.size();
    for (const CellSample& s : patch.samples) {
      const CellProjection r = cc.projectOntoCell(id, s.position);
      if (r.status != PointStatus::Ok || r.cell != id) continue;
      bool near = false;
      for (std::size_t k = 0; k < n_boundary && !near; ++k)
        near = (verts[std::size_t(ids[k])] - r.point).norm() < 0.2 * patch.h;
      if (near) continue;
      ids.push_back(int(verts.size()));
      verts.push_back(r.point);
      vcell.push_back(id);
    }
    if (ids.size() < 3) continue;
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (int v : ids) mean += verts[std::size_t(v)];
    mean /= double(ids.size());
    Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
    for (int v : ids) cov += (verts[std::size_t(v)] - mean) * (verts[std::size_t(v)] - mean).transpose();
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(cov);
    const Eigen::Vector3d u = es.eigenvectors().col(2), w = es.eigenvectors().col(1);
    std::vector<Eigen::Vector2d> uv;
    for (int v : ids) {
      const Eigen::Vector3d d = verts[std::size_t(v)] - mean;
      uv.emplace_back(d.dot(u), d.dot(w));
    }
    for (const auto& t : delaunay(uv)) {
      const Eigen::Vector3d a = verts[std::size_t(ids[std::size_t(t[0])])], b = verts[std::size_t(ids[std::size_t(t[1])])],
                            c = verts[std::size_t(ids[std::size_t(t[2])])];
      const double longest = std::max({(a - b).norm(), (b - c).norm(), (c - a).norm()});
      if (!(longest < 2.0 * patch.h)) continue;
      const CellProjection r = cc.projectOntoCell(id, (a + b + c) / 3.0);
      if (r.status != PointStatus::Ok || r.cell != id) continue;
      tris.push_back({ids[std::size_t(t[0])], ids[std::size_t(t[1])], ids[std::size_t(t[2])]});
      tcell.push_back(id);
    }
  }
  ComplexMesh m;
  m.vertices.resize(3, Eigen::Index(verts.size()));
  for (std::size_t i = 0; i < verts.size(); ++i) m.vertices.col(Eigen::Index(i)) = verts[i];
  m.triangles.resize(3, Eigen::Index(tris.size()));
  for (std::size_t i = 0; i < tris.size(); ++i)
    for (int k = 0; k < 3; ++k) m.triangles(k, Eigen::Index(i)) = tris[i][std::size_t(k)];
  m.triangle_cell = std::move(tcell);
  m.vertex_cell = std::move(vcell);
  return m;
}

}  // namespace pss
