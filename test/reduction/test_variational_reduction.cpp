// Tests of pss/reduction: variational proxy reduction of dense noisy samples (seed 8.3.2,
// math.md section 8) and the ellipsoid-weighted surface of its proxies (seed 8.2, 8.2.1).
#include <pss/common/exceptions.h>
#include <pss/common/symmetric_eigen.h>
#include <pss/reduction/proxy_reduction.h>
#include <pss/reduction/variational_reduction.h>
#include <pss/surface/cloud_samples.h>
#include <pss/surface/point_set_surface.h>

#include "support/samplers.h"

#include <gtest/gtest.h>

#include <pcl/io/pcd_io.h>
#include <pcl/search/kdtree.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <string>
#include <set>
#include <vector>

namespace {

using Cloud = pcl::PointCloud<pcl::PointNormal>;
using Proxies = pcl::PointCloud<pss::PointEllipsoid>;

// n uniform points on the square [-h, h]^2 of z = 0, normals +z, Gaussian noise sigma along z.
Cloud noisyPlane(std::size_t n, double h, double sigma, std::uint64_t seed) {
  pss::test::Rng rng(seed);
  Cloud c;
  for (std::size_t i = 0; i < n; ++i) {
    pcl::PointNormal p;
    p.x = float(rng.uniform(-h, h));
    p.y = float(rng.uniform(-h, h));
    p.z = float(sigma * rng.normal());
    p.normal_x = p.normal_y = 0.0f;
    p.normal_z = 1.0f;
    c.push_back(p);
  }
  return c;
}

std::vector<Eigen::Vector3d> positionsOf(const Cloud& c) {
  std::vector<Eigen::Vector3d> p;
  for (const auto& q : c) p.emplace_back(q.x, q.y, q.z);
  return p;
}
std::vector<Eigen::Vector3d> normalsOf(const Cloud& c) {
  std::vector<Eigen::Vector3d> p;
  for (const auto& q : c) p.emplace_back(q.normal_x, q.normal_y, q.normal_z);
  return p;
}

pss::ProxyReductionOptions countTarget(int k, int threads = 0) {
  pss::ProxyReductionOptions o;
  o.target_count = k;
  o.threads = threads;
  return o;
}

Proxies cloudOf(const std::vector<pss::Ellipsoid>& proxies) {
  Proxies c;
  for (const auto& e : proxies) c.push_back(pss::toPointEllipsoid(e));
  return c;
}

// The surface of the proxies as pss_project builds it from a pss::PointEllipsoid file.
std::unique_ptr<pss::PointSetSurface> surfaceOf(const std::vector<pss::Ellipsoid>& proxies,
                                                pss::SurfaceOptions so = pss::SurfaceOptions()) {
  pss::SampleExtraction ex;
  const Proxies c = cloudOf(proxies);
  const pss::SurfaceSamples s = pss::samplesFromCloud(c, nullptr, ex, true);
  EXPECT_EQ(ex.skipped, 0u);
  return std::make_unique<pss::PointSetSurface>(s, so);
}

struct ProjectionError {
  double mean = 0.0, max = 0.0, ok_fraction = 0.0;
};

// Projects every (selected) dense point onto the surface; distances to the exact surface.
ProjectionError projectionError(const pss::PointSetSurface& surf, const Cloud& dense,
                                const std::function<double(const Eigen::Vector3d&)>& distance,
                                const std::function<bool(const Eigen::Vector3d&)>& selected = nullptr) {
  ProjectionError e;
  std::size_t ok = 0, total = 0;
  for (const auto& q : dense) {
    const Eigen::Vector3d x(q.x, q.y, q.z);
    if (selected && !selected(x)) continue;
    ++total;
    const auto r = surf.project(x);
    if (!r.ok()) continue;
    ++ok;
    const double d = distance(r.point);
    e.mean += d;
    e.max = std::max(e.max, d);
  }
  e.mean /= std::max<std::size_t>(ok, 1);
  e.ok_fraction = double(ok) / double(std::max<std::size_t>(total, 1));
  return e;
}

double median(std::vector<double> v) {
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

// ---------------------------------------------------------------------------------------------
// Building blocks

TEST(AssignmentCost, NormalDeviationPlusEllipticalDistance) {
  pss::Ellipsoid e;
  e.center = Eigen::Vector3d(1, 2, 3);
  e.a1 = 2.0;
  e.a2 = 1.0;
  e.a3 = 0.5;
  const pss::ProxyShape proxy(e);
  // On the centre with the proxy normal: zero.
  EXPECT_DOUBLE_EQ(pss::assignmentCost(e.center, e.normal, 3.0, proxy, 0.05), 0.0);
  // Along t1 by a1 (d_E = 1), normal tilted by 90 degrees (||n - N||^2 = 2), area 3.
  const Eigen::Vector3d p = e.center + 2.0 * e.t1;
  EXPECT_NEAR(pss::assignmentCost(p, e.t1, 3.0, proxy, 0.05), 3.0 * (2.0 + 0.05 * 1.0), 1e-12);
  EXPECT_NEAR(pss::assignmentCost(e.center + 0.25 * e.normal, e.normal, 1.0, proxy, 1.0), 0.25, 1e-12);
}

TEST(RefitProxy, CoversItsPointsAndAveragesTheNormal) {
  const Cloud c = noisyPlane(2000, 1.0, 0.001, 3);
  pss::ProxyReductionOptions o;
  const pss::ReductionPoints pts = pss::prepareReductionPoints(positionsOf(c), normalsOf(c), o);
  // Region: the points of a 0.6 x 0.2 box; R+ with its graph neighbours.
  std::vector<int> region, plus;
  std::vector<char> in(c.size(), 0);
  for (std::size_t i = 0; i < c.size(); ++i)  // working order of pts
    if (std::abs(pts.positions[i].x()) < 0.3 && std::abs(pts.positions[i].y()) < 0.1) region.push_back(int(i)), in[i] = 1;
  plus = region;
  for (int i : region)
    for (const int* a = pts.graph.begin(i); a != pts.graph.end(i); ++a)
      if (!in[*a]) in[*a] = 1, plus.push_back(*a);
  const pss::Ellipsoid e = pss::refitProxy(pts, region, plus, pss::Ellipsoid(), o);
  ASSERT_TRUE(e.isValid());
  EXPECT_GT(e.normal.z(), 0.9999);
  EXPECT_GT(std::abs(e.t1.x()), 0.99);  // long axis along the long side of the box
  EXPECT_GT(e.a1 / e.a2, 2.0);
  EXPECT_LT(e.center.norm(), 0.02);
  const Eigen::Matrix3d M = e.inverseTransform();
  double worst = 0.0;
  for (int i : plus) worst = std::max(worst, (M * (pts.positions[i] - e.center)).norm());
  EXPECT_LT(worst, 1.0);                     // every point of R+ inside
  EXPECT_GT(worst, 0.5 / o.overlap);         // but not by a needlessly large margin
  EXPECT_GE(e.a3, o.normal_axis_ratio * e.a2 * (1 - 1e-12));
}

TEST(FloodRegions, RegionsAreConnectedAndEveryPointIsReached) {
  const Cloud c = pss::test::torus(6000, 1.0, 0.35, 0.002, 5);
  pss::ProxyReductionOptions o = countTarget(40);
  const pss::ReductionPoints pts = pss::prepareReductionPoints(positionsOf(c), normalsOf(c), o);
  pss::ProxyReductionResult r = pss::reduceProxies(pts, o);
  ASSERT_EQ(r.proxies.size(), 40u);
  ASSERT_EQ(r.labels.size(), c.size());
  ASSERT_EQ(pts.order.size(), c.size());
  {  // labels come in caller order; the graph is in the working order of pts
    std::vector<int> w(c.size());
    for (std::size_t a = 0; a < c.size(); ++a) {
      w[a] = r.labels[pts.order[a]];
      ASSERT_EQ(pts.positions[a], Eigen::Vector3d(c[pts.order[a]].x, c[pts.order[a]].y, c[pts.order[a]].z));
    }
    r.labels = w;
  }
  // Connectivity of each region within the graph: BFS restricted to the region.
  std::vector<int> seen(c.size(), 0);
  std::vector<int> pieces(r.proxies.size(), 0);
  for (std::size_t s = 0; s < c.size(); ++s) {
    ASSERT_GE(r.labels[s], 0);
    ASSERT_LT(r.labels[s], 40);
    if (seen[s]) continue;
    ++pieces[r.labels[s]];
    std::vector<int> stack{int(s)};
    seen[s] = 1;
    while (!stack.empty()) {
      const int i = stack.back();
      stack.pop_back();
      for (const int* a = pts.graph.begin(i); a != pts.graph.end(i); ++a)
        if (!seen[*a] && r.labels[*a] == r.labels[i]) seen[*a] = 1, stack.push_back(*a);
    }
  }
  for (int p : pieces) EXPECT_EQ(p, 1);
  // Every proxy covers its region and the graph neighbours of it (R_j+).
  for (std::size_t i = 0; i < c.size(); ++i) {
    const pss::Ellipsoid& e = r.proxies[r.labels[i]];
    EXPECT_LT((e.inverseTransform() * (pts.positions[i] - e.center)).norm(), 1.0);
    for (const int* a = pts.graph.begin(i); a != pts.graph.end(i); ++a) {
      const pss::Ellipsoid& f = r.proxies[r.labels[*a]];
      EXPECT_LT((f.inverseTransform() * (pts.positions[i] - f.center)).norm(), 1.0);
    }
  }
  // Flooding itself rejects a point that seeds two proxies.
  std::vector<pss::ProxyShape> two{pss::ProxyShape(r.proxies[0]), pss::ProxyShape(r.proxies[1])};
  EXPECT_THROW(pss::floodRegions(pts, two, {7, 7}, 0.05), pss::InvalidInputError);
}

// ---------------------------------------------------------------------------------------------
// Shapes

// Rounds big enough for the parallel paths (more than 4096 offers and 2048 fresh points a
// round): the partition is the same for 1, 2 and 3 threads, and every region is connected.
TEST(FloodRegions, ParallelRoundsGiveTheSamePartitionForAnyThreadCount) {
  const Cloud c = pss::test::sphere(60000, 1.0, 0.002, 9);
  pss::ProxyReductionOptions o = countTarget(3000);
  const pss::ReductionPoints pts = pss::prepareReductionPoints(positionsOf(c), normalsOf(c), o);
  std::vector<pss::ProxyShape> proxies;
  std::vector<int> seeds;
  for (int s = 0; s < 3000; ++s) {
    const int i = s * 20;
    pss::Ellipsoid e;
    e.center = pts.positions[i];
    e.normal = pts.normals[i];
    pss::orthonormalFrame(e.normal, e.t1, e.t2);
    e.a1 = e.a2 = e.a3 = 0.05;
    proxies.emplace_back(e);
    seeds.push_back(i);
  }
  const std::vector<int> one = pss::floodRegions(pts, proxies, seeds, 0.05, 1);
  EXPECT_EQ(pss::floodRegions(pts, proxies, seeds, 0.05, 2), one);
  EXPECT_EQ(pss::floodRegions(pts, proxies, seeds, 0.05, 3), one);
  // Connected: a BFS from each seed within its region reaches all of the region.
  std::vector<char> seen(one.size(), 0);
  std::vector<int> stack;
  for (std::size_t j = 0; j < seeds.size(); ++j) {
    ASSERT_EQ(one[seeds[j]], static_cast<int>(j));
    stack.assign(1, seeds[j]);
    seen[seeds[j]] = 1;
    while (!stack.empty()) {
      const int i = stack.back();
      stack.pop_back();
      for (const int* a = pts.graph.begin(i); a != pts.graph.end(i); ++a)
        if (!seen[*a] && one[*a] == one[i]) seen[*a] = 1, stack.push_back(*a);
    }
  }
  for (std::size_t i = 0; i < one.size(); ++i) ASSERT_TRUE(seen[i]) << "point " << i << " of region " << one[i];
}

TEST(ProxyReduction, PlaneHandfulOfProxiesErrorAtTheNoiseLevel) {
  const double sigma = 0.002;
  const Cloud c = noisyPlane(20000, 1.0, sigma, 11);
  pss::ProxyReductionOptions o = countTarget(8);
  const pss::ProxyReductionResult r = pss::reduceProxies(positionsOf(c), normalsOf(c), o);
  ASSERT_EQ(r.proxies.size(), 8u);
  EXPECT_EQ(r.stop, pss::ReductionStop::TargetCount);
  // Mean |N . (p - x)| of a region of pure noise: E|z| = sigma sqrt(2 / pi), plus the tilt and
  // offset of the fitted plane (~ sigma / sqrt(region size), below 2 % here).
  const double e_abs = sigma * std::sqrt(2.0 / M_PI);
  EXPECT_GT(r.max_region_error, 0.9 * e_abs);
  EXPECT_LT(r.max_region_error, 1.1 * e_abs);
  for (const auto& e : r.proxies) {
    EXPECT_GT(e.normal.z(), 0.999);
    EXPECT_LT(std::abs(e.center.z()), sigma);
  }
  // The reduced surface is the plane to well below the noise: it averages thousands of points.
  const auto surf = surfaceOf(r.proxies);
  const ProjectionError pe =
      projectionError(*surf, c, [](const Eigen::Vector3d& x) { return std::abs(x.z()); },
                      [](const Eigen::Vector3d& x) { return std::abs(x.x()) < 0.8 && std::abs(x.y()) < 0.8; });
  std::printf("plane: 8 proxies, max region error %.3g (E|noise| %.3g), surface mean %.3g max %.3g ok %.4f\n",
              r.max_region_error, e_abs, pe.mean, pe.max, pe.ok_fraction);
  EXPECT_GT(pe.ok_fraction, 0.99);
  EXPECT_LT(pe.mean, 0.25 * sigma);
  EXPECT_LT(pe.max, sigma);
}

TEST(ProxyReduction, ErrorTargetOnAPlaneStopsAtTheFirstProxies) {
  const double sigma = 0.002;
  const Cloud c = noisyPlane(20000, 1.0, sigma, 12);
  pss::ProxyReductionOptions o;
  o.target_error = 1.2 * sigma * std::sqrt(2.0 / M_PI);  // just above the noise
  o.initial_proxies = 6;
  const pss::ProxyReductionResult r = pss::reduceProxies(positionsOf(c), normalsOf(c), o);
  EXPECT_EQ(r.stop, pss::ReductionStop::TargetError);
  EXPECT_EQ(r.proxies.size(), 6u);
  EXPECT_LE(r.max_region_error, o.target_error);
  // Below the noise the target cannot be met: the count runs into the cap instead.
  o.target_error = 0.5 * sigma * std::sqrt(2.0 / M_PI);
  o.max_proxies = 50;
  const pss::ProxyReductionResult r2 = pss::reduceProxies(positionsOf(c), normalsOf(c), o);
  EXPECT_EQ(r2.stop, pss::ReductionStop::ProxyLimit);
  EXPECT_EQ(r2.proxies.size(), 50u);
}

TEST(ProxyReduction, CylinderProxiesAreLongAlongTheAxis) {
  const double R = 1.0;
  const Cloud c = pss::test::cylinder(30000, R, -2.0, 2.0, 0.001, 21);
  const pss::ProxyReductionResult r = pss::reduceProxies(positionsOf(c), normalsOf(c), countTarget(80));
  ASSERT_EQ(r.proxies.size(), 80u);
  std::vector<double> ratio, along;
  for (const auto& e : r.proxies) {
    ratio.push_back(e.a1 / e.a2);
    along.push_back(std::abs(e.t1.z()));
  }
  std::printf("cylinder: median a1/a2 %.2f, median |t1.z| %.4f\n", median(ratio), median(along));
  // The normal term keeps regions narrow around the axis (normals turn there) and lets them
  // run along it (normals constant).
  EXPECT_GT(median(ratio), 2.5);
  EXPECT_GT(median(along), 0.98);
  // Reduced surface: error to the cylinder within the sagitta of the proxies across the axis,
  // a2^2 / (2R) (the blend of neighbouring proxies removes most of it).
  std::vector<double> a2;
  for (const auto& e : r.proxies) a2.push_back(e.a2 / 2.0);  // a2 / overlap: the region half-width
  const double sagitta = median(a2) * median(a2) / (2 * R);
  const auto surf = surfaceOf(r.proxies);
  const ProjectionError pe =
      projectionError(*surf, c, [&](const Eigen::Vector3d& x) { return pss::test::cylinderDistance(x, R); },
                      [](const Eigen::Vector3d& x) { return std::abs(x.z()) < 1.5; });
  std::printf("cylinder: surface mean %.3g max %.3g ok %.4f, sagitta of a region %.3g\n", pe.mean, pe.max,
              pe.ok_fraction, sagitta);
  EXPECT_GT(pe.ok_fraction, 0.99);
  EXPECT_LT(pe.mean, sagitta);
}

TEST(ProxyReduction, SphereProxiesAreNearlyIsotropic) {
  const Cloud c = pss::test::sphere(20000, 1.0, 0.001, 31);
  const pss::ProxyReductionResult r = pss::reduceProxies(positionsOf(c), normalsOf(c), countTarget(100));
  ASSERT_EQ(r.proxies.size(), 100u);
  std::vector<double> ratio;
  for (const auto& e : r.proxies) ratio.push_back(e.a1 / e.a2);
  std::printf("sphere: median a1/a2 %.3f, max %.3f\n", median(ratio), *std::max_element(ratio.begin(), ratio.end()));
  // The normal turns alike in every direction: regions are round up to the randomness of
  // the sampling and of the tiling (a Voronoi-like cell of a hexagonal tiling has ratio ~1).
  EXPECT_LT(median(ratio), 1.5);
}

// Every proxy covers its own points, and reaches into every region it borders: for each graph
// edge between two regions, the neighbour's point is inside the proxy (R_j+ is covered), so
// the supports of adjacent regions overlap.
TEST(ProxyReduction, ProxiesCoverTheirPointsAndOverlapTheirNeighbours) {
  const Cloud c = pss::test::torus(20000, 1.0, 0.35, 0.002, 33);
  pss::ProxyReductionOptions o = countTarget(80);
  const pss::ReductionPoints pts = pss::prepareReductionPoints(positionsOf(c), normalsOf(c), o);
  const pss::ProxyReductionResult r = pss::reduceProxies(pts, o);
  ASSERT_EQ(r.proxies.size(), 80u);
  std::vector<Eigen::Matrix3d> M;
  for (const auto& e : r.proxies) M.push_back(e.inverseTransform());
  auto inside = [&](int j, int i) { return (M[j] * (pts.positions[i] - r.proxies[j].center)).norm() < 1.0; };
  // r.labels are in caller order; pts.order maps working to caller indices (empty: the same).
  auto label = [&](int w) { return r.labels[pts.order.empty() ? w : pts.order[w]]; };
  std::size_t outside_own = 0, edges = 0, uncovered = 0;
  std::set<std::pair<int, int>> adjacent;
  for (std::size_t i = 0; i < pts.size(); ++i) {
    const int j = label(int(i));
    outside_own += !inside(j, int(i));
    for (const int* a = pts.graph.begin(i); a != pts.graph.end(i); ++a) {
      const int k = label(*a);
      if (k == j) continue;
      ++edges;
      uncovered += !inside(j, *a);
      adjacent.insert({std::min(j, k), std::max(j, k)});
    }
  }
  std::printf("torus, 80 proxies: %zu adjacent region pairs, %zu cross edges, %zu neighbours outside\n",
              adjacent.size(), edges, uncovered);
  EXPECT_EQ(outside_own, 0u);
  EXPECT_GT(adjacent.size(), 80u);  // a tiling: each region has several neighbours
  EXPECT_EQ(uncovered, 0u);
}

TEST(ProxyReduction, EnergyNeverIncreasesAndFallsWithTheCount) {
  const Cloud c = pss::test::torus(20000, 1.0, 0.35, 0.001, 41);
  pss::ProxyReductionOptions o = countTarget(200);
  o.initial_proxies = 10;
  const pss::ProxyReductionResult r = pss::reduceProxies(positionsOf(c), normalsOf(c), o);
  ASSERT_EQ(r.energy.size(), r.proxy_counts.size());
  ASSERT_EQ(int(r.energy.size()), r.iterations);
  ASSERT_GE(r.iterations, 8);
  std::printf("torus: %d iterations in %d rounds, energy %.4g -> %.4g, last round %s\n", r.iterations, r.rounds,
              r.energy.front(), r.energy.back(), pss::toString(r.last_lloyd));
  for (std::size_t i = 1; i < r.energy.size(); ++i) {
    EXPECT_GE(r.proxy_counts[i], r.proxy_counts[i - 1]);
    // Within one count the Lloyd steps never raise it; an insertion never does either.
    EXPECT_LE(r.energy[i], r.energy[i - 1]) << "iteration " << i << " with " << r.proxy_counts[i] << " proxies";
  }
  EXPECT_NEAR(r.l21_error, r.energy.back(), 1e-9 * r.energy.back());
}

TEST(ProxyReduction, SurfaceErrorFallsAsTheCountGrows) {
  const double R = 1.0, rr = 0.35;
  const Cloud c = pss::test::torus(30000, R, rr, 0.0005, 51);
  double previous_mean = 1e9, previous_l2 = 1e9;
  for (int k : {40, 160, 640}) {
    const pss::ProxyReductionResult r = pss::reduceProxies(positionsOf(c), normalsOf(c), countTarget(k));
    const auto surf = surfaceOf(r.proxies);
    const ProjectionError pe =
        projectionError(*surf, c, [&](const Eigen::Vector3d& x) { return pss::test::torusDistance(x, R, rr); });
    std::printf("torus %d proxies: surface mean %.3g max %.3g ok %.4f, L2 %.3g, max region %.3g\n", k, pe.mean, pe.max,
                pe.ok_fraction, r.l2_error, r.max_region_error);
    // Every dense point is inside min_coverage = 4 proxies, so f is defined there; projections
    // that fail leave the domain on the way, where the blended surface of large proxies on the
    // thin tube (r = 0.35) lies deeper than the proxies' normal half-axes. Known weakness.
    EXPECT_GT(pe.ok_fraction, 0.5);
    for (const auto& q : c) ASSERT_TRUE(surf->evaluate(Eigen::Vector3d(q.x, q.y, q.z)).defined());
    // Four times the proxies: region radii halve, the sagitta a^2 k / 2 falls by about 4.
    EXPECT_LT(pe.mean, 0.6 * previous_mean);
    EXPECT_LT(r.l2_error, 0.6 * previous_l2);
    previous_mean = pe.mean;
    previous_l2 = r.l2_error;
  }
}

// An uneven scan: one dense plane and 40 stray clusters of 8 points each, far apart (with
// k = 6 each is its own component of the graph). One proxy per component, and
// the rest must still share out the plane: before the batch was shared out by error, the plane
// kept one proxy per insertion round's split, and 8 rounds left it a few huge regions.
TEST(ProxyReduction, StrayComponentsDoNotStarveTheDenseSurface) {
  Cloud c = noisyPlane(20000, 1.0, 0.001, 71);
  pss::test::Rng rng(72);
  for (int s = 0; s < 40; ++s) {
    const Eigen::Vector3d base(rng.uniform(-3, 3), rng.uniform(-3, 3), rng.uniform(1, 3));
    for (int q = 0; q < 8; ++q) {
      pcl::PointNormal p;
      p.x = float(base.x() + 0.02 * (q % 4));
      p.y = float(base.y() + 0.02 * (q / 4));
      p.z = float(base.z());
      p.normal_x = p.normal_y = 0.0f;
      p.normal_z = 1.0f;
      c.push_back(p);
    }
  }
  pss::ProxyReductionOptions o = countTarget(240);
  o.k = 6;
  const pss::ProxyReductionResult r = pss::reduceProxies(positionsOf(c), normalsOf(c), o);
  ASSERT_EQ(r.proxies.size(), 240u);
  EXPECT_GE(r.components, 41u);
  std::vector<int> plane_count(240, 0);
  for (std::size_t i = 0; i < 20000; ++i) ++plane_count[r.labels[i]];
  int on_plane = 0, largest = 0;
  for (int n : plane_count) on_plane += n > 0, largest = std::max(largest, n);
  std::printf("stray components: %zu components, %d of 240 proxies on the plane, largest plane region %d points\n",
              r.components, on_plane, largest);
  // 240 - 40 strays = 200 for the plane (a region of strays may also grow onto it).
  EXPECT_GE(on_plane, 190);
  // No plane region above max_region_size = 4 times the mean region size (about 100 points).
  EXPECT_LT(largest, 4 * 20000 / 200);
  const auto surf = surfaceOf(r.proxies);
  const ProjectionError pe = projectionError(*surf, noisyPlane(2000, 0.9, 0.0, 73),
                                             [](const Eigen::Vector3d& x) { return std::abs(x.z()); });
  EXPECT_GT(pe.ok_fraction, 0.99);
  EXPECT_LT(pe.mean, 0.001);
}

// An unevenly sampled surface (a scan: dense near the sensor, sparse far away). Ranked by
// area, the sparse half, whose kNN areas are 16 times larger, takes proxies by its area; ranked
// by points (the default), the proxies follow the points, and the dense half, where nearly all
// of them are, is approximated better: the mean error over all points is smaller.
TEST(ProxyReduction, PointRanksFollowTheDensePartOfAnUnevenScan) {
  auto height = [](double x, double y) { return 0.15 * std::sin(3.0 * x) * std::cos(3.0 * y); };
  Cloud c;
  pss::test::Rng rng(81);
  for (int i = 0; i < 17000; ++i) {
    const double x = i < 16000 ? rng.uniform(-1.0, 0.0) : rng.uniform(0.0, 1.0), y = rng.uniform(-1.0, 1.0);
    const Eigen::Vector3d n = Eigen::Vector3d(-0.45 * std::cos(3.0 * x) * std::cos(3.0 * y),
                                              0.45 * std::sin(3.0 * x) * std::sin(3.0 * y), 1.0)
                                  .normalized();
    pcl::PointNormal p;
    p.x = float(x);
    p.y = float(y);
    p.z = float(height(x, y) + 0.002 * rng.normal());
    p.normal_x = float(n.x());
    p.normal_y = float(n.y());
    p.normal_z = float(n.z());
    c.push_back(p);
  }
  auto truth = [&](const Eigen::Vector3d& x) { return std::abs(x.z() - height(x.x(), x.y())) / std::sqrt(1.0 + 0.2); };
  struct Outcome {
    int dense_proxies = 0;
    ProjectionError error;
  };
  auto run = [&](pss::RankWeight w) {
    pss::ProxyReductionOptions o = countTarget(120);
    o.rank_weight = w;
    const pss::ProxyReductionResult r = pss::reduceProxies(positionsOf(c), normalsOf(c), o);
    Outcome out;
    for (const pss::Ellipsoid& e : r.proxies) out.dense_proxies += e.center.x() < 0.0;
    out.error = projectionError(*surfaceOf(r.proxies), c, truth);
    return out;
  };
  const Outcome points = run(pss::RankWeight::Points), area = run(pss::RankWeight::Area);
  std::printf("uneven scan, 120 proxies: by points %d in the dense half, mean error %.3g (%.3f ok); by area %d, %.3g (%.3f ok)\n",
              points.dense_proxies, points.error.mean, points.error.ok_fraction, area.dense_proxies, area.error.mean,
              area.error.ok_fraction);
  EXPECT_GT(points.dense_proxies, area.dense_proxies + 10);
  EXPECT_LT(points.error.mean, 0.8 * area.error.mean);
  EXPECT_GT(points.error.ok_fraction, 0.99);
}

TEST(ProxyReduction, EveryComponentGetsProxies) {
  Cloud a = pss::test::sphere(3000, 1.0, 0.001, 61);
  const Cloud b = pss::test::sphere(300, 0.3, 0.001, 62, Eigen::Vector3d(5, 0, 0));
  a += b;
  pss::ProxyReductionOptions o = countTarget(12);
  o.initial_proxies = 1;
  const pss::ProxyReductionResult r = pss::reduceProxies(positionsOf(a), normalsOf(a), o);
  EXPECT_EQ(r.components, 2u);
  ASSERT_EQ(r.proxies.size(), 12u);
  std::vector<int> big(12, 0), small(12, 0);
  for (std::size_t i = 0; i < a.size(); ++i) (i < 3000 ? big : small)[r.labels[i]] = 1;
  int in_small = 0;
  for (int j = 0; j < 12; ++j) {
    EXPECT_FALSE(big[j] && small[j]) << "proxy " << j << " spans both components";
    in_small += small[j];
  }
  EXPECT_GE(in_small, 1);
  EXPECT_LT(in_small, 12);
  // Random seeding keeps the guarantee.
  o.seeding = pss::ProxySeeding::Random;
  const pss::ProxyReductionResult q = pss::reduceProxies(positionsOf(a), normalsOf(a), o);
  std::vector<int> seen(12, 0);
  for (std::size_t i = 3000; i < a.size(); ++i) seen[q.labels[i]] = 1;
  EXPECT_GE(std::count(seen.begin(), seen.end(), 1), 1);
}

TEST(ProxyReduction, TeleportationKeepsTheCountAndDoesNotHurt) {
  const Cloud c = pss::test::torus(15000, 1.0, 0.35, 0.001, 71);
  pss::ProxyReductionOptions o = countTarget(120);
  const pss::ProxyReductionResult plain = pss::reduceProxies(positionsOf(c), normalsOf(c), o);
  o.teleport = 4;
  const pss::ProxyReductionResult tele = pss::reduceProxies(positionsOf(c), normalsOf(c), o);
  EXPECT_EQ(tele.proxies.size(), 120u);
  std::printf("teleport: L21 %.4g -> %.4g\n", plain.l21_error, tele.l21_error);
  EXPECT_LT(tele.l21_error, 1.2 * plain.l21_error);
}

// ---------------------------------------------------------------------------------------------
// Real data, bad input, determinism

TEST(ProxyReductionAdapter, RealScanWithoutNormalsHasNoNaN) {
  pcl::PointCloud<pcl::PointXYZ>::Ptr scan(new pcl::PointCloud<pcl::PointXYZ>);
  ASSERT_EQ(pcl::io::loadPCDFile(std::string(PSS_DATA_DIR) + "/milk.pcd", *scan), 0);
  pss::ProxyReduction<pcl::PointXYZ> red;
  red.setInputCloud(scan);
  pss::ProxyReductionOptions o;
  o.target_count = int(scan->size() / 50);
  red.setOptions(o);
  Proxies out;
  red.process(out);
  ASSERT_EQ(out.size(), std::size_t(o.target_count));
  EXPECT_TRUE(red.getResult().estimated_normals);
  EXPECT_TRUE(out.is_dense);
  for (const auto& p : out) {
    const pss::Ellipsoid e = pss::toEllipsoid(p);
    ASSERT_TRUE(e.isValid()) << p.x << " " << p.a1 << " " << p.a2 << " " << p.a3;
    EXPECT_GE(p.a1, p.a2);
  }
  ASSERT_EQ(red.getLabels().size(), scan->size());
  for (int l : red.getLabels()) {
    EXPECT_GE(l, 0);
    EXPECT_LT(l, int(out.size()));
  }
  EXPECT_TRUE(std::isfinite(red.getResult().l21_error) && std::isfinite(red.getResult().l2_error));
  // The surface of the proxies takes every scan point (interior ones at least) somewhere finite.
  pss::SampleExtraction ex;
  const pss::PointSetSurface surf(pss::samplesFromCloud(out, nullptr, ex, true));
  std::size_t ok = 0;
  for (const auto& q : *scan) {
    const auto r = surf.project(Eigen::Vector3d(q.x, q.y, q.z));
    if (r.ok()) {
      ++ok;
      ASSERT_TRUE(r.point.allFinite());
    }
  }
  std::printf("milk: %zu points -> %zu proxies, %zu projected\n", scan->size(), out.size(), ok);
  EXPECT_GT(ok, scan->size() * 9 / 10);
}

// The message of the pss::InvalidInputError that f throws ("" when it throws none).
std::string invalidMessage(const std::function<void()>& f) {
  try {
    f();
  } catch (const pss::InvalidInputError& e) {
    return e.what();
  }
  return "";
}

void expectInvalid(const std::function<void()>& f, const std::string& needle) {
  const std::string m = invalidMessage(f);
  EXPECT_NE(m.find(needle), std::string::npos) << "expected an error naming '" << needle << "', got '" << m << "'";
}

TEST(ProxyReduction, BadInputThrows) {
  const Cloud c = pss::test::sphere(500, 1.0, 0.0, 3);
  const auto P = positionsOf(c), N = normalsOf(c);
  expectInvalid([&] { pss::reduceProxies(std::vector<Eigen::Vector3d>(P.begin(), P.begin() + 8), N, countTarget(2)); },
                "needs more than k points, got 8");
  expectInvalid([&] { pss::reduceProxies(P, N, countTarget(0)); }, "target_count = 0 and target_error = 0");
  expectInvalid([&] { pss::reduceProxies(P, N, countTarget(501)); }, "target_count = 501");
  expectInvalid([&] { pss::reduceProxies(P, N, countTarget(-1)); }, "target_count = -1");
  pss::ProxyReductionOptions o;
  o.target_error = -0.1;
  expectInvalid([&] { pss::reduceProxies(P, N, o); }, "target_error = -0.1");
  o = countTarget(5);
  o.overlap = 0.5;
  expectInvalid([&] { pss::reduceProxies(P, N, o); }, "overlap = 0.5");
  o = countTarget(5);
  o.k = 2;
  expectInvalid([&] { pss::reduceProxies(P, N, o); }, "k = 2");
  expectInvalid([&] { pss::reduceProxies(P, std::vector<Eigen::Vector3d>(N.begin(), N.begin() + 10), countTarget(5)); },
                "10 normals for 500 points");
  auto bad = P;
  bad[17].x() = std::nan("");
  expectInvalid([&] { pss::reduceProxies(bad, N, countTarget(5)); }, "point 17");
  auto zero = N;
  zero[4].setZero();
  expectInvalid([&] { pss::reduceProxies(P, zero, countTarget(5)); }, "normal 4");
  // The adapter: too few finite points.
  pcl::PointCloud<pcl::PointXYZ>::Ptr few(new pcl::PointCloud<pcl::PointXYZ>);
  for (int i = 0; i < 6; ++i) few->push_back(pcl::PointXYZ(float(i), float(i % 2), 0.0f));
  pss::ProxyReduction<pcl::PointXYZ> red;
  red.setInputCloud(few);
  red.setOptions(countTarget(2));
  Proxies out;
  expectInvalid([&] { red.process(out); }, "6 finite points");
}

TEST(ProxyReductionAdapter, ThreadCountInvarianceBitwise) {
  const Cloud c = pss::test::torus(20000, 1.0, 0.35, 0.002, 81);
  Proxies out[2];
  std::vector<int> labels[2];
  for (int t = 0; t < 2; ++t) {
    pss::ProxyReduction<pcl::PointXYZ> red;
    red.setInputCloud(pss::test::positionsOnly(c).makeShared());  // PCA normals: their pass is threaded too
    red.setOptions(countTarget(150, t == 0 ? 1 : 2));
    red.process(out[t]);
    labels[t] = red.getLabels();
  }
  ASSERT_EQ(out[0].size(), out[1].size());
  EXPECT_EQ(labels[0], labels[1]);
  EXPECT_EQ(std::memcmp(out[0].data(), out[1].data(), out[0].size() * sizeof(pss::PointEllipsoid)), 0);
}

TEST(ProxyReductionAdapter, IndicesNonFinitePointsAndSearchMethod) {
  Cloud c = pss::test::sphere(4000, 1.0, 0.001, 91);
  c[10].x = std::numeric_limits<float>::quiet_NaN();
  pss::ProxyReduction<pcl::PointNormal> red;
  red.setInputCloud(c.makeShared());
  red.setOptions(countTarget(30));
  Proxies a;
  red.process(a);
  EXPECT_EQ(red.getSkippedCount(), 1u);
  EXPECT_EQ(red.getLabels()[10], -1);
  EXPECT_FALSE(red.getResult().estimated_normals);
  // The same graph through a pcl::search::KdTree: exact kNN both, so the same result.
  red.setSearchMethod(pcl::search::KdTree<pcl::PointNormal>::Ptr(new pcl::search::KdTree<pcl::PointNormal>));
  Proxies b;
  red.process(b);
  ASSERT_EQ(a.size(), b.size());
  EXPECT_EQ(std::memcmp(a.data(), b.data(), a.size() * sizeof(pss::PointEllipsoid)), 0);
  // Indices: only the upper half is reduced.
  pcl::IndicesPtr upper(new pcl::Indices);
  for (std::size_t i = 0; i < c.size(); ++i)
    if (c[i].z > 0.0f) upper->push_back(int(i));
  pss::ProxyReduction<pcl::PointNormal> half;
  half.setInputCloud(c.makeShared());
  half.setIndices(upper);
  half.setOptions(countTarget(15));
  Proxies h;
  half.process(h);
  ASSERT_EQ(h.size(), 15u);
  for (std::size_t i = 0; i < c.size(); ++i)
    if (i != 10) EXPECT_EQ(half.getLabels()[i] >= 0, c[i].z > 0.0f) << i;
  for (const auto& p : h) EXPECT_GT(p.z, 0.0f);
}

// ---------------------------------------------------------------------------------------------
// Fig. 8.3: the surface of the proxies has no spurious zero sets once the off-center limit
// (eq. 8.10) is applied.

TEST(ProxySurface, OffCenterLimitRemovesSpuriousZeroSets) {
  // An open, strongly curved patch: a quarter of a cylinder of radius 1 reduced to few,
  // long proxies. Past the open edges and the ends the tangent planes of the outer proxies
  // are alone (Fig. 8.2a): there f = n_i . (p_i - x) vanishes on the plane of one ellipsoid,
  // a zero set that the data does not have (Fig. 8.3).
  Cloud c;
  pss::test::Rng rng(101);
  for (int i = 0; i < 12000; ++i) {
    const double phi = rng.uniform(0.0, M_PI / 2), z = rng.uniform(-1.0, 1.0);
    pcl::PointNormal p;
    p.normal_x = float(std::cos(phi));
    p.normal_y = float(std::sin(phi));
    p.normal_z = 0.0f;
    p.x = p.normal_x;
    p.y = p.normal_y;
    p.z = float(z);
    c.push_back(p);
  }
  // Zero crossings of f along the edges of a grid over the bounding box grown by 0.5 (1 along
  // the axis). A crossing is spurious when it is off the cylinder by more than the proxies'
  // sagitta allows (0.05; measured blend error ~1e-3), or past the open edges phi = 0, pi/2 by
  // more than 0.1 (a third of a region's radius; the grid's step is 0.05 to 0.06), where a
  // lone tangent plane leaves the data. Past the ends z = +-1 a proxy's plane continues on the
  // cylinder; how far is reported and bounded below.
  struct Count {
    int crossings = 0, beyond = 0, off_surface = 0;
    double protrusion = 0.0, end_protrusion = 0.0;  // farthest crossing past the data
    int spurious() const { return beyond + off_surface; }
  };
  auto crossings = [&](const pss::PointSetSurface& s) {
    Count n;
    const int g = 40, gz = 66;
    const double x0 = -0.5, x1 = 1.5, z0 = -2.0, z1 = 2.0, margin = 0.1;
    auto at = [&](int i, int j, int k) {
      return Eigen::Vector3d(x0 + (x1 - x0) * i / g, x0 + (x1 - x0) * j / g, z0 + (z1 - z0) * k / gz);
    };
    std::vector<pss::SurfaceEvaluation> e((g + 1) * (g + 1) * (gz + 1));
    auto id = [&](int i, int j, int k) { return (k * (g + 1) + j) * (g + 1) + i; };
    for (int k = 0; k <= gz; ++k)
      for (int j = 0; j <= g; ++j)
        for (int i = 0; i <= g; ++i) e[id(i, j, k)] = s.evaluate(at(i, j, k));
    for (int k = 0; k <= gz; ++k)
      for (int j = 0; j <= g; ++j)
        for (int i = 0; i <= g; ++i)
          for (int d = 0; d < 3; ++d) {
            const int i2 = i + (d == 0), j2 = j + (d == 1), k2 = k + (d == 2);
            if (i2 > g || j2 > g || k2 > gz) continue;
            const auto &a = e[id(i, j, k)], &b = e[id(i2, j2, k2)];
            if (!a.ok() || !b.ok() || (a.value > 0) == (b.value > 0)) continue;
            ++n.crossings;
            const Eigen::Vector3d mid = 0.5 * (at(i, j, k) + at(i2, j2, k2));
            const double phi = std::atan2(mid.y(), mid.x());
            n.protrusion = std::max({n.protrusion, -phi, phi - M_PI / 2});
            n.end_protrusion = std::max(n.end_protrusion, std::abs(mid.z()) - 1.0);
            n.beyond += phi < -margin || phi > M_PI / 2 + margin;
            n.off_surface += pss::test::cylinderDistance(mid, 1.0) > 0.05;
          }
    return n;
  };
  pss::SurfaceOptions off;
  off.off_center_limit = false;
  pss::SurfaceOptions on;  // the default: eps = 0.15
  pss::SurfaceOptions strict = on;
  strict.off_center_epsilon = 0.5;  // the threshold of Fig. 8.8
  auto report = [](const char* what, const Count& n) {
    std::printf("%s: %d zero crossings, %d past the edges (at most %.3f), %d off the cylinder, at most %.3f past the ends\n",
                what, n.crossings, n.beyond, n.protrusion, n.off_surface, n.end_protrusion);
  };

  // An ill-shaped covering (Fig. 8.3): supports grown well past their regions, the settings of
  // earlier versions (overlap 1.5, every point in 4 supports, enlarged up to 2x).
  pss::ProxyReductionOptions loose = countTarget(12);
  loose.overlap = 1.5;
  loose.min_coverage = 4;
  const pss::ProxyReductionResult ill = pss::reduceProxies(positionsOf(c), normalsOf(c), loose);
  const Count ill_without = crossings(*surfaceOf(ill.proxies, off)), ill_with = crossings(*surfaceOf(ill.proxies, on)),
              ill_half = crossings(*surfaceOf(ill.proxies, strict));
  report("ill-shaped covering, no off-center limit", ill_without);
  report("ill-shaped covering, eps 0.15", ill_with);
  report("ill-shaped covering, eps 0.5", ill_half);
  EXPECT_GT(ill_without.spurious(), 20);  // the configuration has them: the test can fail
  // eq. 8.10 removes the eccentric parts (||c'|| >= 0.85), at 0.5 (Fig. 8.8) all of them.
  EXPECT_LT(ill_with.spurious(), ill_without.spurious() / 2);
  EXPECT_EQ(ill_half.spurious(), 0);
  EXPECT_GT(ill_half.crossings, ill_without.crossings / 3);  // the patch itself stays

  // The default reduction: supports that cover R_j+ with a margin of 1.2 ~ 1 / (1 - eps), so
  // that the off-center limit of the default surface ends each lone support about where its
  // data ends. No spurious zero set, and the patch is there.
  const pss::ProxyReductionResult r = pss::reduceProxies(positionsOf(c), normalsOf(c), countTarget(12));
  const Count standard = crossings(*surfaceOf(r.proxies)), plain = crossings(*surfaceOf(r.proxies, off));
  report("default proxies, no off-center limit", plain);
  report("default proxies, default surface", standard);
  EXPECT_EQ(standard.spurious(), 0);
  EXPECT_GT(standard.crossings, plain.crossings / 2);
  // Past the ends: an ellipse covering a strip of half-length L reaches sqrt(2) L (through its
  // corners), times the overlap, valid up to 1 - eps of it: (0.85 sqrt(2) 1.2 - 1) L = 0.44 L
  // with L <= 1, plus R_j+'s ring and a grid step.
  EXPECT_LT(standard.end_protrusion, 0.44 + 0.1);
}

}  // namespace


