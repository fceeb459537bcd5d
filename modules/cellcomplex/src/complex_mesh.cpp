// Meshing a cell complex so that its curves stay mesh polylines (complex_mesh.h).
#include <pss/cellcomplex/complex_mesh.h>
#include <pss/common/exceptions.h>
#include <pss/common/neighbor_graph.h>

#include <Eigen/Eigenvalues>
#include <Eigen/Sparse>
#include <Eigen/SparseCholesky>

#include <algorithm>
#include <array>
#include <cmath>
#include <functional>
#include <limits>
#include <map>
#include <utility>
#include <vector>

namespace pss {
namespace {

struct Tri {
  std::array<int, 3> v;
  std::array<int, 3> nb = {-1, -1, -1};  // the triangle across edge (v[k], v[k + 1]), -1 if none
  Eigen::Vector2d centre = Eigen::Vector2d::Zero();
  double r2 = 0.0;
  bool alive = true;
  bool flat = false;  // collinear corners: no circumcircle, never in a cavity, not output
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

/** Bowyer-Watson Delaunay triangulation of \a pts (counter-clockwise triangles), points
 *  inserted in their order. The triangle holding a new point is found by walking across edges
 *  from the last triangle made, and the cavity (the triangles whose circumcircle holds the
 *  point) grows from it across edges; a walk that does not end, or a start whose circumcircle
 *  does not hold the point, falls back to a scan of all triangles. About O(n sqrt n) for
 *  points in a coherent order (a patch's samples) instead of the O(n^2) of scanning every
 *  triangle for every point (a patch of 25 000 vertices took minutes). */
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
  tris.reserve(std::size_t(8) * std::size_t(n) + 16);
  const auto cross = [&](int a, int b, const Eigen::Vector2d& q) {
    const Eigen::Vector2d ab = pts[std::size_t(b)] - pts[std::size_t(a)], aq = q - pts[std::size_t(a)];
    return ab.x() * aq.y() - ab.y() * aq.x();
  };
  const auto make = [&](int a, int b, int c) {  // counter-clockwise (a, b, c)
    Tri t;
    t.v = {a, b, c};
    t.flat = !circumcircle(pts, t.v, t.centre, t.r2);
    tris.push_back(t);
    return int(tris.size()) - 1;
  };
  const auto inCircle = [&](const Tri& t, const Eigen::Vector2d& q) {
    return !t.flat && (q - t.centre).squaredNorm() < t.r2 * (1.0 - 1e-12);
  };
  {
    int a = n, b = n + 1, c = n + 2;
    if (cross(a, b, pts[std::size_t(c)]) < 0) std::swap(b, c);
    make(a, b, c);
  }
  int last = 0;
  std::vector<int> cavity, stack;
  std::vector<std::array<int, 3>> edges;  // boundary edges of the cavity: a, b, the triangle outside (-1: none)
  std::vector<char> in_cavity;
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector2d& q = pts[std::size_t(i)];
    // Locate: walk towards q across the edges it lies beyond.
    int t = last;
    if (!tris[std::size_t(t)].alive) t = -1;
    for (std::size_t steps = 0; t >= 0; ++steps) {
      if (steps > tris.size()) {
        t = -1;
        break;
      }
      const Tri& tr = tris[std::size_t(t)];
      int next = -2;
      for (int k = 0; k < 3; ++k)
        if (cross(tr.v[std::size_t(k)], tr.v[std::size_t((k + 1) % 3)], q) < 0.0) {
          next = tr.nb[std::size_t(k)];
          break;
        }
      if (next == -2) break;  // q is inside or on t
      t = next;               // -1: outside the super-triangle (cannot happen)
    }
    if (t < 0 || !inCircle(tris[std::size_t(t)], q)) {
      t = -1;
      for (std::size_t k = 0; k < tris.size(); ++k)
        if (tris[k].alive && inCircle(tris[k], q)) {
          t = int(k);
          break;
        }
      if (t < 0) continue;  // on no circumcircle (a duplicate point): skipped
    }
    // The cavity, grown across edges from t.
    cavity.clear();
    stack.assign(1, t);
    in_cavity.resize(tris.size(), 0);
    in_cavity[std::size_t(t)] = 1;
    while (!stack.empty()) {
      const int c = stack.back();
      stack.pop_back();
      cavity.push_back(c);
      for (int k = 0; k < 3; ++k) {
        const int o = tris[std::size_t(c)].nb[std::size_t(k)];
        if (o < 0 || in_cavity[std::size_t(o)] || !inCircle(tris[std::size_t(o)], q)) continue;
        in_cavity[std::size_t(o)] = 1;
        stack.push_back(o);
      }
    }
    edges.clear();
    for (int c : cavity) {
      const Tri& tr = tris[std::size_t(c)];
      for (int k = 0; k < 3; ++k) {
        const int o = tr.nb[std::size_t(k)];
        if (o >= 0 && in_cavity[std::size_t(o)]) continue;
        edges.push_back({tr.v[std::size_t(k)], tr.v[std::size_t((k + 1) % 3)], o});
      }
    }
    for (int c : cavity) {
      tris[std::size_t(c)].alive = false;
      in_cavity[std::size_t(c)] = 0;
    }
    // New triangles (a, b, q), in the order of their edges (a, b) as before.
    std::sort(edges.begin(), edges.end());
    const std::size_t first = tris.size();
    for (const auto& e : edges) {
      const int id = make(e[0], e[1], i);
      tris[std::size_t(id)].nb[0] = e[2];
      if (e[2] >= 0) {
        Tri& o = tris[std::size_t(e[2])];
        for (int k = 0; k < 3; ++k)
          if (o.v[std::size_t(k)] == e[1] && o.v[std::size_t((k + 1) % 3)] == e[0]) o.nb[std::size_t(k)] = id;
      }
    }
    // Among the new triangles: edge (b, q) of (a, b, q) borders (b, c, q), edge (q, a) borders (x, a, q).
    for (std::size_t u = first; u < tris.size(); ++u)
      for (std::size_t w = first; w < tris.size(); ++w) {
        if (tris[w].v[0] == tris[u].v[1]) tris[u].nb[1] = int(w);
        if (tris[w].v[1] == tris[u].v[0]) tris[u].nb[2] = int(w);
      }
    last = int(tris.size()) - 1;
    in_cavity.resize(tris.size(), 0);
  }
  for (const Tri& t : tris)
    if (t.alive && !t.flat && t.v[0] < n && t.v[1] < n && t.v[2] < n) out.push_back(t.v);
  return out;
}

/** \a ids (vertex ids) ordered greedily by nearest neighbour, starting nearest to \a from. */
std::vector<int> orderAlong(std::vector<int> ids, const std::vector<Eigen::Vector3d>& verts, Eigen::Vector3d from) {
  std::vector<int> out;
  out.reserve(ids.size());
  while (!ids.empty()) {
    std::size_t best = 0;
    double bd = std::numeric_limits<double>::infinity();
    for (std::size_t k = 0; k < ids.size(); ++k) {
      const double d = (verts[std::size_t(ids[k])] - from).squaredNorm();
      if (d < bd) {
        bd = d;
        best = k;
      }
    }
    out.push_back(ids[best]);
    from = verts[std::size_t(ids[best])];
    ids.erase(ids.begin() + long(best));
  }
  return out;
}

/** The boundary of patch \a patch as closed loops of mesh vertices: each closed curve, and the
 *  open curves chained at their shared end points, each curve's vertices in order along it.
 *  Empty when the open curves do not close up into loops (a dangling curve) or there is no
 *  boundary. */
std::vector<std::vector<int>> boundaryLoops(const CellComplex& cc, const Cell& patch,
                                            const std::vector<Eigen::Vector3d>& verts,
                                            const std::function<const std::vector<int>&(int)>& cellVertices) {
  std::vector<std::vector<int>> loops;
  std::vector<int> open;
  for (int b : patch.boundary) {
    const Cell& c = cc.cell(b);
    if (c.boundary.empty()) {
      const std::vector<int>& v = cellVertices(b);
      if (v.size() < 3) return {};
      loops.push_back(orderAlong(v, verts, verts[std::size_t(v[0])]));
    } else if (c.boundary.size() == 2) {
      open.push_back(b);
    } else {
      return {};
    }
  }
  std::vector<char> used(open.size(), 0);
  for (std::size_t first = 0; first < open.size(); ++first) {
    if (used[first]) continue;
    std::vector<int> loop;
    const int start = cc.cell(open[first]).boundary[0];
    int at = start;
    do {
      std::size_t k = 0;
      while (k < open.size() && (used[k] || (cc.cell(open[k]).boundary[0] != at && cc.cell(open[k]).boundary[1] != at)))
        ++k;
      if (k == open.size()) return {};
      used[k] = 1;
      const Cell& c = cc.cell(open[k]);
      const std::vector<int>& pv = cellVertices(at);
      if (pv.size() != 1) return {};
      loop.push_back(pv[0]);
      for (int v : orderAlong(cellVertices(open[k]), verts, verts[std::size_t(pv[0])])) loop.push_back(v);
      at = c.boundary[0] == at ? c.boundary[1] : c.boundary[0];
    } while (at != start);
    loops.push_back(std::move(loop));
  }
  return loops;
}

/** Even-odd test of \a x against the closed polygons \a loops (indices into \a uv). */
bool insideLoops(const Eigen::Vector2d& x, const std::vector<std::vector<int>>& loops,
                 const std::vector<Eigen::Vector2d>& uv) {
  bool inside = false;
  for (const auto& loop : loops)
    for (std::size_t k = 0, n = loop.size(); k < n; ++k) {
      const Eigen::Vector2d& a = uv[std::size_t(loop[k])];
      const Eigen::Vector2d& b = uv[std::size_t(loop[(k + 1) % n])];
      if ((a.y() > x.y()) != (b.y() > x.y()) && x.x() < a.x() + (x.y() - a.y()) * (b.x() - a.x()) / (b.y() - a.y()))
        inside = !inside;
    }
  return inside;
}

/** Meshless shape-preserving parametrisation [Floater and Reimers 2001, recon]: the loop's
 *  vertices on the unit circle by chord length, every other vertex the weighted mean of its
 *  nearest neighbours (8, made symmetric; weights 1 / distance), a sparse symmetric positive
 *  definite system. \a pts: the patch's vertices, the first \a n_loop of them the loop in
 *  order. False when the system is singular (a group of vertices not connected to the loop). */
bool floaterParameters(const std::vector<Eigen::Vector3d>& pts, std::size_t n_loop, std::vector<Eigen::Vector2d>& uv) {
  const std::size_t n = pts.size();
  uv.assign(n, Eigen::Vector2d::Zero());
  double total = 0.0;
  std::vector<double> arc(n_loop, 0.0);
  for (std::size_t k = 0; k < n_loop; ++k) {
    arc[k] = total;
    total += (pts[(k + 1) % n_loop] - pts[k]).norm();
  }
  if (!(total > 0.0)) return false;
  const double kTwoPi = 6.283185307179586;
  for (std::size_t k = 0; k < n_loop; ++k)
    uv[k] = Eigen::Vector2d(std::cos(kTwoPi * arc[k] / total), std::sin(kTwoPi * arc[k] / total));
  const std::size_t m = n - n_loop;
  if (m == 0) return true;
  // The 8 nearest neighbours: the exact k-nearest-neighbour graph of the common module.
  const int kNeighbours = int(std::min<std::size_t>(8, n - 1));
  std::vector<std::vector<std::pair<int, double>>> adj(n);
  const NeighborGraph knn = kNearestNeighborGraph(pts, kNeighbours, 1);
  for (std::size_t i = 0; i < n; ++i)
    for (const int* it = knn.begin(i); it != knn.end(i); ++it) {
      const int j = *it;
      const double w = 1.0 / std::max((pts[std::size_t(j)] - pts[i]).norm(), 1e-300);
      adj[i].emplace_back(j, w);
      adj[std::size_t(j)].emplace_back(int(i), w);
    }
  std::vector<Eigen::Triplet<double>> trip;
  Eigen::MatrixX2d rhs = Eigen::MatrixX2d::Zero(long(m), 2);
  for (std::size_t i = n_loop; i < n; ++i) {
    std::sort(adj[i].begin(), adj[i].end());
    double diag = 0.0;
    for (std::size_t a = 0; a < adj[i].size(); ++a) {
      if (a > 0 && adj[i][a].first == adj[i][a - 1].first) continue;  // both ways: once
      const int j = adj[i][a].first;
      const double w = adj[i][a].second;
      diag += w;
      if (std::size_t(j) < n_loop)
        rhs.row(long(i - n_loop)) += w * uv[std::size_t(j)].transpose();
      else
        trip.emplace_back(long(i - n_loop), long(std::size_t(j) - n_loop), -w);
    }
    trip.emplace_back(long(i - n_loop), long(i - n_loop), diag);
  }
  const Eigen::Index size = Eigen::Index(m);
  Eigen::SparseMatrix<double> lap(size, size);
  lap.setFromTriplets(trip.begin(), trip.end());
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> solver(lap);
  if (solver.info() != Eigen::Success) return false;
  const Eigen::MatrixX2d x = solver.solve(rhs);
  if (solver.info() != Eigen::Success || !x.allFinite()) return false;
  for (std::size_t i = 0; i < m; ++i) uv[n_loop + i] = x.row(long(i)).transpose();
  return true;
}

/** Edge flips towards the Delaunay criterion measured on the surface (the angles of the 3-D
 *  triangles): an interior edge whose two opposite angles sum to more than pi is flipped when
 *  its quadrilateral is strictly convex in \a uv, so the triangulation stays an embedding of
 *  the parametrisation. Undoes the shear of a distorting parametrisation. \a tris index \a p
 *  and \a uv. */
void flipTowardsSurfaceDelaunay(std::vector<std::array<int, 3>>& tris, const std::vector<Eigen::Vector3d>& p,
                                const std::vector<Eigen::Vector2d>& uv) {
  const auto angleAt = [&](int apex, int a, int b) {
    const Eigen::Vector3d u = p[std::size_t(a)] - p[std::size_t(apex)], v = p[std::size_t(b)] - p[std::size_t(apex)];
    return std::atan2(u.cross(v).norm(), u.dot(v));
  };
  const auto cross2 = [&](int o, int a, int b) {
    const Eigen::Vector2d u = uv[std::size_t(a)] - uv[std::size_t(o)], v = uv[std::size_t(b)] - uv[std::size_t(o)];
    return u.x() * v.y() - u.y() * v.x();
  };
  const std::size_t max_flips = 20 * tris.size() + 100;  // the Delaunay flip sequence is finite; a guard
  std::size_t flips = 0;
  bool changed = true;
  while (changed && flips < max_flips) {
    changed = false;
    std::map<std::pair<int, int>, std::vector<std::pair<int, int>>> edge_tris;  // edge -> (triangle, corner opposite)
    for (std::size_t t = 0; t < tris.size(); ++t)
      for (int k = 0; k < 3; ++k) {
        const int a = tris[t][std::size_t(k)], b = tris[t][std::size_t((k + 1) % 3)];
        edge_tris[{std::min(a, b), std::max(a, b)}].emplace_back(int(t), (k + 2) % 3);
      }
    std::vector<char> touched(tris.size(), 0);
    for (const auto& e : edge_tris) {
      if (e.second.size() != 2) continue;
      const int t0 = e.second[0].first, t1 = e.second[1].first;
      if (touched[std::size_t(t0)] || touched[std::size_t(t1)]) continue;
      const int a = e.first.first, b = e.first.second;
      const int c = tris[std::size_t(t0)][std::size_t(e.second[0].second)];
      const int d = tris[std::size_t(t1)][std::size_t(e.second[1].second)];
      if (c == d) continue;
      if (angleAt(c, a, b) + angleAt(d, a, b) <= 3.14159265358979323846 + 1e-9) continue;
      // Convex in uv: c and d on opposite sides of a-b, a and b on opposite sides of c-d.
      if (!(cross2(c, d, a) * cross2(c, d, b) < 0.0) || !(cross2(a, b, c) * cross2(a, b, d) < 0.0)) continue;
      // New triangles (c, d, a) and (d, c, b), counter-clockwise in uv like the old ones.
      std::array<int, 3> n0{c, d, a}, n1{d, c, b};
      if (cross2(n0[0], n0[1], n0[2]) < 0.0) std::swap(n0[1], n0[2]);
      if (cross2(n1[0], n1[1], n1[2]) < 0.0) std::swap(n1[1], n1[2]);
      tris[std::size_t(t0)] = n0;
      tris[std::size_t(t1)] = n1;
      touched[std::size_t(t0)] = touched[std::size_t(t1)] = 1;
      changed = true;
      ++flips;
    }
  }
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
    std::vector<Eigen::Vector3d> normals;  // of the interior vertices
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
      normals.push_back(r.normal);
    }
    if (ids.size() < 3) continue;
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (int v : ids) mean += verts[std::size_t(v)];
    mean /= double(ids.size());
    Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
    for (int v : ids) cov += (verts[std::size_t(v)] - mean) * (verts[std::size_t(v)] - mean).transpose();
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(cov);
    // The plane to triangulate in: the principal plane of the vertices, or the plane normal
    // to the mean of the interior normals (signs aligned, twice) if that makes the patch
    // steeper nowhere; its steepest interior normal decides whether the patch is a height
    // field over it.
    Eigen::Vector3d u = es.eigenvectors().col(2), w = es.eigenvectors().col(1);
    const auto steepest = [&normals](const Eigen::Vector3d& a) {
      double c = 1.0;
      for (const Eigen::Vector3d& n : normals) c = std::min(c, std::abs(n.dot(a)));
      return c;
    };
    Eigen::Vector3d axis = es.eigenvectors().col(0);
    double min_cos = steepest(axis);
    Eigen::Vector3d a = axis;
    for (int round = 0; round < 2 && !normals.empty(); ++round) {
      Eigen::Vector3d sum = Eigen::Vector3d::Zero();
      for (const Eigen::Vector3d& n : normals) sum += n.dot(a) < 0.0 ? Eigen::Vector3d(-n) : n;
      if (!(sum.norm() > 0.0)) break;
      a = sum.normalized();
      const double c = steepest(a);
      if (c > min_cos) {
        min_cos = c;
        axis = a;
        u = axis.unitOrthogonal();
        w = axis.cross(u);
      }
    }
    std::vector<Eigen::Vector2d> uv;
    // Steeper than 70 degrees somewhere: projected, the steep part folds or crowds, and the
    // Delaunay triangles there span the patch (measured on the fandisk: a patch whose
    // normals turn by more than 90 degrees lost 13% of its triangles and stood up the rest
    // near its curves). Such a patch with one boundary loop is triangulated in its meshless
    // parametrisation instead [recon].
    const double kHeightFieldCos = 0.34202014332566871;  // cos 70 deg
    bool parametrised = false;
    std::vector<std::vector<int>> loops = boundaryLoops(cc, patch, verts, boundaryVertices);
    {
      std::vector<int> all;  // the loops must hold the boundary vertices, each once
      for (const auto& l : loops) all.insert(all.end(), l.begin(), l.end());
      std::sort(all.begin(), all.end());
      if (all != std::vector<int>(ids.begin(), ids.begin() + long(n_boundary))) loops.clear();
    }
    if (min_cos < kHeightFieldCos && loops.size() == 1) {
      const std::vector<int>& loop = loops[0];
      {
        std::vector<int> order = loop;
        order.insert(order.end(), ids.begin() + long(n_boundary), ids.end());
        std::vector<Eigen::Vector3d> pts;
        for (int v : order) pts.push_back(verts[std::size_t(v)]);
        if (floaterParameters(pts, loop.size(), uv)) {
          ids = order;
          parametrised = true;
        } else {
          uv.clear();
        }
      }
    }
    if (uv.empty())
      for (int v : ids) {
        const Eigen::Vector3d d = verts[std::size_t(v)] - mean;
        uv.emplace_back(d.dot(u), d.dot(w));
      }
    // The loops in uv positions (indices into ids), for the planar triangulations: a Delaunay
    // triangle outside them (across a concave stretch of the boundary) is not on the patch,
    // even where its centroid projects onto it.
    std::vector<std::vector<int>> loops_uv;
    if (!parametrised && !loops.empty()) {
      std::map<int, int> slot;
      for (std::size_t k = 0; k < ids.size(); ++k) slot[ids[k]] = int(k);
      for (const auto& l : loops) {
        loops_uv.emplace_back();
        for (int v : l) loops_uv.back().push_back(slot[v]);
      }
    }
    std::vector<std::array<int, 3>> kept;  // indices into ids and uv
    for (const auto& t : delaunay(uv)) {
      const Eigen::Vector3d a = verts[std::size_t(ids[std::size_t(t[0])])], b = verts[std::size_t(ids[std::size_t(t[1])])],
                            c = verts[std::size_t(ids[std::size_t(t[2])])];
      const double longest = std::max({(a - b).norm(), (b - c).norm(), (c - a).norm()});
      if (!(longest < 2.0 * patch.h)) continue;
      if (!loops_uv.empty() &&
          !insideLoops((uv[std::size_t(t[0])] + uv[std::size_t(t[1])] + uv[std::size_t(t[2])]) / 3.0, loops_uv, uv))
        continue;
      const CellProjection r = cc.projectOntoCell(id, (a + b + c) / 3.0);
      if (r.status != PointStatus::Ok || r.cell != id) continue;
      kept.push_back(t);
    }
    if (parametrised) {
      // The parametrisation shears (a loop on a circle): Delaunay there is not Delaunay on
      // the patch, whose triangles then span two rows of samples.
      std::vector<Eigen::Vector3d> pts;
      for (int v : ids) pts.push_back(verts[std::size_t(v)]);
      flipTowardsSurfaceDelaunay(kept, pts, uv);
    }
    for (const auto& t : kept) {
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
