// The smoothing bias and its correction (math.md section 2b): the local second-order fit
// a = -1/2 tr(II M) from the weighted samples, with II from the sample normals (slope fit), the
// smoothed mean-curvature field (no normals, spherical supports) or the heights (quadric fit,
// ellipsoids without normals), its taper at large h kappa, and the corrected surface in
// projections, f_c and rays. Ground truth: sphere, ring cylinder, torus (elliptic and saddle
// points), and a cylinder under ellipsoidal supports, where the moments are anisotropic and a
// mean-curvature correction is wrong by a factor (A^2 + B^2) / (2 B^2).
#include "support/samplers.h"

#include <pss/surface/point_set_surface.h>
#include <pss/surface/ray_intersection.h>

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>

#include <cmath>
#include <cstdio>
#include <memory>

namespace {

using pss::PointSetSurface;
using pss::SurfaceBias;
using pss::SurfaceOptions;
using pss::SurfaceSamples;
using pss::test::Rng;

Eigen::Vector3d randomUnit(Rng& rng) {
  for (;;) {
    const Eigen::Vector3d v(rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1));
    const double n = v.norm();
    if (n > 0.1 && n <= 1.0) return v / n;
  }
}

SurfaceOptions corrected(bool on = true) {
  SurfaceOptions o;
  o.bias_correction = on;
  return o;
}

// Eigenvalues of the shape operator on the tangent plane of n, ascending.
Eigen::Vector2d tangentEigenvalues(const SurfaceBias& b, const Eigen::Vector3d& n) {
  const Eigen::Vector3d t0 = std::abs(n.x()) < 0.6 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  const Eigen::Vector3d e1 = (t0 - n * n.dot(t0)).normalized(), e2 = n.cross(e1);
  Eigen::Matrix2d S;
  S << e1.dot(b.shape * e1), e1.dot(b.shape * e2), e2.dot(b.shape * e1), e2.dot(b.shape * e2);
  return Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(S).eigenvalues();
}

// Poly4 weights over a flat disc of radius h: M = h^2 / 12 per axis (math.md 2b), so the
// centroid sits delta = (k1 + k2) h^2 / 24 inside a surface of principal curvatures k1, k2.
double predictedOffset(double k1, double k2, double h) { return (k1 + k2) * h * h / 24.0; }

struct Stats {
  double sum = 0, max_abs = 0;
  int n = 0;
  void add(double e) {
    sum += e;
    max_abs = std::max(max_abs, std::abs(e));
    ++n;
  }
  double mean() const { return n ? sum / n : 0.0; }
};

TEST(SurfaceBias, SphereFromNormalsAndFromHeights) {
  const double R = 1.0, h = 0.2;
  const auto cloud = pss::test::fibonacciSphere(40000, R);
  const double delta = predictedOffset(1 / R, 1 / R, h);
  for (bool normals : {true, false}) {
    const PointSetSurface surface(pss::test::globalSamples(cloud, h, normals), corrected());
    Rng rng(5);
    Stats off, k;
    for (int t = 0; t < 200; ++t) {
      const Eigen::Vector3d u = randomUnit(rng);
      const SurfaceBias b = surface.bias(u * R);
      ASSERT_TRUE(b.status == pss::PointStatus::Ok) << pss::toString(b.status);
      EXPECT_EQ(b.from_normals, normals);
      EXPECT_EQ(b.from_field, !normals);  // spherical supports without normals: the smoothed field
      // Outward n when there are normals; without them n follows a reference direction.
      const double sign = b.shape.trace() < 0 ? 1.0 : -1.0;
      const Eigen::Vector2d ev = tangentEigenvalues(b, u) * sign;
      k.add(ev(0) + 1 / R), k.add(ev(1) + 1 / R);
      // II n = 0 and M tangential.
      EXPECT_LT((b.shape * u).norm(), 0.02 / R);
      EXPECT_NEAR(b.scale_curvature, h / R, 0.1 * h / R);
      EXPECT_EQ(b.taper, 1.0);
      off.add(sign * b.offset - delta);
    }
    std::printf("[ measured ] sphere %s: delta %.3e, offset error mean %.2e max %.2e; curvature error max %.3f\n",
                normals ? "normals" : "field", delta, off.mean(), off.max_abs, k.max_abs);
    // Exact samples: the fit's own error is the next order, (h k)^2 / 10 of delta, and the
    // spiral's sampling pattern; the field's medians of pointwise H within 3 %.
    EXPECT_LT(off.max_abs, (normals ? 0.05 : 0.1) * delta) << normals;
    EXPECT_LT(k.max_abs, 0.03 / R) << normals;
  }
}

TEST(SurfaceBias, RingCylinderAndTorusSaddle) {
  {
    const double R = 1.0, h = 0.2, s = 0.025;
    const int per_ring = int(std::lround(2 * M_PI * R / s));
    const PointSetSurface surface(pss::test::globalSamples(pss::test::cylinderRings(81, per_ring, R, -1.0, s), h),
                                  corrected());
    Rng rng(6);
    for (int t = 0; t < 100; ++t) {
      const double phi = rng.uniform(0, 2 * M_PI), z = rng.uniform(-0.4, 0.4);
      const Eigen::Vector3d n(std::cos(phi), std::sin(phi), 0.0);
      const SurfaceBias b = surface.bias(Eigen::Vector3d(n.x(), n.y(), z));
      ASSERT_TRUE(b.status == pss::PointStatus::Ok);
      const Eigen::Vector2d ev = tangentEigenvalues(b, n);
      EXPECT_NEAR(ev(0), -1 / R, 0.03 / R);  // around the axis
      EXPECT_NEAR(ev(1), 0.0, 0.03 / R);     // along it
      EXPECT_NEAR(b.offset, predictedOffset(1 / R, 0, h), 0.05 * predictedOffset(1 / R, 0, h));
    }
  }
  {  // torus R = 1, r = 0.5 at its inner equator: k = 2 and -2, mean curvature 0
    const double R = 1.0, r = 0.5, h = 0.1;
    const PointSetSurface surface(pss::test::globalSamples(pss::test::torus(300000, R, r, 0.0, 3), h), corrected());
    Rng rng(7);
    const double outer = predictedOffset(1 / r, 1 / (R + r), h);
    for (int t = 0; t < 60; ++t) {
      const double u = rng.uniform(0, 2 * M_PI);
      const Eigen::Vector3d x((R - r) * std::cos(u), (R - r) * std::sin(u), 0.0);
      const SurfaceBias b = surface.bias(x);
      ASSERT_TRUE(b.status == pss::PointStatus::Ok);
      const Eigen::Vector3d n(-std::cos(u), -std::sin(u), 0.0);
      const Eigen::Vector2d ev = tangentEigenvalues(b, n);
      EXPECT_NEAR(ev(0), -1 / r, 0.1 / r);
      EXPECT_NEAR(ev(1), 1 / (R - r), 0.1 / r);
      // A saddle of zero mean curvature: no bias to first order; the next orders (k2 varies
      // along the tube) leave ~1e-4 here, which the fit follows: the corrected projection is
      // on the torus.
      EXPECT_LT(std::abs(b.offset), 0.2 * outer);
      const pss::ProjectionResult p = surface.project(x);
      ASSERT_TRUE(p.ok());
      EXPECT_LT(pss::test::torusDistance(p.point, R, r), 0.03 * outer);
    }
  }
}

// Ellipsoidal supports elongated along a cylinder's axis: the weights' moments are B^2 / 12
// around it and A^2 / 12 along it, so the bias is k B^2 / 24, not the mean-curvature
// correction's k (A^2 + B^2) / 48 (4x too large here).
TEST(SurfaceBias, AnisotropicMomentsOfEllipsoidalSupports) {
  const double R = 1.0, s = 0.02, A = 0.4, B = 0.12;
  const int per_ring = int(std::lround(2 * M_PI * R / s));
  const auto cloud = pss::test::cylinderRings(121, per_ring, R, -1.2, s);
  SurfaceSamples samples;
  samples.mode = pss::SupportMode::Ellipsoid;
  for (const auto& p : cloud) {
    const Eigen::Vector3d x(p.x, p.y, p.z), n(p.normal_x, p.normal_y, p.normal_z);
    const Eigen::Vector3d axis = Eigen::Vector3d::UnitZ(), tangent = axis.cross(n);
    Eigen::Matrix3d M;
    M.row(0) = n.transpose() / B;
    M.row(1) = tangent.transpose() / B;
    M.row(2) = axis.transpose() / A;
    samples.positions.push_back(x);
    samples.normals.push_back(n);
    samples.inverse_transforms.push_back(M);
  }
  const double delta = 1 / R * B * B / 24.0, isotropic = 1 / R * (A * A + B * B) / 48.0;
  ASSERT_GT(isotropic, 3 * delta);
  for (const bool normals : {true, false}) {
    SurfaceSamples sm = samples;
    if (!normals) sm.normals.clear();  // ellipsoids without normals: II from the heights
    const PointSetSurface plain(sm, corrected(false)), surface(sm, corrected());
    Rng rng(8);
    Stats before, after, tensor;
    for (int t = 0; t < 200; ++t) {
      const double phi = rng.uniform(0, 2 * M_PI), z = rng.uniform(-0.5, 0.5);
      const double rho = R + rng.uniform(-0.05, 0.05);
      const Eigen::Vector3d x(rho * std::cos(phi), rho * std::sin(phi), z);
      const pss::ProjectionResult p0 = plain.project(x), p1 = surface.project(x);
      ASSERT_TRUE(p0.ok() && p1.ok());
      before.add(p0.point.head<2>().norm() - R);
      after.add(p1.point.head<2>().norm() - R);
      const SurfaceBias b = surface.bias(p0.point);
      EXPECT_FALSE(b.from_field);
      const Eigen::Vector3d tangent(-std::sin(phi), std::cos(phi), 0.0);
      tensor.add(tangent.dot(b.moments * tangent) / (B * B / 12.0) - 1.0);
    }
    std::printf("[ measured ] ellipsoidal cylinder (%s): delta %.3e (isotropic %.3e), rho-R plain %.2e, corrected "
                "mean %.2e max %.2e; M_tt / (B^2/12) - 1 max %.3f\n",
                normals ? "normals" : "heights", delta, isotropic, before.mean(), after.mean(), after.max_abs,
                tensor.max_abs);
    EXPECT_NEAR(before.mean(), -delta, 0.15 * delta);  // the plain surface sits the predicted bias inside
    EXPECT_LT(std::abs(after.mean()), 0.1 * delta);
    EXPECT_LT(after.max_abs, 0.25 * delta);
  }
}

// Thin parts: at h k = 1.5 the quadratic model does not hold (the supports reach around the
// tube); the correction is switched off there instead of overshooting.
TEST(SurfaceBias, TaperedAtLargeScaleCurvature) {
  const double R = 0.08, h = 0.12, s = 0.01;
  const int per_ring = int(std::lround(2 * M_PI * R / s));
  const auto cloud = pss::test::cylinderRings(101, per_ring, R, -0.5, s);
  const PointSetSurface plain(pss::test::globalSamples(cloud, h), corrected(false)),
      surface(pss::test::globalSamples(cloud, h), corrected());
  Rng rng(9);
  Stats before, after;
  for (int t = 0; t < 100; ++t) {
    const double phi = rng.uniform(0, 2 * M_PI), z = rng.uniform(-0.2, 0.2);
    const Eigen::Vector3d x(R * std::cos(phi), R * std::sin(phi), z);
    const SurfaceBias b = surface.bias(x);
    if (b.status != pss::PointStatus::Ok) continue;
    EXPECT_GT(b.scale_curvature, 1.0);
    EXPECT_EQ(b.offset, 0.0);
    const pss::ProjectionResult p0 = plain.project(x), p1 = surface.project(x);
    if (!p0.ok() || !p1.ok()) continue;
    before.add(p0.point.head<2>().norm() - R);
    after.add(p1.point.head<2>().norm() - R);
  }
  ASSERT_GT(after.n, 50);
  EXPECT_LE(after.max_abs, before.max_abs + 1e-12);
}

// The corrected surface is one surface: projections end on f_c = 0, and rays hit it where
// projections put it.
TEST(SurfaceBias, ProjectionsAndRaysEndOnTheCorrectedSurface) {
  const double R = 1.0, h = 0.2;
  const auto surface_ptr =
      std::make_shared<const PointSetSurface>(pss::test::globalSamples(pss::test::fibonacciSphere(40000, R), h), corrected());
  const PointSetSurface& surface = *surface_ptr;
  const double delta = predictedOffset(1 / R, 1 / R, h);
  const pss::RayIntersection rays(surface_ptr);
  Rng rng(10);
  Stats proj, ray, fc;
  for (int t = 0; t < 200; ++t) {
    const Eigen::Vector3d u = randomUnit(rng);
    const pss::ProjectionResult p = surface.project(u * (R + 0.05));
    ASSERT_TRUE(p.ok());
    proj.add(p.point.norm() - R);
    fc.add(surface.correctedValue(p.point));
    // Rays within 60 degrees of the normal, from outside.
    Eigen::Vector3d d = -u + 0.5 * randomUnit(rng);
    d.normalize();
    const pss::RayHit hit = rays.intersect(pss::Ray{u * (R + 0.5) - d * 0.0, d});
    if (!hit.hit()) continue;
    ray.add(hit.point.norm() - R);
  }
  std::printf("[ measured ] corrected sphere: delta %.3e; projections |q|-R max %.2e, f_c max %.2e, ray hits "
              "|y|-R mean %.2e max %.2e (%d)\n",
              delta, proj.max_abs, fc.max_abs, ray.mean(), ray.max_abs, ray.n);
  EXPECT_LT(proj.max_abs, 0.05 * delta);
  EXPECT_LT(fc.max_abs, 0.05 * delta);
  ASSERT_GT(ray.n, 150);
  EXPECT_LT(ray.max_abs, 0.1 * delta);
  // The plain surface's rays sit the full bias inside.
  const pss::RayIntersection plain_rays(
      std::make_shared<const PointSetSurface>(pss::test::globalSamples(pss::test::fibonacciSphere(40000, R), h)));
  const pss::RayHit hit = plain_rays.intersect(pss::Ray{Eigen::Vector3d(0, 0, 2), Eigen::Vector3d(0, 0, -1)});
  ASSERT_TRUE(hit.hit());
  EXPECT_NEAR(hit.point.norm() - R, -delta, 0.1 * delta);
}

}  // namespace

// Where the quadratic model holds: on a sphere (every h k a sphere can have) the raw offset
// against the true one, R minus the radius of the plain surface, for h k from 0.2 to 1.2.
TEST(SurfaceBias, QuadraticModelAgainstScaleCurvature) {
  const double R = 1.0;
  const auto cloud = pss::test::fibonacciSphere(60000, R);
  for (const double h : {0.2, 0.4, 0.6, 0.8, 1.0, 1.2}) {
    for (const bool normals : {true, false}) {
      const PointSetSurface plain(pss::test::globalSamples(cloud, h, normals)),
          surface(pss::test::globalSamples(cloud, h, normals), corrected());
      const Eigen::Vector3d u = Eigen::Vector3d(0.3, 0.5, 0.8).normalized();
      const pss::ProjectionResult p = plain.project(u * R);
      ASSERT_TRUE(p.ok());
      const double truth = R - p.point.norm();
      const SurfaceBias b = surface.bias(p.point);
      const double sign = b.shape.trace() < 0 ? 1.0 : -1.0;
      std::printf("[ measured ] sphere h k %.1f %s: true offset %.4e, raw %.4e (%.1f %%), hk %.3f taper %.2f\n", h / R,
                  normals ? "normals" : "field  ", truth, sign * b.raw_offset, 100 * (sign * b.raw_offset / truth - 1),
                  b.scale_curvature, b.taper);
    }
  }
}

TEST(SurfaceBias, QuadraticModelAgainstScaleCurvatureCylinder) {
  const double R = 1.0, s = 0.02;
  const int per_ring = int(std::lround(2 * M_PI * R / s));
  const auto cloud = pss::test::cylinderRings(201, per_ring, R, -2.0, s);
  for (const double h : {0.2, 0.4, 0.6, 0.8, 1.0, 1.2}) {
    for (const bool normals : {true, false}) {
      const PointSetSurface plain(pss::test::globalSamples(cloud, h, normals)),
          surface(pss::test::globalSamples(cloud, h, normals), corrected());
      const Eigen::Vector3d x(0.6, 0.8, 0.1);
      const pss::ProjectionResult p = plain.project(x);
      ASSERT_TRUE(p.ok());
      const double truth = R - p.point.head<2>().norm();
      const SurfaceBias b = surface.bias(p.point);
      const double sign = b.shape.trace() < 0 ? 1.0 : -1.0;
      std::printf("[ measured ] cylinder h k %.1f %s: true offset %.4e, raw %.4e (%.1f %%), hk %.3f taper %.2f\n", h / R,
                  normals ? "normals" : "field  ", truth, sign * b.raw_offset, 100 * (sign * b.raw_offset / truth - 1),
                  b.scale_curvature, b.taper);
    }
  }
}
