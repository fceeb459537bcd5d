// Tests of the point-sampled cell complexes (seed ch. 9, math.md section 10), each against
// analytic truth; the tolerances and where they come from are stated with each test.
#include <pss/cellcomplex/cell_complex.h>
#include <pss/cellcomplex/cell_weights.h>
#include <pss/common/exceptions.h>
#include "support/expect_invalid.h"
#include "complex_shapes.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <random>
#include <vector>

namespace {

using pss::test::addSegment;
using pss::test::Cube;
using pss::test::interiorParams;
using pss::test::unitSquare;
using pss::Cell;
using pss::CellComplex;
using pss::CellProjection;
using pss::CellSample;
using pss::PointStatus;
using V3 = Eigen::Vector3d;

const double kPi = 3.14159265358979323846;

// ---------------------------------------------------------------------------------------
// omega (9.3)

TEST(SingularWeight, EdgeValuesMonotoneAndPole) {
  const double h = 0.7;
  EXPECT_EQ(pss::singularWeight(h, h), 0.0);
  EXPECT_EQ(pss::singularWeight(2 * h, h), 0.0);
  EXPECT_TRUE(std::isinf(pss::singularWeight(0.0, h)));
  // Near the edge omega = (1 - u)^3 + (11/12)(1 - u)^4 + ... (series of ln^2 u - (1 - u)^2 at
  // u = 1): the cancellation-free form keeps full relative accuracy there (the naive formula
  // loses all digits at 1 - u = 1e-6). Relative tolerance: 1.0 x the next term, 11/12 e.
  for (double e : {1e-2, 1e-4, 1e-6}) {
    const double w = pss::singularWeight((1 - e) * h, h);
    EXPECT_NEAR(w / (e * e * e), 1.0 + 11.0 / 12.0 * e, 1.0 * e * e + 1e-9) << e;
  }
  double prev = std::numeric_limits<double>::infinity();
  for (int i = 1; i <= 1000; ++i) {
    const double r = h * std::pow(10.0, -15.0 + 15.0 * i / 1000.0) * (1 - 1e-12);
    const double w = pss::singularWeight(r, h);
    EXPECT_TRUE(std::isfinite(w));
    EXPECT_LE(w, prev);
    prev = w;
  }
  // No overflow close to the pole: ln(1e-300)^2 ~ 4.8e5.
  EXPECT_NEAR(pss::singularWeight(1e-300 * h, h), std::pow(std::log(1e-300), 2) - 1.0, 1e-6);
  // Against the printed formula away from the edge.
  const double u = 0.3;
  EXPECT_NEAR(pss::singularWeight(u * h, h), std::pow(std::log(u), 2) - u * u + 2 * u - 1, 1e-14);
}

// ---------------------------------------------------------------------------------------
// validate()

TEST(CellComplexValidate, BadComplexesNameTheCell) {
  {  // dangling reference
    CellComplex cc;
    cc.addPoint(V3(0, 0, 0), 0.5);
    addSegment(cc, V3(0, 0, 0), V3(1, 0, 0), {0.5}, 0.8, {0, 7});
    pss::test::expectInvalid([&] { cc.validate(); }, "cell 1 has a dangling boundary reference 7");
  }
  {  // a cycle (two curves bounding each other)
    CellComplex cc;
    cc.addPoint(V3(0, 0, 0), 0.5);
    addSegment(cc, V3(0, 0, 0), V3(1, 0, 0), {0.5}, 0.8, {2});
    addSegment(cc, V3(0, 0, 0), V3(0, 1, 0), {0.5}, 0.8, {1});
    pss::test::expectInvalid([&] { cc.validate(); }, "cycle of boundary references");
    pss::test::expectInvalid([&] { cc.validate(); }, "cell 1 ");
  }
  {  // a cell without samples
    CellComplex cc;
    cc.addPoint(V3(0, 0, 0), 0.5);
    cc.addPoint(V3(1, 0, 0), 0.5);
    Cell empty;
    empty.dim = 1;
    empty.h = 0.5;
    empty.boundary = {0, 1};
    cc.addCell(empty);
    pss::test::expectInvalid([&] { cc.validate(); }, "cell 2 has no samples");
    pss::test::expectInvalid([&] { cc.build(); }, "cell 2 has no samples");
  }
  {  // wrong boundary dimension, bad h, 0-cell with two samples
    CellComplex cc;
    cc.addPoint(V3(0, 0, 0), 0.5);
    Cell face;
    face.dim = 2;
    face.h = 1.0;
    face.samples.emplace_back(V3(0, 0, 0));
    face.boundary = {0};
    cc.addCell(face);
    pss::test::expectInvalid([&] { cc.validate(); }, "cell 1 (dimension 2) is bounded by cell 0 of dimension 0");
    CellComplex c2;
    c2.addPoint(V3(0, 0, 0), 0.0);
    pss::test::expectInvalid([&] { c2.validate(); }, "cell 0 has support radius h = 0");
    CellComplex c3;
    Cell two;
    two.h = 1;
    two.samples = {CellSample(V3(0, 0, 0)), CellSample(V3(1, 0, 0))};
    c3.addCell(two);
    pss::test::expectInvalid([&] { c3.validate(); }, "cell 0 is a 0-cell with 2 samples");
  }
  {  // options out of range
    CellComplex cc;
    pss::CellComplexOptions o;
    o.local_tolerance = 0.0;
    pss::test::expectInvalid([&] { cc.setOptions(o); }, "local_tolerance = 0");
    o = pss::CellComplexOptions();
    o.max_sweeps = 0;
    pss::test::expectInvalid([&] { cc.setOptions(o); }, "max_sweeps = 0");
    pss::test::expectInvalid([&] { cc.projectOntoCell(0, V3(0, 0, 0)); }, "not built");
  }
  {  // projecting before build()
    CellComplex cc;
    cc.addPoint(V3(0, 0, 0), 0.5);
    pss::test::expectInvalid([&] { cc.project(V3(0, 0, 0)); }, "not built");
  }
}

// ---------------------------------------------------------------------------------------
// Fig. 9.6: 5 points, 5 curves, 1 face, one sample per element.

struct Fig96 {
  CellComplex cc;
  std::vector<V3> corners;
  std::vector<int> curve_ids;
  int face = -1;
  V3 face_sample = V3(0.0, 0.0, 0.2);
  Fig96() {
    for (int k = 0; k < 5; ++k) {
      const double a = 2 * kPi * k / 5;
      corners.emplace_back(std::cos(a), std::sin(a), 0.0);
      cc.addPoint(corners.back(), 0.5);
    }
    // The face's h = 2.6 exceeds the shape's diameter (~2.3), and so do the curves': a curve
    // whose support ended inside the face's would drop out of the face's sums abruptly (its
    // q_j(x) ceases to exist while omega_face(|x - q_j|) > 0), a discontinuity of P that the
    // support rule of seed 9.2.3 excludes.
    for (int k = 0; k < 5; ++k) {
      const V3 mid = 0.5 * (corners[k] + corners[(k + 1) % 5]);
      Cell c;
      c.dim = 1;
      c.h = 2.6;
      c.samples.emplace_back(V3(1.12 * mid.x(), 1.12 * mid.y(), 0.05));  // bulging out and up
      c.boundary = {k, (k + 1) % 5};
      curve_ids.push_back(cc.addCell(std::move(c)));
    }
    Cell f;
    f.dim = 2;
    f.h = 2.6;
    f.samples.emplace_back(face_sample);
    f.boundary = curve_ids;
    face = cc.addCell(std::move(f));
    cc.build();
  }
};

TEST(CellComplexFig96, CurvesPassThroughTheirEndPoints) {
  // At an end point x = q_j the weight omega is at its pole, so c = x and Q(x) = x: exact up to
  // rounding (|P(q) - q| < 1e-9 per the spec; the pole rule returns q_j itself).
  Fig96 s;
  for (int k = 0; k < 5; ++k) {
    for (int end : {k, (k + 1) % 5}) {
      const CellProjection r = s.cc.projectOntoCell(s.curve_ids[k], s.corners[end]);
      ASSERT_EQ(r.status, PointStatus::Ok);
      EXPECT_LT((r.point - s.corners[end]).norm(), 1e-9) << "curve " << k << " end " << end;
    }
    // The whole complex: the corner itself (nearest candidate, lowest dimension on ties).
    const CellProjection r = s.cc.project(s.corners[k]);
    ASSERT_EQ(r.status, PointStatus::Ok);
    EXPECT_EQ(r.dim, 0);
    EXPECT_EQ(r.cell, k);
    EXPECT_LT((r.point - s.corners[k]).norm(), 1e-9);
  }
}

TEST(CellComplexFig96, FacePointsNearTheBoundaryStayInside) {
  Fig96 s;
  int on_face = 0, on_boundary = 0;
  // Query points in a ring around the boundary (radius 0.8 .. 1.3 of the corner circle) and
  // at heights -0.1 .. 0.3.
  for (int i = 0; i < 40; ++i) {
    const double a = 2 * kPi * (i + 0.37) / 40;
    for (double rad : {0.8, 0.95, 1.05, 1.3}) {
      for (double z : {-0.1, 0.1, 0.3}) {
        const V3 x(rad * std::cos(a), rad * std::sin(a), z);
        const CellProjection r = s.cc.project(x);
        ASSERT_EQ(r.status, PointStatus::Ok) << x.transpose();
        // On the surface S = {P(x) = x} (eq. 9.1), up to the sweep tolerance 1e-10 h with
        // h <= 2.6, hence 1e-9.
        const CellProjection again = s.cc.project(r.point);
        EXPECT_LT((again.point - r.point).norm(), 1e-9) << x.transpose();
        if (r.dim != 2) {
          ++on_boundary;
          continue;
        }
        ++on_face;
        // No face point beyond a half-space (9.4): recompute b_k = t_k x n for every curve at
        // its projection q_k(P), signed towards the face's sample (which dominates the
        // centroid), and require b_k^T (P - q_k) >= 0 up to 1e-9 (the same quantities as the
        // library's at the converged point, only evaluated independently; rounding ~1e-15).
        for (int k = 0; k < 5; ++k) {
          const CellProjection q = s.cc.projectOntoCell(s.curve_ids[k], r.point);
          // A curve with no support at P does not restrict the face there (nor in the library).
          if (q.status != PointStatus::Ok || q.dim != 1) continue;
          V3 b = q.tangent.cross(r.normal).normalized();
          if (b.dot(s.face_sample - q.point) < 0) b = -b;
          EXPECT_GE(b.dot(r.point - q.point), -1e-9) << "curve " << k << " x " << x.transpose();
        }
      }
    }
  }
  EXPECT_GT(on_face, 100);
  EXPECT_GT(on_boundary, 20);
}

TEST(CellComplexFig96, FaceContainsItsBoundaryCurves) {
  // A point q on a curve has q_j(q) = q: the pole of omega makes c = q, so the face's
  // projection returns q (within rounding, 1e-9).
  Fig96 s;
  for (int k = 0; k < 5; ++k) {
    for (double t : {0.2, 0.5, 0.8}) {
      const V3 x = (1 - t) * s.corners[k] + t * s.corners[(k + 1) % 5] + V3(0, 0, 0.05);
      const CellProjection q = s.cc.projectOntoCell(s.curve_ids[k], x);
      ASSERT_EQ(q.status, PointStatus::Ok);
      ASSERT_EQ(q.dim, 1);
      const CellProjection f = s.cc.projectOntoCell(s.face, q.point);
      ASSERT_EQ(f.status, PointStatus::Ok);
      EXPECT_LT((f.point - q.point).norm(), 1e-9) << "curve " << k << " t " << t;
    }
  }
}

TEST(CellComplexFig96, SmoothBlendKeepsInterpolationAndChangesTheCorners) {
  // With the blend (9.6) the curves still pass through their end points and the face still
  // contains its curves (the reference a curve hands on equals its candidate wherever that
  // lies inside its half-spaces, in particular on the curve), both to 1e-9 as above; near the
  // corners, where the curves' planes through their end points cut the face's support, the
  // face moves (the blend's purpose): some face point differs from the half-space mode by
  // more than 1e-3 (measured 4.5e-3 on this ring at 0.85 x the corner radius).
  Fig96 hard;
  Fig96 s;
  pss::CellComplexOptions o;
  o.boundary_mode = pss::BoundaryMode::SmoothBlend;
  s.cc.setOptions(o);
  for (int k = 0; k < 5; ++k) {
    const CellProjection r = s.cc.projectOntoCell(s.curve_ids[k], s.corners[k]);
    ASSERT_EQ(r.status, PointStatus::Ok);
    EXPECT_LT((r.point - s.corners[k]).norm(), 1e-9);
    const V3 x = 0.5 * (s.corners[k] + s.corners[(k + 1) % 5]) + V3(0, 0, 0.05);
    const CellProjection q = s.cc.projectOntoCell(s.curve_ids[k], x);
    ASSERT_EQ(q.status, PointStatus::Ok);
    const CellProjection f = s.cc.projectOntoCell(s.face, q.point);
    ASSERT_EQ(f.status, PointStatus::Ok);
    EXPECT_LT((f.point - q.point).norm(), 1e-9);
  }
  double largest = 0.0;
  for (int i = 0; i < 50; ++i) {
    const double a = 2 * kPi * i / 50;
    const V3 x(0.85 * std::cos(a), 0.85 * std::sin(a), 0.2);
    const CellProjection p = hard.cc.projectOntoCell(hard.face, x), q = s.cc.projectOntoCell(s.face, x);
    ASSERT_EQ(p.status, PointStatus::Ok);
    ASSERT_EQ(q.status, PointStatus::Ok);
    largest = std::max(largest, (p.point - q.point).norm());
  }
  EXPECT_GT(largest, 1e-3);
  std::printf("fig 9.6 blend: largest change %.3g\n", largest);
}

// ---------------------------------------------------------------------------------------
// A unit square patch bounded by 4 straight curves and 4 corner points.

TEST(CellComplexSquare, ReproducesThePlane) {
  // Every sample and every boundary projection has z = 0 exactly, so the centroid does and the
  // covariance's z row vanishes: the plane z = 0 is reproduced up to rounding (1e-9), and the
  // orthogonal foot point keeps (u, v).
  const CellComplex cc = unitSquare();
  for (int i = 0; i <= 18; ++i)
    for (int j = 0; j <= 18; ++j)
      for (double z : {0.01, 0.05, 0.12}) {
        const double u = 0.05 + 0.05 * i, v = 0.05 + 0.05 * j;
        const CellProjection r = cc.project(V3(u, v, z));
        ASSERT_EQ(r.status, PointStatus::Ok);
        EXPECT_LT(std::abs(r.point.z()), 1e-9);
        if (r.dim == 2) {
          EXPECT_LT(std::abs(r.point.x() - u) + std::abs(r.point.y() - v), 1e-9);
          EXPECT_NEAR(std::abs(r.normal.z()), 1.0, 1e-12);
        }
      }
}

TEST(CellComplexSquare, OutsideTheBoundaryLandsOnIt) {
  // Beyond a side the half-space (9.4) resets to the curve, which is the straight segment:
  // exact to 1e-9. Beyond a corner, the corner point.
  const CellComplex cc = unitSquare();
  for (double u : {0.2, 0.5, 0.8}) {
    const CellProjection r = cc.project(V3(u, -0.06, 0.03));
    ASSERT_EQ(r.status, PointStatus::Ok);
    EXPECT_EQ(r.dim, 1);
    EXPECT_LT((r.point - V3(u, 0, 0)).norm(), 1e-9);
  }
  const CellProjection r = cc.project(V3(1.05, 1.05, 0.02));
  ASSERT_EQ(r.status, PointStatus::Ok);
  EXPECT_EQ(r.dim, 0);
  EXPECT_EQ(r.cell, 2);
}

TEST(CellComplexSquare, SmoothBlendKeepsThePlaneAndTheInterior) {
  // eq. 9.6 as a function: exactly g Q + (1 - g) q_j with g = exp(-(h_j/h)^2), Q where h_j >= 0.
  const V3 Q(1, 2, 3), q(0, 0, 1);
  EXPECT_EQ(pss::smoothBoundaryBlend(Q, q, 0.0, 0.5), Q);
  const double g = std::exp(-0.25);
  EXPECT_LT((pss::smoothBoundaryBlend(Q, q, -0.25, 0.5) - (g * Q + (1 - g) * q)).norm(), 1e-15);
  // In the complex the blend changes only the reference points of curves beyond their end
  // points; over the square those lie in z = 0 too, so the plane stays exact (1e-9), and
  // inside the square (where every edge projection is within its segment) the results are
  // bitwise those of the half-space mode.
  CellComplex hard = unitSquare();
  CellComplex blend = unitSquare();
  pss::CellComplexOptions o;
  o.boundary_mode = pss::BoundaryMode::SmoothBlend;
  blend.setOptions(o);
  for (int i = -2; i <= 22; ++i)
    for (int j = -2; j <= 22; ++j) {
      const V3 x(0.05 * i, 0.05 * j, 0.04);
      const CellProjection a = hard.project(x), b = blend.project(x);
      ASSERT_EQ(b.status, PointStatus::Ok) << x.transpose();
      EXPECT_LT(std::abs(b.point.z()), 1e-9);
      if (i >= 1 && i <= 19 && j >= 1 && j <= 19) {
        EXPECT_EQ(a.point, b.point) << x.transpose();
        EXPECT_EQ(a.cell, b.cell);
      }
    }
}

TEST(CellComplexSquare, FarOrInvalidQueriesFailWithNaN) {
  const CellComplex cc = unitSquare();
  const CellProjection far = cc.project(V3(5, 5, 5));
  EXPECT_EQ(far.status, PointStatus::OutOfDomain);
  EXPECT_TRUE(far.point.array().isNaN().all());
  EXPECT_EQ(far.cell, -1);
  const CellProjection bad = cc.project(V3(std::nan(""), 0, 0));
  EXPECT_EQ(bad.status, PointStatus::InvalidInput);
  EXPECT_TRUE(bad.point.array().isNaN().all());
}

TEST(CellComplexSquare, DegenerateCellsFailWithNaN) {
  // A patch whose samples lie on one line has no plane (the covariance has rank one): every
  // query in reach fails as Degenerate with a NaN point; a curve with all samples at one
  // point likewise. Nothing throws or crashes, including queries exactly at a sample.
  CellComplex cc;
  Cell line;
  line.dim = 2;
  line.h = 0.3;
  for (int i = 0; i < 10; ++i) line.samples.emplace_back(V3(0.1 * i, 0, 0));
  line.closed = true;
  cc.addCell(line);
  Cell dot;
  dot.dim = 1;
  dot.h = 0.3;
  for (int i = 0; i < 5; ++i) dot.samples.emplace_back(V3(5, 5, 5));
  cc.addCell(dot);
  cc.build();
  for (const V3& x : {V3(0.35, 0.05, 0.02), V3(0.3, 0, 0), V3(5, 5, 5), V3(5.1, 5, 5)}) {
    const CellProjection r = cc.project(x);
    EXPECT_EQ(r.status, PointStatus::Degenerate) << x.transpose();
    EXPECT_TRUE(r.point.array().isNaN().all());
    EXPECT_EQ(r.cell, -1);
  }
}

TEST(CellComplexSquare, LargeCellUsesTheGrid) {
  // 250 x 250 samples in one patch, h = 3 spacings: with the grid each query touches ~30
  // samples, so 4000 queries take milliseconds (an O(n) scan would touch 2.5e8). Plane exact
  // to 1e-9 as above.
  CellComplex cc;
  const int n = 250;
  const double s = 1.0 / (n + 1);
  const V3 p[4] = {V3(0, 0, 0), V3(1, 0, 0), V3(1, 1, 0), V3(0, 1, 0)};
  for (const V3& c : p) cc.addPoint(c, 3 * s);
  std::vector<int> curves;
  for (int k = 0; k < 4; ++k) curves.push_back(addSegment(cc, p[k], p[(k + 1) % 4], interiorParams(n), 3 * s, {k, (k + 1) % 4}));
  Cell f;
  f.dim = 2;
  f.h = 3 * s;
  for (int i = 1; i <= n; ++i)
    for (int j = 1; j <= n; ++j) f.samples.emplace_back(V3(s * i, s * j, 0.0));
  f.boundary = curves;
  cc.addCell(std::move(f));
  cc.build();
  Eigen::Matrix3Xd q(3, 4000);
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  for (int i = 0; i < q.cols(); ++i) q.col(i) = V3(uni(rng), uni(rng), (uni(rng) - 0.5) * s);
  const std::vector<CellProjection> r = cc.projectPoints(q);
  for (int i = 0; i < q.cols(); ++i) {
    ASSERT_EQ(r[std::size_t(i)].status, PointStatus::Ok);
    EXPECT_LT(std::abs(r[std::size_t(i)].point.z()), 1e-9);
  }
}

// ---------------------------------------------------------------------------------------
// A cylinder side patch bounded by two closed circles (no 0-cells).

// An L-shaped plane patch, [0, 1]^2 without the notch [0.5, 1]^2, bounded by 6 straight
// curves; the corner (0.5, 0.5) is reflex. Next to it, a query in the notch has the projections
// of both notch curves among its boundary terms; each lies beyond the other's line, so a
// centroid that includes them (c_M of eq. 9.2) can sit on the notch side of a curve, and the
// half-space (9.4) signed by it let the patch go on into the notch. Signed by the patch's own
// samples, the notch stays empty and the L stays whole.
TEST(CellComplexReflexCorner, TheNotchOfAnLStaysEmpty) {
  const double h = 0.15;
  CellComplex cc;
  const V3 c[6] = {V3(0, 0, 0), V3(1, 0, 0), V3(1, 0.5, 0), V3(0.5, 0.5, 0), V3(0.5, 1, 0), V3(0, 1, 0)};
  for (const V3& p : c) cc.addPoint(p, h);
  std::vector<int> curves;
  for (int k = 0; k < 6; ++k) {
    const int n = int(std::lround((c[(k + 1) % 6] - c[k]).norm() / 0.05)) - 1;
    curves.push_back(addSegment(cc, c[k], c[(k + 1) % 6], interiorParams(n), h, {k, (k + 1) % 6}));
  }
  Cell f;
  f.dim = 2;
  f.h = h;
  for (int i = 1; i < 20; ++i)
    for (int j = 1; j < 20; ++j) {
      const double x = 0.05 * i, y = 0.05 * j;
      if (x >= 0.5 - 1e-9 && y >= 0.5 - 1e-9) continue;  // the notch and its two edges
      f.samples.emplace_back(V3(x, y, 0));
    }
  f.boundary = curves;
  const int patch = cc.addCell(f);
  cc.build();
  int in_notch = 0, on_l = 0;
  for (int i = -8; i <= 8; ++i)
    for (int j = -8; j <= 8; ++j) {
      const V3 x(0.5 + 0.01 * i + 0.003, 0.5 + 0.01 * j + 0.002, 0.01);
      const CellProjection p = cc.project(x);
      ASSERT_EQ(p.status, PointStatus::Ok) << x.transpose();
      EXPECT_NEAR(p.point.z(), 0.0, 1e-9);
      const bool notch = x.x() > 0.5 && x.y() > 0.5;
      if (notch) {
        ++in_notch;
        EXPECT_NE(p.cell, patch) << "the patch reaches into the notch at " << x.transpose();
        EXPECT_TRUE(p.point.x() <= 0.5 + 1e-9 || p.point.y() <= 0.5 + 1e-9) << p.point.transpose();
      } else if (std::min(std::abs(x.x() - 0.5), std::abs(x.y() - 0.5)) > 0.005) {
        ++on_l;
        EXPECT_EQ(p.cell, patch) << "a hole in the L at " << x.transpose();
        EXPECT_NEAR((p.point - V3(x.x(), x.y(), 0)).norm(), 0.0, 1e-9);
      }
    }
  EXPECT_GT(in_notch, 50);
  EXPECT_GT(on_l, 150);
}

TEST(CellComplexCylinder, ProjectionsLieOnTheCylinderWithinTheBias) {
  const double R = 1.0, hc = 0.3, hs = 0.3;
  const int n_around = 64;
  CellComplex cc;
  int circle[2];
  for (int k = 0; k < 2; ++k) {
    Cell c;
    c.dim = 1;
    c.h = hc;
    c.closed = true;
    for (int i = 0; i < n_around; ++i) {
      const double a = 2 * kPi * i / n_around;
      c.samples.emplace_back(V3(R * std::cos(a), R * std::sin(a), double(k)));
    }
    circle[k] = cc.addCell(std::move(c));
  }
  Cell side;
  side.dim = 2;
  side.h = hs;
  for (int row = 0; row < 10; ++row)
    for (int i = 0; i < n_around; ++i) {
      const double a = 2 * kPi * (i + 0.5 * (row % 2)) / n_around;
      side.samples.emplace_back(V3(R * std::cos(a), R * std::sin(a), 0.05 + 0.1 * row));
    }
  side.boundary = {circle[0], circle[1]};
  const int patch = cc.addCell(std::move(side));
  cc.build();

  // Bias bound [derived, math.md sections 2/10]: the weighted centroid of samples on a curve
  // of curvature 1/R lies m2 / (2R) inside, m2 the second moment of the weights along it. For
  // poly4 over a line m2 = h^2 / 11 (ratio of Beta integrals), so the circles shrink by
  // h_c^2 / (22 R) = 0.0041; the patch, with the disc moment h^2 / 12 per axis along the
  // curved direction, by h_s^2 / (24 R) = 0.0038. Near the circles the patch interpolates
  // them. Bound: 1.5 x the larger (the discrete sampling at ~3 samples per h shifts the
  // moments by tens of percent), on the inner side only (+1e-6 for rounding of the outer).
  const double bias = std::max(hc * hc / (22 * R), hs * hs / (24 * R));
  double worst = 0.0;
  for (int i = 0; i < 36; ++i) {
    const double a = 2 * kPi * (i + 0.21) / 36;
    for (double z : {0.01, 0.08, 0.3, 0.5, 0.77, 0.95, 0.995})
      for (double rad : {0.93, 1.0, 1.06}) {
        const CellProjection r = cc.project(V3(rad * std::cos(a), rad * std::sin(a), z));
        ASSERT_EQ(r.status, PointStatus::Ok);
        const double rr = std::hypot(r.point.x(), r.point.y());
        worst = std::max(worst, R - rr);
        EXPECT_LE(rr, R + 1e-6);
        EXPECT_GE(rr, R - 1.5 * bias) << "z " << z << " a " << a;
        // Inside the half-spaces of the two circles (9.4), up to the circles' own bias tilt.
        EXPECT_GE(r.point.z(), -1e-9);
        EXPECT_LE(r.point.z(), 1.0 + 1e-9);
        if (r.cell == patch) {
          // Normal radial to ~ the bias over h (the fit tilts by at most that order).
          const V3 radial = V3(r.point.x(), r.point.y(), 0).normalized();
          EXPECT_GT(std::abs(r.normal.dot(radial)), std::cos(bias / hs * 2));
        }
      }
  }
  RecordProperty("worst_inward_offset", std::to_string(worst));
  std::printf("cylinder: worst inward offset %.5f (bound %.5f)\n", worst, 1.5 * bias);
}

// ---------------------------------------------------------------------------------------
// Tangent constraints (seed 9.3.1).

TEST(CellComplexConstraints, PrescribedEndTangentIsInterpolated) {
  // A bent curve from A = 0 to B = e_x through (0.25, 0.1), (0.5, 0.15), (0.75, 0.1). Its
  // natural tangent at A points ~20 deg up; with the tangent e_x prescribed in A, the frame at
  // the pole is e_x exactly (1e-12), and close to A the constraint term omega h^2 t t^T
  // (omega = ln^2(r/h) ~ 50 at r = 1e-3 h) outweighs the samples' covariance (~0.07) by ~700,
  // so the tangent is within 1 deg; without the constraint it stays > 10 deg off.
  const auto make = [](bool constrained) {
    CellComplex cc;
    Cell a;
    a.h = 0.8;
    CellSample s(V3(0, 0, 0));
    if (constrained) s.tangent = V3(1, 0, 0);
    a.samples.push_back(s);
    cc.addCell(a);
    cc.addPoint(V3(1, 0, 0), 0.8);
    Cell c;
    c.dim = 1;
    c.h = 0.8;
    for (const V3& p : {V3(0.25, 0.1, 0), V3(0.5, 0.15, 0), V3(0.75, 0.1, 0)}) c.samples.emplace_back(p);
    c.boundary = {0, 1};
    cc.addCell(c);
    cc.build();
    return cc;
  };
  const CellComplex with = make(true), without = make(false);
  const auto angleDeg = [](const V3& t) { return std::acos(std::min(1.0, std::abs(t.normalized().x()))) * 180 / kPi; };
  const CellProjection at = with.projectOntoCell(2, V3(0, 0, 0));
  ASSERT_EQ(at.status, PointStatus::Ok);
  ASSERT_EQ(at.dim, 1);
  EXPECT_LT(1.0 - std::abs(at.tangent.x()), 1e-12);
  const V3 near(8e-4, 1e-4, 0);
  const CellProjection a = with.projectOntoCell(2, near), b = without.projectOntoCell(2, near);
  ASSERT_EQ(a.status, PointStatus::Ok);
  ASSERT_EQ(b.status, PointStatus::Ok);
  ASSERT_EQ(a.dim, 1);
  ASSERT_EQ(b.dim, 1);
  EXPECT_LT(angleDeg(a.tangent), 1.0);
  EXPECT_GT(angleDeg(b.tangent), 10.0);
}

TEST(CellComplexConstraints, PrescribedNormalsMakeTwoPatchesMeetSmoothly) {
  // The parabolic cylinder z = x^2 / 2 cut along the line x = 0 into two patches A (x < 0) and
  // B (x > 0) bounded by one curve C (with two end points). Analytic normals at x = -+d are
  // (-+d, 0, 1) / |.|: a jump of 2 atan(d) = 0.57 deg at d = 0.005. Each patch alone fits its
  // plane one-sidedly, tilting it by about the slope at the mean |x| of its support (~h/3 =
  // 0.05 rad = 3 deg per side, so a jump of ~6 deg). With the normal e_z prescribed on C's
  // samples (9.3.1), the frames at the curve are e_z and the jump falls below 1 deg; without,
  // it stays above 3 deg (measured: 0.09 deg with, 4.0 deg without).
  const auto make = [](bool constrained) {
    const double h = 0.15;
    CellComplex cc;
    cc.addPoint(V3(0, -0.6, 0), h);
    cc.addPoint(V3(0, 0.6, 0), h);
    Cell c;
    c.dim = 1;
    c.h = h;
    for (int i = -11; i <= 11; ++i) c.samples.emplace_back(V3(0, 0.05 * i, 0), constrained ? V3(0, 0, 1) : V3(0, 0, 0));
    c.boundary = {0, 1};
    const int curve = cc.addCell(c);
    for (double side : {-1.0, 1.0}) {
      Cell f;
      f.dim = 2;
      f.h = h;
      for (int i = 1; i <= 12; ++i)
        for (int j = -12; j <= 12; ++j) {
          const double x = side * 0.05 * i;
          f.samples.emplace_back(V3(x, 0.05 * j, 0.5 * x * x));
        }
      f.boundary = {curve};
      cc.addCell(f);
    }
    cc.build();
    return cc;
  };
  const double d = 0.005;
  for (bool constrained : {true, false}) {
    const CellComplex cc = make(constrained);
    for (double y : {-0.2, 0.0, 0.23}) {
      const CellProjection a = cc.projectOntoCell(3, V3(-d, y, 0.5 * d * d + 0.01));
      const CellProjection b = cc.projectOntoCell(4, V3(d, y, 0.5 * d * d + 0.01));
      ASSERT_EQ(a.status, PointStatus::Ok);
      ASSERT_EQ(b.status, PointStatus::Ok);
      ASSERT_EQ(a.dim, 2);
      ASSERT_EQ(b.dim, 2);
      const double jump = std::acos(std::min(1.0, std::abs(a.normal.dot(b.normal)))) * 180 / kPi;
      if (constrained) EXPECT_LT(jump, 1.0) << y;
      else EXPECT_GT(jump, 3.0) << y;
    }
  }
}

// ---------------------------------------------------------------------------------------
// A cube: 8 points, 12 curves, 6 faces.


TEST(CellComplexCube, NearAnEdgeLandsOnTheEdgeSegment) {
  // The straight edge is reproduced exactly (collinear samples and end points: the covariance
  // has rank one along the edge), and both faces reset to it outside their half-spaces; the
  // nearest candidate is the foot point on the edge: 1e-9.
  const Cube cube;
  const int edge = cube.edgeBetween(5, 7);  // x = 1, z = 1, y in [0, 1]
  ASSERT_GE(edge, 0);
  for (double y : {0.15, 0.3, 0.5, 0.72, 0.85})
    for (const V3& off : {V3(0.05, 0, 0.05), V3(0.1, 0, 0.02), V3(0.02, 0, 0.1), V3(0.01, 0, 0.01)}) {
      const CellProjection r = cube.cc.project(V3(V3(1, y, 1) + off));
      ASSERT_EQ(r.status, PointStatus::Ok);
      EXPECT_EQ(r.dim, 1);
      EXPECT_EQ(r.cell, edge);
      EXPECT_LT((r.point - V3(1, y, 1)).norm(), 1e-9) << y << " " << off.transpose();
      EXPECT_NEAR(std::abs(r.tangent.y()), 1.0, 1e-12);
    }
  // Beyond a corner: the corner (cell 7).
  const CellProjection c = cube.cc.project(V3(1.04, 1.05, 1.06));
  ASSERT_EQ(c.status, PointStatus::Ok);
  EXPECT_EQ(c.dim, 0);
  EXPECT_EQ(c.cell, 7);
}

TEST(CellComplexCube, NearAFaceMiddleLandsOnTheFacePlane) {
  // Planar samples and boundary: exact plane (1e-9), foot point keeps the tangential
  // coordinates.
  const Cube cube;
  for (double u : {0.3, 0.5, 0.66})
    for (double v : {0.35, 0.5, 0.61})
      for (double d : {-0.08, 0.03, 0.1}) {
        const CellProjection r = cube.cc.project(V3(u, v, 1 + d));
        ASSERT_EQ(r.status, PointStatus::Ok);
        EXPECT_EQ(r.dim, 2);
        EXPECT_EQ(r.cell, cube.face_ids[2 * 2 + 1]);  // axis z, value 1
        EXPECT_LT((r.point - V3(u, v, 1)).norm(), 1e-9);
      }
}

TEST(CellComplexCube, FaceNormalsMeetAtNinetyDegrees) {
  // Two faces meeting at the edge x = 1, z = 1: normals +-e_z and +-e_x; 90 deg +- 1 deg.
  const Cube cube;
  for (double y : {0.2, 0.5, 0.8}) {
    const CellProjection top = cube.cc.project(V3(0.93, y, 1.04));
    const CellProjection side = cube.cc.project(V3(1.04, y, 0.93));
    ASSERT_EQ(top.status, PointStatus::Ok);
    ASSERT_EQ(side.status, PointStatus::Ok);
    ASSERT_EQ(top.dim, 2);
    ASSERT_EQ(side.dim, 2);
    const double angle = std::acos(std::min(1.0, std::abs(top.normal.dot(side.normal)))) * 180 / kPi;
    EXPECT_NEAR(angle, 90.0, 1.0);
  }
}

TEST(CellComplexCube, DeterministicForOneAndTwoThreads) {
  Cube cube;
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> uni(-0.15, 1.15);
  Eigen::Matrix3Xd pts(3, 3000);
  for (int i = 0; i < pts.cols(); ++i) {
    V3 p(uni(rng), uni(rng), uni(rng));
    // Push towards the nearest face so most points are near the surface.
    int a = 0;
    double best = 1e9;
    for (int k = 0; k < 3; ++k)
      for (double v : {0.0, 1.0})
        if (std::abs(p(k) - v) < best) {
          best = std::abs(p(k) - v);
          a = k;
        }
    p(a) = std::round(p(a)) + (p(a) - std::round(p(a))) * 0.5;
    pts.col(i) = p;
  }
  pss::CellComplexOptions o;
  o.threads = 1;
  cube.cc.setOptions(o);
  const std::vector<CellProjection> one = cube.cc.projectPoints(pts);
  o.threads = 2;
  cube.cc.setOptions(o);
  const std::vector<CellProjection> two = cube.cc.projectPoints(pts);
  ASSERT_EQ(one.size(), two.size());
  int ok = 0;
  for (std::size_t i = 0; i < one.size(); ++i) {
    EXPECT_EQ(std::memcmp(one[i].point.data(), two[i].point.data(), sizeof(double) * 3), 0) << i;
    EXPECT_EQ(one[i].cell, two[i].cell);
    EXPECT_EQ(one[i].status, two[i].status);
    ok += one[i].status == PointStatus::Ok;
  }
  EXPECT_GT(ok, 2900);
}

}  // namespace

namespace {

TEST(CellComplexReadme, ExampleCompilesAndHolds) {
  // The README example: a straight edge between two points; exact (1e-12).
  pss::CellComplex cc;
  int a = cc.addPoint({0, 0, 0}, 0.4), b = cc.addPoint({1, 0, 0}, 0.4);
  pss::Cell edge;
  edge.dim = 1;
  edge.h = 0.4;
  edge.boundary = {a, b};
  for (double t : {0.25, 0.5, 0.75}) edge.samples.emplace_back(Eigen::Vector3d(t, 0, 0));
  cc.addCell(edge);
  cc.build();
  pss::CellProjection r = cc.project({0.5, 0.1, 0});
  ASSERT_EQ(r.status, pss::PointStatus::Ok);
  EXPECT_EQ(r.dim, 1);
  EXPECT_EQ(r.cell, 2);
  EXPECT_LT((r.point - Eigen::Vector3d(0.5, 0, 0)).norm(), 1e-12);
}

}  // namespace
