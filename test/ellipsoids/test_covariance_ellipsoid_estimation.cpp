// Tests of pss/ellipsoids/covariance_ellipsoid_estimation.h, the PCL adapter: covariance
// ellipsoids of clean samples (seed 8.3.1, math.md section 7) on plane grids, cylinder rings,
// saddles and random samplings, their orientation with and without input normals, the sector
// neighbourhood, bad input, thread count invariance, search methods and indices; and the
// anisotropic surface built from them (seed 8.2, 8.2.1, math.md sections 2 and 6).
#include <pss/common/exceptions.h>
#include <pss/common/ellipsoid.h>
#include <pss/ellipsoids/covariance_ellipsoid.h>
#include <pss/ellipsoids/covariance_ellipsoid_estimation.h>
#include <pss/ellipsoids/covariance_ellipsoid_pipeline.h>
#include <pss/surface/cloud_samples.h>
#include <pss/surface/point_set_surface.h>

#include "support/ellipsoid_fixtures.h"
#include "support/expect_invalid.h"
#include "support/samplers.h"

#include <gtest/gtest.h>

#include <pcl/search/kdtree.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

namespace {

using pss::EllipsoidStatus;
using pss::test::expectInvalid;
using pss::test::sameBits;
using Ellipsoids = pcl::PointCloud<pss::PointEllipsoid>;

template <typename PointT>
Ellipsoids estimate(const pcl::PointCloud<PointT>& cloud, int k = 16,
                    const pss::CovarianceEllipsoidOptions& opt = pss::CovarianceEllipsoidOptions(),
                    pss::CovarianceEllipsoidEstimation<PointT>* out_est = nullptr) {
  pss::CovarianceEllipsoidEstimation<PointT> est;
  est.setInputCloud(cloud.makeShared());
  est.setKSearch(k);
  est.setOptions(opt);
  Ellipsoids out;
  est.compute(out);
  if (out_est) *out_est = est;
  return out;
}

std::vector<EllipsoidStatus> statusOf(const pcl::PointCloud<pcl::PointNormal>& cloud, int k,
                                      std::vector<std::vector<int>>* graph = nullptr,
                                      const pss::CovarianceEllipsoidOptions& opt = pss::CovarianceEllipsoidOptions()) {
  pss::CovarianceEllipsoidEstimation<pcl::PointNormal> est;
  est.setInputCloud(cloud.makeShared());
  est.setKSearch(k);
  est.setOptions(opt);
  Ellipsoids out;
  est.compute(out);
  if (graph) *graph = est.getNeighborGraph().toLists();
  return est.getStatus();
}

// Fraction of the symmetrised neighbourhood N_i inside E_i (math.md section 7: >= 0.8).
double coverage(const Ellipsoids& ell, const std::vector<std::vector<int>>& graph, double* worst = nullptr) {
  std::size_t inside = 0, total = 0;
  double w = 1.0;
  for (std::size_t i = 0; i < ell.size(); ++i) {
    if (!std::isfinite(ell[i].a1)) continue;
    const Eigen::Matrix3d m = pss::toEllipsoid(ell[i]).inverseTransform();
    const Eigen::Vector3d p(ell[i].x, ell[i].y, ell[i].z);
    std::size_t in_i = 0;
    for (int j : graph[i]) {
      const Eigen::Vector3d q(ell[j].x, ell[j].y, ell[j].z);
      if ((m * (q - p)).norm() < 1.0) ++in_i;
    }
    inside += in_i;
    total += graph[i].size();
    w = std::min(w, double(in_i) / double(graph[i].size()));
  }
  if (worst) *worst = w;
  return double(inside) / double(total);
}

bool interior(const pss::PointEllipsoid& p, double x0, double x1, double y0, double y1, double margin) {
  return p.x > x0 + margin && p.x < x1 - margin && p.y > y0 + margin && p.y < y1 - margin;
}

// ---------------------------------------------------------------------------------------------
// Plane grid: spheres with +z normals.

TEST(CovarianceEllipsoidEstimation, PlaneGridGivesSpheres) {
  const auto grid = pss::test::planeGrid(0, 2, 0, 2, 0.05);
  // k completing the neighbour shells of the square lattice (12: |d| <= 2s, 20: <= sqrt(5) s);
  // with k = 16 the 4 of 8 tied neighbours at sqrt(5) s that a k-d tree picks make it anisotropic.
  for (int k : {12, 20}) {
    std::vector<std::vector<int>> graph;
    const auto status = statusOf(grid, k, &graph);
    const auto ell = estimate(grid, k);
    std::size_t n = 0, spheres = 0;
    for (std::size_t i = 0; i < ell.size(); ++i) {
      if (!interior(ell[i], 0, 2, 0, 2, 0.3)) continue;  // symmetrisation perturbs N_i near the edge
      ++n;
      if (status[i] == EllipsoidStatus::Sphere) ++spheres;
      EXPECT_FLOAT_EQ(ell[i].a1, ell[i].a2);
      EXPECT_FLOAT_EQ(ell[i].a1, ell[i].a3);
      EXPECT_NEAR(ell[i].normal_z, 1.0, 1e-6);  // oriented by the input normals
    }
    EXPECT_EQ(spheres, n) << "k = " << k;
    double worst = 0;
    const double frac = coverage(ell, graph, &worst);
    std::printf("plane grid k=%d: %zu interior spheres, a1 = %.4f (spacing 0.05), coverage %.3f (worst %.3f)\n", k,
                n, ell[20 * 41 + 20].a1, frac, worst);
    EXPECT_GE(frac, 0.8);
  }
}

TEST(CovarianceEllipsoidEstimation, OrientationPropagatesWithoutNormals) {
  const auto sphere = pss::test::fibonacciSphere(2000, 1.0);
  const auto xyz = pss::test::positionsOnly(sphere);
  pss::CovarianceEllipsoidEstimation<pcl::PointXYZ> est;
  est.setInputCloud(xyz.makeShared());
  Ellipsoids out;
  est.compute(out);
  EXPECT_FALSE(est.usedInputNormals());
  ASSERT_EQ(out.size(), xyz.size());
  int outward = 0;
  for (const auto& p : out) outward += (p.x * p.normal_x + p.y * p.normal_y + p.z * p.normal_z) > 0 ? 1 : 0;
  EXPECT_EQ(outward, int(out.size()));  // the top sample points up, the rest follow: all outward
}

// Clouds of many orientation blocks (16384 samples each): the blocks' trees must join into one
// consistent orientation, on a sphere (all outward: the top sample points up) and on a torus
// in scrambled input order (consistent: all outward or all inward; the torus is not
// simply connected, so a sign error would show as a seam).
TEST(CovarianceEllipsoidEstimation, OrientationIsConsistentAcrossBlocks) {
  {
    const auto xyz = pss::test::positionsOnly(pss::test::fibonacciSphere(60000, 1.0));
    const auto out = estimate(xyz, 16);
    int outward = 0;
    for (const auto& p : out) outward += (p.x * p.normal_x + p.y * p.normal_y + p.z * p.normal_z) > 0 ? 1 : 0;
    EXPECT_EQ(outward, int(out.size()));
  }
  {
    auto xyz = pss::test::positionsOnly(pss::test::torus(50000, 1.0, 0.35, 0.0, 9));
    pss::test::Rng rng(2);
    for (std::size_t i = xyz.size() - 1; i > 0; --i) std::swap(xyz[i], xyz[static_cast<std::size_t>(rng.uniform() * (i + 1))]);
    const auto out = estimate(xyz, 16);
    int outward = 0;
    for (const auto& p : out) {
      const Eigen::Vector3d x(p.x, p.y, p.z);
      const Eigen::Vector3d c = Eigen::Vector3d(x.x(), x.y(), 0).normalized();  // tube centre
      outward += (x - c).dot(Eigen::Vector3d(p.normal_x, p.normal_y, p.normal_z)) > 0 ? 1 : 0;
    }
    EXPECT_TRUE(outward == int(out.size()) || outward == 0) << outward << " of " << out.size() << " outward";
  }
}

// ---------------------------------------------------------------------------------------------
// Cylinder as far-apart rings (seed Fig. 8.8).

struct RingStats {
  double ratio_min = 1e9, ratio_mean = 0, along_min = 1, normal_min = 1, coverage = 0;
  double a1 = 0, a2 = 0, a3 = 0;
  bool all_ok = true;
};

// Rings of 60 points (in-ring spacing s = 2 pi R / 60 = 0.105 R) at spacing dz.
RingStats ringStats(double dz, const pss::CovarianceEllipsoidOptions& opt = {}, int rings = 14, int per_ring = 60,
                    double R = 1.0) {
  const auto cloud = pss::test::cylinderRings(rings, per_ring, R, 0.0, dz);
  std::vector<std::vector<int>> graph;
  const auto status = statusOf(cloud, 16, &graph, opt);
  const auto ell = estimate(cloud, 16, opt);
  RingStats s;
  int n = 0;
  for (int r = 2; r < rings - 2; ++r)
    for (int i = 0; i < per_ring; ++i) {
      const auto& p = ell[r * per_ring + i];
      if (status[r * per_ring + i] != EllipsoidStatus::Ok) s.all_ok = false;
      s.along_min = std::min(s.along_min, std::abs(double(p.t1_z)));
      const double ratio = p.a1 / p.a2;
      s.ratio_min = std::min(s.ratio_min, ratio);
      s.ratio_mean += ratio;
      ++n;
      const Eigen::Vector3d radial = Eigen::Vector3d(p.x, p.y, 0).normalized();
      s.normal_min = std::min(s.normal_min, Eigen::Vector3d(p.normal_x, p.normal_y, p.normal_z).dot(radial));
    }
  s.ratio_mean /= n;
  s.coverage = coverage(ell, graph);
  const auto& p = ell[(rings / 2) * per_ring];
  s.a1 = p.a1;
  s.a2 = p.a2;
  s.a3 = p.a3;
  return s;
}

TEST(CovarianceEllipsoidEstimation, CylinderRingsGiveEllipsoidsLongAlongTheAxis) {
  // Rings 2.9 s apart: the 16 neighbours span the ring (+-4 s) and the two adjacent rings.
  // (Much further apart, 16 neighbours no longer reach the adjacent rings: one arc, degenerate.)
  const RingStats s = ringStats(0.3);
  std::printf("cylinder rings dz=0.30 (2.9 s): a1/a2 min %.3f mean %.3f, min |t1.z| %.4f, min n.radial %.4f, "
              "a1 %.3f a2 %.3f a3 %.3f, coverage %.3f\n",
              s.ratio_min, s.ratio_mean, s.along_min, s.normal_min, s.a1, s.a2, s.a3, s.coverage);
  EXPECT_TRUE(s.all_ok);
  EXPECT_GT(s.normal_min, 0.999);
  EXPECT_GE(s.coverage, 0.8);
  EXPECT_GT(s.along_min, 0.97);  // a1 along the axis
  EXPECT_GT(s.ratio_min, 1.2);
}

// ---------------------------------------------------------------------------------------------
// The surface with ellipsoidal weights (eq. 8.6-8.10) built from the estimated ellipsoids.

std::shared_ptr<pss::PointSetSurface> surfaceOf(const Ellipsoids& ell, const pss::SurfaceOptions& opt = {}) {
  pss::SampleExtraction ex;
  const pss::SurfaceSamples samples = pss::samplesFromCloud(ell, nullptr, ex, true);
  EXPECT_EQ(samples.mode, pss::SupportMode::Ellipsoid);
  return std::make_shared<pss::PointSetSurface>(samples, opt);
}

// Worst |r - r*| of surface points projected over four ring spacings, r* the biased radius.
struct RingSurface {
  double worst = 0, delta = 0;
  int failed = 0;
  double worst_true = 0;  ///< max |r - R|
  double mean_true = 0;   ///< mean r - R
};
RingSurface ringSurface(double dz, const pss::CovarianceEllipsoidOptions& opt = {}, bool corrected = false) {
  const int rings = 14, per_ring = 60;
  const double R = 1.0;
  const auto cloud = pss::test::cylinderRings(rings, per_ring, R, 0.0, dz);
  const auto ell = estimate(cloud, 16, opt);
  pss::SurfaceOptions so;
  so.bias_correction = corrected;
  const auto surf = surfaceOf(ell, so);
  // Bias (math.md section 2): the centroid moves towards the axis by k E_w[v^2] / 2 with v the
  // circumferential offset; for poly4 over an ellipse of circumferential half-axis a2 with
  // uniform density E_w[v^2] = a2^2 / 12, so r* = R - a2^2 / (24 R) (the axial half-axis
  // does not enter: no curvature along the axis).
  double a2 = 0;
  int n2 = 0;
  for (int r = 2; r < rings - 2; ++r)
    for (int i = 0; i < per_ring; ++i, ++n2) a2 += ell[r * per_ring + i].a2;
  a2 /= n2;
  const double delta = a2 * a2 / (24 * R), r_star = R - delta;
  const double zmid = 0.5 * (rings - 1) * dz;
  double worst = 0, sum = 0, worst_naive = 0;
  int n = 0, failed = 0;
  // Over four ring spacings (1.2 R), 25 heights (between and on rings) x 24 angles.
  for (int iz = 0; iz <= 24; ++iz)
    for (int ia = 0; ia < 24; ++ia) {
      const double z = zmid - 2 * dz + 4 * dz * iz / 24.0, phi = 2 * M_PI * (ia + 0.37) / 24.0;
      const Eigen::Vector3d x(1.05 * R * std::cos(phi), 1.05 * R * std::sin(phi), z);
      const auto res = surf->project(x);
      if (!res.ok()) {
        ++failed;
        continue;
      }
      const double rad = std::hypot(res.point.x(), res.point.y());
      worst = std::max(worst, std::abs(rad - r_star));
      worst_naive = std::max(worst_naive, std::abs(rad - R));
      sum += rad - r_star;
      ++n;
    }
  std::printf("cylinder surface dz=%.2f%s%s: mean a2 %.4f, r* = %.5f (delta %.5f), mean r - r* %.2e, "
              "max |r - r*| %.2e, max |r - R| %.2e, %d failed of %d\n",
              dz, opt.sectors ? " (sectors)" : "", corrected ? " (bias-corrected)" : "", a2, r_star, delta, sum / n,
              worst, worst_naive, failed, n + failed);
  return {worst, delta, failed, worst_naive, sum / n - delta};
}

TEST(EllipsoidSurface, CylinderRingsReproduceTheRadius) {
  const RingSurface s = ringSurface(0.3);
  EXPECT_EQ(s.failed, 0);
  // Tolerance: 10 % of delta for the spread of a2 and the discrete in-ring sums, plus the
  // axial ripple of only ~3 rings under each support (measured: max |r - r*| = 6.1e-4 R against
  // max |r - R| = 4.9e-3 R, so the bias model is confirmed).
  EXPECT_LT(s.worst, 0.1 * s.delta + 7.5e-4);
}

// The bias correction (math.md 2b) with the moments of the ellipsoidal weights: the corrected
// surface lies on the cylinder itself. A mean-curvature correction H m2 / 2 would move it by
// (a1^2 + a2^2) / (48 R), past R by several times delta on these long ellipses.
TEST(EllipsoidSurface, BiasCorrectedCylinderRingsLieOnTheCylinder) {
  const RingSurface plain = ringSurface(0.3), fixed = ringSurface(0.3, {}, true);
  EXPECT_EQ(fixed.failed, 0);
  // The mean lands on R (measured: 1 % of delta); what is left is the axial ripple of ~3 rings
  // under each support, which the slope fit follows in part (measured max 1.65e-3 against the
  // plain surface's 5.03e-3 from R).
  EXPECT_LT(std::abs(fixed.mean_true), 0.05 * fixed.delta);
  EXPECT_LT(fixed.worst_true, 0.4 * plain.worst_true);
}

// The sector neighbourhood [recon] on rings 4.8 s apart (Fig. 8.8: the compact case): the 16
// nearest neighbours are mostly in-ring, so the seed's kNN covariance gives ellipses about as
// long around as along; the sector set spans the ring spacing along the axis and the in-ring
// spacing around: with in-ring points at s and 2s and the adjacent rings' points at dz in the
// set, the variances are about 12.5 s^2 along the axis and 1.5 s^2 around, a1 / a2 = 2.9; and
// the surface still reproduces r*.
TEST(CovarianceEllipsoidEstimation, SectorNeighbourhoodSpansTheRingSpacing) {
  pss::CovarianceEllipsoidOptions sectors;
  sectors.sectors = 8;
  const RingStats knn = ringStats(0.5), sec = ringStats(0.5, sectors);
  std::printf("cylinder rings dz=0.50 (4.8 s): a1/a2 mean %.3f (kNN) vs %.3f (sectors), min |t1.z| %.4f\n",
              knn.ratio_mean, sec.ratio_mean, sec.along_min);
  EXPECT_LT(knn.ratio_mean, 1.5);
  EXPECT_TRUE(sec.all_ok);
  EXPECT_GT(sec.normal_min, 0.999);
  EXPECT_GT(sec.along_min, 0.97);  // a1 along the axis
  EXPECT_GT(sec.ratio_min, 2.0);
  const RingSurface surf = ringSurface(0.5, sectors);
  EXPECT_EQ(surf.failed, 0);
  // The same tolerance as for dz = 0.3 with kNN supports: the longer axial half-axis keeps
  // ~3 rings under each support, so the axial ripple does not grow with the ring spacing.
  EXPECT_LT(surf.worst, 0.1 * surf.delta + 7.5e-4);
}

TEST(CovarianceEllipsoidEstimation, SectorNeighbourhoodOfAPlaneGridIsNearlyIsotropic) {
  const auto grid = pss::test::planeGrid(0, 2, 0, 2, 0.05);
  pss::CovarianceEllipsoidOptions opt;
  opt.sectors = 8;
  const auto status = statusOf(grid, 16, nullptr, opt);
  const auto ell = estimate(grid, 16, opt);
  std::size_t n = 0, spheres = 0;
  double ratio_min = 1;
  for (std::size_t i = 0; i < ell.size(); ++i) {
    if (!interior(ell[i], 0, 2, 0, 2, 0.3)) continue;
    ++n;
    spheres += status[i] == EllipsoidStatus::Sphere ? 1 : 0;
    ratio_min = std::min(ratio_min, double(ell[i].a2 / ell[i].a1));
    EXPECT_NEAR(ell[i].normal_z, 1.0, 1e-6);
  }
  std::printf("plane grid, sectors: %zu of %zu spheres, a2/a1 >= %.3f\n", spheres, n, ratio_min);
  // The square lattice has 8 neighbours tied at sqrt(5) s: a sector of 2 keeps (1, 1) and one
  // of (2, 1), (1, 2). At worst every diagonal sector keeps the one along x: variances 30 s^2
  // against 18 s^2 (axis sectors (1, 0), (2, 0) on both axes), a2/a1 = sqrt(18/30) = 0.775;
  // a tangent frame off the lattice axes moves a few more points across sector edges.
  EXPECT_GE(ratio_min, 0.75);
}

// ---------------------------------------------------------------------------------------------
// Saddle z = (x^2 - y^2) / 2R sampled anisotropically: axes along the principal directions.

TEST(CovarianceEllipsoidEstimation, SaddleAxesFollowThePrincipalDirections) {
  const double R = 1.0, sx = 0.05, sy = 0.02;
  pcl::PointCloud<pcl::PointXYZ> cloud;
  for (double x = -0.5; x <= 0.5 + 1e-9; x += sx)
    for (double y = -0.5; y <= 0.5 + 1e-9; y += sy) cloud.push_back(pcl::PointXYZ(x, y, (x * x - y * y) / (2 * R)));
  const auto ell = estimate(cloud, 16);
  pss::CovarianceEllipsoidEstimation<pcl::PointXYZ> est;
  int n = 0;
  double worst_t1 = 1, worst_t2 = 1, worst_n = 1;
  for (const auto& p : ell) {
    if (std::abs(p.x) > 0.12 || std::abs(p.y) > 0.12) continue;
    ++n;
    ASSERT_LT(p.a2, 0.9 * p.a1);  // anisotropic, kept as an ellipsoid
    // Principal directions of the saddle at (x, y): tangents (1, 0, x/R) and (0, 1, -y/R).
    const Eigen::Vector3d d1 = Eigen::Vector3d(1, 0, p.x / R).normalized(), d2 = Eigen::Vector3d(0, 1, -p.y / R).normalized();
    const Eigen::Vector3d nrm = d1.cross(d2).normalized();
    worst_t1 = std::min(worst_t1, std::abs(Eigen::Vector3d(p.t1_x, p.t1_y, p.t1_z).dot(d1)));
    worst_t2 = std::min(worst_t2, std::abs(Eigen::Vector3d(p.t2_x, p.t2_y, p.t2_z).dot(d2)));
    worst_n = std::min(worst_n, std::abs(Eigen::Vector3d(p.normal_x, p.normal_y, p.normal_z).dot(nrm)));
  }
  std::printf("saddle: %d ellipsoids near the saddle point, min |t1.d1| %.5f |t2.d2| %.5f |n.n| %.5f, a1 %.4f a2 %.4f "
              "a3 %.4f\n",
              n, worst_t1, worst_t2, worst_n, ell[ell.size() / 2].a1, ell[ell.size() / 2].a2, ell[ell.size() / 2].a3);
  EXPECT_GT(n, 50);
  // Within 4 degrees (measured: 2.3 and 3.0 degrees; the grid is not aligned with the lines of
  // curvature away from the saddle point, whose tangents also tilt by xy / R^2).
  EXPECT_GT(worst_t1, std::cos(4 * M_PI / 180));
  EXPECT_GT(worst_t2, std::cos(4 * M_PI / 180));
  EXPECT_GT(worst_n, 0.999);
}

TEST(CovarianceEllipsoidEstimation, CoverageOfTheSymmetrisedNeighbourhoods) {
  // Random samplings: noisy sphere, cylinder, torus. At least 80 % of N_i inside E_i.
  const std::vector<std::pair<std::string, pcl::PointCloud<pcl::PointNormal>>> clouds = {
      {"sphere", pss::test::sphere(5000, 1.0, 0.002, 11)},
      {"cylinder", pss::test::cylinder(5000, 0.5, -1.0, 1.0, 0.0, 12)},
      {"torus", pss::test::torus(8000, 1.0, 0.3, 0.0, 13)}};
  for (const auto& c : clouds) {
    std::vector<std::vector<int>> graph;
    statusOf(c.second, 16, &graph);
    const auto ell = estimate(c.second, 16);
    double worst = 0;
    const double frac = coverage(ell, graph, &worst);
    pss::CovarianceEllipsoidOptions plain;
    plain.min_coverage = 0.0;
    const double frac_plain = coverage(estimate(c.second, 16, plain), graph);
    std::printf("coverage %s: %.3f (worst point %.3f); eq. 8.14 alone: %.3f\n", c.first.c_str(), frac, worst, frac_plain);
    EXPECT_GE(frac, 0.8) << c.first;
    EXPECT_GE(worst, 0.8) << c.first;
  }
}

// ---------------------------------------------------------------------------------------------
// Bad input, determinism, search methods.

TEST(CovarianceEllipsoidEstimation, BadInputThrows) {
  const auto sphere = pss::test::positionsOnly(pss::test::sphere(500, 1.0, 0.0, 3));
  expectInvalid([&] { estimate(sphere, 2); }, "k = 2");
  expectInvalid([&] { estimate(sphere, 0); }, "k = 0");
  expectInvalid([&] { estimate(pcl::PointCloud<pcl::PointXYZ>(), 16); }, "empty");
  auto small = sphere;
  small.resize(10);
  expectInvalid([&] { estimate(small, 16); }, "k = 16");
  auto nan = sphere;
  nan[7].y = std::numeric_limits<float>::quiet_NaN();
  expectInvalid([&] { estimate(nan, 16); }, "point 7");
  pss::CovarianceEllipsoidOptions bad;
  bad.scale = -1;
  expectInvalid([&] { estimate(sphere, 16, bad); }, "scale");
  bad = {};
  bad.min_coverage = 1.5;
  expectInvalid([&] { estimate(sphere, 16, bad); }, "min_coverage");
  bad = {};
  bad.sectors = 2;
  expectInvalid([&] { estimate(sphere, 16, bad); }, "sectors = 2");
  bad.sectors = 8;
  bad.sector_count = 0;
  expectInvalid([&] { estimate(sphere, 16, bad); }, "sector_count");
  pss::CovarianceEllipsoidEstimation<pcl::PointXYZ> est;
  Ellipsoids out;
  expectInvalid([&] { est.compute(out); }, "no input");
  est.setInputCloud(sphere.makeShared());
  est.setRadiusSearch(0.1);
  expectInvalid([&] { est.compute(out); }, "radius");
  // Math layer too.
  expectInvalid([&] { pss::estimateCovarianceEllipsoids({}, {}, 16); }, "empty");
}

TEST(CovarianceEllipsoidEstimation, DegenerateNeighbourhoodIsNaN) {
  // A plane grid plus a line of points far away: the line's neighbourhoods are collinear.
  auto cloud = pss::test::positionsOnly(pss::test::planeGrid(0, 1, 0, 1, 0.1));
  const std::size_t first = cloud.size();
  for (int i = 0; i < 40; ++i) cloud.push_back(pcl::PointXYZ(10 + 0.1 * i, 0, 0));
  pss::CovarianceEllipsoidEstimation<pcl::PointXYZ> est;
  est.setInputCloud(cloud.makeShared());
  Ellipsoids out;
  est.compute(out);
  EXPECT_FALSE(out.is_dense);
  EXPECT_EQ(est.getStatus()[first + 20], EllipsoidStatus::Degenerate);
  EXPECT_TRUE(std::isnan(out[first + 20].a1));
  EXPECT_NE(est.getStatus()[55], EllipsoidStatus::Degenerate);
}

TEST(CovarianceEllipsoidEstimation, ThreadCountInvarianceBitwise) {
  const auto sphere = pss::test::sphere(20000, 1.0, 0.003, 21);
  const auto xyz = pss::test::positionsOnly(sphere);
  auto run = [&](int threads, bool normals) {
    pss::CovarianceEllipsoidOptions opt;
    opt.threads = threads;
    return normals ? estimate(sphere, 16, opt) : estimate(xyz, 16, opt);
  };
  for (bool normals : {true, false}) {
    const auto ref = run(1, normals);
    for (int threads : {2, 3, 8}) {
      const auto out = run(threads, normals);
      ASSERT_EQ(out.size(), ref.size());
      std::size_t differ = 0;
      for (std::size_t i = 0; i < ref.size(); ++i) differ += sameBits(out[i], ref[i]) ? 0 : 1;
      EXPECT_EQ(differ, 0u) << threads << " threads, normals " << normals;
    }
  }
}

TEST(CovarianceEllipsoidEstimation, SearchMethodAndIndices) {
  const auto cloud = pss::test::positionsOnly(pss::test::sphere(3000, 1.0, 0.0, 5));
  const auto ref = estimate(cloud, 16);
  pss::CovarianceEllipsoidEstimation<pcl::PointXYZ> est;
  est.setInputCloud(cloud.makeShared());
  est.setSearchMethod(pcl::search::KdTree<pcl::PointXYZ>::Ptr(new pcl::search::KdTree<pcl::PointXYZ>));
  Ellipsoids out;
  est.compute(out);
  ASSERT_EQ(out.size(), ref.size());
  for (std::size_t i = 0; i < ref.size(); ++i) {
    EXPECT_FLOAT_EQ(out[i].a1, ref[i].a1);
    EXPECT_FLOAT_EQ(out[i].normal_z, ref[i].normal_z);
  }
  // Indices select output points; neighbours come from the whole cloud.
  pcl::IndicesPtr idx(new pcl::Indices{5, 17, 2999});
  pss::CovarianceEllipsoidEstimation<pcl::PointXYZ> sub;
  sub.setInputCloud(cloud.makeShared());
  sub.setIndices(idx);
  Ellipsoids part;
  sub.compute(part);
  ASSERT_EQ(part.size(), 3u);
  EXPECT_TRUE(sameBits(part[1], ref[17]));
}

}  // namespace
