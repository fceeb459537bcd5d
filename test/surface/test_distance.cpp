// Tests of pss/surface/distance.h against analytic distances on a sphere and brute force:
// the exact point-triangle distance against dense sampling of the triangle, the searches
// against the minimum over every point or triangle, and the three references (cloud, mesh,
// point set surface) against |r - R| within the bound of each.
#include <pss/surface/distance.h>

#include "support/expect_invalid.h"
#include "support/samplers.h"

#include <pcl/conversions.h>
#include <pcl/point_types.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <vector>

namespace {

using pss::test::Rng;
namespace pd = pss::distance;

Eigen::Vector3d randomUnit(Rng& rng) { return Eigen::Vector3d(rng.normal(), rng.normal(), rng.normal()).normalized(); }

Eigen::Matrix3Xd positions(const pcl::PointCloud<pcl::PointNormal>& cloud) {
  Eigen::Matrix3Xd m(3, cloud.size());
  for (std::size_t i = 0; i < cloud.size(); ++i) m.col(i) = cloud[i].getVector3fMap().cast<double>();
  return m;
}

/** Points at the radii \a radii (cycled) in random directions. */
Eigen::Matrix3Xd pointsAtRadii(const std::vector<double>& radii, int n, Rng& rng) {
  Eigen::Matrix3Xd q(3, n);
  for (int i = 0; i < n; ++i) q.col(i) = radii[i % radii.size()] * randomUnit(rng);
  return q;
}

/** A closed latitude-longitude triangulation of the sphere of radius R (vertices on it). */
void uvSphere(double R, int rings, int segments, Eigen::Matrix3Xd& v, Eigen::Matrix3Xi& t) {
  std::vector<Eigen::Vector3d> vs{Eigen::Vector3d(0, 0, R)};
  for (int i = 1; i < rings; ++i) {
    const double th = M_PI * i / rings;
    for (int j = 0; j < segments; ++j) {
      const double ph = 2 * M_PI * j / segments;
      vs.emplace_back(R * std::sin(th) * std::cos(ph), R * std::sin(th) * std::sin(ph), R * std::cos(th));
    }
  }
  vs.emplace_back(0, 0, -R);
  const int south = static_cast<int>(vs.size()) - 1;
  auto at = [&](int i, int j) { return 1 + (i - 1) * segments + ((j % segments) + segments) % segments; };
  std::vector<Eigen::Vector3i> ts;
  for (int j = 0; j < segments; ++j) ts.emplace_back(0, at(1, j), at(1, j + 1));
  for (int i = 1; i + 1 < rings; ++i)
    for (int j = 0; j < segments; ++j) {
      ts.emplace_back(at(i, j), at(i + 1, j), at(i + 1, j + 1));
      ts.emplace_back(at(i, j), at(i + 1, j + 1), at(i, j + 1));
    }
  for (int j = 0; j < segments; ++j) ts.emplace_back(south, at(rings - 1, j + 1), at(rings - 1, j));
  v.resize(3, vs.size());
  for (std::size_t i = 0; i < vs.size(); ++i) v.col(i) = vs[i];
  t.resize(3, ts.size());
  for (std::size_t i = 0; i < ts.size(); ++i) t.col(i) = ts[i];
}

double circumradius(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  const double la = (b - c).norm(), lb = (c - a).norm(), lc = (a - b).norm();
  const double area2 = (b - a).cross(c - a).norm();  // twice the area
  return la * lb * lc / (2.0 * area2);
}

// ---------------------------------------------------------------------------------------------
// Point-triangle distance

TEST(Distance, PointTriangleAgainstDenseSampling) {
  Rng rng(1);
  const int N = 150;  // barycentric grid: any point of the triangle is within maxEdge / N of a node
  for (int trial = 0; trial < 200; ++trial) {
    const Eigen::Vector3d a(rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1));
    const Eigen::Vector3d b(rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1));
    const Eigen::Vector3d c(rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1));
    const Eigen::Vector3d p(rng.uniform(-2, 2), rng.uniform(-2, 2), rng.uniform(-2, 2));
    const pd::TriangleClosestPoint cp = pd::closestPointOnTriangle(p, a, b, c);
    double brute = std::numeric_limits<double>::infinity();
    for (int i = 0; i <= N; ++i)
      for (int j = 0; i + j <= N; ++j) {
        const Eigen::Vector3d x = a + (double(i) / N) * (b - a) + (double(j) / N) * (c - a);
        brute = std::min(brute, (p - x).norm());
      }
    const double d = std::sqrt(cp.squared_distance);
    const double max_edge = std::max({(b - a).norm(), (c - b).norm(), (a - c).norm()});
    EXPECT_LE(d, brute + 1e-12) << trial;
    EXPECT_LE(brute - d, max_edge / N) << trial;
    EXPECT_NEAR(d, pd::pointTriangleDistance(p, a, b, c), 0.0);
    EXPECT_NEAR((p - cp.point).norm(), d, 1e-12);
    // The closest point lies on the triangle: barycentric weights in [0, 1], in its plane.
    const Eigen::Vector3d n = (b - a).cross(c - a);
    EXPECT_NEAR(n.normalized().dot(cp.point - a), 0.0, 1e-12);
    const double wb = n.dot((cp.point - a).cross(c - a)) / n.squaredNorm();
    const double wc = n.dot((b - a).cross(cp.point - a)) / n.squaredNorm();
    EXPECT_GE(wb, -1e-9);
    EXPECT_GE(wc, -1e-9);
    EXPECT_LE(wb + wc, 1 + 1e-9);
  }
}

TEST(Distance, PointTriangleDegenerate) {
  const Eigen::Vector3d a(0, 0, 0), b(1, 0, 0), c(2, 0, 0), p(0.5, 1, 0);
  EXPECT_NEAR(pd::pointTriangleDistance(p, a, b, c), 1.0, 1e-15);              // collinear corners
  EXPECT_NEAR(pd::pointTriangleDistance(Eigen::Vector3d(3, 0, 0), a, b, c), 1.0, 1e-15);
  EXPECT_NEAR(pd::pointTriangleDistance(Eigen::Vector3d(0, 3, 4), a, a, a), 5.0, 1e-15);  // one point
  // In the plane, inside: distance along the normal.
  EXPECT_NEAR(pd::pointTriangleDistance(Eigen::Vector3d(0.2, 0.2, -0.7), a, b, Eigen::Vector3d(0, 1, 0)), 0.7, 1e-15);
}

// ---------------------------------------------------------------------------------------------
// Cloud to cloud

// Fibonacci sphere of n points, R = 1: its covering radius delta (chord from any point of the
// sphere to the nearest sample) is below 1.5 sqrt(4 pi / n) R: each sample holds an area
// 4 pi R^2 / n, a hexagonal cell of that area has circumradius 0.62 sqrt(4 pi / n) R, and the
// spiral's cells are near-hexagonal with some stretched near the poles (margin 2.4x).
// Nearest-sample distance of x at radius r, foot f, sample s at chord c = |f - s| <= delta:
//   d^2 = r^2 + R^2 - 2 r R cos(theta) = (r - R)^2 + (r / R) c^2,  so
//   |r - R| <= d <= sqrt((r - R)^2 + (r / R) delta^2).
TEST(Distance, CloudToCloudSphere) {
  const double R = 1.0;
  const std::size_t n = 20000;
  const Eigen::Matrix3Xd ref = positions(pss::test::fibonacciSphere(n, R));
  const double delta = 1.5 * std::sqrt(4 * M_PI / n) * R;
  Rng rng(3);
  const std::vector<double> radii{0.3, 0.9, 1.0, 1.02, 1.5, 4.0};
  const Eigen::Matrix3Xd q = pointsAtRadii(radii, 3000, rng);
  const std::vector<double> d = pd::cloudToCloud(ref, q);
  ASSERT_EQ(d.size(), 3000u);
  double worst = 0.0;
  for (int i = 0; i < q.cols(); ++i) {
    const double r = q.col(i).norm();
    ASSERT_TRUE(std::isfinite(d[i]));
    // Float coordinates of the samples: radii off R by up to 1e-7.
    EXPECT_GE(d[i], std::abs(r - R) - 1e-6) << i;
    EXPECT_LE(d[i], std::sqrt((r - R) * (r - R) + r / R * delta * delta) + 1e-6) << i;
    worst = std::max(worst, std::sqrt(std::max(0.0, d[i] * d[i] - (r - R) * (r - R)) * R / r));
  }
  std::printf("[ measured ] cloud to cloud: largest chord to the nearest sample %.3e (bound %.3e)\n", worst, delta);
  // The search is exact: equal to the minimum over all samples (the same arithmetic).
  for (int i = 0; i < q.cols(); i += 10) {
    double best = std::numeric_limits<double>::infinity();
    for (int k = 0; k < ref.cols(); ++k) best = std::min(best, (ref.col(k) - q.col(i)).squaredNorm());
    EXPECT_EQ(d[i], std::sqrt(best)) << i;
  }
}

TEST(Distance, CloudToCloudNonFiniteAndErrors) {
  Eigen::Matrix3Xd ref(3, 3);
  ref << 0, 1, NAN, 0, 0, 0, 0, 0, 0;
  Eigen::Matrix3Xd q(3, 2);
  q << 0.5, NAN, 2, 0, 0, 0;
  const std::vector<double> d = pd::cloudToCloud(ref, q);
  EXPECT_NEAR(d[0], std::sqrt(0.25 + 4.0), 1e-15);
  EXPECT_TRUE(std::isnan(d[1]));
  Eigen::Matrix3Xd bad(3, 1);
  bad << NAN, 0, 0;
  pss::test::expectInvalid([&] { pd::cloudToCloud(bad, q); }, "no finite point");
}

// A stray point far away does not spoil the search (a uniform grid over the bounding box would
// put every other point into one cell); still exact.
TEST(Distance, FarOutlierInTheReference) {
  const Eigen::Matrix3Xd sphere = positions(pss::test::fibonacciSphere(20000, 1.0));
  Eigen::Matrix3Xd ref(3, sphere.cols() + 1);
  ref << sphere, Eigen::Vector3d(1e6, 0, 0);
  Rng rng(8);
  Eigen::Matrix3Xd q = pointsAtRadii({0.9, 1.1}, 2000, rng);
  q.col(0) = Eigen::Vector3d(1e6 + 3, 4, 0);
  const auto t0 = std::chrono::steady_clock::now();
  const std::vector<double> d = pd::cloudToCloud(ref, q);
  std::printf("[ measured ] 20001 points with a stray one at 1e6, 2000 queries: %.1f ms\n",
              std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
  EXPECT_DOUBLE_EQ(d[0], 5.0);
  for (int i = 1; i < q.cols(); i += 20) {
    double best = std::numeric_limits<double>::infinity();
    for (int k = 0; k < ref.cols(); ++k) best = std::min(best, (ref.col(k) - q.col(i)).squaredNorm());
    EXPECT_EQ(d[i], std::sqrt(best)) << i;
  }
}

TEST(Distance, ThreadCountDoesNotMatter) {
  const Eigen::Matrix3Xd ref = positions(pss::test::fibonacciSphere(5000, 1.0));
  Rng rng(4);
  const Eigen::Matrix3Xd q = pointsAtRadii({0.8, 1.1, 2.0}, 2000, rng);
  pd::DistanceOptions one, two;
  one.threads = 1;
  two.threads = 2;
  std::atomic<std::size_t> done{0};
  two.progress = &done;
  EXPECT_EQ(pd::cloudToCloud(ref, q, one), pd::cloudToCloud(ref, q, two));
  EXPECT_EQ(done.load(), 2000u);
}

// ---------------------------------------------------------------------------------------------
// Cloud to mesh

// Every triangle has its corners on the sphere; within its plane it lies in the cap cut off
// at distance sqrt(R^2 - rho^2) from the centre (rho its circumradius), so every point of the
// mesh has a radius in [R - s, R], s = max (R - sqrt(R^2 - rho^2)) the largest sagitta. The ray
// through x meets the mesh at such a radius, hence |r - R| - s <= d <= |r - R| + s.
TEST(Distance, CloudToMeshSphere) {
  const double R = 1.0;
  Eigen::Matrix3Xd v;
  Eigen::Matrix3Xi t;
  uvSphere(R, 40, 80, v, t);
  double s = 0.0;
  for (int k = 0; k < t.cols(); ++k) {
    const double rho = circumradius(v.col(t(0, k)), v.col(t(1, k)), v.col(t(2, k)));
    s = std::max(s, R - std::sqrt(std::max(0.0, R * R - rho * rho)));
  }
  Rng rng(5);
  const Eigen::Matrix3Xd q = pointsAtRadii({0.2, 0.95, 1.0, 1.01, 1.3, 3.0}, 3000, rng);
  const std::vector<double> d = pd::cloudToMesh(v, t, q);
  double worst = 0.0;
  for (int i = 0; i < q.cols(); ++i) {
    const double r = q.col(i).norm();
    EXPECT_GE(d[i], std::abs(r - R) - s - 1e-12) << i;
    EXPECT_LE(d[i], std::abs(r - R) + s + 1e-12) << i;
    worst = std::max(worst, std::abs(d[i] - std::abs(r - R)));
  }
  std::printf("[ measured ] cloud to mesh (%ld triangles): largest | d - |r-R| | %.3e (sagitta bound %.3e)\n",
              static_cast<long>(t.cols()), worst, s);
  // The search equals the minimum over all triangles.
  for (int i = 0; i < q.cols(); i += 15) {
    double best = std::numeric_limits<double>::infinity();
    for (int k = 0; k < t.cols(); ++k)
      best = std::min(best, pd::closestPointOnTriangle(q.col(i), v.col(t(0, k)), v.col(t(1, k)), v.col(t(2, k)))
                                .squared_distance);
    EXPECT_EQ(d[i], std::sqrt(best)) << i;
  }
}

TEST(Distance, CloudToMeshRandomTrianglesAgainstBruteForce) {
  Rng rng(6);
  Eigen::Matrix3Xd v(3, 300);
  for (int i = 0; i < v.cols(); ++i) v.col(i) = Eigen::Vector3d(rng.uniform(0, 4), rng.uniform(0, 1), rng.uniform(0, 2));
  Eigen::Matrix3Xi t(3, 100);
  for (int k = 0; k < t.cols(); ++k) t.col(k) = Eigen::Vector3i(3 * k, 3 * k + 1, 3 * k + 2);
  Eigen::Matrix3Xd q(3, 500);
  for (int i = 0; i < q.cols(); ++i) q.col(i) = Eigen::Vector3d(rng.uniform(-3, 7), rng.uniform(-3, 4), rng.uniform(-3, 5));
  const std::vector<double> d = pd::cloudToMesh(v, t, q);
  for (int i = 0; i < q.cols(); ++i) {
    double best = std::numeric_limits<double>::infinity();
    for (int k = 0; k < t.cols(); ++k)
      best = std::min(best, pd::pointTriangleDistance(q.col(i), v.col(t(0, k)), v.col(t(1, k)), v.col(t(2, k))));
    EXPECT_EQ(d[i], best) << i;
  }
  Eigen::Matrix3Xi bad(3, 1);
  bad << 0, 1, 300;
  pss::test::expectInvalid([&] { pd::cloudToMesh(v, bad, q); }, "vertex index 300");
}

TEST(Distance, PolygonMeshAsFans) {
  pcl::PointCloud<pcl::PointXYZ> c;
  for (const auto& p : {Eigen::Vector3f(0, 0, 0), Eigen::Vector3f(1, 0, 0), Eigen::Vector3f(1, 1, 0), Eigen::Vector3f(0, 1, 0)})
    c.push_back(pcl::PointXYZ(p.x(), p.y(), p.z()));
  pcl::PolygonMesh mesh;
  pcl::toPCLPointCloud2(c, mesh.cloud);
  pcl::Vertices quad, edge;
  quad.vertices = {0, 1, 2, 3};
  edge.vertices = {0, 1};
  mesh.polygons = {quad, edge};
  Eigen::Matrix3Xd v;
  Eigen::Matrix3Xi t;
  pd::meshTriangles(mesh, v, t);
  ASSERT_EQ(t.cols(), 2);
  EXPECT_EQ(t.col(1), Eigen::Vector3i(0, 2, 3));
  Eigen::Matrix3Xd q(3, 2);
  q << 0.5, 2, 0.5, 0.5, 2, 0;
  const std::vector<double> d = pd::cloudToMesh(mesh, q);
  EXPECT_DOUBLE_EQ(d[0], 2.0);
  EXPECT_DOUBLE_EQ(d[1], 1.0);
  EXPECT_EQ(pd::positionsOf(c).col(2), Eigen::Vector3d(1, 1, 0));
  mesh.polygons[0].vertices[2] = 9;
  pss::test::expectInvalid([&] { pd::meshTriangles(mesh, v, t); }, "vertex index 9");
}

// ---------------------------------------------------------------------------------------------
// Cloud to surface

// The bias-corrected surface of a Fibonacci sphere (R = 1, h = 0.2) lies at R within the bias
// tolerance of test_projection.cpp (10 % of delta = H m2 / 2 = h^2 / 12, plus the sampling
// term): the orthogonal projection distance of x at radius r is |r - R| within that bound.
TEST(Distance, CloudToSurfaceSphere) {
  const double R = 1.0, h = 0.2;
  const std::size_t n = 10000;
  pss::SurfaceOptions so;
  so.bias_correction = true;
  const pss::PointSetSurface surface(pss::test::globalSamples(pss::test::fibonacciSphere(n, R), h), so);
  const double delta = h * h / (12 * R);
  const double spacing = std::sqrt(4 * M_PI * R * R / n);
  const double neff = 9.0 / 25.0 * M_PI * h * h / (spacing * spacing);
  const double tol = 0.1 * delta + std::sqrt(0.0198) * h * h / R / 2.0 / std::sqrt(neff);
  Rng rng(7);
  const Eigen::Matrix3Xd q = pointsAtRadii({0.95, 0.98, 1.0, 1.03, 1.06}, 500, rng);
  pss::ProjectionOptions po;
  po.method = pss::ProjectionOperator::Orthogonal;
  po.compute_curvature = false;
  std::vector<pss::PointStatus> status;
  const std::vector<double> d = pd::cloudToSurface(surface, q, po, pd::DistanceOptions(), &status);
  double worst = 0.0;
  for (int i = 0; i < q.cols(); ++i) {
    ASSERT_EQ(status[i], pss::PointStatus::Ok) << i;
    const double r = q.col(i).norm();
    EXPECT_NEAR(d[i], std::abs(r - R), tol) << i;
    worst = std::max(worst, std::abs(d[i] - std::abs(r - R)));
  }
  std::printf("[ measured ] cloud to surface: largest | d - |r-R| | %.3e (bias bound %.3e, delta %.3e)\n", worst, tol,
              delta);
  // Far outside the support: no distance.
  Eigen::Matrix3Xd far(3, 1);
  far << 5, 0, 0;
  EXPECT_TRUE(std::isnan(pd::cloudToSurface(surface, far, po)[0]));
  // Any thread count, the same distances.
  pd::DistanceOptions one, two;
  one.threads = 1;
  two.threads = 2;
  EXPECT_EQ(pd::cloudToSurface(surface, q, po, one), pd::cloudToSurface(surface, q, po, two));
}

// ---------------------------------------------------------------------------------------------
// Statistics

TEST(Distance, SummarizeAndHistogram) {
  std::vector<double> d;
  for (int i = 0; i <= 100; ++i) d.push_back(i);
  d.push_back(NAN);
  const pd::DistanceStatistics s = pd::summarize(d);
  EXPECT_EQ(s.count, 102u);
  EXPECT_EQ(s.invalid, 1u);
  EXPECT_EQ(s.valid(), 101u);
  EXPECT_DOUBLE_EQ(s.mean, 50.0);
  EXPECT_DOUBLE_EQ(s.rms, std::sqrt(100.0 * 101.0 * 201.0 / 6.0 / 101.0));
  EXPECT_EQ(s.max, 100.0);
  EXPECT_EQ(s.min, 0.0);
  EXPECT_DOUBLE_EQ(s.p50, 50.0);
  EXPECT_DOUBLE_EQ(s.p90, 90.0);
  EXPECT_DOUBLE_EQ(s.p99, 99.0);
  EXPECT_DOUBLE_EQ(pd::percentileOfSorted({0.0, 1.0}, 25), 0.25);
  const pd::DistanceStatistics none = pd::summarize({NAN, NAN});
  EXPECT_EQ(none.invalid, 2u);
  EXPECT_EQ(none.max, 0.0);

  const pd::Histogram h = pd::histogram(d, 0.0, 50.0, 5);
  ASSERT_EQ(h.counts.size(), 5u);
  EXPECT_EQ(h.counts[0], 10u);  // 0..9
  EXPECT_EQ(h.counts[4], 11u);  // 40..50
  EXPECT_EQ(h.above, 50u);
  EXPECT_EQ(h.below, 0u);
  pss::test::expectInvalid([&] { pd::histogram(d, 1.0, 1.0, 5); }, "empty");
  pss::test::expectInvalid([&] { pd::histogram(d, 0.0, 1.0, 0); }, "bins");
}

}  // namespace
