// Trimming a patch by a closed curve drawn on it (seed Fig. 9.10, issue 14): a plane square
// trimmed by a circle to a disc, a hole, a split; a cap cut from a closed sphere; a hole in a
// fandisk patch; bad input.
#include <pss/cellcomplex/cell_complex.h>
#include <pss/cellcomplex/complex_mesh.h>
#include <pss/cellcomplex/mesh_complex.h>
#include <pss/cellcomplex/trim.h>
#include <pss/common/exceptions.h>
#include <pss/common/status.h>
#include <pss/io/triangle_mesh_io.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <string>
#include <utility>
#include <vector>

namespace {

using pss::Cell;
using pss::CellComplex;
using pss::CellProjection;
using pss::PointStatus;
using pss::TrimKeep;
using V3 = Eigen::Vector3d;
const double kPi = 3.14159265358979323846;

// The unit square [0, 1]^2 x {0} sampled on a grid of spacing 0.025 (the patch: the 39 x 39
// interior nodes), bounded by 4 corner points and 4 straight curves; h = 0.08 everywhere.
constexpr double kSpacing = 0.025, kH = 0.08;
CellComplex fineSquare() {
  CellComplex cc;
  const V3 p[4] = {V3(0, 0, 0), V3(1, 0, 0), V3(1, 1, 0), V3(0, 1, 0)};
  for (const V3& c : p) cc.addPoint(c, kH);
  std::vector<int> curves;
  for (int k = 0; k < 4; ++k) {
    Cell c;
    c.dim = 1;
    c.h = kH;
    for (int i = 1; i < 40; ++i) c.samples.emplace_back(V3(p[k] + (p[(k + 1) % 4] - p[k]) * (i / 40.0)));
    c.boundary = {k, (k + 1) % 4};
    curves.push_back(cc.addCell(c));
  }
  Cell f;
  f.dim = 2;
  f.h = kH;
  for (int i = 1; i < 40; ++i)
    for (int j = 1; j < 40; ++j) f.samples.emplace_back(V3(i * kSpacing, j * kSpacing, 0.0));
  f.boundary = curves;
  cc.addCell(f);
  cc.build();
  return cc;
}

/** A closed polygon of n points on the circle of radius r about c in the plane normal to axis. */
Eigen::Matrix3Xd circle(const V3& c, const V3& axis, double r, int n) {
  const V3 a = axis.normalized();
  const V3 u = a.unitOrthogonal(), v = a.cross(u);
  Eigen::Matrix3Xd m(3, n);
  for (int i = 0; i < n; ++i) {
    const double t = 2 * kPi * i / n;
    m.col(i) = c + r * (std::cos(t) * u + std::sin(t) * v);
  }
  return m;
}

// The circle of radius 0.3 about (0.5, 0.5), drawn 0.03 above the square (it is projected onto
// the patch). 400 points: its chords lie within 0.3 (1 - cos(pi / 400)) = 9e-6 of the circle.
constexpr double kR = 0.3;
const V3 kCentre(0.5, 0.5, 0.0);
Eigen::Matrix3Xd drawnCircle() { return circle(V3(0.5, 0.5, 0.03), V3::UnitZ(), kR, 400); }

// Bias of the trimming curve [derived as in the cap test of Fig. 9.3]: a curve of poly4 weights
// with support h shrinks a circle of radius R by m2 / (2R), m2 = h^2 / 11 (the 1-D moment);
// 1.5 x that, plus the chords of the drawn polygon.
double curveBias(double h, double r) { return 1.5 * h * h / (22.0 * r) + 1e-5; }

TEST(TrimComplex, CircleTrimsAPlaneSquareToADisc) {
  const CellComplex square = fineSquare();
  pss::TrimInfo info;
  const CellComplex disc = pss::trimPatch(square, 8, drawnCircle(), pss::TrimOptions(), &info);
  // The square's points and curves bounded only the patch: gone; the patch and the curve remain.
  ASSERT_EQ(disc.size(), 2);
  for (int i = 0; i < 8; ++i) EXPECT_EQ(info.new_id[std::size_t(i)], -1);
  EXPECT_EQ(info.patch, 0);
  EXPECT_EQ(info.curve, 1);
  EXPECT_EQ(disc.cell(info.patch).boundary, std::vector<int>{info.curve});
  EXPECT_TRUE(disc.cell(info.curve).closed);
  EXPECT_NEAR(info.spacing, kSpacing, 0.1 * kSpacing);  // the patch's median spacing
  // The curve's samples are the drawn circle projected onto the plane.
  const Cell& curve = disc.cell(info.curve);
  EXPECT_EQ(int(curve.samples.size()), info.curve_samples);
  EXPECT_NEAR(info.curve_samples, 2 * kPi * kR / kSpacing, 1.0);
  for (const pss::CellSample& s : curve.samples) {
    EXPECT_NEAR(s.position.z(), 0.0, 1e-12);
    EXPECT_NEAR((s.position - kCentre).norm(), kR, 1e-5);
    EXPECT_NEAR(std::abs(s.normal.z()), 1.0, 1e-12);  // the patch's normal as a constraint
  }
  // Inside samples: those within the circle, less the ones within half a spacing of it.
  const double disc_samples = kPi * (kR - 0.5 * kSpacing) * (kR - 0.5 * kSpacing) / (kSpacing * kSpacing);
  EXPECT_NEAR(info.inside_samples, disc_samples, 0.04 * disc_samples);
  EXPECT_EQ(info.inside_samples + info.outside_samples + info.dropped_samples, 39 * 39);
  EXPECT_EQ(int(disc.cell(info.patch).samples.size()), info.inside_samples);
  for (const pss::CellSample& s : disc.cell(info.patch).samples)
    EXPECT_LE((s.position - kCentre).norm(), kR - 0.45 * kSpacing);

  const double hc = disc.cell(info.curve).h, bias = curveBias(hc, kR);
  EXPECT_DOUBLE_EQ(hc, kH);  // max(2.5 x 0.025, the patch's h)
  int on_patch = 0, on_curve = 0;
  for (int i = 1; i < 20; ++i)
    for (int j = 1; j < 20; ++j)
      for (double z : {-0.03, 0.0, 0.03}) {
        const V3 x(0.05 * i, 0.05 * j, z);
        const double rx = (x - V3(0.5, 0.5, z)).norm();
        const CellProjection p = disc.project(x);
        if (rx > kR + hc) {  // beyond every support of the disc and of its rim
          EXPECT_EQ(p.status, PointStatus::OutOfDomain) << x.transpose();
          continue;
        }
        ASSERT_EQ(p.status, PointStatus::Ok) << x.transpose();
        EXPECT_NEAR(p.point.z(), 0.0, 1e-9) << x.transpose();  // the plane, exactly
        const double rp = (p.point - kCentre).norm();
        if (p.cell == info.patch) {
          ++on_patch;
          EXPECT_LE(rp, kR + bias) << "nothing of the disc beyond its rim: " << x.transpose();
          EXPECT_NEAR((p.point - x).norm(), std::abs(z), 1e-9);  // straight down inside the disc
        } else {
          ++on_curve;
          ASSERT_EQ(p.cell, info.curve);
          EXPECT_NEAR(rp, kR, bias);
        }
        if (rx < kR - hc) EXPECT_EQ(p.cell, info.patch) << x.transpose();
        if (rx > kR + 0.5 * kSpacing) EXPECT_EQ(p.cell, info.curve) << x.transpose();
      }
  std::printf("disc: %d curve samples (h %.3g, bias bound %.2g), %d inside / %d outside samples; queries: %d on the disc, %d on its rim\n",
              info.curve_samples, hc, bias, info.inside_samples, info.outside_samples, on_patch, on_curve);
  EXPECT_GT(on_patch, 0);
  EXPECT_GT(on_curve, 0);
}

TEST(TrimComplex, TheMeshOfATrimmedDiscEndsAtTheCurve) {
  pss::TrimInfo info;
  const CellComplex disc = pss::trimPatch(fineSquare(), 8, drawnCircle(), pss::TrimOptions(), &info);
  const pss::ComplexMesh mesh = pss::meshCellComplex(disc);
  double area = 0.0;
  std::map<std::pair<int, int>, int> edge_use;
  for (Eigen::Index t = 0; t < mesh.triangles.cols(); ++t) {
    const Eigen::Vector3i tri = mesh.triangles.col(t);
    area += 0.5 * (mesh.vertices.col(tri[1]) - mesh.vertices.col(tri[0])).cross(mesh.vertices.col(tri[2]) - mesh.vertices.col(tri[0])).norm();
    for (int e = 0; e < 3; ++e) {
      const int a = tri[e], b = tri[(e + 1) % 3];
      ++edge_use[{std::min(a, b), std::max(a, b)}];
    }
  }
  for (Eigen::Index v = 0; v < mesh.vertices.cols(); ++v) {
    EXPECT_NEAR(mesh.vertices(2, v), 0.0, 1e-9);
    EXPECT_LE((V3(mesh.vertices.col(v)) - kCentre).norm(), kR + curveBias(kH, kR));
  }
  int open = 0, open_on_curve = 0, overused = 0;
  for (const auto& e : edge_use) {
    overused += e.second > 2;
    if (e.second == 1) {
      ++open;
      open_on_curve += mesh.vertex_cell[std::size_t(e.first.first)] == info.curve &&
                       mesh.vertex_cell[std::size_t(e.first.second)] == info.curve;
    }
  }
  // The area of the polygon inscribed with the curve's samples: (n / 2) r^2 sin(2 pi / n), r at
  // most the bias below 0.3.
  const double n = info.curve_samples, r_lo = kR - curveBias(kH, kR);
  const double lo = 0.5 * n * r_lo * r_lo * std::sin(2 * kPi / n), hi = kPi * kR * kR;
  std::printf("trimmed disc mesh: %ld vertices, %ld triangles, area %.5f in [%.5f, %.5f]; %d open edges (%d along the curve), %d over-used\n",
              long(mesh.vertices.cols()), long(mesh.triangles.cols()), area, lo, hi, open, open_on_curve, overused);
  EXPECT_GE(area, lo);
  EXPECT_LE(area, hi);
  EXPECT_EQ(overused, 0);
  EXPECT_EQ(open, open_on_curve) << "the disc's only boundary is the curve";
  EXPECT_EQ(open, info.curve_samples);
}

TEST(TrimComplex, OutsideCutsAHoleAndBothSplitsThePatch) {
  const CellComplex square = fineSquare();
  pss::TrimOptions o;
  o.keep = TrimKeep::Outside;
  pss::TrimInfo hi;
  const CellComplex holed = pss::trimPatch(square, 8, drawnCircle(), o, &hi);
  ASSERT_EQ(holed.size(), 10);
  EXPECT_EQ(hi.patch, 8);
  EXPECT_EQ(hi.curve, 9);
  EXPECT_EQ(holed.cell(8).boundary.size(), 5u);
  o.keep = TrimKeep::Both;
  pss::TrimInfo bi;
  const CellComplex split = pss::trimPatch(square, 8, drawnCircle(), o, &bi);
  ASSERT_EQ(split.size(), 11);
  EXPECT_EQ(bi.inside_patch, 10);
  EXPECT_EQ(int(split.cell(8).samples.size()) + int(split.cell(10).samples.size()) + bi.dropped_samples, 39 * 39);
  const double bias = curveBias(kH, kR);
  for (int i = 1; i < 20; ++i)
    for (int j = 1; j < 20; ++j) {
      const V3 x(0.05 * i, 0.05 * j, 0.02);
      const double rx = (x - V3(0.5, 0.5, 0.02)).norm();
      const CellProjection h = holed.project(x), s = split.project(x);
      ASSERT_EQ(s.status, PointStatus::Ok) << x.transpose() << " " << pss::toString(s.status);
      // Deep in the hole, the rim's support ends: no sample (out of domain) or too few for a
      // frame (degenerate) at its edge.
      if (rx < kR - 0.75 * kH) {
        EXPECT_TRUE(h.status != PointStatus::Ok || h.cell == hi.curve) << x.transpose();
        if (rx < kR - kH) EXPECT_EQ(h.status, PointStatus::OutOfDomain) << x.transpose();
        continue;
      }
      ASSERT_EQ(h.status, PointStatus::Ok) << x.transpose() << " " << pss::toString(h.status);
      EXPECT_NEAR(h.point.z(), 0.0, 1e-9);
      EXPECT_NEAR(s.point.z(), 0.0, 1e-9);
      if (h.cell == 8) EXPECT_GE((h.point - kCentre).norm(), kR - bias) << "nothing of the patch inside the hole";
      if (rx < kR - 0.5 * kSpacing) EXPECT_EQ(h.cell, hi.curve) << "the hole: " << x.transpose();
      if (rx > kR + kH) EXPECT_EQ(h.cell, 8);
      if (rx < kR - kH) EXPECT_EQ(s.cell, bi.inside_patch);
      if (rx > kR + kH) EXPECT_EQ(s.cell, 8);
      if (s.cell == 8 || s.cell == bi.inside_patch) EXPECT_NEAR((s.point - x).norm(), 0.02, 1e-9);  // the plane, both parts
    }
}

// A closed sphere (no boundary) of 2000 Fibonacci samples; the drawn circle at z = 0.6 (radius
// 0.8), 5 % outside the sphere. The cap above it is the smaller side, the inside.
CellComplex sphere(double h) {
  CellComplex cc;
  Cell f;
  f.dim = 2;
  f.h = h;
  f.closed = true;
  const int n = 2000;
  const double golden = kPi * (3.0 - std::sqrt(5.0));
  for (int i = 0; i < n; ++i) {
    const double z = 1.0 - (2.0 * i + 1.0) / n, r = std::sqrt(1.0 - z * z);
    f.samples.emplace_back(V3(r * std::cos(golden * i), r * std::sin(golden * i), z), V3(r * std::cos(golden * i), r * std::sin(golden * i), z));
  }
  cc.addCell(f);
  cc.build();
  return cc;
}

TEST(TrimComplex, CapCutFromAClosedSphere) {
  const double h = 0.2, zc = 0.6, rc = 0.8;
  const CellComplex ball = sphere(h);
  pss::TrimInfo info;
  const CellComplex cap = pss::trimPatch(ball, 0, circle(V3(0, 0, 1.05 * zc), V3::UnitZ(), 1.05 * rc, 200), pss::TrimOptions(), &info);
  ASSERT_EQ(cap.size(), 2);
  EXPECT_LT(info.inside_samples, info.outside_samples);
  // The cap's area fraction (1 - 0.6) / 2 = 20 % of the samples; half of those dropped along
  // the curve were above it.
  EXPECT_NEAR(info.inside_samples + 0.5 * info.dropped_samples, 400, 20);
  // Bias [math.md §2]: the sphere's surface sinks by about h^2 / 12 (poly4); the curve, on it,
  // shrinks by m2 / (2 x 0.8) more: 1.5 x the sum.
  const double hc = cap.cell(info.curve).h;
  const double bias = 1.5 * (h * h / 12.0 + hc * hc / (22.0 * rc));
  for (const pss::CellSample& s : cap.cell(info.curve).samples) {
    EXPECT_NEAR(s.position.norm(), 1.0, 1.5 * h * h / 12.0);  // projected onto the sphere
    EXPECT_NEAR(s.position.z(), zc, 0.05) << "the drawn circle's projection";
  }
  int on_cap = 0, on_curve = 0;
  double worst_normal = 0.0;
  for (int i = 0; i < 36; ++i)
    for (double polar : {0.0, 0.2, 0.4, 0.6, 0.8, 1.0, 1.1, 1.2, 2.0, 3.0}) {
      const double az = 2 * kPi * (i + 0.25) / 36;
      const V3 u(std::sin(polar) * std::cos(az), std::sin(polar) * std::sin(az), std::cos(polar));
      const CellProjection p = cap.project(1.03 * u);
      if (polar > 1.15) {  // 0.25 or more below the rim (polar 0.93): beyond the curve's support (h = 0.2)
        EXPECT_EQ(p.status, PointStatus::OutOfDomain) << polar;
        continue;
      }
      ASSERT_EQ(p.status, PointStatus::Ok) << polar;
      if (p.cell == info.patch) {
        ++on_cap;
        EXPECT_NEAR(p.point.norm(), 1.0, bias);
        EXPECT_GE(p.point.z(), zc - bias - 0.05) << "nothing of the cap below its rim";
        worst_normal = std::max(worst_normal, std::acos(std::min(1.0, std::abs(p.normal.dot(p.point.normalized())))));
      } else {
        ++on_curve;
        ASSERT_EQ(p.cell, info.curve);
        EXPECT_NEAR(std::hypot(p.point.x(), p.point.y()), rc, bias + 0.05);
      }
      if (polar < 0.7) EXPECT_EQ(p.cell, info.patch);
      if (polar > 0.95) EXPECT_EQ(p.cell, info.curve) << "below the rim: on the curve";
    }
  std::printf("sphere cap: %d curve samples, %d / %d samples inside / outside; %d queries on the cap (normal within %.2f deg of radial), %d on the rim\n",
              info.curve_samples, info.inside_samples, info.outside_samples, on_cap, worst_normal * 180 / kPi, on_curve);
  EXPECT_LT(worst_normal * 180 / kPi, 2.0);
  // The hint chooses the other side.
  pss::TrimOptions o;
  o.inside_hint = V3(0, 0, -1);
  pss::TrimInfo other;
  pss::trimPatch(ball, 0, circle(V3(0, 0, zc), V3::UnitZ(), rc, 200), o, &other);
  EXPECT_EQ(other.inside_samples, info.outside_samples);
  EXPECT_EQ(other.outside_samples, info.inside_samples);
}

TEST(TrimComplex, BothPartsOfASplitSphereJoinTangentContinuously) {
  const double h = 0.2;
  const CellComplex ball = sphere(h);
  pss::TrimOptions o;
  o.keep = TrimKeep::Both;
  pss::TrimInfo info;
  const CellComplex split = pss::trimPatch(ball, 0, circle(V3(0, 0, 0.6), V3::UnitZ(), 0.8, 200), o, &info);
  ASSERT_EQ(split.size(), 3);
  // Across the curve, 2 % of the curve's h on either side of its samples (along the sphere,
  // normal to the curve), the normals of the two patches: the curve carries the sphere's normal
  // as a constraint (9.3), so both parts take it at the curve; without the constraints each
  // part has its own one-sided fit.
  const Cell& curve = split.cell(info.curve);
  const std::size_t k = curve.samples.size();
  const double step = 0.02 * curve.h;
  auto worstJump = [&](const CellComplex& cc) {
    double worst = 0.0;
    for (std::size_t i = 0; i < k; i += 3) {
      const V3 q = curve.samples[i].position, n = curve.samples[i].normal.normalized();
      const V3 t = (curve.samples[(i + 1) % k].position - curve.samples[(i + k - 1) % k].position).normalized();
      V3 b = n.cross(t);
      if (b.z() < 0) b = -b;  // towards the cap
      const CellProjection a = cc.project(q + step * b), c = cc.project(q - step * b);
      EXPECT_EQ(a.status, PointStatus::Ok);
      EXPECT_EQ(c.status, PointStatus::Ok);
      EXPECT_EQ(a.cell, info.inside_patch);
      EXPECT_EQ(c.cell, info.patch);
      worst = std::max(worst, std::acos(std::min(1.0, std::abs(a.normal.dot(c.normal)))) * 180 / kPi);
    }
    return worst;
  };
  const double with = worstJump(split);
  CellComplex free_split = split;
  pss::CellComplexOptions free_options = split.options();
  free_options.use_constraints = false;
  free_split.setOptions(free_options);
  free_split.build();
  const double without = worstJump(free_split);
  std::printf("split sphere: normal jump across the curve %.3f deg with its constraints, %.3f deg without\n", with, without);
  EXPECT_LT(with, 1.0);
  EXPECT_GT(without, 2.0 * with);
}

TEST(TrimComplex, AHoleInAFandiskPatch) {
  const pss::io::TriangleMesh m = pss::io::loadTriangleMesh(std::string(PSS_DATA_DIR) + "/fandisk.off");
  pss::MeshComplexInfo mi;
  CellComplex fan = pss::complexFromMesh(m.vertices, m.triangles, pss::MeshComplexOptions(), &mi);
  fan.build();
  // The largest patch; the centre: its sample farthest from every sample of its boundary.
  int patch = -1;
  for (int c = 0; c < fan.size(); ++c)
    if (fan.cell(c).dim == 2 && (patch < 0 || fan.cell(c).samples.size() > fan.cell(patch).samples.size())) patch = c;
  std::vector<V3> rim;
  for (int b : fan.cell(patch).boundary)
    for (const pss::CellSample& s : fan.cell(b).samples) rim.push_back(s.position);
  V3 centre = V3::Zero();
  double far = -1;
  for (const pss::CellSample& s : fan.cell(patch).samples) {
    double d = 1e300;
    for (const V3& q : rim) d = std::min(d, (q - s.position).norm());
    if (d > far) far = d, centre = s.position;
  }
  const CellProjection c0 = fan.projectOntoCell(patch, centre);
  ASSERT_EQ(c0.status, PointStatus::Ok);
  const double h = fan.cell(patch).h, radius = std::min(0.9 * h, 0.5 * (far - h));
  ASSERT_GT(radius, 0.5 * h) << "the patch has room for a hole";
  pss::TrimOptions o;
  o.keep = TrimKeep::Outside;
  pss::TrimInfo info;
  const CellComplex holed = pss::trimPatch(fan, patch, circle(c0.point + 0.1 * h * c0.normal, c0.normal, radius, 64), o, &info);
  ASSERT_EQ(holed.size(), fan.size() + 1);
  // The curve's samples lie on the original patch: fixed points of its projection.
  double worst = 0.0;
  for (const pss::CellSample& s : holed.cell(info.curve).samples) {
    const CellProjection p = fan.projectOntoCell(patch, s.position);
    ASSERT_EQ(p.status, PointStatus::Ok);
    worst = std::max(worst, (p.point - s.position).norm());
  }
  EXPECT_LT(worst, 1e-8 * h);
  // The hole's centre lands on the curve; one and a half supports beyond the curve, the surface
  // is the original one (no removed sample and no curve sample in reach).
  // Half way from the hole's centre (the curve's medial axis, where its projection is
  // undefined) to the curve: on the curve.
  const V3 half = c0.point + 0.5 * radius * c0.normal.unitOrthogonal();
  const CellProjection mid = holed.project(half);
  ASSERT_EQ(mid.status, PointStatus::Ok);
  EXPECT_EQ(mid.cell, info.curve);
  EXPECT_NEAR((mid.point - c0.point).norm(), radius, 0.15 * radius);
  int compared = 0;
  double moved = 0.0;
  for (const pss::CellSample& s : holed.cell(patch).samples) {
    double d = 1e300;
    for (const pss::CellSample& q : holed.cell(info.curve).samples) d = std::min(d, (q.position - s.position).norm());
    if (d < 1.5 * holed.cell(info.curve).h + h) continue;
    const V3 x = s.position + 0.2 * h * c0.normal;
    const CellProjection a = fan.project(x), b = holed.project(x);
    if (a.status != PointStatus::Ok || a.cell != patch) continue;
    ASSERT_EQ(b.status, PointStatus::Ok);
    EXPECT_EQ(b.cell, patch);
    moved = std::max(moved, (a.point - b.point).norm());
    ++compared;
  }
  std::printf("fandisk patch %d (%zu samples, h %.4g): hole of radius %.4g, %d curve samples, %d samples removed; %d far queries moved at most %.2g\n",
              patch, fan.cell(patch).samples.size(), h, radius, info.curve_samples, info.inside_samples, compared, moved);
  EXPECT_GT(compared, 50);
  EXPECT_LT(moved, 1e-9 * h);
  // The mesh has the hole: open edges along the curve.
  const pss::ComplexMesh mesh = pss::meshCellComplex(holed);
  std::map<std::pair<int, int>, int> edge_use;
  for (Eigen::Index t = 0; t < mesh.triangles.cols(); ++t)
    for (int e = 0; e < 3; ++e) {
      const int a = mesh.triangles(e, t), b = mesh.triangles((e + 1) % 3, t);
      ++edge_use[{std::min(a, b), std::max(a, b)}];
    }
  int open_on_curve = 0;
  for (const auto& e : edge_use)
    open_on_curve += e.second == 1 && mesh.vertex_cell[std::size_t(e.first.first)] == info.curve &&
                     mesh.vertex_cell[std::size_t(e.first.second)] == info.curve;
  EXPECT_GE(open_on_curve, info.curve_samples - 2);
}

TEST(TrimComplex, BadInputIsRefusedByName) {
  const CellComplex square = fineSquare();
  auto refused = [&](int patch, const Eigen::Matrix3Xd& curve, const std::string& words, pss::TrimOptions o = pss::TrimOptions()) {
    try {
      pss::trimPatch(square, patch, curve, o);
      ADD_FAILURE() << "accepted, expected: " << words;
    } catch (const pss::InvalidInputError& e) {
      EXPECT_NE(std::string(e.what()).find(words), std::string::npos) << e.what();
    }
  };
  refused(9, drawnCircle(), "out of range");
  refused(4, drawnCircle(), "not a patch");
  refused(8, drawnCircle().leftCols(2), "at least 3 points");
  Eigen::Matrix3Xd nan = drawnCircle();
  nan(1, 7) = std::nan("");
  refused(8, nan, "point 7 is not finite");
  refused(8, Eigen::Matrix3Xd::Constant(3, 5, 0.5), "fewer than 3 distinct");
  refused(8, circle(V3(0.5, 0.5, 0), V3::UnitZ(), 0.55, 100), "leaves it");
  refused(8, circle(V3(0.5, 0.5, 5), V3::UnitZ(), 0.3, 100), "does not project");
  refused(8, circle(V3(0.5, 0.5, 0), V3::UnitZ(), 0.01, 100), "inside of the curve holds");
  pss::TrimOptions bad;
  bad.spacing = -1;
  refused(8, drawnCircle(), "spacing", bad);
  // The input is untouched.
  EXPECT_EQ(square.size(), 9);
  EXPECT_EQ(square.cell(8).samples.size(), 39u * 39u);
}

}  // namespace
