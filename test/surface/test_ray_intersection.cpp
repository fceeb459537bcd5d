// Tests of pss/surface/ray_intersection.h (math.md sections 2, 4 and 6; the hierarchy has its own
// test_bounding_volume_hierarchy.cpp): the hit distance on a sphere at the biased radius r*, hits
// and misses by impact parameter, rays from inside, the exact plane, the frontmost of two sheets, iteration counts,
// the open boundary of a square patch, the three operators, thread-count independence and the
// option checks.
#include <pss/common/exceptions.h>
#include <pss/common/weight_kernels.h>
#include <pss/surface/bounding_volume_hierarchy.h>
#include <pss/surface/point_set_surface.h>
#include <pss/surface/ray_intersection.h>
#include <pss/surface/pinhole_camera.h>
#include <pss/common/neighborhood.h>

#include <pcl/io/pcd_io.h>

#include "support/samplers.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <functional>
#include <string>
#include <vector>

namespace {

using pss::NormalMethod;
using pss::PointSetSurface;
using pss::PointStatus;
using pss::Ray;
using pss::RayHit;
using pss::RayIntersection;
using pss::RayIntersectionOptions;
using pss::RayOperator;
using pss::SupportMode;
using pss::SurfaceOptions;
using pss::SurfaceSamples;
using pss::test::Rng;

using pss::test::globalSamples;

PointSetSurface::ConstPtr build(const SurfaceSamples& s, const SurfaceOptions& o = SurfaceOptions()) {
  return std::make_shared<const PointSetSurface>(s, o);
}

Eigen::Vector3d randomUnit(Rng& rng) {
  return Eigen::Vector3d(rng.normal(), rng.normal(), rng.normal()).normalized();
}

// A unit vector orthogonal to u, random about it.
Eigen::Vector3d randomOrthogonal(Rng& rng, const Eigen::Vector3d& u) {
  Eigen::Vector3d v = randomUnit(rng);
  v -= u * u.dot(v);
  return v.normalized();
}

int median(std::vector<int> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0 : v[v.size() / 2];
}

// ---------------------------------------------------------------------------------------------
// Sphere R = 1, h = 0.2, 40 000 Fibonacci samples (spacing 0.0177 = h / 11): the zero set is the
// sphere of radius r* = R - h^2 / (12 R) (poly4 bias, math.md section 2). The hit distance of a
// ray from distance D aimed at the centre is D - r*; section 4 asks for 1e-3 R, which is 3 %
// of delta = h^2 / 12 = 3.3e-3 and above the sampling term of test_projection (~1e-4).
constexpr double kR = 1.0, kH = 0.2;
const double kRStar = kR - kH * kH / (12 * kR);

const PointSetSurface::ConstPtr& sphereSurface() {
  static const PointSetSurface::ConstPtr s = build(globalSamples(pss::test::fibonacciSphere(40000, kR), kH));
  return s;
}

struct SphereRun {
  double worst_t = 0;  ///< max |t - (D - r*)|
  int misses = 0;
  std::vector<int> iterations;
};

SphereRun aimAtCentre(const RayIntersection& rays, int count, std::uint64_t seed) {
  Rng rng(seed);
  SphereRun run;
  const double D = 3.0;
  for (int i = 0; i < count; ++i) {
    const Eigen::Vector3d u = randomUnit(rng);
    const RayHit hit = rays.intersect(Ray{D * u, -u});
    if (!hit.hit()) {
      ++run.misses;
      continue;
    }
    run.worst_t = std::max(run.worst_t, std::abs(hit.t - (D - kRStar)));
    run.iterations.push_back(hit.iterations);
    EXPECT_LT((hit.point - (D - hit.t) * u).norm(), 1e-12);
    // Exact and frame normals along u (uniform sphere: they agree by symmetry, section 5).
    EXPECT_GT(std::abs(hit.normal.dot(u)), 1.0 - 1e-5);  // unoriented without normals
    EXPECT_GT(std::abs(hit.frame_normal.dot(u)), 1.0 - 1e-5);
  }
  return run;
}

TEST(RayIntersection, SphereHitAtBiasedRadius) {
  for (bool estimate : {true, false}) {  // start at the sample-plane estimate, or at t_in (section 4)
    RayIntersectionOptions o;
    o.start_from_estimate = estimate;
    const RayIntersection rays(sphereSurface(), o);
    const SphereRun run = aimAtCentre(rays, 400, 1);
    std::printf("[ measured ] sphere plane iteration from %s: |t - (D - r*)| max %.2e (delta %.2e), median "
                "iterations %d\n",
                estimate ? "estimate" : "t_in", run.worst_t, kR - kRStar, median(run.iterations));
    EXPECT_EQ(run.misses, 0);
    EXPECT_LT(run.worst_t, 1e-3 * kR);
    EXPECT_LE(median(run.iterations), 5);  // section 4
  }
}

TEST(RayIntersection, SphereTracingAndMarching) {
  for (RayOperator op : {RayOperator::SphereTracing, RayOperator::Marching}) {
    RayIntersectionOptions o;
    o.method = op;
    const RayIntersection rays(sphereSurface(), o);
    const SphereRun run = aimAtCentre(rays, 200, 2);
    std::printf("[ measured ] sphere %s: |t - (D - r*)| max %.2e, median evaluations %d\n", pss::toString(op),
                run.worst_t, median(run.iterations));
    EXPECT_EQ(run.misses, 0) << pss::toString(op);
    EXPECT_LT(run.worst_t, 1e-3 * kR) << pss::toString(op);
  }
}

// Impact parameter b: the ray passes the centre at distance b. b < r* - h crosses the surface
// well inside the domain; b > r* + h passes outside every support (the supports reach h beyond
// the samples at most), so there is nothing to hit.
TEST(RayIntersection, SphereImpactParameter) {
  const RayIntersection rays(sphereSurface());
  Rng rng(3);
  int hits_inner = 0, misses_outer = 0;
  const int n = 300;
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d u = randomUnit(rng), v = randomOrthogonal(rng, u);
    const double b_in = rng.uniform(0.0, kRStar - kH), b_out = rng.uniform(kRStar + kH, kRStar + 2 * kH);
    const RayHit in = rays.intersect(Ray{3.0 * u + b_in * v, -u});
    if (in.hit()) {
      ++hits_inner;
      // Entry point on the sphere r*: t = 3 - sqrt(r*^2 - b^2).
      EXPECT_NEAR(in.t, 3.0 - std::sqrt(kRStar * kRStar - b_in * b_in), 1e-3 * kR) << "b = " << b_in;
    }
    const RayHit out = rays.intersect(Ray{3.0 * u + b_out * v, -u});
    if (!out.hit()) ++misses_outer;
    EXPECT_EQ(out.status, PointStatus::OutOfDomain) << "b = " << b_out;
  }
  EXPECT_EQ(hits_inner, n);
  EXPECT_EQ(misses_outer, n);
}

TEST(RayIntersection, SphereFromInside) {
  const RayIntersection rays(sphereSurface());
  Rng rng(4);
  double worst = 0;
  for (int i = 0; i < 200; ++i) {
    const Eigen::Vector3d o = 0.3 * rng.uniform() * randomUnit(rng), d = randomUnit(rng);
    const RayHit hit = rays.intersect(Ray{o, d});
    ASSERT_TRUE(hit.hit()) << pss::toString(hit.status);
    // |o + t d| = r*: t = -o.d + sqrt((o.d)^2 - |o|^2 + r*^2).
    const double od = o.dot(d);
    worst = std::max(worst, std::abs(hit.t - (-od + std::sqrt(od * od - o.squaredNorm() + kRStar * kRStar))));
  }
  EXPECT_LT(worst, 1e-3 * kR);
}

// Without normals (covariance frames, spheres of the support radius as volumes) and with
// ellipsoid supports that are balls of radius h (M = I / h): the same zero set.
TEST(RayIntersection, SphereWithoutNormalsAndWithEllipsoids) {
  const auto cloud = pss::test::fibonacciSphere(40000, kR);
  SurfaceSamples plain = globalSamples(cloud, kH, false);
  SurfaceSamples ell = globalSamples(cloud, kH, true);
  ell.mode = SupportMode::Ellipsoid;
  ell.inverse_transforms.assign(ell.size(), Eigen::Matrix3d::Identity() / kH);
  for (const SurfaceSamples* s : {&plain, &ell}) {
    const RayIntersection rays(build(*s));
    const SphereRun run = aimAtCentre(rays, 200, 5);
    std::printf("[ measured ] sphere %s: |t - (D - r*)| max %.2e, median iterations %d\n",
                s == &plain ? "without normals" : "ellipsoid supports", run.worst_t, median(run.iterations));
    EXPECT_EQ(run.misses, 0);
    EXPECT_LT(run.worst_t, 1e-3 * kR);
    EXPECT_LE(median(run.iterations), 5);
  }
}

// ---------------------------------------------------------------------------------------------
// Plane z = 0 (regular grid): f(x) = -z exactly in the interior (math.md section 2), so one plane
// step lands on the exact t and the second confirms it; rounding only.
TEST(RayIntersection, PlaneExact) {
  const auto grid = pss::test::planeGrid(-1, 1, -1, 1, 0.05);
  for (bool normals : {true, false}) {
    const RayIntersection rays(build(globalSamples(grid, 0.2, normals)));
    Rng rng(6);
    for (int i = 0; i < 200; ++i) {
      const Eigen::Vector3d target(rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5), 0.0);
      const Eigen::Vector3d d = Eigen::Vector3d(rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5), -1).normalized();
      const Eigen::Vector3d o = target - 2.0 * d;
      const RayHit hit = rays.intersect(Ray{o, d});
      ASSERT_TRUE(hit.hit()) << pss::toString(hit.status);
      EXPECT_NEAR(hit.t, 2.0, 1e-9);
      EXPECT_NEAR(hit.point.z(), 0.0, 1e-9);
      EXPECT_LE(hit.iterations, 3);
      EXPECT_GT(std::abs(hit.normal.z()), 1 - 1e-9);
    }
  }
}

// ---------------------------------------------------------------------------------------------
// Frontmost hit: two concentric spheres (radii 1 and 0.5, h = 0.2: gap 0.5 > 2 h) and two
// parallel planes (z = 0 and z = 0.5, h = 0.2). The nearer sheet must always win.
TEST(RayIntersection, FrontmostOfTwoSpheres) {
  auto outer = pss::test::fibonacciSphere(40000, 1.0);
  const auto inner = pss::test::fibonacciSphere(10000, 0.5);
  outer += inner;
  const RayIntersection rays(build(globalSamples(outer, kH)));
  const double r1 = 1.0 - kH * kH / 12.0, r2 = 0.5 - kH * kH / (12 * 0.5);
  Rng rng(7);
  for (int i = 0; i < 200; ++i) {
    const Eigen::Vector3d u = randomUnit(rng), v = randomOrthogonal(rng, u);
    const double b = rng.uniform(0.0, 0.3);  // passes through the inner sphere too
    const RayHit hit = rays.intersect(Ray{3.0 * u + b * v, -u});
    ASSERT_TRUE(hit.hit());
    EXPECT_NEAR(hit.t, 3.0 - std::sqrt(r1 * r1 - b * b), 1e-3);
    // From the centre: the inner sphere first.
    const RayHit in = rays.intersect(Ray{Eigen::Vector3d::Zero(), u});
    ASSERT_TRUE(in.hit());
    EXPECT_NEAR(in.t, r2, 1e-3);
  }
}

TEST(RayIntersection, FrontmostOfTwoPlanes) {
  auto low = pss::test::planeGrid(-1, 1, -1, 1, 0.05);
  auto high = low;
  for (auto& p : high) p.z = 0.5f;
  low += high;
  const RayIntersection rays(build(globalSamples(low, 0.2)));
  Rng rng(8);
  for (int i = 0; i < 200; ++i) {
    const Eigen::Vector3d d = Eigen::Vector3d(rng.uniform(-0.3, 0.3), rng.uniform(-0.3, 0.3), -1).normalized();
    const Eigen::Vector3d at(rng.uniform(-0.4, 0.4), rng.uniform(-0.4, 0.4), 0.5);
    const RayHit down = rays.intersect(Ray{at - 1.5 * d, d});
    ASSERT_TRUE(down.hit());
    EXPECT_NEAR(down.point.z(), 0.5, 1e-9);
    const RayHit up = rays.intersect(Ray{Eigen::Vector3d(at.x(), at.y(), -1.0), -d});
    ASSERT_TRUE(up.hit());
    EXPECT_NEAR(up.point.z(), 0.0, 1e-9);
    const RayHit between = rays.intersect(Ray{Eigen::Vector3d(at.x(), at.y(), 0.25), d});
    ASSERT_TRUE(between.hit());
    EXPECT_NEAR(between.point.z(), 0.0, 1e-9);
  }
}

// ---------------------------------------------------------------------------------------------
// Open boundary (math.md section 6): square patch [0, 1]^2, spacing s = h/3, threshold tau_0 of
// poly4 (eps = 1 - tau_0). Rays straight down, swept across the edge x = 1 in steps of 0.01 h;
// the last hit marks the boundary. The spec's "+-0.1 h of the last row" is the continuum value;
// a sampled half-plane ends s/2 beyond its last row (each row stands for a strip of width s, see
// test_point_set_surface OffCenterBoundaryAtLastRow), so for s = h/3 the boundary is expected at
// 1 + s/2 = 1 + 0.167 h, checked to +-0.1 h. What the rays must get right is that boundary
// itself: the last hit agrees with the first invalid point of a sweep of isValid() along z = 0
// to the sweep step. Nothing is hit beyond 1 + 0.5 h.
TEST(RayIntersection, BoundaryOfSquarePatch) {
  const double h = 0.15, s = h / 3;
  const auto grid = pss::test::planeGrid(0, 1, 0, 1, s);
  SurfaceOptions so;
  so.off_center_epsilon = 1.0 - pss::WeightKernel(pss::Kernel::Poly4).boundaryOffCenter();
  const auto surface = build(globalSamples(grid, h), so);
  const RayIntersection rays(surface);
  const double step = 0.01 * h;
  for (double y : {0.5, 0.5 + s / 2, 0.3}) {
    double last_hit = -1, last_valid = -1;
    for (int k = -100; k <= 200; ++k) {
      const double x = 1.0 + k * step;
      const RayHit hit = rays.intersect(Ray{Eigen::Vector3d(x, y, 1.0), -Eigen::Vector3d::UnitZ()});
      if (hit.hit()) {
        last_hit = x;
        EXPECT_LT(x, 1.0 + 0.5 * h);
        EXPECT_NEAR(hit.point.z(), 0.0, 1e-9);
      }
      if (surface->isValid(Eigen::Vector3d(x, y, 0.0))) last_valid = x;
    }
    std::printf("[ measured ] square patch, y = %.3f: boundary %+.3f h from the last row (isValid: %+.3f h, "
                "sampled-strip prediction %+.3f h)\n",
                y, (last_hit - 1.0) / h, (last_valid - 1.0) / h, s / (2 * h));
    EXPECT_NEAR(last_hit, 1.0 + s / 2, 0.1 * h);
    EXPECT_NEAR(last_hit, last_valid, step + 1e-12);
  }
}

// ---------------------------------------------------------------------------------------------
// Batch: the same hits as one by one, bit for bit, for 1 and 2 threads.
TEST(RayIntersection, BatchIndependentOfThreads) {
  std::vector<Ray> rays;
  Rng rng(9);
  for (int i = 0; i < 2000; ++i) {
    const Eigen::Vector3d u = randomUnit(rng), v = randomOrthogonal(rng, u);
    rays.push_back(Ray{3.0 * u + rng.uniform(0.0, 1.3) * v, -u});
  }
  std::vector<RayHit> results[2];
  for (int threads : {1, 2}) {
    RayIntersectionOptions o;
    o.threads = threads;
    RayIntersection(sphereSurface(), o).intersect(rays, results[threads - 1]);
  }
  const RayIntersection single(sphereSurface());
  int hits = 0;
  for (std::size_t i = 0; i < rays.size(); ++i) {
    const RayHit one = single.intersect(rays[i]);
    for (const auto& r : results) {
      ASSERT_EQ(r[i].status, one.status);
      EXPECT_EQ(std::memcmp(&r[i].t, &one.t, sizeof(double)), 0);
      EXPECT_EQ(std::memcmp(r[i].normal.data(), one.normal.data(), 3 * sizeof(double)), 0);
      EXPECT_EQ(r[i].iterations, one.iterations);
    }
    hits += one.hit();
  }
  EXPECT_GT(hits, 1000);
  EXPECT_LT(hits, 2000);
}

// The occupancy grid (default) and the hierarchy give the same hits, to the tolerance, with
// slabs and with plain supports, with and without skipped runs.
TEST(RayIntersection, GridAgreesWithHierarchy) {
  RayIntersectionOptions by_bvh, all_runs;
  by_bvh.use_grid = false;
  all_runs.skip_far_runs = false;
  const PointSetSurface::ConstPtr plain = build(globalSamples(pss::test::fibonacciSphere(40000, kR), kH, false));
  for (const PointSetSurface::ConstPtr& surface : {sphereSurface(), plain}) {
    for (const RayIntersectionOptions& o : {RayIntersectionOptions(), all_runs}) {
      const RayIntersection grid(surface, o), bvh(surface, by_bvh);
      Rng rng(10);
      for (int i = 0; i < 1000; ++i) {
        const Eigen::Vector3d u = randomUnit(rng), v = randomOrthogonal(rng, u);
        const Ray ray{3.0 * u + rng.uniform(0.0, 1.3) * v, -u};
        const RayHit a = grid.intersect(ray), b = bvh.intersect(ray);
        ASSERT_EQ(a.hit(), b.hit()) << "ray " << i;
        if (a.hit()) EXPECT_NEAR(a.t, b.t, 1e-6);  // the same (frontmost) root
      }
    }
  }
}

// A sparse real scan (bun0: 397 points, per-point radii from the 16th neighbour, so supports in
// its sparse parts are several grid cells wide): the grid must not lose the reference's hits
// (march, issue 17). Here f has several roots within one candidate segment; the plane iteration
// finds the one nearest its start, which is not always the reference's frontmost one (measured:
// another root on 497 of 4518 hits, 337 of them farther; issue 17, item 1, still open). With
// skip_far_runs (the default) runs in sparse regions are never skipped, and what the heuristic
// drops elsewhere stays below 1 % of the hits.
TEST(RayIntersection, GridKeepsTheHitsOfASparseRealScan) {
  pcl::PointCloud<pcl::PointXYZ> cloud;
  ASSERT_EQ(pcl::io::loadPCDFile(std::string(PSS_DATA_DIR) + "/bun0.pcd", cloud), 0);
  pss::SurfaceSamples s;
  for (const auto& p : cloud) s.positions.emplace_back(p.x, p.y, p.z);
  const std::vector<double> dk = pss::kthNeighborDistances(cloud, 16);
  s.mode = pss::SupportMode::PerPoint;
  for (double d : dk) s.radii.push_back(1.5 * d);
  const PointSetSurface::ConstPtr surface = build(s);
  Eigen::Vector3d lo = s.positions[0], hi = lo;
  for (const auto& p : s.positions) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
  const pss::PinholeCamera cam = pss::PinholeCamera::orbit(0.5 * (lo + hi), 0.5 * (hi - lo).norm(), 30, 20, 128, 128);
  const std::vector<Ray> rays = cam.rays();
  RayIntersectionOptions by_march, all_runs;
  by_march.method = RayOperator::Marching;
  all_runs.skip_far_runs = false;
  std::vector<RayHit> reference, full, fast;
  RayIntersection(surface, by_march).intersect(rays, reference);
  RayIntersection(surface, all_runs).intersect(rays, full);
  RayIntersection(surface).intersect(rays, fast);
  int n_ref = 0, n_fast = 0, agree = 0, differ = 0, nearer = 0;
  for (std::size_t i = 0; i < rays.size(); ++i) {
    n_ref += reference[i].hit();
    n_fast += fast[i].hit();
    agree += reference[i].hit() == full[i].hit();
    if (reference[i].hit() && full[i].hit() && std::abs(full[i].t - reference[i].t) > 1e-6) {
      ++differ;
      nearer += full[i].t < reference[i].t;
    }
  }
  std::printf("[ measured ] bun0 128 x 128: reference (march) %d hits, grid %d hits (skip_far_runs), all runs agree on %d of %zu; "
              "other root on %d (nearer %d)\n", n_ref, n_fast, agree, rays.size(), differ, nearer);
  ASSERT_GT(n_ref, 1000);
  EXPECT_GE(agree, 0.99 * rays.size());  // hit or miss: grazing rays may tip either way
  EXPECT_LE(differ, 0.15 * n_ref);       // another root than the reference's frontmost one
  EXPECT_GE(n_fast, 0.99 * n_ref);
}

// ---------------------------------------------------------------------------------------------
// The fast path (plane iteration over the grid, the defaults) against the reference (march:
// steps of 0.05 x the support, bracketed refinement, the same validity rules; issue 17) on every
// pixel of a small frame: the same hit or miss and the same root. Both refine until a step is
// below tolerance x h and converge about quadratically, so each lies well within tolerance x h
// of the root: the depths must agree to 2 x tolerance x h.
struct Agreement {
  int pixels = 0, hits = 0, hit_miss = 0, depth = 0;
  double worst = 0.0;  ///< largest |t - t_ref| / h over the common hits
};

Agreement agreeWithReference(const PointSetSurface::ConstPtr& surface, int size, double azimuth = 30.0,
                             double elevation = 20.0) {
  const PointSetSurface::SampleArrays sa = surface->samples();
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e300), hi = -lo;
  for (std::size_t i = 0; i < sa.size; ++i) {
    const Eigen::Vector3d p = Eigen::Vector3d(sa.px[i], sa.py[i], sa.pz[i]) + surface->origin();
    lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
  }
  const pss::PinholeCamera cam =
      pss::PinholeCamera::orbit(0.5 * (lo + hi), 0.5 * (hi - lo).norm(), azimuth, elevation, size, size);
  const std::vector<Ray> rays = cam.rays();
  RayIntersectionOptions ref_o;
  ref_o.method = RayOperator::Marching;
  const RayIntersection fast(surface), ref(surface, ref_o);
  std::vector<RayHit> a, b;
  fast.intersect(rays, a);
  ref.intersect(rays, b);
  const double h = surface->typicalRadius();
  const double tol = 2.0 * RayIntersectionOptions().tolerance * h;
  Agreement r;
  r.pixels = static_cast<int>(rays.size());
  for (std::size_t i = 0; i < rays.size(); ++i) {
    r.hits += b[i].hit();
    if (a[i].hit() != b[i].hit()) {
      ++r.hit_miss;
    } else if (a[i].hit()) {
      r.worst = std::max(r.worst, std::abs(a[i].t - b[i].t) / h);
      r.depth += std::abs(a[i].t - b[i].t) > tol;
    }
  }
  return r;
}

/** \a max_differing: the pixels allowed to differ (0: every pixel agrees). Where it is not 0
 *  the fast path still misses or passes roots that the reference finds (issue 17, item 1, open):
 *  the bound is the measured count, a guard against regressions. */
void expectAgreement(const char* name, const PointSetSurface::ConstPtr& surface, int size, int min_hits,
                     int max_differing = 0) {
  const Agreement r = agreeWithReference(surface, size);
  std::printf("[ measured ] %s %d x %d: %d reference hits, %d hit/miss and %d depth differences, worst |dt| %.2e h\n",
              name, size, size, r.hits, r.hit_miss, r.depth, r.worst);
  EXPECT_GE(r.hits, min_hits) << name;
  EXPECT_LE(r.hit_miss + r.depth, max_differing) << name;
  if (max_differing == 0) EXPECT_LE(r.worst, 2.0 * RayIntersectionOptions().tolerance) << name;
}

TEST(RayIntersection, FastPathAgreesWithReferenceOnSpheres) {
  expectAgreement("sphere (normals)", sphereSurface(), 64, 800);
  expectAgreement("sphere", build(globalSamples(pss::test::fibonacciSphere(40000, kR), kH, false)), 64, 800);
  auto outer = pss::test::fibonacciSphere(40000, 1.0);
  outer += pss::test::fibonacciSphere(10000, 0.5);
  expectAgreement("nested spheres", build(globalSamples(outer, kH, false)), 64, 800);
}

TEST(RayIntersection, FastPathAgreesWithReferenceOnTorusAndPlane) {
  // Torus: one ray grazing the inner rim gets a root 10 h behind the reference's, one misses.
  expectAgreement("torus", build(globalSamples(pss::test::torus(20000, 1.0, 0.3, 0.0, 3), 0.1, false)), 64, 500, 2);
  // Plane patch: rays through the strip beyond the last sample row at the open boundary, where
  // the ray passes no cell plane near enough for an estimate (skip_far_runs), or the reference
  // ends the boundary one march step earlier (4 before the weight limit of min_valid_weight, 2 with it).
  expectAgreement("plane patch", build(globalSamples(pss::test::planeGrid(-1, 1, -1, 1, 0.05), 0.2, false)), 64, 500, 2);
}

// The bounded surface's weight limit (SurfaceOptions::min_valid_weight, math.md section 6): in
// the outermost shell of the supports of a noisy sphere (no sample normals), the covariance of
// a few far samples gives an arbitrary normal, and f has isolated zeros that pass the
// off-center limit: a halo of hits around the silhouette, up to one support off the sphere,
// found by the reference march (pss_bench render: 473 of 262 144 pixels). With the limit no
// valid hit lies further off the sphere than the noise and the smoothing bias allow; without
// it (min_valid_weight 0) the halo is there, so this test can fail.
TEST(RayIntersection, NoHitsInTheOutermostShellOfCovarianceSupports) {
  const double h = 0.1, sigma = 0.006;  // 20 000 samples, spacing 0.025: the bench's sphere at half the density
  const SurfaceSamples samples = globalSamples(pss::test::sphere(20000, 1.0, sigma, 5), h, false);
  auto halo = [&](double min_valid_weight, int& hits) {
    SurfaceOptions so;
    so.min_valid_weight = min_valid_weight;
    const auto surface = build(samples, so);
    const pss::PinholeCamera cam = pss::PinholeCamera::orbit(Eigen::Vector3d::Zero(), 1.0, 30.0, 20.0, 160, 160);
    RayIntersectionOptions ref_o;
    ref_o.method = RayOperator::Marching;
    std::vector<RayHit> fast, ref;
    RayIntersection(surface).intersect(cam.rays(), fast);
    RayIntersection(surface, ref_o).intersect(cam.rays(), ref);
    int far = 0;
    hits = 0;
    for (const std::vector<RayHit>* v : {&fast, &ref})
      for (const RayHit& r : *v) {
        if (!r.hit()) continue;
        ++hits;
        far += std::abs(r.point.norm() - 1.0) > 0.25 * h;  // the bias is h^2 / (10 R) ~ 0.1 h, the noise 0.06 h
      }
    return far;
  };
  int hits_with = 0, hits_without = 0;
  const int with = halo(SurfaceOptions().min_valid_weight, hits_with), without = halo(0.0, hits_without);
  std::printf("[ measured ] noisy sphere 160 x 160, fast + reference: %d of %d hits more than h / 4 off the sphere "
              "with the weight limit, %d of %d without\n", with, hits_with, without, hits_without);
  EXPECT_GT(hits_with, 20000);
  EXPECT_EQ(with, 0);
  EXPECT_GT(without, 0);  // the halo this limit removes
}

// A thin double-sided sheet: two parallel squares 1.2 h apart, the hard case for frontmost
// roots (both sides lie within one candidate run of most rays).
TEST(RayIntersection, FastPathAgreesWithReferenceOnThinSheet) {
  const double h = 0.2;
  auto low = pss::test::planeGrid(-1, 1, -1, 1, 0.05);
  auto high = low;
  for (auto& p : high) p.z = static_cast<float>(1.2 * h);
  low += high;
  // Measured: 60 of the 4096 pixels differ (68 before the weight limit of min_valid_weight). The ones inspected lie near the boundary of the
  // near square, where its surface reaches beyond its last sample row into cells without a
  // plane: the run's estimate is then the far square's, and the iteration lands there.
  expectAgreement("thin sheet", build(globalSamples(low, h, false)), 64, 500, 60);
}

// The merged segments come in increasing t_in and do not overlap.
TEST(RayIntersection, SegmentsSortedAndMerged) {
  const RayIntersection rays(sphereSurface());
  const auto seg = rays.segments(Ray{Eigen::Vector3d(0.1, 0.05, 3.0), -Eigen::Vector3d::UnitZ()});
  ASSERT_EQ(seg.size(), 2u);  // thin shells around the two crossings
  for (std::size_t i = 0; i < seg.size(); ++i) {
    EXPECT_LE(seg[i].first, seg[i].second);
    if (i > 0) EXPECT_GT(seg[i].first, seg[i - 1].second);
  }
  EXPECT_LT(seg[0].first, 3.0 - kRStar);
  EXPECT_GT(seg[0].second, 3.0 - kRStar);
  // The slabs are thin: much less than the support radius around the crossing.
  EXPECT_LT(seg[0].second - seg[0].first, kH);
}

// ---------------------------------------------------------------------------------------------
// Misuse throws; a bad ray is data.
TEST(RayIntersection, OptionChecksAndBadRays) {
  EXPECT_THROW(RayIntersection(nullptr), pss::InvalidInputError);
  auto bad = [](std::function<void(RayIntersectionOptions&)> f, const char* name) {
    RayIntersectionOptions o;
    f(o);
    try {
      RayIntersection r(sphereSurface(), o);
      ADD_FAILURE() << name << " accepted";
    } catch (const pss::InvalidInputError& e) {
      EXPECT_NE(std::string(e.what()).find(name), std::string::npos) << e.what();
    }
  };
  bad([](RayIntersectionOptions& o) { o.tolerance = 0; }, "tolerance");
  bad([](RayIntersectionOptions& o) { o.max_iterations = 0; }, "max_iterations");
  bad([](RayIntersectionOptions& o) { o.kappa = 1.5; }, "kappa");
  bad([](RayIntersectionOptions& o) { o.march_step = 0.6; }, "march_step");
  bad([](RayIntersectionOptions& o) { o.entry_step = 0.0; }, "entry_step");
  bad([](RayIntersectionOptions& o) { o.safeguard_step = 0.6; }, "safeguard_step");
  bad([](RayIntersectionOptions& o) { o.min_cosine = 1.0; }, "min_cosine");
  bad([](RayIntersectionOptions& o) { o.t_max = -1; }, "t_max");
  bad([](RayIntersectionOptions& o) { o.threads = -1; }, "threads");
  bad([](RayIntersectionOptions& o) { o.grid_cell = 0.0; }, "grid_cell");
  {
    RayIntersectionOptions o;
    o.method = RayOperator::SphereTracing;
    const auto plain = build(globalSamples(pss::test::fibonacciSphere(2000, 1.0), 0.3, false));
    EXPECT_THROW(RayIntersection(plain, o), pss::InvalidInputError);
  }
  const RayIntersection rays(sphereSurface());
  EXPECT_EQ(rays.intersect(Ray{Eigen::Vector3d(NAN, 0, 0), Eigen::Vector3d::UnitX()}).status,
            PointStatus::InvalidInput);
  EXPECT_EQ(rays.intersect(Ray{Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()}).status, PointStatus::InvalidInput);
  const RayHit miss = rays.intersect(Ray{Eigen::Vector3d(0, 0, 3), Eigen::Vector3d::UnitZ()});
  EXPECT_EQ(miss.status, PointStatus::OutOfDomain);
  EXPECT_EQ(miss.segments, 0);
  EXPECT_TRUE(std::isnan(miss.t));
  EXPECT_EQ(pss::rayOperatorFromString("Sphere"), RayOperator::SphereTracing);
  EXPECT_THROW(pss::rayOperatorFromString("x"), pss::InvalidInputError);
}

}  // namespace
