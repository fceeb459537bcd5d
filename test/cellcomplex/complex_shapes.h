#pragma once
// Analytic cell complexes shared by the cell-complex tests (test layer only).
#include <pss/cellcomplex/cell_complex.h>

#include <cmath>
#include <utility>
#include <vector>

namespace pss {
namespace test {

using V3c = Eigen::Vector3d;

/** A curve cell from samples at a + (b - a) t for t in \a ts, bounded by \a bounds. */
inline int addSegment(pss::CellComplex& cc, const V3c& a, const V3c& b, const std::vector<double>& ts, double h,
               std::vector<int> bounds) {
  pss::Cell c;
  c.dim = 1;
  c.h = h;
  for (double t : ts) c.samples.emplace_back(V3c(a + (b - a) * t));
  c.boundary = std::move(bounds);
  return cc.addCell(std::move(c));
}

inline std::vector<double> interiorParams(int n) {  // (1..n) / (n + 1)
  std::vector<double> t;
  for (int i = 1; i <= n; ++i) t.push_back(double(i) / double(n + 1));
  return t;
}

/** The unit cube [0, 1]^3: 8 points, 12 straight curves, 6 planar faces, h = 0.25. */
struct Cube {
  pss::CellComplex cc;
  std::vector<int> edge_ids;
  std::vector<std::pair<int, int>> edge_ends;
  std::vector<int> face_ids;
  explicit Cube(int samples_per_edge = 9) {
    for (int i = 0; i < 8; ++i) cc.addPoint(corner(i), 0.25);
    // Edges: corner pairs differing in one bit.
    for (int i = 0; i < 8; ++i)
      for (int bit = 0; bit < 3; ++bit) {
        const int j = i | (1 << bit);
        if (j == i) continue;
        edge_ends.push_back({i, j});
        edge_ids.push_back(addSegment(cc, corner(i), corner(j), interiorParams(samples_per_edge), 0.25, {i, j}));
      }
    // Faces: axis a fixed at value v; samples on the 9 x 9 interior grid.
    for (int a = 0; a < 3; ++a)
      for (int v = 0; v < 2; ++v) {
        pss::Cell f;
        f.dim = 2;
        f.h = 0.25;
        const int b = (a + 1) % 3, c = (a + 2) % 3;
        for (int i = 1; i <= 9; ++i)
          for (int j = 1; j <= 9; ++j) {
            V3c p;
            p(a) = v;
            p(b) = 0.1 * i;
            p(c) = 0.1 * j;
            f.samples.emplace_back(p);
          }
        for (std::size_t e = 0; e < edge_ends.size(); ++e) {
          const V3c p = corner(edge_ends[e].first), q = corner(edge_ends[e].second);
          if (p(a) == v && q(a) == v) f.boundary.push_back(edge_ids[e]);
        }
        face_ids.push_back(cc.addCell(std::move(f)));
      }
    cc.build();
  }
  static V3c corner(int i) { return V3c(i & 1, (i >> 1) & 1, (i >> 2) & 1); }
  int edgeBetween(int i, int j) const {
    for (std::size_t e = 0; e < edge_ends.size(); ++e)
      if ((edge_ends[e].first == i && edge_ends[e].second == j) || (edge_ends[e].first == j && edge_ends[e].second == i))
        return edge_ids[e];
    return -1;
  }
};


/** The unit square [0, 1]^2 x {0}: 4 corner points, 4 straight curves (9 interior samples
 *  each), one patch on the 9 x 9 interior grid; h = 0.25 everywhere. */
inline pss::CellComplex unitSquare() {
  pss::CellComplex cc;
  const V3c p[4] = {V3c(0, 0, 0), V3c(1, 0, 0), V3c(1, 1, 0), V3c(0, 1, 0)};
  for (const V3c& c : p) cc.addPoint(c, 0.25);
  std::vector<int> curves;
  for (int k = 0; k < 4; ++k) curves.push_back(addSegment(cc, p[k], p[(k + 1) % 4], interiorParams(9), 0.25, {k, (k + 1) % 4}));
  pss::Cell f;
  f.dim = 2;
  f.h = 0.25;
  for (int i = 1; i <= 9; ++i)
    for (int j = 1; j <= 9; ++j) f.samples.emplace_back(V3c(0.1 * i, 0.1 * j, 0.0));
  f.boundary = curves;
  cc.addCell(std::move(f));
  cc.build();
  return cc;
}

/** The side of the cylinder of radius \a R about the z axis between z = 0 and z = 1: two
 *  closed circles of 64 samples (h = hc), the patch of 10 staggered rows of 64 (h = hs). */
struct CylinderSide {
  pss::CellComplex cc;
  int circle[2] = {-1, -1};
  int patch = -1;
  explicit CylinderSide(double R = 1.0, double hc = 0.3, double hs = 0.3, int n_around = 64) {
    const double pi = 3.14159265358979323846;
    for (int k = 0; k < 2; ++k) {
      pss::Cell c;
      c.dim = 1;
      c.h = hc;
      c.closed = true;
      for (int i = 0; i < n_around; ++i) {
        const double a = 2 * pi * i / n_around;
        c.samples.emplace_back(V3c(R * std::cos(a), R * std::sin(a), double(k)));
      }
      circle[k] = cc.addCell(std::move(c));
    }
    pss::Cell side;
    side.dim = 2;
    side.h = hs;
    for (int row = 0; row < 10; ++row)
      for (int i = 0; i < n_around; ++i) {
        const double a = 2 * pi * (i + 0.5 * (row % 2)) / n_around;
        side.samples.emplace_back(V3c(R * std::cos(a), R * std::sin(a), 0.05 + 0.1 * row));
      }
    side.boundary = {circle[0], circle[1]};
    patch = cc.addCell(std::move(side));
    cc.build();
  }
};

}  // namespace test
}  // namespace pss
