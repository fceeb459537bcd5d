// The figure configurations of seed ch. 9 (issue 14): the icosahedron with and without tangent
// constraints (Fig. 9.7), a patch bounded by one closed curve (Fig. 9.3: a spherical cap), a
// Moebius strip bounded by one closed curve (non-orientable), and the cone of Fig. 9.8.
#include <pss/cellcomplex/cell_complex.h>
#include <pss/common/status.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <utility>
#include <vector>

namespace {

using pss::Cell;
using pss::CellComplex;
using pss::CellProjection;
using pss::PointStatus;
using V3 = Eigen::Vector3d;
const double kPi = 3.14159265358979323846;

double degrees(const V3& a, const V3& b) { return std::acos(std::min(1.0, std::abs(a.dot(b)))) * 180.0 / kPi; }

// ---------------------------------------------------------------------------------------
// Fig. 9.7: the icosahedron inscribed in the unit sphere, 12 points, 30 straight curves with 4
// interior samples each, 20 flat faces with 15 interior samples each. Without constraints every
// face reproduces its plane, so across an edge the normal jumps by the icosahedron's dihedral
// supplement, 180 - 138.19 = 41.81 deg. With the radial normal prescribed on the curve samples
// and in the points (9.3.1, 9.3.2), both faces take the curve's normal at the curve: the jump
// goes to zero as the curve is approached.

struct Icosahedron {
  CellComplex cc;
  std::vector<V3> v;
  std::vector<std::pair<int, int>> edges;  // vertex pairs
  std::vector<int> edge_cell;
  std::vector<std::array<int, 3>> faces;  // vertex triples
  std::vector<int> face_cell;
  std::vector<std::array<int, 3>> face_edges;  // indices into edges

  explicit Icosahedron(bool constrained, double h = 0.45) {
    const double phi = 0.5 * (1.0 + std::sqrt(5.0));
    for (double s : {-1.0, 1.0})
      for (double t : {-1.0, 1.0}) {
        v.push_back(V3(0, s, t * phi).normalized());
        v.push_back(V3(s, t * phi, 0).normalized());
        v.push_back(V3(t * phi, 0, s).normalized());
      }
    const double edge_len = 2.0 / std::sqrt(1.0 + phi * phi);  // 2 / |(0, 1, phi)|
    for (int i = 0; i < 12; ++i) {
      pss::Cell p;
      p.dim = 0;
      p.h = h;
      p.samples.emplace_back(v[std::size_t(i)], constrained ? v[std::size_t(i)] : V3::Zero());
      cc.addCell(p);
    }
    for (int i = 0; i < 12; ++i)
      for (int j = i + 1; j < 12; ++j) {
        if (std::abs((v[std::size_t(i)] - v[std::size_t(j)]).norm() - edge_len) > 1e-9) continue;
        Cell c;
        c.dim = 1;
        c.h = h;
        for (int k = 1; k <= 4; ++k) {
          const V3 p = v[std::size_t(i)] + (v[std::size_t(j)] - v[std::size_t(i)]) * (k / 5.0);
          c.samples.emplace_back(p, constrained ? V3(p.normalized()) : V3::Zero());
        }
        c.boundary = {i, j};
        edges.push_back({i, j});
        edge_cell.push_back(cc.addCell(c));
      }
    const auto edgeOf = [&](int a, int b) {
      for (std::size_t e = 0; e < edges.size(); ++e)
        if ((edges[e].first == a && edges[e].second == b) || (edges[e].first == b && edges[e].second == a)) return int(e);
      return -1;
    };
    for (int i = 0; i < 12; ++i)
      for (int j = i + 1; j < 12; ++j)
        for (int k = j + 1; k < 12; ++k) {
          const int a = edgeOf(i, j), b = edgeOf(j, k), c = edgeOf(i, k);
          if (a < 0 || b < 0 || c < 0) continue;
          Cell f;
          f.dim = 2;
          f.h = h;
          const int n = 7;  // barycentric grid, interior points only: 15 samples
          for (int x = 1; x < n; ++x)
            for (int y = 1; x + y < n; ++y) {
              const int z = n - x - y;
              f.samples.emplace_back(V3((x * v[std::size_t(i)] + y * v[std::size_t(j)] + z * v[std::size_t(k)]) / n));
            }
          f.boundary = {edge_cell[std::size_t(a)], edge_cell[std::size_t(b)], edge_cell[std::size_t(c)]};
          faces.push_back({i, j, k});
          face_edges.push_back({a, b, c});
          face_cell.push_back(cc.addCell(f));
        }
    cc.build();
  }
};

/** Per edge and parameter: the angle between the normals of the two faces at distance eps
 *  from the curve on either side. Returns the largest, and the smallest in \a least. */
double normalJump(const Icosahedron& ico, double eps, double& least, int& failed) {
  double most = 0.0;
  least = 180.0;
  failed = 0;
  for (std::size_t e = 0; e < ico.edges.size(); ++e) {
    std::vector<int> adjacent;
    for (std::size_t f = 0; f < ico.faces.size(); ++f)
      for (int k = 0; k < 3; ++k)
        if (ico.face_edges[f][std::size_t(k)] == int(e)) adjacent.push_back(int(f));
    if (adjacent.size() != 2) {
      ++failed;
      continue;
    }
    const V3 a = ico.v[std::size_t(ico.edges[e].first)], b = ico.v[std::size_t(ico.edges[e].second)];
    for (double t : {0.35, 0.5, 0.65}) {
      const V3 q = a + t * (b - a);
      V3 n[2];
      bool ok = true;
      for (int s = 0; s < 2; ++s) {
        const auto& tri = ico.faces[std::size_t(adjacent[std::size_t(s)])];
        const V3 centroid = (ico.v[std::size_t(tri[0])] + ico.v[std::size_t(tri[1])] + ico.v[std::size_t(tri[2])]) / 3.0;
        V3 in = centroid - q;
        const V3 dir = (b - a).normalized();
        in = (in - dir * dir.dot(in)).normalized();
        const CellProjection r = ico.cc.projectOntoCell(ico.face_cell[std::size_t(adjacent[std::size_t(s)])], q + eps * in);
        if (r.status != PointStatus::Ok || r.dim != 2) {
          ok = false;
          break;
        }
        n[s] = r.normal;
      }
      if (!ok) {
        ++failed;
        continue;
      }
      const double jump = degrees(n[0], n[1]);
      most = std::max(most, jump);
      least = std::min(least, jump);
    }
  }
  return most;
}

TEST(ComplexFigures, IcosahedronTangentConstraintsMakeTheEdgesSmooth) {
  const Icosahedron plain(false), smooth(true);
  ASSERT_EQ(plain.edges.size(), 30u);
  ASSERT_EQ(plain.faces.size(), 20u);
  const double dihedral_supplement = 180.0 - std::acos(-std::sqrt(5.0) / 3.0) * 180.0 / kPi;  // 41.81
  for (double eps : {0.01, 0.003}) {
    double least_plain, least_smooth;
    int failed_plain, failed_smooth;
    const double most_plain = normalJump(plain, eps, least_plain, failed_plain);
    const double most_smooth = normalJump(smooth, eps, least_smooth, failed_smooth);
    std::printf("icosahedron, %g from the curve: normal jump without constraints %.3f..%.3f deg (dihedral supplement "
                "%.3f), with %.3f..%.3f deg; %d / %d failed\n",
                eps, least_plain, most_plain, dihedral_supplement, least_smooth, most_smooth, failed_plain, failed_smooth);
    EXPECT_EQ(failed_plain, 0);
    EXPECT_EQ(failed_smooth, 0);
    // Flat faces: the jump is the dihedral supplement, to rounding.
    EXPECT_NEAR(least_plain, dihedral_supplement, 1e-6);
    EXPECT_NEAR(most_plain, dihedral_supplement, 1e-6);
    if (eps < 0.005) EXPECT_LT(most_smooth, 1.0);
  }
}

// ---------------------------------------------------------------------------------------
// Fig. 9.3: a patch bounded by one closed curve (no 0-cells): the spherical cap of the unit
// sphere above z = 0.8, bounded by the circle of radius 0.6 at z = 0.8.

TEST(ComplexFigures, ClosedCurveBoundsACap) {
  const double h = 0.3, rim = 0.6, zr = 0.8;
  CellComplex cc;
  Cell c;
  c.dim = 1;
  c.h = h;
  c.closed = true;
  for (int i = 0; i < 60; ++i) {
    const double a = 2 * kPi * i / 60;
    c.samples.emplace_back(V3(rim * std::cos(a), rim * std::sin(a), zr));
  }
  const int circle = cc.addCell(c);
  Cell f;
  f.dim = 2;
  f.h = h;
  for (int ring = 0; ring < 6; ++ring) {  // polar angles up to just inside the rim
    const double theta = std::asin(rim) * ring / 6.0;
    const int n = ring == 0 ? 1 : 6 * ring;
    for (int i = 0; i < n; ++i) {
      const double a = 2 * kPi * (i + 0.5 * (ring % 2)) / n;
      f.samples.emplace_back(V3(std::sin(theta) * std::cos(a), std::sin(theta) * std::sin(a), std::cos(theta)));
    }
  }
  f.boundary = {circle};
  const int cap = cc.addCell(f);
  cc.build();
  // Bias [derived as in the cylinder test]: the circle (radius 0.6) shrinks by h^2 / (22 x 0.6)
  // and the cap (radius 1) sinks by about h^2 / 12 (the disc moment per axis, both directions
  // curved): 1.5 x the larger.
  const double bias = 1.5 * std::max(h * h / (22 * rim), h * h / 12.0);
  int on_cap = 0, on_curve = 0;
  double worst = 0.0;
  for (int i = 0; i < 24; ++i) {
    const double a = 2 * kPi * (i + 0.3) / 24;
    for (double r : {0.0, 0.2, 0.4, 0.55, 0.65, 0.72})
      for (double dz : {-0.05, 0.0, 0.05}) {
        const double zs = r < 1 ? std::sqrt(1 - r * r) : 0;
        const V3 x(r * std::cos(a), r * std::sin(a), zs + dz);
        const CellProjection p = cc.project(x);
        ASSERT_EQ(p.status, PointStatus::Ok) << r << " " << dz;
        const double rr = std::hypot(p.point.x(), p.point.y());
        if (p.cell == cap) {
          ++on_cap;
          worst = std::max(worst, std::abs(p.point.norm() - 1.0));
          EXPECT_NEAR(p.point.norm(), 1.0, bias);
          EXPECT_LE(rr, rim + 1e-9);  // nothing of the cap outside its rim's half-space
          EXPECT_GE(p.point.z(), zr - 1e-9);
        } else {
          ++on_curve;
          EXPECT_EQ(p.cell, circle);
          EXPECT_NEAR(rr, rim, bias);
          EXPECT_NEAR(p.point.z(), zr, 1e-9);  // the samples' plane
        }
        if (r >= 0.65) EXPECT_NEAR(rr, rim, bias) << "beyond the rim: on the curve";
        if (r <= 0.4) EXPECT_EQ(p.cell, cap);
      }
  }
  std::printf("cap: %d on the cap (worst radial offset %.4f, bound %.4f), %d on the closed curve\n", on_cap, worst, bias,
              on_curve);
}

// ---------------------------------------------------------------------------------------
// A Moebius strip bounded by one closed curve (non-orientable): centre circle of radius 1,
// half-width w; p(u, v) = ((1 + v cos(u/2)) cos u, (1 + v cos(u/2)) sin u, v sin(u/2)). Its
// boundary v = w, u in [0, 4 pi), is one closed curve.

V3 moebius(double u, double v) {
  const double r = 1.0 + v * std::cos(0.5 * u);
  return V3(r * std::cos(u), r * std::sin(u), v * std::sin(0.5 * u));
}

V3 moebiusNormal(double u, double v) {
  const double e = 1e-6;
  const V3 du = (moebius(u + e, v) - moebius(u - e, v)) / (2 * e), dv = (moebius(u, v + e) - moebius(u, v - e)) / (2 * e);
  return du.cross(dv).normalized();
}

/** Distance of x to the strip |v| <= w (a dense parameter grid, then a local refinement). */
double moebiusDistance(const V3& x, double w) {
  double best = std::numeric_limits<double>::infinity(), bu = 0, bv = 0;
  for (int i = 0; i < 720; ++i)
    for (int j = 0; j <= 30; ++j) {
      const double u = 2 * kPi * i / 720, v = -w + 2 * w * j / 30;
      const double d = (moebius(u, v) - x).squaredNorm();
      if (d < best) best = d, bu = u, bv = v;
    }
  for (double step = 2 * kPi / 720; step > 1e-9; step *= 0.5)
    for (int k = 0; k < 4; ++k) {
      const double cand[4][2] = {{bu + step, bv}, {bu - step, bv}, {bu, std::min(w, bv + step)}, {bu, std::max(-w, bv - step)}};
      for (const auto& c : cand) {
        const double d = (moebius(c[0], c[1]) - x).squaredNorm();
        if (d < best) best = d, bu = c[0], bv = c[1];
      }
    }
  return std::sqrt(best);
}

TEST(ComplexFigures, MoebiusStripBoundedByOneClosedCurve) {
  const double w = 0.3, h = 0.3;
  CellComplex cc;
  Cell c;
  c.dim = 1;
  c.h = h;
  c.closed = true;
  for (int i = 0; i < 160; ++i) c.samples.emplace_back(moebius(4 * kPi * i / 160, w));
  const int edge = cc.addCell(c);
  Cell f;
  f.dim = 2;
  f.h = h;
  for (int i = 0; i < 72; ++i)
    for (int j = 1; j <= 5; ++j) f.samples.emplace_back(moebius(2 * kPi * (i + 0.5 * (j % 2)) / 72, -w + 2 * w * j / 6));
  f.boundary = {edge};
  const int strip = cc.addCell(f);
  cc.build();
  // Bias bound [derived as for the cylinder]: 1.5 x h^2 / (24 rho), rho = 1 - w the smallest
  // radius of the centre circle's parallels (the strip's twist bends it less than that).
  const double bias = 1.5 * h * h / (24 * (1 - w));
  double worst = 0.0;
  int on_strip = 0;
  for (int i = 0; i < 40; ++i) {
    const double u = 2 * kPi * (i + 0.37) / 40;
    for (double v : {-0.2, 0.0, 0.15})
      for (double d : {-0.04, 0.03}) {
        const V3 x = moebius(u, v) + d * moebiusNormal(u, v);
        const CellProjection p = cc.project(x);
        ASSERT_EQ(p.status, PointStatus::Ok) << u << " " << v;
        EXPECT_EQ(p.cell, strip);
        ++on_strip;
        const double dist = moebiusDistance(p.point, w);
        worst = std::max(worst, dist);
        EXPECT_LT(dist, bias) << u << " " << v;
        EXPECT_GT(std::abs(p.normal.dot(moebiusNormal(u, v))), std::cos(5 * kPi / 180));
      }
    // Beyond the boundary, in the tangent plane: on the one closed curve.
    const V3 out = moebius(u, 1.4 * w);
    const CellProjection b = cc.project(out);
    ASSERT_EQ(b.status, PointStatus::Ok);
    // On the curve: reported as the curve, or as the strip at a point of its boundary (the
    // repeated sweep at q_j finds the strip interpolating it there, at distance ~0).
    const CellProjection onto = cc.projectOntoCell(edge, b.point);
    ASSERT_EQ(onto.status, PointStatus::Ok);
    EXPECT_EQ(onto.cell, edge);
    EXPECT_LT((onto.point - b.point).norm(), 1e-9 * h) << u << " landed on " << b.cell;
    EXPECT_LT(moebiusDistance(b.point, w), bias);
  }
  // Non-orientable: the strip's (unsigned) normals, carried continuously once around the
  // centre circle, come back reversed.
  V3 carried = V3::Zero(), first = V3::Zero();
  for (int k = 0; k <= 120; ++k) {
    const CellProjection p = cc.project(moebius(2 * kPi * k / 120, 0.0) + 0.01 * moebiusNormal(2 * kPi * k / 120, 0.0));
    ASSERT_EQ(p.status, PointStatus::Ok);
    V3 n = p.normal;
    if (k == 0) first = n;
    else if (n.dot(carried) < 0) n = -n;
    if (k > 0) EXPECT_GT(n.dot(carried), std::cos(10 * kPi / 180));  // a continuous field
    carried = n;
  }
  EXPECT_LT(carried.dot(first), -0.99);
  std::printf("moebius: %d projections on the strip, worst distance %.4f (bound %.4f); carried normal . first %.4f\n",
              on_strip, worst, bias, carried.dot(first));
}

// ---------------------------------------------------------------------------------------
// Fig. 9.8: a cone (tip (0, 0, 1), rim the unit circle at z = 0, half-angle 45 deg) from 8
// triangular cells around the tip; every curve sampled with one point, every face with three,
// all on the cone; the cone's normals prescribed on the curve samples and the rim points, none
// at the tip. Across the generators the surface is then tangent continuous in the limit, against
// the faceted jump without constraints.

struct Cone {
  CellComplex cc;
  std::vector<int> side, face;  // the 8 generator curves, the 8 faces (face k between side k and k + 1)
  static V3 at(double a, double s) { return V3(s * std::cos(a), s * std::sin(a), 1.0 - s); }  // s = 1: the rim
  static V3 normal(double a) { return V3(std::cos(a), std::sin(a), 1.0).normalized(); }
  explicit Cone(bool constrained, double h = 0.9) {
    const double step = 2 * kPi / 8;
    const int tip = cc.addPoint(V3(0, 0, 1), h);
    std::vector<int> rim;
    for (int i = 0; i < 8; ++i) {
      Cell p;
      p.dim = 0;
      p.h = h;
      p.samples.emplace_back(at(i * step, 1.0), constrained ? normal(i * step) : V3::Zero());
      rim.push_back(cc.addCell(p));
    }
    const auto curve = [&](const V3& p, const V3& n, std::vector<int> bounds) {
      Cell c;
      c.dim = 1;
      c.h = h;
      c.samples.emplace_back(p, constrained ? n : V3::Zero());
      c.boundary = std::move(bounds);
      return cc.addCell(c);
    };
    for (int i = 0; i < 8; ++i) side.push_back(curve(at(i * step, 0.5), normal(i * step), {tip, rim[std::size_t(i)]}));
    std::vector<int> arc;
    for (int i = 0; i < 8; ++i)
      arc.push_back(curve(at((i + 0.5) * step, 1.0), normal((i + 0.5) * step), {rim[std::size_t(i)], rim[std::size_t((i + 1) % 8)]}));
    for (int i = 0; i < 8; ++i) {
      Cell f;
      f.dim = 2;
      f.h = h;
      const double m = (i + 0.5) * step;
      f.samples.emplace_back(at(m, 0.35));
      f.samples.emplace_back(at(m - 0.25 * step, 0.7));
      f.samples.emplace_back(at(m + 0.25 * step, 0.7));
      f.boundary = {side[std::size_t(i)], side[std::size_t((i + 1) % 8)], arc[std::size_t(i)]};
      face.push_back(cc.addCell(f));
    }
    cc.build();
  }
};

/** The normal jump across generator i at s (distance from the tip over the rim's, 1 at the
 *  rim), eps either side of it; NaN when a projection fails. */
double coneJump(const Cone& cone, int i, double s, double eps) {
  const double a = i * 2 * kPi / 8;
  const V3 q = Cone::at(a, s);
  const V3 across = V3(-std::sin(a), std::cos(a), 0.0);  // tangent to the cone, normal to the generator
  const CellProjection p0 = cone.cc.projectOntoCell(cone.face[std::size_t((i + 7) % 8)], q - eps * across);
  const CellProjection p1 = cone.cc.projectOntoCell(cone.face[std::size_t(i)], q + eps * across);
  if (p0.status != PointStatus::Ok || p1.status != PointStatus::Ok || p0.dim != 2 || p1.dim != 2)
    return std::numeric_limits<double>::quiet_NaN();
  return degrees(p0.normal, p1.normal);
}

TEST(ComplexFigures, ConeIsSmoothAcrossItsGenerators) {
  // With the normals prescribed, the frames at a generator tend to its normal as it is
  // approached, but only as 1 / ln(r / h)^2 (the weight omega of the constraint against the
  // other curve of the face, whose constraint differs by 45 deg): slowest near the tip, where
  // the faces are narrow (the seed: "the edges are more visible towards the top"). Measured
  // at 0.001 from the generator: 2.2 deg at s = 0.3, 0.77 at 0.5, 0.48 at 0.7; without
  // constraints the facets meet at 23-27 deg.
  const Cone smooth(true), plain(false);
  double worst_plain = 180.0;
  for (int i = 0; i < 8; ++i)
    for (double s : {0.3, 0.5, 0.7}) {
      const double far = coneJump(smooth, i, s, 0.01), near = coneJump(smooth, i, s, 0.001);
      ASSERT_TRUE(std::isfinite(far) && std::isfinite(near)) << i << " " << s;
      EXPECT_LT(near, far) << "the jump shrinks towards the curve: " << i << " " << s;
      EXPECT_LT(near, s >= 0.5 ? 1.0 : 3.0) << i << " " << s;
      const double flat = coneJump(plain, i, s, 0.001);
      ASSERT_TRUE(std::isfinite(flat));
      worst_plain = std::min(worst_plain, flat);
      if (i == 0) std::printf("cone, s = %.1f: normal jump %.3f deg at 0.01, %.3f at 0.001 from the generator; %.3f without constraints\n", s, far, near, flat);
    }
  EXPECT_GT(worst_plain, 20.0);
  // The tip has no constraint: the faces still meet in it (a cone point, not a smooth one).
  const CellProjection t = smooth.cc.project(V3(0.01, 0.02, 1.05));
  ASSERT_EQ(t.status, PointStatus::Ok);
  EXPECT_LT((t.point - V3(0, 0, 1)).norm(), 1e-9);
}
}  // namespace
