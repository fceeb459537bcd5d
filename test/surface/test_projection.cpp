// Tests of pss/surface/projection.h through PointSetSurface::project (math.md sections 2, 3, 5):
// exact reproduction of a plane, the biased radius r* of spheres, cylinders and tori, principal
// curvatures, iteration counts, the domain and the option checks.
#include <pss/common/symmetric_eigen.h>
#include <pss/common/exceptions.h>
#include <pss/surface/point_set_surface.h>
#include <pss/surface/projection.h>

#include "support/samplers.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <map>
#include <numeric>
#include <sstream>
#include <string>
#include <vector>

namespace {

using pss::CovarianceCenter;
using pss::NormalMethod;
using pss::PointSetSurface;
using pss::PointStatus;
using pss::ProjectionOperator;
using pss::ProjectionOptions;
using pss::ProjectionResult;
using pss::SupportMode;
using pss::SurfaceOptions;
using pss::SurfaceSamples;
using pss::test::Rng;

using pss::test::globalSamples;

// Near-uniform torus (major R about the z axis, minor r): rings of constant v spaced s apart along
// the tube, each with round(2 pi (R + r cos v) / s) points, alternate rings offset by half a step.
// Area per sample ~ s^2 everywhere (the samplers' random torus is too noisy for the bias test).
pcl::PointCloud<pcl::PointNormal> torusRings(double R, double r, double s) {
  pcl::PointCloud<pcl::PointNormal> c;
  const int nv = 2 * int(std::lround(M_PI * r / s));  // even: v = 0 and v = pi are rings
  for (int i = 0; i < nv; ++i) {
    const double v = 2 * M_PI * i / nv;
    const double rho = R + r * std::cos(v);
    const int nu = std::max(3, int(std::lround(2 * M_PI * rho / s)));
    for (int j = 0; j < nu; ++j) {
      const double u = 2 * M_PI * (j + 0.5 * (i % 2)) / nu;
      const Eigen::Vector3d n(std::cos(v) * std::cos(u), std::cos(v) * std::sin(u), std::sin(v));
      const Eigen::Vector3d p(rho * std::cos(u), rho * std::sin(u), r * std::sin(v));
      pcl::PointNormal q;
      q.x = float(p.x()), q.y = float(p.y()), q.z = float(p.z());
      q.normal_x = float(n.x()), q.normal_y = float(n.y()), q.normal_z = float(n.z());
      c.push_back(q);
    }
  }
  c.width = c.size();
  c.height = 1;
  return c;
}

double percentile(std::vector<int> v, double p) {
  std::sort(v.begin(), v.end());
  const std::size_t k = std::min(v.size() - 1, std::size_t(std::ceil(p * v.size())) - (p > 0 ? 1 : 0));
  return v[k];
}

Eigen::Vector3d randomUnit(Rng& rng) {
  return Eigen::Vector3d(rng.normal(), rng.normal(), rng.normal()).normalized();
}

// ---------------------------------------------------------------------------------------------
// Plane: exact (math.md section 3 tests)

// Plane grid z = 0, s = 0.05, h = 3 s, outward normals +z. As f(x) = -z and n = e_z exactly
// (test_point_set_surface), every operator lands on (u, v, 0) in its first step, and the second
// step confirms (moves by rounding only), so iterations = 2 (1 if x is within the tolerance
// already) and |q - (u, v, 0)| is rounding,
// ~1e-16: 1e-9 is the bound. The query-centred covariance tilts n(x) off e_z by
// O(z |c - x| / h^2) for z != 0 (up to ~3e-3 here), so its first step lands next to the plane,
// the second on it (where its n is exact) and a third confirms.
TEST(Projection, PlaneReproducedExactly) {
  const double s = 0.05, h = 3 * s;
  const auto cloud = pss::test::planeGrid(-1, 1, -1, 1, s);
  struct V {
    NormalMethod m;
    CovarianceCenter c;
    bool normals;
  };
  const V variants[] = {{NormalMethod::Covariance, CovarianceCenter::Centroid, true},
                        {NormalMethod::Covariance, CovarianceCenter::Centroid, false},
                        {NormalMethod::Covariance, CovarianceCenter::Query, true},
                        {NormalMethod::InputNormals, CovarianceCenter::Centroid, true},
                        {NormalMethod::OrientedAverage, CovarianceCenter::Centroid, true}};
  const ProjectionOperator ops[] = {ProjectionOperator::Simple, ProjectionOperator::AlmostOrthogonal,
                                    ProjectionOperator::Orthogonal};
  Rng rng(1);
  for (const V& v : variants) {
    SurfaceOptions so;
    so.normal_method = v.m;
    so.covariance_center = v.c;
    const PointSetSurface surface(globalSamples(cloud, h, v.normals), so);
    for (ProjectionOperator op : ops) {
      ProjectionOptions po;
      po.method = op;
      for (int t = 0; t < 200; ++t) {
        // The query-centred covariance's normal is the in-plane eigenvector beyond |z| = h/sqrt(12)
        // = 0.29 h (see test_point_set_surface), so it starts within 0.25 h.
        const double zmax = v.c == CovarianceCenter::Query ? 0.25 : 0.5;
        const Eigen::Vector3d x(rng.uniform(-0.6, 0.6), rng.uniform(-0.6, 0.6), rng.uniform(-zmax, zmax) * h);
        const ProjectionResult r = surface.project(x, po);
        const std::string what = std::string(pss::toString(op)) + " " + pss::toString(v.m) +
                                 (v.c == CovarianceCenter::Query ? "/query" : "") + (v.normals ? "" : "/unoriented");
        std::ostringstream detail;
        detail.precision(17);
        detail << what << " x=" << x.transpose() << " q=" << r.point.transpose() << " iterations " << r.iterations
               << " status " << pss::toString(r.status);
        ASSERT_TRUE(r.ok()) << detail.str();
        EXPECT_LT(std::abs(r.point.z()), 1e-9) << detail.str();  // on the plane
        // The foot point is (u, v, 0), except for the simple operator with the tilted query-centred
        // normal: it moves along n(x), not along e_z, and drifts tangentially by ~z * tilt (its
        // path is not orthogonal, math.md section 3).
        if (!(op == ProjectionOperator::Simple && v.c == CovarianceCenter::Query))
          EXPECT_LT((r.point - Eigen::Vector3d(x.x(), x.y(), 0.0)).norm(), 1e-9) << detail.str();
        // One step when x is already within the tolerance (1e-4 h) of the plane.
        if (v.c == CovarianceCenter::Query)
          EXPECT_LE(r.iterations, 3) << detail.str();
        else
          EXPECT_EQ(r.iterations, std::abs(x.z()) < po.tolerance * h ? 1 : 2) << detail.str();
        // Exact normal +-e_z (oriented like n(q); unoriented data may give either sign).
        EXPECT_LT(std::abs(std::abs(r.normal.z()) - 1.0), 1e-12);
        if (v.normals) EXPECT_GT(r.normal.z(), 0.0);
        EXPECT_LT(std::abs(std::abs(r.frame_normal.z()) - 1.0), 1e-12);
        // Flat: both curvatures vanish. The Hessian is a difference of exact gradients (-e_z up
        // to 1e-15) over 2 * 1e-3 h, so |k| <= 1e-15 / 3e-4 ~ 1e-11.
        EXPECT_LT(std::abs(r.k1), 1e-9);
        EXPECT_LT(std::abs(r.k2), 1e-9);
      }
    }
  }
}

// ---------------------------------------------------------------------------------------------
// Biased radius r* (math.md section 2) and curvature (section 5)
//
// With isotropic poly4 weights of support h on a dense uniform sampling the zero set moves
// towards the centre of curvature by delta = H m2 / 2, H = (k1 + k2)/2, m2 = E_w[rho^2] = h^2/6.
// Tolerances: 10 % of delta for the higher-order terms of that expansion (relative size
// O((h k)^2) = 4 % for h k = 0.2; the spec's numeric check found 1 %), plus a sampling term.
// The samplings are deterministic and quasi-uniform (Fibonacci sphere, offset rings), so their
// discretisation error of the weighted centroid is a quadrature error; it is bounded here by
// the random-sampling standard error of the centroid height, sqrt(Var_w(rho^2/2 k)) / sqrt(N_eff),
// N_eff = (sum w)^2 / sum w^2 = 9/25 N for poly4 on a disc holding N samples, Var_w(rho^2) =
// h^4/21 - h^4/36 = 0.0198 h^4. That is a conservative bound for a quasi-uniform set (whose
// quadrature error decays faster than 1/sqrt(N)) and still well below delta.
struct BiasTolerance {
  double delta;     ///< predicted shift
  double sampling;  ///< sampling term
  double total() const { return 0.1 * std::abs(delta) + sampling; }
};

BiasTolerance biasTolerance(double k1, double k2, double h, double spacing) {
  BiasTolerance t;
  const double m2 = h * h / 6.0;
  t.delta = 0.5 * (k1 + k2) * m2 / 2.0;
  const double n = M_PI * h * h / (spacing * spacing);  // samples in a support disc
  const double neff = 9.0 / 25.0 * n;
  const double kmax = std::max(std::abs(k1), std::abs(k2));
  t.sampling = std::sqrt(0.0198) * h * h * kmax / 2.0 / std::sqrt(neff);
  return t;
}

struct Stats {
  double mean = 0, max_abs = 0;
  int n = 0;
  void add(double e) {
    mean += e;
    max_abs = std::max(max_abs, std::abs(e));
    ++n;
  }
  double avg() const { return n ? mean / n : NAN; }
};

TEST(Projection, SphereAtBiasedRadius) {
  const double R = 1.0, h = 0.2;
  const std::size_t n = 40000;
  const double spacing = std::sqrt(4 * M_PI * R * R / n);
  const PointSetSurface surface(globalSamples(pss::test::fibonacciSphere(n, R), h));
  const double rstar = R - h * h / (12 * R);
  const BiasTolerance tol = biasTolerance(1 / R, 1 / R, h, spacing);
  ASSERT_NEAR(R - tol.delta, rstar, 1e-15);
  Rng rng(2);
  for (ProjectionOperator op : {ProjectionOperator::AlmostOrthogonal, ProjectionOperator::Orthogonal}) {
    ProjectionOptions po;
    po.method = op;
    Stats radius, k1e, k2e;
    double worst_dir = 0, worst_normal = 0;
    for (int t = 0; t < 500; ++t) {
      const Eigen::Vector3d u = randomUnit(rng);
      const Eigen::Vector3d x = u * (R + rng.uniform(-0.5, 0.5) * h);
      const ProjectionResult r = surface.project(x, po);
      ASSERT_TRUE(r.ok()) << pss::toString(r.status);
      radius.add(r.point.norm() - rstar);
      // Foot point along x/|x| (math.md section 3: < 1e-3 rad).
      worst_dir = std::max(worst_dir, std::acos(std::min(1.0, r.point.normalized().dot(u))));
      worst_normal = std::max(worst_normal, std::acos(std::min(1.0, r.normal.dot(u))));
      k1e.add(r.k1 * rstar - 1.0);
      k2e.add(r.k2 * rstar - 1.0);
    }
    std::printf("[ measured ] sphere R=1 h=0.2 %s: delta=%.3e tol=%.3e (sampling %.2e): |q|-r* mean %.2e max %.2e; "
                "k1 r*-1 max %.2e, k2 r*-1 max %.2e; foot angle %.2e, normal angle %.2e rad\n",
                pss::toString(op), tol.delta, tol.total(), tol.sampling, radius.avg(), radius.max_abs, k1e.max_abs,
                k2e.max_abs, worst_dir, worst_normal);
    EXPECT_LT(radius.max_abs, tol.total());
    EXPECT_LT(std::abs(radius.avg()), 0.1 * tol.delta);  // the mean averages the sampling term out
    EXPECT_LT(k1e.max_abs, 0.03);                        // k1 = k2 = 1/r*, 3 % (section 5)
    EXPECT_LT(k2e.max_abs, 0.03);
    EXPECT_LT(worst_dir, 1e-3);
    EXPECT_LT(worst_normal, 1e-3);
  }
}

TEST(Projection, CylinderAtBiasedRadius) {
  const double R = 1.0, h = 0.2, s = 0.025;
  const int per_ring = int(std::lround(2 * M_PI * R / s));
  const int rings = 81;  // z in [-1, 1]
  const PointSetSurface surface(globalSamples(pss::test::cylinderRings(rings, per_ring, R, -1.0, s), h));
  const double rstar = R - h * h / (24 * R);
  const BiasTolerance tol = biasTolerance(1 / R, 0.0, h, s);
  ASSERT_NEAR(R - tol.delta, rstar, 1e-15);
  Rng rng(3);
  Stats radius, k1e, k2e;
  double worst_axis = 0;
  for (int t = 0; t < 500; ++t) {
    const double phi = rng.uniform(0, 2 * M_PI), z = rng.uniform(-0.5, 0.5);  // >= 2.5 h from the open ends
    const double rho = R + rng.uniform(-0.5, 0.5) * h;
    const Eigen::Vector3d x(rho * std::cos(phi), rho * std::sin(phi), z);
    const ProjectionResult r = surface.project(x);
    ASSERT_TRUE(r.ok()) << pss::toString(r.status);
    radius.add(r.point.head<2>().norm() - rstar);
    k1e.add(r.k1 * rstar - 1.0);
    k2e.add(r.k2 * rstar);  // relative to k1
    // Max-curvature direction is around the axis, the other along it (math.md section 5).
    worst_axis = std::max(worst_axis, std::abs(r.direction1.z()));
    worst_axis = std::max(worst_axis, 1.0 - std::abs(r.direction2.z()));
  }
  std::printf("[ measured ] cylinder R=1 h=0.2: delta=%.3e tol=%.3e (sampling %.2e): rho-r* mean %.2e max %.2e; "
              "k1 r*-1 max %.2e, k2 r* max %.2e; direction error %.2e\n",
              tol.delta, tol.total(), tol.sampling, radius.avg(), radius.max_abs, k1e.max_abs, k2e.max_abs,
              worst_axis);
  EXPECT_LT(radius.max_abs, tol.total());
  EXPECT_LT(std::abs(radius.avg()), 0.1 * tol.delta);
  EXPECT_LT(k1e.max_abs, 0.03);  // (1/r*, 0) within 3 % of 1/r*
  EXPECT_LT(k2e.max_abs, 0.03);
  EXPECT_LT(worst_axis, 1e-3);
}

// Torus R = 1, r = 0.5, h = 0.1 = 0.2 r (the curvature tolerance of section 5 needs h <= 0.2 r).
// Outer equator (v = 0): k = (1/r, 1/(R+r)), delta = (1/r + 1/(R+r)) m2/4 (math.md section 2).
// Inner equator (v = pi): k = (1/r, -1/(R-r)) = (2, -2): H = 0, so delta = 0 there.
// The "radius" checked is the distance of q from the core circle, expected r - delta.
struct TorusBand {
  const char* name;
  double v0;
  double k1, k2;
};

TEST(Projection, TorusAtBiasedRadiusAndCurvature) {
  const double R = 1.0, r = 0.5, h = 0.1, s = 0.025;
  const PointSetSurface surface(globalSamples(torusRings(R, r, s), h));
  const TorusBand bands[] = {{"outer equator", 0.0, 1 / r, 1 / (R + r)}, {"inner equator", M_PI, 1 / r, -1 / (R - r)}};
  Rng rng(4);
  for (const TorusBand& b : bands) {
    const BiasTolerance tol = biasTolerance(b.k1, b.k2, h, s);
    Stats radius, k1e, k2e;
    for (int t = 0; t < 300; ++t) {
      const double u = rng.uniform(0, 2 * M_PI), v = b.v0 + rng.uniform(-0.05, 0.05);
      const double tube = r + rng.uniform(-0.5, 0.5) * h;
      const double rho = R + tube * std::cos(v);
      const Eigen::Vector3d x(rho * std::cos(u), rho * std::sin(u), tube * std::sin(v));
      const ProjectionResult p = surface.project(x);
      ASSERT_TRUE(p.ok()) << b.name << " " << pss::toString(p.status);
      const double q = p.point.head<2>().norm() - R;
      radius.add(std::sqrt(q * q + p.point.z() * p.point.z()) - (r - tol.delta));
      k1e.add(p.k1 / b.k1 - 1.0);
      k2e.add(p.k2 / b.k2 - 1.0);
      // PointSetSurface::curvature at the projected point gives the same.
      const pss::SurfaceCurvature c = surface.curvature(p.point);
      ASSERT_EQ(c.status, PointStatus::Ok);
      EXPECT_NEAR(c.k1, p.k1, 1e-9 * std::abs(p.k1));
      EXPECT_NEAR(c.k2, p.k2, 1e-9 * std::abs(b.k1));
    }
    std::printf("[ measured ] torus R=1 r=0.5 h=0.1 %s: delta=%.3e tol=%.3e (sampling %.2e): dist-(r-delta) mean %.2e "
                "max %.2e; k1 rel. err mean %.2e max %.2e, k2 rel. err mean %.2e max %.2e\n",
                b.name, tol.delta, tol.total(), tol.sampling, radius.avg(), radius.max_abs, k1e.avg(), k1e.max_abs,
                k2e.avg(), k2e.max_abs);
    EXPECT_LT(radius.max_abs, tol.total()) << b.name;
    EXPECT_LT(std::abs(radius.avg()), 0.1 * std::abs(tol.delta) + tol.sampling / std::sqrt(double(radius.n)))
        << b.name;
    EXPECT_LT(k1e.max_abs, 0.03) << b.name;
    EXPECT_LT(k2e.max_abs, 0.03) << b.name;
  }
}

// ---------------------------------------------------------------------------------------------
// Iteration counts (math.md section 3): start points within h of the surface, default
// almost-orthogonal operator: median <= 3, 95th percentile <= 5.

struct IterationFixture {
  std::string name;
  pcl::PointCloud<pcl::PointNormal> cloud;
  double h;
  std::function<bool(const Eigen::Vector3d&)> interior;  ///< away from open boundaries
};

// ---------------------------------------------------------------------------------------------
// Bias correction (SurfaceOptions::bias_correction): the result moves back by a = -tr(II M) / 2
// along n, from the local second-order fit (test_surface_bias has the fit itself). What remains
// is the next order of the expansion, O(delta (h k)^2), 4 % of delta at h k = 0.2; the test allows
// 10 % of delta (the same allowance as the r* tests) plus the sampling term, around the true
// surface instead of r*. Off by default: the plain surface is the thesis's.

SurfaceOptions corrected() {
  SurfaceOptions o;
  o.bias_correction = true;
  return o;
}

TEST(Projection, BiasCorrectionOffByDefault) {
  const PointSetSurface surface(globalSamples(pss::test::fibonacciSphere(4000, 1.0), 0.3));
  EXPECT_FALSE(surface.biasCorrected());
  EXPECT_EQ(surface.correctedValue(Eigen::Vector3d(1.02, 0, 0)), surface.value(Eigen::Vector3d(1.02, 0, 0)));
  const ProjectionResult r = surface.project(Eigen::Vector3d(1.02, 0, 0));
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r.bias_shift, 0.0);
  EXPECT_NEAR(std::abs(surface.value(r.point)), 0.0, 1e-6);  // on f = 0
}

TEST(Projection, BiasCorrectedSphereCylinderTorus) {
  Rng rng(12);
  {  // sphere R = 1, h = 0.2: delta = h^2 / 12
    const double R = 1.0, h = 0.2;
    const std::size_t n = 40000;
    const PointSetSurface surface(globalSamples(pss::test::fibonacciSphere(n, R), h), corrected());
    ASSERT_TRUE(surface.biasCorrected());
    const BiasTolerance tol = biasTolerance(1 / R, 1 / R, h, std::sqrt(4 * M_PI * R * R / n));
    Stats radius;
    for (int t = 0; t < 500; ++t) {
      const Eigen::Vector3d v = randomUnit(rng);
      const ProjectionResult r = surface.project(v * (R + rng.uniform(-0.5, 0.5) * h));
      ASSERT_TRUE(r.ok()) << pss::toString(r.status);
      radius.add(r.point.norm() - R);
      EXPECT_NEAR(std::abs(r.bias_shift), tol.delta, 0.1 * tol.delta);
    }
    std::printf("[ measured ] corrected sphere: delta=%.3e |q|-R mean %.2e max %.2e (tol %.2e)\n", tol.delta,
                radius.avg(), radius.max_abs, tol.total());
    EXPECT_LT(radius.max_abs, tol.total());
    EXPECT_LT(std::abs(radius.avg()), 0.05 * tol.delta);
  }
  {  // cylinder R = 1, h = 0.2: delta = h^2 / 24
    const double R = 1.0, h = 0.2, s = 0.025;
    const int per_ring = int(std::lround(2 * M_PI * R / s));
    const PointSetSurface surface(globalSamples(pss::test::cylinderRings(81, per_ring, R, -1.0, s), h), corrected());
    const BiasTolerance tol = biasTolerance(1 / R, 0.0, h, s);
    Stats radius;
    for (int t = 0; t < 500; ++t) {
      const double phi = rng.uniform(0, 2 * M_PI), z = rng.uniform(-0.5, 0.5);
      const double rho = R + rng.uniform(-0.5, 0.5) * h;
      const ProjectionResult r = surface.project(Eigen::Vector3d(rho * std::cos(phi), rho * std::sin(phi), z));
      ASSERT_TRUE(r.ok()) << pss::toString(r.status);
      radius.add(r.point.head<2>().norm() - R);
    }
    std::printf("[ measured ] corrected cylinder: delta=%.3e rho-R mean %.2e max %.2e (tol %.2e)\n", tol.delta,
                radius.avg(), radius.max_abs, tol.total());
    EXPECT_LT(radius.max_abs, tol.total());
    EXPECT_LT(std::abs(radius.avg()), 0.05 * tol.delta);
  }
  {  // torus R = 1, r = 0.5, h = 0.1, at the outer equator (H > 0) and the inner one (H = 0)
    const double R = 1.0, r = 0.5, h = 0.1, s = 0.025;
    const PointSetSurface surface(globalSamples(torusRings(R, r, s), h), corrected());
    const TorusBand bands[] = {{"outer equator", 0.0, 1 / r, 1 / (R + r)}, {"inner equator", M_PI, 1 / r, -1 / (R - r)}};
    for (const TorusBand& b : bands) {
      const BiasTolerance outer = biasTolerance(1 / r, 1 / (R + r), h, s);  // the largest delta on the torus
      const BiasTolerance tol = biasTolerance(b.k1, b.k2, h, s);
      Stats radius;
      for (int t = 0; t < 300; ++t) {
        const double u = rng.uniform(0, 2 * M_PI), v = b.v0 + rng.uniform(-0.05, 0.05);
        const double tube = r + rng.uniform(-0.5, 0.5) * h;
        const double rho = R + tube * std::cos(v);
        const ProjectionResult p = surface.project(Eigen::Vector3d(rho * std::cos(u), rho * std::sin(u), tube * std::sin(v)));
        ASSERT_TRUE(p.ok()) << b.name << " " << pss::toString(p.status);
        const double q = p.point.head<2>().norm() - R;
        radius.add(std::sqrt(q * q + p.point.z() * p.point.z()) - r);
      }
      // H varies along the tube by O(h^2 H'') over a support, included in the 10 %.
      const double allowed = 0.1 * std::abs(outer.delta) + tol.sampling;
      std::printf("[ measured ] corrected torus %s: delta=%.3e dist-r mean %.2e max %.2e (tol %.2e)\n", b.name,
                  tol.delta, radius.avg(), radius.max_abs, allowed);
      EXPECT_LT(radius.max_abs, allowed) << b.name;
    }
  }
}

// Noisy samples (sigma = h / 17, the projection benchmark's torus): the correction removes the
// mean offset and lowers the mean error; the noise of the local fit adds less than it removes.
TEST(Projection, BiasCorrectionOnNoisyTorus) {
  const double h = 0.05;
  const auto cloud = pss::test::torus(200000, 1.0, 0.3, 0.003, 7);
  const SurfaceSamples samples = globalSamples(cloud, h, false);
  const PointSetSurface plain(samples), fixed(samples, corrected());
  ProjectionOptions po;
  po.compute_curvature = false;
  double signed_plain = 0, signed_fixed = 0, abs_plain = 0, abs_fixed = 0;
  int n = 0;
  auto dist = [](const Eigen::Vector3d& y) { return std::hypot(y.head<2>().norm() - 1.0, y.z()) - 0.3; };
  for (std::size_t i = 0; i < cloud.size(); i += 7) {
    const Eigen::Vector3d x(cloud[i].x, cloud[i].y, cloud[i].z);
    const ProjectionResult a = plain.project(x, po), b = fixed.project(x, po);
    if (!a.ok() || !b.ok()) continue;
    signed_plain += dist(a.point), abs_plain += std::abs(dist(a.point));
    signed_fixed += dist(b.point), abs_fixed += std::abs(dist(b.point));
    ++n;
  }
  ASSERT_GT(n, 28000);
  std::printf("[ measured ] noisy torus: mean signed %.2e -> %.2e, mean abs %.3e -> %.3e\n", signed_plain / n,
              signed_fixed / n, abs_plain / n, abs_fixed / n);
  // Mean delta over the torus: E[H] m2 / 2 with E[H] = 1/(2 r) (the k2 term averages out).
  const double mean_delta = 0.5 / 0.3 * (h * h / 6) / 2;
  EXPECT_NEAR(signed_plain / n, -mean_delta, 0.15 * mean_delta);
  EXPECT_LT(std::abs(signed_fixed / n), 0.15 * mean_delta);
  EXPECT_LT(abs_fixed, 0.9 * abs_plain);
}

TEST(Projection, IterationCounts) {
  std::vector<IterationFixture> fx;
  fx.push_back({"plane", pss::test::planeGrid(-1, 1, -1, 1, 0.025), 0.1,
                [](const Eigen::Vector3d& p) { return std::abs(p.x()) < 0.7 && std::abs(p.y()) < 0.7; }});
  fx.push_back({"sphere", pss::test::fibonacciSphere(40000, 1.0), 0.2, [](const Eigen::Vector3d&) { return true; }});
  fx.push_back({"cylinder", pss::test::cylinderRings(81, 251, 1.0, -1.0, 0.025), 0.2,
                [](const Eigen::Vector3d& p) { return std::abs(p.z()) < 0.5; }});
  fx.push_back({"torus", torusRings(1.0, 0.5, 0.025), 0.1, [](const Eigen::Vector3d&) { return true; }});
  Rng rng(5);
  for (const auto& f : fx) {
    const PointSetSurface surface(globalSamples(f.cloud, f.h));
    std::vector<int> its;
    int failed = 0;
    double closest_failure = 1.0;  // smallest |d|/h of a start point that did not converge
    std::map<PointStatus, int> why;
    for (int t = 0; t < 2000; ++t) {
      const auto& p = f.cloud[std::size_t(rng.uniform() * f.cloud.size())];
      const Eigen::Vector3d pos(p.x, p.y, p.z), n(p.normal_x, p.normal_y, p.normal_z);
      if (!f.interior(pos)) continue;
      // Distance to the surface uniform in (-h, h), along the exact normal of a sample.
      const double d = rng.uniform(-1.0, 1.0);
      const Eigen::Vector3d x = pos + d * f.h * n;
      const ProjectionResult r = surface.project(x);
      if (!r.ok()) {
        ++failed;
        ++why[r.status];
        closest_failure = std::min(closest_failure, std::abs(d));
        continue;
      }
      its.push_back(r.iterations);
    }
    std::string reasons;
    for (const auto& [st, c] : why) reasons += std::string(" ") + pss::toString(st) + ": " + std::to_string(c);
    std::printf("[ measured ] %-8s start points not Ok:%s; closest to the surface at |d| = %.2f h\n", f.name.c_str(),
                reasons.c_str(), closest_failure);
    ASSERT_GT(its.size(), 500u);
    // Only start points at the very edge of the domain may fail: at |d| = 0.9 h the support disc
    // on the surface has radius sqrt(1 - 0.81) h = 0.44 h and holds >= ~10 samples
    // more than min_neighbors = 4 (spacing <= h/4 in all fixtures); beyond ~0.96 h it holds fewer.
    EXPECT_GE(closest_failure, 0.9) << f.name;
    const double med = percentile(its, 0.5), p95 = percentile(its, 0.95);
    // Pessimistic variant: every start point that did not converge counts as max + 1 iterations.
    std::vector<int> all(its);
    all.insert(all.end(), failed, ProjectionOptions().max_iterations + 1);
    EXPECT_LE(percentile(all, 0.5), 3) << f.name;
    EXPECT_LE(percentile(all, 0.95), 5) << f.name;
    std::printf("[ measured ] iterations %-8s (|d| < h, %zu converged, %d not Ok): median %.0f, p95 %.0f, max %d\n",
                f.name.c_str(), its.size(), failed, med, p95, *std::max_element(its.begin(), its.end()));
    EXPECT_LE(med, 3) << f.name;
    EXPECT_LE(p95, 5) << f.name;
  }
}

// ---------------------------------------------------------------------------------------------
// Domain and failure modes

TEST(Projection, OutsideDomain) {
  const PointSetSurface surface(globalSamples(pss::test::fibonacciSphere(2000, 1.0), 0.3));
  for (ProjectionOperator op :
       {ProjectionOperator::Simple, ProjectionOperator::AlmostOrthogonal, ProjectionOperator::Orthogonal}) {
    ProjectionOptions po;
    po.method = op;
    for (const Eigen::Vector3d& x : {Eigen::Vector3d(5, 0, 0), Eigen::Vector3d(0, 0, 1.31), Eigen::Vector3d(0, 0, 0)}) {
      const ProjectionResult r = surface.project(x, po);
      EXPECT_EQ(r.status, PointStatus::OutOfDomain) << x.transpose();
      EXPECT_FALSE(r.ok());
      EXPECT_EQ(r.iterations, 1);
      EXPECT_EQ(r.point, x);  // the last iterate is kept
      EXPECT_FALSE(r.normal.allFinite());
      EXPECT_TRUE(std::isnan(r.k1));
    }
    const ProjectionResult bad = surface.project(Eigen::Vector3d(std::nan(""), 0, 0), po);
    EXPECT_EQ(bad.status, PointStatus::InvalidInput);
  }
}

TEST(Projection, IterationLimitReportsNoConvergence) {
  const PointSetSurface surface(globalSamples(pss::test::fibonacciSphere(4000, 1.0), 0.25));
  ProjectionOptions po;
  po.max_iterations = 1;  // one step cannot confirm convergence from 0.1 off the sphere
  po.fallback_to_simple = false;
  const ProjectionResult r = surface.project(Eigen::Vector3d(0, 0, 1.1), po);
  EXPECT_EQ(r.status, PointStatus::NoConvergence);
  EXPECT_EQ(r.iterations, 1);
  EXPECT_FALSE(r.used_fallback);
  EXPECT_TRUE(r.point.allFinite());  // the last iterate
  EXPECT_LT(std::abs(r.point.norm() - 1.0), 0.05);
  // With the fallback the simple operator gets its own budget from the last iterate, and
  // the result says so.
  po.fallback_to_simple = true;
  po.max_iterations = 2;
  const ProjectionResult f = surface.project(Eigen::Vector3d(0.6, 0.0, 0.95), po);
  EXPECT_TRUE(f.used_fallback);
  EXPECT_LE(f.iterations, 4);
  const double r_star = 1.0 - 0.25 * 0.25 / 12.0;  // poly4 bias, math.md section 2
  if (f.ok()) EXPECT_LT(std::abs(f.point.norm() - r_star), 1e-3);
}

TEST(Projection, OutputSwitches) {
  const PointSetSurface surface(globalSamples(pss::test::fibonacciSphere(4000, 1.0), 0.25));
  ProjectionOptions po;
  po.compute_curvature = false;
  ProjectionResult r = surface.project(Eigen::Vector3d(0.3, 0.4, 0.8), po);
  ASSERT_TRUE(r.ok());
  EXPECT_TRUE(std::isnan(r.k1));
  EXPECT_TRUE(r.normal.allFinite());
  po.compute_normal = false;
  r = surface.project(Eigen::Vector3d(0.3, 0.4, 0.8), po);
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r.normal, r.frame_normal);  // without the gradient the frame normal is reported
}

void expectInvalid(const std::function<void()>& f, const std::string& needle) {
  try {
    f();
    FAIL() << "expected pss::InvalidInputError mentioning '" << needle << "'";
  } catch (const pss::InvalidInputError& e) {
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << "message: " << e.what();
  }
}

TEST(Projection, BadOptionsThrow) {
  const PointSetSurface surface(globalSamples(pss::test::fibonacciSphere(1000, 1.0), 0.4));
  ProjectionOptions po;
  po.tolerance = 0.0;
  expectInvalid([&] { surface.project(Eigen::Vector3d(1, 0, 0), po); }, "tolerance");
  po = ProjectionOptions();
  po.max_iterations = 0;
  expectInvalid([&] { surface.project(Eigen::Vector3d(1, 0, 0), po); }, "max_iterations = 0");
  EXPECT_EQ(pss::projectionOperatorFromString("almost"), ProjectionOperator::AlmostOrthogonal);
  EXPECT_EQ(pss::projectionOperatorFromString(pss::toString(ProjectionOperator::Orthogonal)),
            ProjectionOperator::Orthogonal);
  expectInvalid([] { pss::projectionOperatorFromString("newton"); }, "newton");
}

}  // namespace
