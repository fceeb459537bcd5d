// Tests of pss/surface/point_set_surface.h: the implicit function f(x) = n(x)^T (c(x) - x)
// (math.md section 2), its domain, its analytic gradient (section 5), the normal variants,
// the off-center limit (section 6) and input validation.
#include <pss/common/symmetric_eigen.h>
#include <pss/common/exceptions.h>
#include <pss/common/ellipsoid.h>
#include <pss/common/weight_kernels.h>
#include <pss/surface/point_set_surface.h>

#include "support/samplers.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <functional>
#include <string>
#include <vector>

namespace {

using pss::CovarianceCenter;
using pss::NormalMethod;
using pss::PointSetSurface;
using pss::PointStatus;
using pss::SupportMode;
using pss::SurfaceOptions;
using pss::SurfaceSamples;
using pss::test::Rng;

SurfaceSamples fromCloud(const pcl::PointCloud<pcl::PointNormal>& cloud, bool normals) {
  SurfaceSamples s;
  for (const auto& p : cloud) {
    s.positions.emplace_back(p.x, p.y, p.z);
    if (normals) s.normals.emplace_back(p.normal_x, p.normal_y, p.normal_z);
  }
  return s;
}

SurfaceSamples globalSamples(const pcl::PointCloud<pcl::PointNormal>& cloud, double h, bool normals = true) {
  SurfaceSamples s = fromCloud(cloud, normals);
  s.mode = SupportMode::Global;
  s.radius = h;
  return s;
}

// Per-point radii h_i = h * U(0.85, 1.25), seeded (eq. 8.5).
SurfaceSamples perPointSamples(const pcl::PointCloud<pcl::PointNormal>& cloud, double h, bool normals,
                               std::uint64_t seed) {
  SurfaceSamples s = fromCloud(cloud, normals);
  s.mode = SupportMode::PerPoint;
  Rng rng(seed);
  for (std::size_t i = 0; i < cloud.size(); ++i) s.radii.push_back(h * rng.uniform(0.85, 1.25));
  return s;
}

// Ellipsoids H_i = [t1 t2 n] diag(1.4h, 0.9h, 0.6h) with t1 at a random angle in the tangent
// plane of the exact normal (eq. 8.6).
SurfaceSamples ellipsoidSamples(const pcl::PointCloud<pcl::PointNormal>& cloud, double h, bool normals,
                                std::uint64_t seed) {
  SurfaceSamples s = fromCloud(cloud, normals);
  s.mode = SupportMode::Ellipsoid;
  Rng rng(seed);
  for (const auto& p : cloud) {
    pss::Ellipsoid e;
    e.normal = Eigen::Vector3d(p.normal_x, p.normal_y, p.normal_z).normalized();
    Eigen::Vector3d a, b;
    pss::orthonormalFrame(e.normal, a, b);
    const double phi = rng.uniform(0, 2 * M_PI);
    e.t1 = std::cos(phi) * a + std::sin(phi) * b;
    e.t2 = e.normal.cross(e.t1);
    e.a1 = 1.4 * h;
    e.a2 = 0.9 * h;
    e.a3 = 0.6 * h;
    s.inverse_transforms.push_back(e.inverseTransform());
  }
  return s;
}

// Analytic test surfaces with a support radius that gives 25-50 samples per support.
struct Fixture {
  std::string name;
  pcl::PointCloud<pcl::PointNormal> cloud;
  double h;
};

std::vector<Fixture> fixtures() {
  return {
      {"plane", pss::test::planeGrid(-1, 1, -1, 1, 0.05), 0.15},
      {"sphere", pss::test::fibonacciSphere(3000, 1.0), 0.25},
      {"cylinder", pss::test::cylinderRings(40, 100, 1.0, -1.0, 0.05), 0.2},
      {"torus", pss::test::torus(6000, 1.0, 0.4, 0.0, 5), 0.16},
  };
}

// Random points near the samples: a sample plus up to +-`normal_offset` h along its normal and
// +-0.3 h tangentially, i.e. well inside the domain but off the surface.
std::vector<Eigen::Vector3d> nearPoints(const pcl::PointCloud<pcl::PointNormal>& cloud, double h, int n,
                                        std::uint64_t seed, double normal_offset = 0.3) {
  Rng rng(seed);
  std::vector<Eigen::Vector3d> out;
  for (int k = 0; k < n; ++k) {
    const auto& p = cloud[std::size_t(rng.uniform() * cloud.size())];
    const Eigen::Vector3d nrm(p.normal_x, p.normal_y, p.normal_z);
    Eigen::Vector3d t1, t2;
    pss::orthonormalFrame(nrm.normalized(), t1, t2);
    out.push_back(Eigen::Vector3d(p.x, p.y, p.z) + h * (rng.uniform(-normal_offset, normal_offset) * nrm +
                                                         rng.uniform(-0.3, 0.3) * t1 + rng.uniform(-0.3, 0.3) * t2));
  }
  return out;
}

struct Variant {
  const char* name;
  NormalMethod method;
  CovarianceCenter center;
  bool normals;  ///< samples carry normals (also used to orient variant (a))
};

const std::vector<Variant> kVariants = {
    {"covariance/centroid", NormalMethod::Covariance, CovarianceCenter::Centroid, true},
    {"covariance/centroid/unoriented", NormalMethod::Covariance, CovarianceCenter::Centroid, false},
    {"covariance/query", NormalMethod::Covariance, CovarianceCenter::Query, true},
    {"covariance/query/unoriented", NormalMethod::Covariance, CovarianceCenter::Query, false},
    {"input-normals", NormalMethod::InputNormals, CovarianceCenter::Centroid, true},
    {"oriented-average", NormalMethod::OrientedAverage, CovarianceCenter::Centroid, true},
};

SurfaceOptions optionsFor(const Variant& v) {
  SurfaceOptions o;
  o.normal_method = v.method;
  o.covariance_center = v.center;
  return o;
}

// ---------------------------------------------------------------------------------------------
// Plane: f(x) = -z exactly (math.md section 2 tests)

// Plane grid z = 0, outward normals +z, spacing s = 0.05, h = 3 s. For |z| < h/2 every sample
// has p_i - x = (a_i, b_i, -z): c(x) lies in the plane (c_z = -z W / W), the covariance about c
// has an exactly zero third row and column, and sum w n_i n_i^T = W e_z e_z^T, so all variants
// give n = e_z and f = n^T (c - x) = -z up to rounding of sums of ~40 terms of size h (a few
// 1e-17) -- 1e-12 is the spec's bound and leaves four orders of margin.
// The query-centred covariance sum w (p_i - x)(p_i - x)^T has off-diagonal terms -z sum w a_i
// off the plane, so its n(x) tilts for z != 0 (by ~1e-7 here; f is then not exactly -z); on the
// plane itself (z = 0) it is exact as well, which is what its projection needs.
TEST(PointSetSurface, PlaneReproducedExactly) {
  const double s = 0.05, h = 3 * s;
  const auto cloud = pss::test::planeGrid(-1, 1, -1, 1, s);
  Rng rng(1);
  for (const Variant& v : kVariants) {
    const bool on_plane_only = v.center == CovarianceCenter::Query;
    const PointSetSurface surface(globalSamples(cloud, h, v.normals), optionsFor(v));
    for (int t = 0; t < 300; ++t) {
      const Eigen::Vector3d x(rng.uniform(-0.6, 0.6), rng.uniform(-0.6, 0.6),
                              on_plane_only ? 0.0 : rng.uniform(-0.5, 0.5) * h);
      const pss::SurfaceEvaluation e = surface.evaluate(x, true);
      ASSERT_TRUE(e.ok()) << v.name << " x=" << x.transpose() << " status " << pss::toString(e.status);
      const double sign = v.normals ? 1.0 : (e.normal.z() > 0 ? 1.0 : -1.0);  // unoriented: either sign
      EXPECT_NEAR(e.value, -sign * x.z(), 1e-12) << v.name;
      EXPECT_NEAR(surface.value(x), e.value, 1e-15) << v.name;
      EXPECT_LT((e.normal - sign * Eigen::Vector3d::UnitZ()).norm(), 1e-12) << v.name;
      EXPECT_NEAR(e.centroid.z(), 0.0, 1e-12) << v.name;  // c(x) in the plane
      if (!on_plane_only)  // (the tilt of the query-centred n has a non-zero derivative)
        EXPECT_LT((e.gradient + sign * Eigen::Vector3d::UnitZ()).norm(), 1e-12) << v.name;  // grad f = -e_z
      if (v.normals) EXPECT_NEAR(surface.signedDistanceLike(x), x.z(), 1e-12) << v.name;
    }
  }
}

// Same on a rotated plane far from the origin, built in double (no float rounding of the
// samples): f(x) = -(x - p0)^T n0. Coordinates of size 1e3 carry absolute rounding 1e-13, which
// the library's local frame keeps from growing; 1e-9 is the bound.
TEST(PointSetSurface, RotatedTranslatedPlaneReproduced) {
  const double s = 0.05, h = 3 * s;
  const Eigen::Matrix3d R = Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  const Eigen::Vector3d p0(1000.0, -2000.0, 500.0);
  const Eigen::Vector3d n0 = R.col(2);
  SurfaceSamples samples;
  for (int i = -20; i <= 20; ++i)
    for (int j = -20; j <= 20; ++j) {
      samples.positions.push_back(p0 + R * Eigen::Vector3d(i * s, j * s, 0));
      samples.normals.push_back(n0);
    }
  samples.radius = h;
  Rng rng(2);
  for (const Variant& v : kVariants) {
    if (v.center == CovarianceCenter::Query || !v.normals) continue;
    const PointSetSurface surface(samples, optionsFor(v));
    for (int t = 0; t < 200; ++t) {
      const Eigen::Vector3d x =
          p0 + R * Eigen::Vector3d(rng.uniform(-0.6, 0.6), rng.uniform(-0.6, 0.6), rng.uniform(-0.5, 0.5) * h);
      const pss::SurfaceEvaluation e = surface.evaluate(x, true);
      ASSERT_TRUE(e.ok()) << v.name;
      EXPECT_NEAR(e.value, -(x - p0).dot(n0), 1e-9) << v.name;
      EXPECT_LT((e.normal - n0).norm(), 1e-9) << v.name;
      EXPECT_NEAR((e.centroid - p0).dot(n0), 0.0, 1e-9) << v.name;
      EXPECT_LT((e.gradient + n0).norm(), 1e-9) << v.name;
    }
  }
}

// "The normal variants agree on exact data" (math.md section 2): on the plane the covariance
// normal (both centres, evaluated on the plane where the query-centred covariance is exact
// too), the eigenvector of sum w n n^T and the normalised average are the same vector; the
// unoriented covariance normal is re-oriented by the input normals (sign flips fixed).
TEST(PointSetSurface, NormalVariantsAgreeOnExactData) {
  const double s = 0.05, h = 3 * s;
  const auto cloud = pss::test::planeGrid(-1, 1, -1, 1, s);
  std::vector<PointSetSurface> surfaces;
  for (const Variant& v : kVariants)
    if (v.normals) surfaces.emplace_back(globalSamples(cloud, h, true), optionsFor(v));
  Rng rng(3);
  for (int t = 0; t < 300; ++t) {
    const Eigen::Vector3d x(rng.uniform(-0.6, 0.6), rng.uniform(-0.6, 0.6), 0.0);
    const pss::SurfaceEvaluation ref = surfaces[0].evaluate(x);
    ASSERT_TRUE(ref.ok());
    for (std::size_t k = 1; k < surfaces.size(); ++k) {
      const pss::SurfaceEvaluation e = surfaces[k].evaluate(x);
      ASSERT_TRUE(e.ok());
      EXPECT_LT((e.normal - ref.normal).norm(), 1e-12) << "variant " << k;
      EXPECT_NEAR(e.value, ref.value, 1e-12);
      EXPECT_LT((e.centroid - ref.centroid).norm(), 1e-12);
    }
  }
  // Flipping every input normal flips n (and f) for every oriented variant. (The query-centred
  // covariance is exact only on the plane itself, z = 0, see PlaneReproducedExactly.)
  auto flipped = cloud;
  for (auto& p : flipped) p.normal_z = -p.normal_z;
  for (const Variant& v : kVariants) {
    if (!v.normals) continue;
    const PointSetSurface surface(globalSamples(flipped, h, true), optionsFor(v));
    const double z = v.center == CovarianceCenter::Query ? 0.0 : 0.03;
    const pss::SurfaceEvaluation e = surface.evaluate(Eigen::Vector3d(0.1, 0.2, z));
    ASSERT_TRUE(e.ok());
    EXPECT_LT((e.normal + Eigen::Vector3d::UnitZ()).norm(), 1e-12) << v.name;
    EXPECT_NEAR(e.value, z, 1e-12) << v.name;
  }
}

// On a uniformly (Fibonacci) sampled sphere the variants agree by symmetry up to the sampling
// irregularity: all estimate the radial direction u from the same samples. For the average of
// exact normals (b2), m = sum w n_i = (sum w p_i)/R, so the angle to u is the tangential offset of
// c(x) over R; for a quasi-uniform set with N ~ pi h^2/s^2 = 200 samples in support that offset is
// O(h/N) = 1e-3 h, i.e. ~2e-4 rad, and the eigenvector variants see the same imbalance. The bound
// 1e-3 rad is the foot-point tolerance of math.md section 3 (projection direction = x/|x|).
// Points within +-0.1 h of the surface (see GradientMatchesFiniteDifferences for why the
// query-centred variant needs that).
TEST(PointSetSurface, NormalVariantsAgreeOnSphere) {
  const auto cloud = pss::test::fibonacciSphere(20000, 1.0);
  const double h = 0.2;
  std::vector<std::pair<const Variant*, PointSetSurface>> surfaces;
  for (const Variant& v : kVariants)
    if (v.normals) surfaces.emplace_back(&v, PointSetSurface(globalSamples(cloud, h, true), optionsFor(v)));
  Rng rng(4);
  std::vector<double> worst(surfaces.size(), 0.0);
  double worst_pair = 0.0;
  for (int t = 0; t < 300; ++t) {
    const Eigen::Vector3d u = Eigen::Vector3d(rng.normal(), rng.normal(), rng.normal()).normalized();
    const Eigen::Vector3d x = u * (1.0 + rng.uniform(-0.1, 0.1) * h);
    std::vector<Eigen::Vector3d> n;
    for (std::size_t k = 0; k < surfaces.size(); ++k) {
      const pss::SurfaceEvaluation e = surfaces[k].second.evaluate(x);
      ASSERT_TRUE(e.ok());
      worst[k] = std::max(worst[k], std::acos(std::min(1.0, e.normal.dot(u))));
      n.push_back(e.normal);
    }
    for (std::size_t k = 1; k < n.size(); ++k)
      worst_pair = std::max(worst_pair, std::acos(std::min(1.0, n[k].dot(n[0]))));
  }
  for (std::size_t k = 0; k < surfaces.size(); ++k) {
    std::printf("[ measured ] fibonacci sphere: max angle n(x) vs radial, %-22s %.3g rad\n", surfaces[k].first->name,
                worst[k]);
    EXPECT_LT(worst[k], 1e-3) << surfaces[k].first->name;
  }
  std::printf("[ measured ] fibonacci sphere: max angle between variants %.3g rad\n", worst_pair);
  EXPECT_LT(worst_pair, 1e-3);
}

// ---------------------------------------------------------------------------------------------
// Domain

// W = 0 outside the union of supports -> OutOfDomain, f = NaN, never 0 (math.md section 2).
TEST(PointSetSurface, OutsideDomainIsNaNNeverZero) {
  const double s = 0.05, h = 3 * s;
  const auto cloud = pss::test::planeGrid(-1, 1, -1, 1, s);
  for (const Variant& v : kVariants) {
    const PointSetSurface surface(globalSamples(cloud, h, v.normals), optionsFor(v));
    const std::vector<Eigen::Vector3d> outside = {
        {10, 10, 10},             // far away, outside the index grid
        {0.0, 0.0, 1.01 * h},     // above the plane beyond every support
        {0.3, -0.2, -1.2 * h},    // below
        {1.0 + 1.01 * h, 0.0, 0}  // in the plane, beyond the last row
    };
    for (const auto& x : outside) {
      const pss::SurfaceEvaluation e = surface.evaluate(x, true);
      EXPECT_EQ(e.status, PointStatus::OutOfDomain) << v.name << " x=" << x.transpose();
      EXPECT_FALSE(e.defined());
      EXPECT_TRUE(std::isnan(e.value)) << v.name;
      EXPECT_TRUE(std::isnan(surface.value(x)));
      EXPECT_TRUE(std::isnan(surface.signedDistanceLike(x)));
      EXPECT_FALSE(surface.isValid(x));
      EXPECT_FALSE(e.normal.allFinite());
      EXPECT_FALSE(e.gradient.allFinite());
      EXPECT_EQ(e.neighbors, 0);
    }
  }
}

// Fewer than min_neighbors (4) samples in support: outside the domain as well, even though W > 0.
// Outside the corner (-1,-1) at (-1-2s, -1-2s): the corner sample is 2.83 s < h = 3 s away, the
// next ones sqrt(13) s = 3.6 s > h, so exactly one sample is in support.
TEST(PointSetSurface, TooFewNeighborsIsOutOfDomain) {
  const double s = 0.05, h = 3 * s;
  const PointSetSurface surface(globalSamples(pss::test::planeGrid(-1, 1, -1, 1, s), h));
  const pss::SurfaceEvaluation e = surface.evaluate(Eigen::Vector3d(-1 - 2 * s, -1 - 2 * s, 0));
  EXPECT_EQ(e.neighbors, 1);
  EXPECT_GT(e.weight_sum, 0.0);
  EXPECT_EQ(e.status, PointStatus::OutOfDomain);
  EXPECT_TRUE(std::isnan(e.value));
  // NaN / Inf queries are InvalidInput, not a value.
  const double inf = std::numeric_limits<double>::infinity();
  EXPECT_EQ(surface.evaluate(Eigen::Vector3d(inf, 0, 0)).status, PointStatus::InvalidInput);
  EXPECT_TRUE(std::isnan(surface.value(Eigen::Vector3d(std::nan(""), 0, 0))));
}

// The automatic minimum (SurfaceOptions::min_neighbors = 0): ellipsoids with sample normals
// take the thesis's domain, the union of the supports (T8 8.2), so a point inside one ellipsoid
// alone is on the surface of that ellipsoid's plane (up to the off-center limit); spherical
// supports, and variant (a), keep 4.
TEST(PointSetSurface, EllipsoidsWithNormalsTakeTheUnionOfTheSupports) {
  SurfaceSamples s;
  s.mode = SupportMode::Ellipsoid;
  // Four ellipsoids 1 x 0.5 x 0.25 in the plane z = 0, 3 apart: disjoint supports.
  for (int i = 0; i < 4; ++i) {
    s.positions.emplace_back(3.0 * (i % 3), i == 3 ? 3.0 : 0.0, 0.0);
    s.normals.emplace_back(0.0, 0.0, 1.0);
    s.inverse_transforms.push_back(Eigen::Vector3d(1.0, 2.0, 4.0).asDiagonal());
  }
  const Eigen::Vector3d x(3.3, 0.1, 0.05);  // r = 0.5 in the middle ellipsoid only
  const PointSetSurface automatic(s);
  EXPECT_EQ(automatic.options().min_neighbors, 1);
  const pss::SurfaceEvaluation e = automatic.evaluate(x);
  ASSERT_EQ(e.status, PointStatus::Ok);
  EXPECT_EQ(e.neighbors, 1);
  EXPECT_NEAR(e.value, -0.05, 1e-12);  // f = n . (p - x)
  const pss::ProjectionResult q = automatic.project(x);
  ASSERT_TRUE(q.ok());
  EXPECT_NEAR(q.point.z(), 0.0, 1e-9);
  // Past 1 - eps = 0.85 of the lone ellipsoid: off center (eq. 8.10), not a spurious plane.
  EXPECT_FALSE(automatic.isValid(Eigen::Vector3d(3.9, 0.0, 0.0)));
  // Variant (a), or an explicit minimum of 4: outside the domain.
  pss::SurfaceOptions covariance;
  covariance.normal_method = pss::NormalMethod::Covariance;
  const PointSetSurface cov(s, covariance);
  EXPECT_EQ(cov.options().min_neighbors, 4);
  EXPECT_EQ(cov.evaluate(x).status, PointStatus::OutOfDomain);
  pss::SurfaceOptions four;
  four.min_neighbors = 4;
  EXPECT_EQ(PointSetSurface(s, four).evaluate(x).status, PointStatus::OutOfDomain);
  // Spherical supports keep 4 automatically.
  SurfaceSamples sphere = s;
  sphere.mode = SupportMode::PerPoint;
  sphere.inverse_transforms.clear();
  sphere.radii.assign(4, 1.0);
  const PointSetSurface spherical(sphere);
  EXPECT_EQ(spherical.options().min_neighbors, 4);
  EXPECT_EQ(spherical.evaluate(x).status, PointStatus::OutOfDomain);
}

// Off-center value of the continuum (math.md section 6): a uniformly sampled half-plane whose edge
// is at signed distance a (units of h) *behind* the query point, poly4 weights with support h:
// ||c'|| = |int int_{v <= -a} theta(r) v dA| / int int_{v <= -a} theta(r) dA. Independent
// quadrature (midpoint, n x n; ~1e-5 accurate for n = 1000).
double continuumOffCenter(double a, int n = 1000) {
  double num = 0, den = 0;
  const double v1 = std::min(-a, 1.0);
  if (v1 <= -1.0) return NAN;
  for (int i = 0; i < n; ++i) {
    const double v = -1.0 + (v1 + 1.0) * (i + 0.5) / n;
    const double half = std::sqrt(std::max(0.0, 1 - v * v));
    double row = 0;
    for (int j = 0; j < n; ++j) {
      const double u = -half + 2 * half * (j + 0.5) / n;
      row += std::pow(std::max(0.0, 1 - u * u - v * v), 4);
    }
    row *= 2 * half / n;
    num += row * v;
    den += row;
  }
  return std::abs(num) / den;
}

// The spec's table (math.md section 6) from the continuum formula; validates the helper.
TEST(PointSetSurface, OffCenterTableOfSpec) {
  EXPECT_NEAR(continuumOffCenter(0.0), pss::WeightKernel(pss::Kernel::Poly4).boundaryOffCenter(), 1e-4);
  EXPECT_NEAR(continuumOffCenter(-0.5), 0.025, 1e-3);
  EXPECT_NEAR(continuumOffCenter(-0.25), 0.104, 1e-3);
  EXPECT_NEAR(continuumOffCenter(0.0), 0.235, 1e-3);
  EXPECT_NEAR(continuumOffCenter(0.25), 0.402, 1e-3);
  EXPECT_NEAR(continuumOffCenter(0.5), 0.590, 1e-3);
}

// Off-center on a grid of spacing s = h/10 (math.md section 6 tests). Each sample row stands for a
// strip of width s, so the sampled half-plane effectively ends s/2 beyond the last row: a query at
// a_d h outside the last row sees the continuum value at a = a_d - s/(2h), up to the midpoint-rule
// error O((s/h)^2) = 1e-2 relative. With eps = 1 - tau_0 the boundary is therefore s/2 = 0.05 h
// beyond the last row, inside the spec's +-0.1 h; with the default eps = 0.15 it is where the
// continuum value reaches 0.85, shifted by the same s/2. In the interior, at a grid point, c' = 0
// by symmetry up to the float rounding of the sample coordinates (6e-8 / h = 2e-7).
TEST(PointSetSurface, OffCenterBoundaryAtLastRow) {
  const double h = 0.3, s = h / 10, last = 1.2;
  const auto cloud = pss::test::planeGrid(0, last, 0, last, s);
  const double tau0 = pss::WeightKernel(pss::Kernel::Poly4).boundaryOffCenter();
  const PointSetSurface def(globalSamples(cloud, h));  // eps = 0.15
  const pss::SurfaceEvaluation mid = def.evaluate(Eigen::Vector3d(20 * s, 20 * s, 0));
  ASSERT_TRUE(mid.ok());
  EXPECT_LT(mid.off_center, 1e-6);
  for (double ad : {-0.5, -0.25, 0.0, 0.25, 0.5}) {
    const pss::SurfaceEvaluation e = def.evaluate(Eigen::Vector3d(last + ad * h, 0.6, 0));
    const double expected = continuumOffCenter(ad - s / (2 * h));
    std::printf("[ measured ] off-center at %+.2f h from the last row: %.4f (continuum at a - s/2h: %.4f)\n", ad,
                e.off_center, expected);
    EXPECT_NEAR(e.off_center, expected, 0.01 * std::max(expected, 0.1));
  }
  // The boundary: first point of a sweep (steps of 0.005 h) that is not Ok.
  auto sweep = [&](const PointSetSurface& surface) {
    for (int k = -100; k <= 300; ++k) {
      const double x = last + 0.005 * k * h;
      if (!surface.isValid(Eigen::Vector3d(x, 0.6, 0))) return x;
    }
    return double(NAN);
  };
  SurfaceOptions o;
  o.off_center_epsilon = 1.0 - tau0;
  const double b0 = sweep(PointSetSurface(globalSamples(cloud, h), o));
  std::printf("[ measured ] boundary for eps = 1 - tau0: %+.3f h from the last row\n", (b0 - last) / h);
  EXPECT_NEAR(b0, last, 0.1 * h);                      // spec: within +-0.1 h of the last row
  EXPECT_NEAR(b0, last + s / 2, 0.01 * h + 0.005 * h);  // prediction, O((s/h)^2) h + sweep step
  // Default eps: where the continuum value reaches 0.85 (bisection), plus s/2.
  double lo = 0.5, hi = 1.0;
  for (int it = 0; it < 14; ++it) (continuumOffCenter(0.5 * (lo + hi)) < 0.85 ? lo : hi) = 0.5 * (lo + hi);
  const double predicted = last + (0.5 * (lo + hi)) * h + s / 2;
  const double b1 = sweep(def);
  std::printf("[ measured ] boundary for eps = 0.15: %+.3f h from the last row (predicted %+.3f h)\n",
              (b1 - last) / h, (predicted - last) / h);
  // Near the support edge fewer rows contribute and the quadrature error of c' grows to ~2 %
  // (0.9 % measured at +0.5 h above); over the slope d||c'||/da ~ 0.75 that is 0.025 h.
  EXPECT_NEAR(b1, predicted, 0.025 * h + 0.005 * h);
  EXPECT_EQ(def.evaluate(Eigen::Vector3d(b1, 0.6, 0)).status, PointStatus::OffCenter);
  // The limit can be switched off: the same point is then Ok.
  SurfaceOptions off;
  off.off_center_limit = false;
  EXPECT_TRUE(PointSetSurface(globalSamples(cloud, h), off).isValid(Eigen::Vector3d(b1, 0.6, 0)));
}

// ---------------------------------------------------------------------------------------------
// Gradient (math.md section 5)

// grad f from evaluate(x, true) against central differences of f, relative error < 1e-5, for
// every fixture, normal variant and support mode (poly4, the default; it is C^3 so the
// difference quotient is smooth across support boundaries).
// Step d = 1e-4 h: f varies on the scale of the smallest support axis (>= 0.6 h here), so the
// truncation error |f'''| d^2 / 6 is ~ (1e-4 / 0.6)^2 / 6 ~ 5e-9 relative, and rounding in f
// (~1e-15 h) contributes 1e-15 h / d = 1e-11: the 1e-5 bound has three orders of margin and
// fails for any wrong term of J_c or J_n (each is O(1)).
// Unoriented covariance normals may flip sign between x +- d: f is re-oriented by n(x).
// The query-centred covariance (seed eq. 9.7) is tested closer to the surface, |t| <= 0.1 h: its
// variance along the normal is t^2 + O(sagitta^2) while each tangential one is m2/2 = h^2/12
// (poly4), so its two smallest eigenvalues cross at |t| = h/sqrt(12) = 0.29 h, where n(x) turns by
// 90 degrees, f''' ~ 1/gap^2 diverges and no difference quotient converges at a usable step
// (checked: there the error falls as d^2 towards the analytic value, 1.5e-3 at d = 1e-4 h to
// 1.5e-7 at 1e-6 h). At |t| <= 0.1 h the gap keeps >= 88 % of its on-surface value.
TEST(PointSetSurface, GradientMatchesFiniteDifferences) {
  const std::vector<Fixture> fx = fixtures();
  const SupportMode modes[] = {SupportMode::Global, SupportMode::PerPoint, SupportMode::Ellipsoid};
  const char* mode_names[] = {"global", "per-point", "ellipsoid"};
  for (const Fixture& f : fx) {
    const std::vector<Eigen::Vector3d> pts_far = nearPoints(f.cloud, f.h, 40, 100, 0.3);
    const std::vector<Eigen::Vector3d> pts_close = nearPoints(f.cloud, f.h, 40, 101, 0.1);
    for (int m = 0; m < 3; ++m)
      for (const Variant& v : kVariants) {
        const std::vector<Eigen::Vector3d>& pts = v.center == CovarianceCenter::Query ? pts_close : pts_far;
        SurfaceSamples samples;
        if (modes[m] == SupportMode::Global) samples = globalSamples(f.cloud, f.h, v.normals);
        if (modes[m] == SupportMode::PerPoint) samples = perPointSamples(f.cloud, f.h, v.normals, 7);
        if (modes[m] == SupportMode::Ellipsoid) samples = ellipsoidSamples(f.cloud, f.h, v.normals, 8);
        const PointSetSurface surface(samples, optionsFor(v));
        ASSERT_EQ(surface.supportMode(), modes[m]);
        const double d = 1e-4 * f.h;
        int tested = 0;
        double worst = 0.0;
        for (const Eigen::Vector3d& x : pts) {
          const pss::SurfaceEvaluation e = surface.evaluate(x, true);
          if (!e.defined()) continue;
          Eigen::Vector3d fd;
          bool ok = true;
          for (int j = 0; j < 3 && ok; ++j) {
            const pss::SurfaceEvaluation ep = surface.evaluate(x + d * Eigen::Vector3d::Unit(j));
            const pss::SurfaceEvaluation em = surface.evaluate(x - d * Eigen::Vector3d::Unit(j));
            ok = ep.defined() && em.defined();
            if (!ok) break;
            const double fp = ep.normal.dot(e.normal) < 0 ? -ep.value : ep.value;
            const double fm = em.normal.dot(e.normal) < 0 ? -em.value : em.value;
            fd(j) = (fp - fm) / (2 * d);
          }
          if (!ok) continue;
          ++tested;
          const double rel = (e.gradient - fd).norm() / fd.norm();
          worst = std::max(worst, rel);
          EXPECT_LT(rel, 1e-5) << f.name << " " << mode_names[m] << " " << v.name << " x=" << x.transpose()
                               << "\n analytic " << e.gradient.transpose() << "\n central  " << fd.transpose();
        }
        // Not vacuous: nearly all points near the samples are in the domain.
        EXPECT_GE(tested, 36) << f.name << " " << mode_names[m] << " " << v.name;
        std::printf("[ measured ] grad f vs central differences: %-8s %-9s %-31s worst rel. error %.2g (%d pts)\n",
                    f.name.c_str(), mode_names[m], v.name, worst, tested);
      }
  }
}

// The Wendland profile is C^2: the same check holds (spherical supports, default normals).
TEST(PointSetSurface, GradientMatchesFiniteDifferencesWendland) {
  SurfaceOptions o;
  o.kernel = pss::Kernel::Wendland;
  for (const Fixture& f : fixtures()) {
    const PointSetSurface surface(globalSamples(f.cloud, f.h), o);
    const double d = 1e-4 * f.h;
    int tested = 0;
    for (const Eigen::Vector3d& x : nearPoints(f.cloud, f.h, 40, 200)) {
      const pss::SurfaceEvaluation e = surface.evaluate(x, true);
      if (!e.defined()) continue;
      Eigen::Vector3d fd;
      for (int j = 0; j < 3; ++j)
        fd(j) = (surface.value(x + d * Eigen::Vector3d::Unit(j)) - surface.value(x - d * Eigen::Vector3d::Unit(j))) /
                (2 * d);
      if (!fd.allFinite()) continue;
      ++tested;
      EXPECT_LT((e.gradient - fd).norm() / fd.norm(), 1e-5) << f.name;
    }
    EXPECT_GE(tested, 36) << f.name;
  }
}

// ---------------------------------------------------------------------------------------------
// Curvature sign convention (math.md section 5): positive where the surface bends away from the
// normal. On a sphere with outward normals k1 = k2 = 1/r* > 0 (r* = R - h^2/(12R), poly4);
// with inward normals both are negative. Tolerance 3 % (section 5 tests).
TEST(PointSetSurface, CurvatureSignFollowsNormals) {
  const double R = 1.0, h = 0.2;
  const double rstar = R - h * h / (12 * R);
  auto cloud = pss::test::fibonacciSphere(20000, R);
  auto inward = cloud;
  for (auto& p : inward) p.normal_x = -p.normal_x, p.normal_y = -p.normal_y, p.normal_z = -p.normal_z;
  const PointSetSurface out(globalSamples(cloud, h));
  const PointSetSurface in(globalSamples(inward, h));
  Rng rng(9);
  for (int t = 0; t < 50; ++t) {
    const Eigen::Vector3d u = Eigen::Vector3d(rng.normal(), rng.normal(), rng.normal()).normalized();
    const Eigen::Vector3d x = rstar * u;
    const pss::SurfaceCurvature a = out.curvature(x);
    const pss::SurfaceCurvature b = in.curvature(x);
    ASSERT_EQ(a.status, PointStatus::Ok);
    ASSERT_EQ(b.status, PointStatus::Ok);
    EXPECT_NEAR(a.k1, 1 / rstar, 0.03 / rstar);
    EXPECT_NEAR(a.k2, 1 / rstar, 0.03 / rstar);
    EXPECT_NEAR(b.k1, -1 / rstar, 0.03 / rstar);
    EXPECT_NEAR(b.k2, -1 / rstar, 0.03 / rstar);
    EXPECT_GE(a.k1, a.k2);
    EXPECT_GE(b.k1, b.k2);
    // The exact normal is oriented like n(x): outward resp. inward.
    EXPECT_GT(a.normal.dot(u), 0.999);
    EXPECT_LT(b.normal.dot(u), -0.999);
    // Principal directions: unit, tangent, orthogonal.
    EXPECT_NEAR(a.direction1.norm(), 1.0, 1e-12);
    EXPECT_NEAR(a.direction1.dot(a.normal), 0.0, 1e-9);
    EXPECT_NEAR(a.direction1.dot(a.direction2), 0.0, 1e-9);
  }
  // Outside the domain the curvature is not Ok and NaN.
  const pss::SurfaceCurvature far = out.curvature(Eigen::Vector3d(5, 5, 5));
  EXPECT_NE(far.status, PointStatus::Ok);
  EXPECT_TRUE(std::isnan(far.k1));
}

// ---------------------------------------------------------------------------------------------
// Construction and validation

TEST(PointSetSurface, ReportsConfiguration) {
  const auto cloud = pss::test::planeGrid(0, 1, 0, 1, 0.1);
  const PointSetSurface a(globalSamples(cloud, 0.3, true));
  EXPECT_EQ(a.size(), cloud.size());
  EXPECT_TRUE(a.hasNormals());
  EXPECT_EQ(a.normalMethod(), NormalMethod::InputNormals);  // Auto with normals
  EXPECT_EQ(a.supportMode(), SupportMode::Global);
  EXPECT_DOUBLE_EQ(a.typicalRadius(), 0.3);
  const PointSetSurface b(globalSamples(cloud, 0.3, false));
  EXPECT_FALSE(b.hasNormals());
  EXPECT_EQ(b.normalMethod(), NormalMethod::Covariance);  // Auto without normals
  EXPECT_EQ(pss::normalMethodFromString("oriented"), NormalMethod::OrientedAverage);
  EXPECT_EQ(pss::normalMethodFromString(pss::toString(NormalMethod::InputNormals)), NormalMethod::InputNormals);
  EXPECT_THROW(pss::normalMethodFromString("nope"), pss::InvalidInputError);
}

void expectInvalid(const std::function<void()>& f, const std::string& needle) {
  try {
    f();
    FAIL() << "expected pss::InvalidInputError mentioning '" << needle << "'";
  } catch (const pss::InvalidInputError& e) {
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << "message: " << e.what();
  }
}

TEST(PointSetSurface, BadInputThrowsNamingTheProblem) {
  const auto cloud = pss::test::planeGrid(0, 1, 0, 1, 0.1);
  const SurfaceSamples good = globalSamples(cloud, 0.3);

  expectInvalid([] { PointSetSurface(SurfaceSamples{}); }, "empty");
  {
    SurfaceSamples s = good;
    s.positions.resize(2);
    s.normals.resize(2);
    expectInvalid([&] { PointSetSurface{s}; }, "at least 3");
  }
  {
    SurfaceSamples s = good;
    s.positions[5].y() = std::numeric_limits<double>::infinity();
    expectInvalid([&] { PointSetSurface{s}; }, "non-finite");
    s.positions[5].y() = std::nan("");
    expectInvalid([&] { PointSetSurface{s}; }, "sample 5");
  }
  {
    SurfaceSamples s = good;
    for (auto& p : s.positions) p = Eigen::Vector3d(0.5, 0.5, 0.5);
    expectInvalid([&] { PointSetSurface{s}; }, "identical");
  }
  {
    SurfaceSamples s = good;
    for (std::size_t i = 0; i < s.positions.size(); ++i) s.positions[i] = Eigen::Vector3d(1, 2, 3) * double(i);
    expectInvalid([&] { PointSetSurface{s}; }, "collinear");
  }
  for (double r : {0.0, -0.5, std::nan(""), std::numeric_limits<double>::infinity()}) {
    SurfaceSamples s = good;
    s.radius = r;
    expectInvalid([&] { PointSetSurface{s}; }, "radius");
  }
  {
    SurfaceSamples s = good;
    s.mode = SupportMode::PerPoint;
    s.radii.assign(s.size() - 1, 0.3);
    expectInvalid([&] { PointSetSurface{s}; }, "radii");
    s.radii.assign(s.size(), 0.3);
    s.radii[7] = -1.0;
    expectInvalid([&] { PointSetSurface{s}; }, "radius of sample 7");
  }
  {
    SurfaceSamples s = good;
    s.mode = SupportMode::Ellipsoid;
    s.inverse_transforms.assign(s.size(), Eigen::Matrix3d::Identity());
    s.inverse_transforms[3].row(2).setZero();  // singular
    expectInvalid([&] { PointSetSurface{s}; }, "ellipsoid of sample 3");
    s.inverse_transforms.pop_back();
    expectInvalid([&] { PointSetSurface{s}; }, "ellipsoids");
  }
  {
    SurfaceSamples s = good;
    s.normals.pop_back();
    expectInvalid([&] { PointSetSurface{s}; }, "normals");
    s = good;
    s.normals[4].setZero();
    expectInvalid([&] { PointSetSurface{s}; }, "normal of sample 4");
  }
  {
    SurfaceOptions o;
    o.normal_method = NormalMethod::OrientedAverage;
    expectInvalid([&] { PointSetSurface(globalSamples(cloud, 0.3, false), o); }, "needs samples with normals");
    o = SurfaceOptions();
    o.min_neighbors = -1;
    expectInvalid([&] { PointSetSurface(good, o); }, "min_neighbors");
    o = SurfaceOptions();
    o.off_center_epsilon = 1.0;
    expectInvalid([&] { PointSetSurface(good, o); }, "off_center_epsilon");
    o = SurfaceOptions();
    o.curvature_step = 0.0;
    expectInvalid([&] { PointSetSurface(good, o); }, "curvature_step");
  }
  // Messages start with the class name (architecture.md), after the ": " that
  // pcl::PCLException puts in front of every description when no file/function is given.
  try {
    PointSetSurface(SurfaceSamples{});
  } catch (const pss::InvalidInputError& e) {
    EXPECT_EQ(std::string(e.what()).rfind(": PointSetSurface", 0), 0u) << e.what();
  }
}

// ---------------------------------------------------------------------------------------------
// Seed Fig. 8.3: an ill-shaped covering. A sheet z = 0 (extruded 2-D line) with spherical supports
// and one column of highly eccentric ellipses tilted by 45 degrees; beyond the reach of the
// sheet's supports only the column supports space, c(x) is its centre and n(x) its normal, so f
// vanishes on its tilted plane: a spurious zero set. The off-center limit (eq. 8.10) removes it.

struct IllShaped {
  pss::SurfaceSamples samples;
  Eigen::Vector3d p, t;  // the eccentric column's centre (y = 0) and long axis
};

IllShaped illShaped() {
  IllShaped s;
  auto& smp = s.samples;
  smp.mode = pss::SupportMode::Ellipsoid;
  auto add = [&](const Eigen::Vector3d& p, const Eigen::Vector3d& n, const pss::Ellipsoid& e) {
    smp.positions.push_back(p);
    smp.normals.push_back(n);
    smp.inverse_transforms.push_back(e.inverseTransform());
  };
  for (int i = 0; i <= 20; ++i)
    for (int j = -10; j <= 10; ++j) {
      pss::Ellipsoid e;  // sphere of radius 0.65, frame of the sheet
      e.a1 = e.a2 = e.a3 = 0.65;
      add(Eigen::Vector3d(0.1 * i, 0.1 * j, 0.0), Eigen::Vector3d::UnitZ(), e);
    }
  const double a = M_PI / 4;
  s.t = Eigen::Vector3d(std::cos(a), 0, std::sin(a));
  s.p = Eigen::Vector3d(1.05, 0, 0);
  for (int j = -3; j <= 3; ++j) {
    pss::Ellipsoid e;
    e.t1 = s.t;
    e.t2 = Eigen::Vector3d::UnitY();
    e.normal = e.t1.cross(e.t2);  // (-sin a, 0, cos a)
    e.a1 = 1.0;
    e.a2 = 1.0;
    e.a3 = 0.3;
    add(s.p + Eigen::Vector3d(0, 0.1 * j, 0), e.normal, e);
  }
  return s;
}

// Zero crossings of f along vertical lines x in [1.05, 2.1] (y = 0) above the sheet (z > 0.3),
// counted where the crossing point is a valid surface point.
struct Crossings {
  int valid = 0;
  double max_off_center = 0;  // ||c'|| at the valid crossings
  double min_off_center = 1;
};

Crossings spuriousCrossings(const pss::PointSetSurface& surf) {
  Crossings c;
  for (double x = 1.05; x <= 2.1; x += 0.01) {
    pss::SurfaceEvaluation prev = surf.evaluate(Eigen::Vector3d(x, 0, 0.3));
    for (double z = 0.31; z <= 1.2; z += 0.01) {
      const pss::SurfaceEvaluation cur = surf.evaluate(Eigen::Vector3d(x, 0, z));
      if (prev.defined() && cur.defined() && (prev.value > 0) != (cur.value > 0)) {
        const double z0 = z - 0.01 * cur.value / (cur.value - prev.value);
        const auto at = surf.evaluate(Eigen::Vector3d(x, 0, z0));
        if (at.ok()) {
          ++c.valid;
          c.max_off_center = std::max(c.max_off_center, at.off_center);
          c.min_off_center = std::min(c.min_off_center, at.off_center);
        }
      }
      prev = cur;
    }
  }
  return c;
}

TEST(EllipsoidSurface, IllShapedCoveringSpuriousZeroSetRemovedByOffCenterLimit) {
  const IllShaped s = illShaped();
  pss::SurfaceOptions no_limit;
  no_limit.off_center_limit = false;
  no_limit.normal_method = pss::NormalMethod::InputNormals;  // eq. 8.8
  const pss::PointSetSurface without(s.samples, no_limit);
  // Without the limit: f = 0 exactly on the column's tilted plane where it is alone.
  const Eigen::Vector3d on_plane = s.p + 0.95 * s.t;
  const auto e = without.evaluate(on_plane);
  ASSERT_TRUE(e.ok());
  EXPECT_NEAR(e.value, 0.0, 1e-12);
  const Crossings c0 = spuriousCrossings(without);
  pss::SurfaceOptions limit = no_limit;
  limit.off_center_limit = true;
  limit.off_center_epsilon = 0.15;
  const pss::PointSetSurface with(s.samples, limit);
  const Crossings c1 = spuriousCrossings(with);
  std::printf("ill-shaped covering: ||c'|| at the tilted plane %.3f; spurious valid crossings without limit %d "
              "(||c'|| %.3f..%.3f), with eps = 0.15: %d\n",
              e.off_center, c0.valid, c0.min_off_center, c0.max_off_center, c1.valid);
  EXPECT_GT(c0.valid, 5);
  EXPECT_EQ(c1.valid, 0);
  EXPECT_FALSE(with.evaluate(on_plane).ok());
  // The sheet itself stays valid, also under the column.
  for (double x : {0.5, 1.0, 1.05, 1.5})
    for (double y : {-0.2, 0.0, 0.3}) {
      const auto r = with.project(Eigen::Vector3d(x, y, 0.05));
      EXPECT_TRUE(r.ok()) << x << " " << y;
      if (r.ok()) EXPECT_LT(std::abs(r.point.z()), 0.2) << x << " " << y;
    }
}

}  // namespace
