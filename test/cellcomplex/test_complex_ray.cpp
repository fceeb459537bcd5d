// Ray intersection of point-sampled cell complexes (complex_ray.h) against ground truth: the
// unit square patch (the plane z = 0, exact), the cube of 8 / 12 / 6 cells (the exact first
// crossing of the box, on the right face also next to an edge), the cylinder side (its MLS
// surface within the bias of the projection tests, fixed points of P), misses and bad rays.
#include <pss/cellcomplex/cell_complex.h>
#include <pss/cellcomplex/complex_ray.h>
#include <pss/cellcomplex/mesh_complex.h>
#include <pss/common/exceptions.h>
#include <pss/io/triangle_mesh_io.h>
#include "support/expect_invalid.h"
#include "complex_shapes.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <random>
#include <vector>

namespace {

using pss::CellComplex;
using pss::ComplexRayCaster;
using pss::ComplexRayHit;
using pss::ComplexRayOptions;
using pss::PointStatus;
using V3 = Eigen::Vector3d;

const double kPi = 3.14159265358979323846;

V3 randomUnit(std::mt19937& rng) {
  std::normal_distribution<double> g(0.0, 1.0);
  V3 v;
  do v = V3(g(rng), g(rng), g(rng));
  while (v.norm() < 1e-3);
  return v.normalized();
}

/** The hit-position bound on a plane [derived]: the hit is P(y) for a y of the ray within
 *  tolerance x h of the plane, the orthogonal foot of y; it lies off the ray-plane crossing by
 *  at most tolerance h / |cos|, plus rounding. */
double planeBound(const ComplexRayOptions& o, double h, double cosine) {
  return o.tolerance * h / std::max(std::abs(cosine), 1e-3) + 1e-12;
}

// ---------------------------------------------------------------------------------------
// The unit square: the plane is reproduced exactly (test_cellcomplex), so the hits are the
// ray-plane crossings inside the square.

TEST(ComplexRaySquare, HitsThePlaneInsideAndMissesOutside) {
  const CellComplex cc = pss::test::unitSquare();
  const ComplexRayCaster caster(cc);
  const ComplexRayOptions& o = caster.options();
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(0.02, 0.98);
  int hits = 0;
  std::vector<int> steps;
  for (int i = 0; i < 60; ++i) {
    const V3 target(u(rng), u(rng), 0.0);
    V3 dir = randomUnit(rng);
    if (std::abs(dir.z()) < 0.05) dir = V3(dir.x(), dir.y(), 0.05).normalized();  // not grazing: <= 87 deg
    const V3 origin = target - 2.0 * dir;
    const ComplexRayHit h = caster.intersect(origin, 3.0 * dir);  // not unit: normalized inside
    ASSERT_EQ(h.status, PointStatus::Ok) << "ray " << i;
    ++hits;
    steps.push_back(h.steps);
    EXPECT_LT((h.point - target).norm(), planeBound(o, 0.25, dir.z())) << "ray " << i;
    EXPECT_NEAR(h.t, 2.0, planeBound(o, 0.25, dir.z()));
    EXPECT_EQ(h.dim, 2);
    EXPECT_EQ(h.cell, 8);  // the patch (ids: 4 points, 4 curves, the patch)
    EXPECT_NEAR(std::abs(h.normal.z()), 1.0, 1e-12);
    EXPECT_LT(h.normal.dot(dir), 0.0);  // facing the origin, from either side
  }
  std::sort(steps.begin(), steps.end());
  std::printf("square: %d hits, median %d projections per ray\n", hits, steps[steps.size() / 2]);
  EXPECT_LE(steps[steps.size() / 2], 20);

  // Outside the square (0.05 beyond an edge) and parallel to it above the plane: misses,
  // reported as misses (not as failures to converge).
  const V3 misses[][2] = {{V3(1.05, 0.5, 1.0), V3(0, 0, -1)},   {V3(0.5, -0.05, -1.0), V3(0, 0, 1)},
                          {V3(-3.0, 0.5, 0.01), V3(1, 0, 0)},   {V3(0.5, -3.0, 0.001), V3(0, 1, 0)},
                          {V3(2.0, 2.0, 1.0), V3(1, 1, 1)},     {V3(1.2, 1.2, 0.5), V3(1, -1, -0.2)}};
  for (const auto& m : misses) {
    const ComplexRayHit h = caster.intersect(m[0], m[1]);
    EXPECT_EQ(h.status, PointStatus::OutOfDomain) << m[0].transpose() << " steps " << h.steps;
    EXPECT_FALSE(h.hit());
    EXPECT_TRUE(std::isnan(h.point.x()));
  }
}

TEST(ComplexRaySquare, GrazingRaysHitOrMissCleanly) {
  // A ray 1 deg above the plane hits it (plane iteration handles |cos| >= 1e-3); a ray along
  // the plane in it lies on the patch from its entry: the first point of the patch on it.
  const CellComplex cc = pss::test::unitSquare();
  const ComplexRayCaster caster(cc);
  const double a = kPi / 180.0;
  const V3 dir(std::cos(a), 0.0, -std::sin(a));
  const V3 target(0.6, 0.4, 0.0);
  const ComplexRayHit h = caster.intersect(target - 1.0 * dir, dir);
  ASSERT_EQ(h.status, PointStatus::Ok);
  EXPECT_LT((h.point - target).norm(), planeBound(caster.options(), 0.25, dir.z()));
  const ComplexRayHit in = caster.intersect(V3(-2.0, 0.5, 0.0), V3(1, 0, 0));
  ASSERT_EQ(in.status, PointStatus::Ok);
  EXPECT_LT((in.point - V3(0.0, 0.5, 0.0)).norm(), 1e-9);  // the corner curve x = 0
}

TEST(ComplexRaySquare, BadRaysAndOptions) {
  const CellComplex cc = pss::test::unitSquare();
  const ComplexRayCaster caster(cc);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(caster.intersect(V3(0.5, 0.5, 1), V3::Zero()).status, PointStatus::InvalidInput);
  EXPECT_EQ(caster.intersect(V3(nan, 0.5, 1), V3(0, 0, -1)).status, PointStatus::InvalidInput);
  EXPECT_EQ(caster.intersect(V3(0.5, 0.5, 1), V3(0, nan, -1)).status, PointStatus::InvalidInput);
  CellComplex unbuilt;
  unbuilt.addPoint(V3::Zero(), 1.0);
  pss::test::expectInvalid([&] { ComplexRayCaster c(unbuilt); }, "not built");
  ComplexRayOptions o;
  o.kappa = 0.0;
  pss::test::expectInvalid([&] { ComplexRayCaster c(cc, o); }, "kappa");
  o = ComplexRayOptions();
  o.max_steps = 0;
  pss::test::expectInvalid([&] { ComplexRayCaster c(cc, o); }, "max_steps");
  Eigen::Matrix3Xd two(3, 2), one(3, 1);
  two.setZero();
  one.setZero();
  pss::test::expectInvalid([&] { caster.intersectRays(two, one); }, "2 origins but 1 directions");
}

TEST(ComplexRaySquare, FrontmostOfTwoStackedSquares) {
  // Two squares 0.6 apart (more than 2 h): from above the upper, from below the lower.
  CellComplex cc;
  for (double z : {0.0, 0.6}) {
    const V3 p[4] = {V3(0, 0, z), V3(1, 0, z), V3(1, 1, z), V3(0, 1, z)};
    const int base = cc.size();
    for (const V3& c : p) cc.addPoint(c, 0.25);
    std::vector<int> curves;
    for (int k = 0; k < 4; ++k)
      curves.push_back(pss::test::addSegment(cc, p[k], p[(k + 1) % 4], pss::test::interiorParams(9), 0.25,
                                             {base + k, base + (k + 1) % 4}));
    pss::Cell f;
    f.dim = 2;
    f.h = 0.25;
    for (int i = 1; i <= 9; ++i)
      for (int j = 1; j <= 9; ++j) f.samples.emplace_back(V3(0.1 * i, 0.1 * j, z));
    f.boundary = curves;
    cc.addCell(std::move(f));
  }
  cc.build();
  const ComplexRayCaster caster(cc);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(0.1, 0.9), tilt(-0.3, 0.3);
  for (int i = 0; i < 20; ++i) {
    const V3 at(u(rng), u(rng), 0.0);
    const V3 down = V3(tilt(rng), tilt(rng), -1.0).normalized();
    const V3 upper = at + V3(0, 0, 0.6);
    const ComplexRayHit a = caster.intersect(upper - 2.0 * down, down);
    ASSERT_TRUE(a.hit());
    EXPECT_EQ(a.cell, 17);
    EXPECT_LT((a.point - upper).norm(), 1e-9);
    const ComplexRayHit b = caster.intersect(at + 2.0 * down, -down);
    ASSERT_TRUE(b.hit());
    EXPECT_EQ(b.cell, 8);
    EXPECT_LT((b.point - at).norm(), 1e-9);
  }
}

// ---------------------------------------------------------------------------------------
// The cube [0, 1]^3: every face reproduces its plane exactly and ends at its edges, so a ray
// meets the complex where it first enters the box, on the face it enters through.

/** The box entry of o + t d (d unit, o outside): t, the axis and side of the face. */
bool boxEntry(const V3& o, const V3& d, double& t, int& axis, int& side) {
  double t0 = -std::numeric_limits<double>::infinity(), t1 = std::numeric_limits<double>::infinity();
  axis = -1;
  for (int k = 0; k < 3; ++k) {
    if (d(k) == 0.0) {
      if (o(k) < 0.0 || o(k) > 1.0) return false;
      continue;
    }
    double a = (0.0 - o(k)) / d(k), b = (1.0 - o(k)) / d(k);
    int s = 0;
    if (a > b) std::swap(a, b), s = 1;
    if (a > t0) t0 = a, axis = k, side = s;
    t1 = std::min(t1, b);
  }
  t = t0;
  return t0 <= t1 && t0 > 0.0;
}

/** Distance of a point on the cube's surface to the nearest edge. */
double edgeDistance(const V3& p, int axis) {
  double e = 1e9;
  for (int k = 0; k < 3; ++k)
    if (k != axis) e = std::min({e, std::abs(p(k)), std::abs(1.0 - p(k))});
  return e;
}

TEST(ComplexRayCube, HitsTheFaceItEntersThrough) {
  const pss::test::Cube cube;
  const ComplexRayCaster caster(cube.cc);
  const ComplexRayOptions& o = caster.options();
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  int hits = 0, misses = 0;
  std::vector<int> steps;
  const V3 centre(0.5, 0.5, 0.5);
  for (int i = 0; i < 400; ++i) {
    const V3 origin = centre + 2.5 * randomUnit(rng);
    // Aim at a random point of a slightly larger box: some rays miss.
    const V3 aim(1.2 * u(rng) - 0.1, 1.2 * u(rng) - 0.1, 1.2 * u(rng) - 0.1);
    const V3 d = (aim - origin).normalized();
    double t;
    int axis, side;
    const bool expect_hit = boxEntry(origin, d, t, axis, side);
    const ComplexRayHit h = caster.intersect(origin, d);
    if (!expect_hit) {
      ++misses;
      EXPECT_EQ(h.status, PointStatus::OutOfDomain) << "ray " << i << " steps " << h.steps;
      continue;
    }
    const V3 entry = origin + t * d;
    const double clearance = edgeDistance(entry, axis);
    if (clearance < 1e-6) continue;  // on an edge: either face or the curve
    ASSERT_EQ(h.status, PointStatus::Ok) << "ray " << i;
    ++hits;
    steps.push_back(h.steps);
    const double bound = planeBound(o, 0.25, d(axis));
    EXPECT_LT((h.point - entry).norm(), bound) << "ray " << i;
    EXPECT_NEAR(h.t, t, bound);
    EXPECT_EQ(h.cell, cube.face_ids[std::size_t(2 * axis + (side == 0 ? 0 : 1))]) << "ray " << i;
    const V3 n = V3::Unit(axis) * (side == 0 ? -1.0 : 1.0);  // outward: the origin is outside
    EXPECT_LT((h.normal - n).norm(), 1e-9) << "ray " << i;
  }
  std::sort(steps.begin(), steps.end());
  std::printf("cube: %d hits, %d misses, median %d / max %d projections per hit\n", hits, misses,
              steps[steps.size() / 2], steps.back());
  EXPECT_GT(hits, 250);
  EXPECT_GT(misses, 10);
}

TEST(ComplexRayCube, RaysNextToAnEdgeLandOnTheRightFace) {
  // Targets on face A at distance delta from its edge with face B, seen from outside both
  // (45 deg between the outward normals, tilted): the hit is on A for every delta, and on B
  // for the mirrored target.
  const pss::test::Cube cube;
  const ComplexRayCaster caster(cube.cc);
  const int top = cube.face_ids[5], right = cube.face_ids[1];  // z = 1, x = 1
  for (double delta : {1e-2, 1e-4, 1e-6, 1e-8})
    for (double tilt : {-0.3, 0.0, 0.4}) {
      const V3 d = V3(-1.0, tilt, -1.0).normalized();
      const V3 on_top(1.0 - delta, 0.5, 1.0), on_right(1.0, 0.5, 1.0 - delta);
      const ComplexRayHit a = caster.intersect(on_top - 2.0 * d, d);
      ASSERT_TRUE(a.hit()) << delta;
      EXPECT_EQ(a.cell, top) << "delta " << delta << " tilt " << tilt;
      EXPECT_LT((a.point - on_top).norm(), planeBound(caster.options(), 0.25, d.z()));
      EXPECT_NEAR(a.normal.z(), 1.0, 1e-9);
      const ComplexRayHit b = caster.intersect(on_right - 2.0 * d, d);
      ASSERT_TRUE(b.hit()) << delta;
      EXPECT_EQ(b.cell, right) << "delta " << delta << " tilt " << tilt;
      EXPECT_LT((b.point - on_right).norm(), planeBound(caster.options(), 0.25, d.x()));
      EXPECT_NEAR(b.normal.x(), 1.0, 1e-9);
    }
  // Just past the edge (outside the cube), the ray goes on to the far faces' side: it meets the
  // right face lower down, the exact box entry.
  const V3 d = V3(-1.0, 0.0, -0.2).normalized();
  const V3 o = V3(1.0 + 1e-6, 0.5, 1.0) - 2.0 * d;
  double t;
  int axis, side;
  ASSERT_TRUE(boxEntry(o, d, t, axis, side));
  const ComplexRayHit c = caster.intersect(o, d);
  ASSERT_TRUE(c.hit());
  EXPECT_LT((c.point - (o + t * d)).norm(), 1e-8);
}

TEST(ComplexRayCube, FromInsideTheFirstWallAndThreadCountsAgree) {
  const pss::test::Cube cube;
  ComplexRayOptions opt;
  opt.threads = 1;
  const ComplexRayCaster one(cube.cc, opt);
  opt.threads = 2;
  const ComplexRayCaster two(cube.cc, opt);
  std::mt19937 rng(5);
  const int n = 192;
  Eigen::Matrix3Xd o(3, n), d(3, n);
  const V3 origins[3] = {V3(0.3, 0.6, 0.45), V3(0.5, 0.5, 0.5), V3(0.85, 0.1, 0.9)};
  for (int i = 0; i < n; ++i) {
    o.col(i) = origins[i % 3];
    d.col(i) = randomUnit(rng);
  }
  const std::vector<ComplexRayHit> a = one.intersectRays(o, d), b = two.intersectRays(o, d);
  for (int i = 0; i < n; ++i) {
    double t;
    int axis = -1, side = 0;
    // The exit of the box from inside: the smallest positive slab crossing.
    t = std::numeric_limits<double>::infinity();
    for (int k = 0; k < 3; ++k) {
      const double dk = d(k, i);
      if (dk == 0.0) continue;
      const double tk = ((dk > 0 ? 1.0 : 0.0) - o(k, i)) / dk;
      if (tk < t) t = tk, axis = k, side = dk > 0;
    }
    const V3 exit = o.col(i) + t * d.col(i);
    ASSERT_TRUE(a[std::size_t(i)].hit());
    if (edgeDistance(exit, axis) > 1e-6) {
      EXPECT_EQ(a[std::size_t(i)].cell, cube.face_ids[std::size_t(2 * axis + side)]);
      EXPECT_LT((a[std::size_t(i)].point - exit).norm(), planeBound(one.options(), 0.25, d(axis, i)));
      EXPECT_LT(a[std::size_t(i)].normal.dot(d.col(i)), 0.0);  // facing the origin: inward
    }
    EXPECT_EQ(a[std::size_t(i)].status, b[std::size_t(i)].status);
    EXPECT_EQ(a[std::size_t(i)].cell, b[std::size_t(i)].cell);
    EXPECT_EQ(a[std::size_t(i)].t, b[std::size_t(i)].t);  // bit-identical
  }
}

// ---------------------------------------------------------------------------------------
// The cylinder side (R = 1, 0 <= z <= 1, open at both ends).

TEST(ComplexRayCylinder, HitsTheSideMissesThroughTheOpenEnds) {
  const pss::test::CylinderSide cyl;
  const ComplexRayCaster caster(cyl.cc);
  // The bias bound of the projection test (test_cellcomplex): the surface lies within
  // 1.5 max(hc^2 / 22, hs^2 / 24) / R inside the circle of the samples.
  const double bias = 1.5 * std::max(0.3 * 0.3 / 22.0, 0.3 * 0.3 / 24.0);
  std::mt19937 rng(2);
  std::uniform_real_distribution<double> ang(0.0, 2 * kPi), zz(0.1, 0.9), tilt(-0.3, 0.3);
  for (int i = 0; i < 40; ++i) {
    const double a = ang(rng), z = zz(rng);
    const V3 radial(std::cos(a), std::sin(a), 0.0);
    const V3 d = (V3(-radial.x(), -radial.y(), tilt(rng))).normalized();
    const V3 target = radial + V3(0, 0, z);  // on the sample circle
    const V3 origin = target - 2.0 * d;
    const ComplexRayHit h = caster.intersect(origin, d);
    ASSERT_EQ(h.status, PointStatus::Ok) << "ray " << i;
    EXPECT_EQ(h.cell, cyl.patch);
    const double r = std::hypot(h.point.x(), h.point.y());
    EXPECT_LE(r, 1.0 + 1e-6);
    EXPECT_GE(r, 1.0 - bias);
    // The near side, at most the bias inside the sample circle along the ray (|d . radial| >= 0.95).
    EXPECT_GE(h.t, 2.0 - 1e-6);
    EXPECT_LE(h.t, 2.0 + bias / 0.95);
    // The hit is on the complex: a fixed point of P to the hit tolerance.
    const pss::CellProjection p = cyl.cc.project(h.point);
    ASSERT_EQ(p.status, PointStatus::Ok);
    EXPECT_LT((p.point - h.point).norm(), 1e-8);
    // On the ray.
    EXPECT_LT((origin + h.t * d - h.point).norm(), 1e-8);
    // Normal ~ radial (to the bias over h, as the projection test), facing the origin.
    const V3 rad = V3(h.point.x(), h.point.y(), 0).normalized();
    EXPECT_GT(h.normal.dot(rad), std::cos(2 * bias / 0.3));
  }
  // Along the axis through both open ends, and above the top: misses.
  for (const auto& m : {std::make_pair(V3(0, 0, 3), V3(0, 0, -1)), std::make_pair(V3(0.2, -0.3, -2), V3(0.01, 0.02, 1)),
                        std::make_pair(V3(-3, 0, 1.2), V3(1, 0, 0))}) {
    const ComplexRayHit h = caster.intersect(m.first, m.second);
    EXPECT_EQ(h.status, PointStatus::OutOfDomain) << m.first.transpose() << " steps " << h.steps;
  }
  // From inside: the wall ahead, its normal facing inwards.
  const ComplexRayHit in = caster.intersect(V3(0, 0, 0.5), V3(1, 0, 0));
  ASSERT_TRUE(in.hit());
  EXPECT_NEAR(in.point.x(), 1.0, bias);
  EXPECT_NEAR(in.normal.x(), -1.0, 1e-3);
}

// ---------------------------------------------------------------------------------------
// A real part: the fandisk complex at 30 deg (data/fandisk.off) against its own mesh.

/** The first crossing t > 0 of o + t d with triangle (a, b, c) (Moeller-Trumbore), or +inf. */
double rayTriangle(const V3& o, const V3& d, const V3& a, const V3& b, const V3& c) {
  const V3 e1 = b - a, e2 = c - a, p = d.cross(e2);
  const double det = e1.dot(p);
  if (std::abs(det) < 1e-300) return std::numeric_limits<double>::infinity();
  const V3 s = o - a;
  const double u = s.dot(p) / det;
  if (u < 0.0 || u > 1.0) return std::numeric_limits<double>::infinity();
  const V3 q = s.cross(e1);
  const double v = d.dot(q) / det;
  if (v < 0.0 || u + v > 1.0) return std::numeric_limits<double>::infinity();
  const double t = e2.dot(q) / det;
  return t > 0.0 ? t : std::numeric_limits<double>::infinity();
}

TEST(ComplexRayFandisk, HitsLieOnTheMesh) {
  const pss::io::TriangleMesh m = pss::io::loadTriangleMesh(std::string(PSS_DATA_DIR) + "/fandisk.off");
  CellComplex cc = pss::complexFromMesh(m.vertices, m.triangles);
  cc.build();
  double edge = 0.0;
  for (Eigen::Index f = 0; f < m.triangles.cols(); ++f)
    for (int k = 0; k < 3; ++k)
      edge += (m.vertices.col(m.triangles(k, f)) - m.vertices.col(m.triangles((k + 1) % 3, f))).norm();
  edge /= 3.0 * double(m.triangles.cols());
  const V3 lo = m.vertices.rowwise().minCoeff(), hi = m.vertices.rowwise().maxCoeff();
  const V3 centre = 0.5 * (lo + hi);
  const double radius = 0.5 * (hi - lo).norm();
  const ComplexRayCaster caster(cc);
  std::mt19937 rng(17);
  // Rays aimed at a random point inside a random triangle (barycentric coordinates at least
  // 0.05): a ray aimed at a vertex passes exactly through it, and the mesh's own ray test then
  // finds no triangle there and hits one behind by rounding.
  std::uniform_int_distribution<int> pick(0, int(m.triangles.cols()) - 1);
  std::uniform_real_distribution<double> unit(0.05, 0.95);
  std::vector<double> dt, angle;
  int hits = 0, agree = 0, rays = 0;
  for (int i = 0; i < 400; ++i) {
    const int f0 = pick(rng);
    double u = unit(rng), v = unit(rng);
    if (u + v > 0.95) u = 0.95 - u * 0.9, v = 0.95 - v * 0.9;
    const V3 target = (1.0 - u - v) * m.vertices.col(m.triangles(0, f0)) + u * m.vertices.col(m.triangles(1, f0)) +
                      v * m.vertices.col(m.triangles(2, f0));
    const V3 origin = centre + 2.0 * radius * randomUnit(rng);
    const V3 d = (target - origin).normalized();
    double tm = std::numeric_limits<double>::infinity();
    int tri = -1;
    for (Eigen::Index f = 0; f < m.triangles.cols(); ++f) {
      const double t = rayTriangle(origin, d, m.vertices.col(m.triangles(0, f)), m.vertices.col(m.triangles(1, f)),
                                   m.vertices.col(m.triangles(2, f)));
      if (t < tm) tm = t, tri = int(f);
    }
    if (tri < 0) continue;  // through a crack between triangles at the vertex
    ++rays;
    const ComplexRayHit h = caster.intersect(origin, d);
    if (!h.hit() && std::getenv("PSS_DEBUG_RAYS")) {
      const pss::CellProjection pm = cc.project(origin + tm * d);
      std::printf("ray %d: no hit (%s, %d steps); mesh t %.5g, cos %.3f, mesh point projects %.3g edges away onto cell %d (%s)\n", i,
                  toString(h.status), h.steps, tm, std::abs(d.dot((m.vertices.col(m.triangles(1, tri)) - m.vertices.col(m.triangles(0, tri))).cross(m.vertices.col(m.triangles(2, tri)) - m.vertices.col(m.triangles(0, tri))).normalized())),
                  (pm.point - (origin + tm * d)).norm() / edge, pm.cell, toString(pm.status));
      std::printf("   origin %.17g %.17g %.17g d %.17g %.17g %.17g\n", origin.x(), origin.y(), origin.z(), d.x(), d.y(), d.z());
    }
    if (!h.hit()) continue;
    ++hits;
    ASSERT_TRUE(h.point.allFinite());
    ASSERT_TRUE(h.normal.allFinite());
    EXPECT_LT(h.normal.dot(d), 0.0);
    const V3 a = m.vertices.col(m.triangles(0, tri)), b = m.vertices.col(m.triangles(1, tri)),
             c = m.vertices.col(m.triangles(2, tri));
    const V3 n = (b - a).cross(c - a).normalized();
    const double cosine = std::abs(n.dot(d));
    // The depth difference across the surface: the offset of the complex from the mesh along
    // the mesh normal.
    dt.push_back(std::abs(h.t - tm) * cosine / edge);
    if (std::abs(h.t - tm) * cosine < edge) ++agree;
    else if (std::getenv("PSS_DEBUG_RAYS")) {
      const pss::CellProjection pm = cc.project(origin + tm * d);
      std::printf("ray %d: t %.5g mesh %.5g (%+.3g edges) cell %d dim %d steps %d cos %.3f; mesh point projects %.3g edges away onto cell %d (%d)\n", i, h.t, tm, (h.t - tm) / edge, h.cell, h.dim, h.steps, cosine,
                  (pm.point - (origin + tm * d)).norm() / edge, pm.cell, int(pm.status));
      const V3 mp = origin + tm * d;
      std::printf("   hit %.6f %.6f %.6f mesh point %.17g %.17g %.17g -> %.6f %.6f %.6f\n", h.point.x(), h.point.y(), h.point.z(), mp.x(), mp.y(), mp.z(), pm.point.x(), pm.point.y(), pm.point.z());
    }
    angle.push_back(std::acos(std::min(1.0, std::abs(h.normal.dot(n)))) * 180.0 / kPi);
  }
  std::sort(dt.begin(), dt.end());
  std::sort(angle.begin(), angle.end());
  ASSERT_FALSE(dt.empty());
  std::printf("fandisk rays: %d of %d hit, %d within one edge length of the mesh; depth offset / edge median %.3g, "
              "90%% %.3g; normal vs the mesh triangle median %.3g deg, 90%% %.3g deg\n",
              hits, rays, agree, dt[dt.size() / 2], dt[dt.size() * 9 / 10], angle[angle.size() / 2],
              angle[angle.size() * 9 / 10]);
  // The projections of the vertices are within 0.36 edges for 99 % (test_mesh_complex): the hits
  // should be the same surface, in front, on nearly every ray. PSS_DEBUG_RAYS=1 lists the others.
  // Measured: 395 of 398 hit, all 395 within an edge; two of the misses graze the surface (the
  // cosine to the mesh normal 0.13 and 0.03), one crosses the mesh 2.4e-4 from a sharp edge,
  // outside the complex, whose curve lies that much inside the mesh's edge there. Before the
  // corners' sides and the reflex union (cell_complex.h), and with rays aimed at vertices:
  // 117 of 119, 114 within an edge.
  EXPECT_GE(hits, rays * 98 / 100);
  EXPECT_GE(agree, hits * 99 / 100);
  EXPECT_LT(dt[dt.size() / 2], 0.05);
  EXPECT_LT(angle[angle.size() / 2], 5.0);
}

}  // namespace
