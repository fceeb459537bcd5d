// Tests of pss/common/neighborhood.h against brute force.
#include <pss/common/exceptions.h>
#include <pss/common/neighborhood.h>
#include <pss/common/point_types.h>

#include "support/samplers.h"

#include <pcl/point_types.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <set>
#include <string>

namespace {

using pss::test::Rng;

pcl::PointCloud<pcl::PointXYZ> randomCloud(int n, std::uint64_t seed) {
  Rng rng(seed);
  pcl::PointCloud<pcl::PointXYZ> c;
  for (int i = 0; i < n; ++i)
    c.push_back(pcl::PointXYZ(float(rng.uniform(-1, 1)), float(rng.uniform(-1, 1)), float(rng.uniform(-1, 1))));
  return c;
}

double dist(const pcl::PointXYZ& a, const pcl::PointXYZ& b) {
  const double dx = double(a.x) - b.x, dy = double(a.y) - b.y, dz = double(a.z) - b.z;
  return std::sqrt(dx * dx + dy * dy + dz * dz);
}

// Brute-force sorted distances from point i to all others, with their indices.
std::vector<std::pair<double, int>> sortedDistances(const pcl::PointCloud<pcl::PointXYZ>& c, int i) {
  std::vector<std::pair<double, int>> d;
  for (int j = 0; j < int(c.size()); ++j)
    if (j != i) d.emplace_back(dist(c[i], c[j]), j);
  std::sort(d.begin(), d.end());
  return d;
}

// FLANN works in float: distances may differ from the double brute force by ~1e-7 relative;
// a neighbour whose distance is that close to the k-th is ambiguous and accepted either way.
constexpr double kFloatSlack = 1e-6;

TEST(Neighborhood, KNearestMatchesBruteForce) {
  const auto cloud = randomCloud(500, 1);
  for (int k : {1, 5, 16}) {
    const auto knn = pss::kNearestNeighbors(cloud, k);
    ASSERT_EQ(knn.size(), cloud.size());
    for (int i = 0; i < int(cloud.size()); ++i) {
      ASSERT_EQ(int(knn[i].size()), k) << "point " << i;
      const auto ref = sortedDistances(cloud, i);
      const double dk = ref[k - 1].first;
      std::set<int> seen;
      for (int j : knn[i]) {
        EXPECT_NE(j, i) << "self included";
        EXPECT_TRUE(seen.insert(j).second) << "duplicate neighbour";
        EXPECT_LE(dist(cloud[i], cloud[j]), dk * (1 + kFloatSlack)) << "not among the " << k << " nearest";
      }
    }
  }
}

TEST(Neighborhood, KthDistanceMatchesBruteForce) {
  const auto cloud = randomCloud(400, 2);
  const int k = 8;
  const auto d = pss::kthNeighborDistances(cloud, k);
  ASSERT_EQ(d.size(), cloud.size());
  for (int i = 0; i < int(cloud.size()); ++i)
    EXPECT_NEAR(d[i], sortedDistances(cloud, i)[k - 1].first, 1e-6 * d[i]) << "point " << i;
}

TEST(Neighborhood, ThreadCountDoesNotChangeResults) {
  const auto cloud = randomCloud(3000, 3);
  EXPECT_EQ(pss::kNearestNeighbors(cloud, 10, nullptr, 1), pss::kNearestNeighbors(cloud, 10, nullptr, 2));
  EXPECT_EQ(pss::radiusNeighbors(cloud, 0.1, nullptr, 1), pss::radiusNeighbors(cloud, 0.1, nullptr, 2));
  EXPECT_EQ(pss::kthNeighborDistances(cloud, 4, nullptr, 1), pss::kthNeighborDistances(cloud, 4, nullptr, 2));
}

// The symmetrisation tests moved to test_neighbor_graph.cpp (pss::symmetrizeNeighborGraph).

TEST(Neighborhood, RadiusMatchesBruteForce) {
  const auto cloud = randomCloud(600, 5);
  const double r = 0.2;
  const auto nb = pss::radiusNeighbors(cloud, r);
  ASSERT_EQ(nb.size(), cloud.size());
  for (int i = 0; i < int(cloud.size()); ++i) {
    EXPECT_TRUE(std::is_sorted(nb[i].begin(), nb[i].end()));
    std::set<int> got(nb[i].begin(), nb[i].end());
    EXPECT_EQ(got.count(i), 0u) << "self included";
    for (int j = 0; j < int(cloud.size()); ++j) {
      if (j == i) continue;
      const double d = dist(cloud[i], cloud[j]);
      if (d < r * (1 - kFloatSlack)) EXPECT_EQ(got.count(j), 1u) << i << " misses " << j << " at " << d;
      if (d > r * (1 + kFloatSlack)) EXPECT_EQ(got.count(j), 0u) << i << " has " << j << " at " << d;
    }
  }
}

TEST(Neighborhood, MedianSpacingOfGrid) {
  const double s = 0.05;
  const auto grid = pss::test::positionsOnly(pss::test::planeGrid(0, 1, 0, 1, s));
  // Every grid point's nearest neighbour is exactly one spacing away (float coordinates).
  EXPECT_NEAR(pss::medianSpacing(grid), s, 1e-6);
  EXPECT_NEAR(pss::medianSpacing(grid, 50), s, 1e-6);  // subsampled
}

TEST(Neighborhood, CustomPointTypes) {
  pcl::PointCloud<pss::PointRadius> c;
  for (int i = 0; i < 10; ++i) {
    pss::PointRadius p;
    p.x = float(i);
    p.y = float(i % 3);
    p.z = 0.0f;
    p.radius = 1.0f;
    c.push_back(p);
  }
  const auto knn = pss::kNearestNeighbors(c, 2);
  EXPECT_EQ(knn.size(), 10u);
  EXPECT_GT(pss::medianSpacing(c), 0.0);
}

void expectInvalid(const std::function<void()>& f, const std::string& needle) {
  try {
    f();
    FAIL() << "expected pss::InvalidInputError mentioning '" << needle << "'";
  } catch (const pss::InvalidInputError& e) {
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
  }
}

TEST(Neighborhood, BadInputThrows) {
  const auto cloud = randomCloud(20, 6);
  const pcl::PointCloud<pcl::PointXYZ> empty;
  expectInvalid([&] { pss::kNearestNeighbors(cloud, 0); }, "k = 0");
  expectInvalid([&] { pss::kNearestNeighbors(cloud, -3); }, "k = -3");
  expectInvalid([&] { pss::kNearestNeighbors(cloud, 20); }, "k = 20");  // k must be < n
  expectInvalid([&] { pss::kthNeighborDistances(cloud, 25); }, "k = 25");
  expectInvalid([&] { pss::kNearestNeighbors(empty, 3); }, "empty");
  expectInvalid([&] { pss::radiusNeighbors(cloud, 0.0); }, "radius");
  expectInvalid([&] { pss::radiusNeighbors(cloud, -1.0); }, "radius");
  expectInvalid([&] { pss::radiusNeighbors(cloud, std::nan("")); }, "radius");
  expectInvalid([&] { pss::radiusNeighbors(empty, 1.0); }, "empty");
  expectInvalid([&] { pss::medianSpacing(empty); }, "at least 2");
  // An InvalidInputError is a pcl::PCLException (architecture.md: catchable like PCL's).
  EXPECT_THROW(pss::kNearestNeighbors(cloud, 0), pcl::PCLException);
}

}  // namespace
