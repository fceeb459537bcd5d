// Tests of pss/surface/support_setup.h: the global radius, per-point radii from the k-th
// neighbour (eq. 8.5), the cloud's own supports, the median fallback, thread-count
// independence, a given pcl::search, and input validation.
#include <pss/common/exceptions.h>
#include <pss/common/neighborhood.h>
#include <pss/common/point_types.h>
#include <pss/surface/support_setup.h>

#include "support/samplers.h"

#include <pcl/search/kdtree.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

namespace {

using pss::SampleExtraction;
using pss::SupportMode;
using pss::SupportSetup;

pcl::PointCloud<pcl::PointXYZ> grid(int n, double spacing) {
  pcl::PointCloud<pcl::PointXYZ> c;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) c.push_back(pcl::PointXYZ(float(i * spacing), float(j * spacing), 0.1f * float(i % 2)));
  return c;
}

template <typename F>
void expectInvalid(F f, const std::string& part) {
  try {
    f();
    ADD_FAILURE() << "no exception, expected one with '" << part << "'";
  } catch (const pss::InvalidInputError& e) {
    EXPECT_NE(std::string(e.what()).find(part), std::string::npos) << e.what();
  }
}

TEST(SupportSetup, GlobalRadiusTakesPrecedenceOverK) {
  const auto cloud = grid(6, 0.1);
  SupportSetup setup;
  setup.radius = 0.25;
  setup.k = 8;
  SampleExtraction ex;
  const pss::SurfaceSamples s = pss::setupSupports(cloud, nullptr, setup, ex);
  EXPECT_EQ(s.mode, SupportMode::Global);
  EXPECT_EQ(s.radius, 0.25);
  EXPECT_TRUE(s.radii.empty());
  EXPECT_EQ(s.size(), cloud.size());
  EXPECT_EQ(ex.kept.size(), cloud.size());
}

TEST(SupportSetup, KRadiiAreScaledKthNeighbourDistances) {
  pcl::PointCloud<pcl::PointXYZ> cloud = grid(7, 0.1);
  cloud.push_back(pcl::PointXYZ(std::numeric_limits<float>::quiet_NaN(), 0, 0));  // skipped
  SupportSetup setup;
  setup.k = 6;
  setup.options.radius_scale = 2.0;
  SampleExtraction ex;
  const pss::SurfaceSamples s = pss::setupSupports(cloud, nullptr, setup, ex);
  ASSERT_EQ(s.mode, SupportMode::PerPoint);
  EXPECT_EQ(ex.skipped, 1u);
  pcl::PointCloud<pcl::PointXYZ> finite = grid(7, 0.1);
  const std::vector<double> d = pss::kthNeighborDistances(finite, 6);
  ASSERT_EQ(s.radii.size(), d.size());
  // The same k-th neighbours as PCL's search; distances in double here, in float there.
  for (std::size_t i = 0; i < d.size(); ++i) EXPECT_NEAR(s.radii[i], 2.0 * d[i], 1e-6 * d[i]);
  // The default scale is 1.5.
  EXPECT_EQ(SupportSetup().options.radius_scale, 1.5);
}

TEST(SupportSetup, IndicesSelectTheSamples) {
  const auto cloud = grid(6, 0.1);
  pcl::Indices indices;
  for (int i = 0; i < 36; i += 2) indices.push_back(i);
  SupportSetup setup;
  setup.k = 4;
  SampleExtraction ex;
  const pss::SurfaceSamples s = pss::setupSupports(cloud, &indices, setup, ex);
  EXPECT_EQ(s.size(), indices.size());
  EXPECT_EQ(ex.kept, std::vector<int>(indices.begin(), indices.end()));
}

TEST(SupportSetup, RelativeCoordinatesAgreeToFloatRounding) {
  auto cloud = grid(6, 0.1);
  for (auto& p : cloud) p.x += 3.0f;
  SupportSetup setup;
  setup.k = 5;
  SampleExtraction ex;
  const pss::SurfaceSamples a = pss::setupSupports(cloud, nullptr, setup, ex);
  setup.relative_coordinates = true;
  const pss::SurfaceSamples b = pss::setupSupports(cloud, nullptr, setup, ex);
  ASSERT_EQ(a.radii.size(), b.radii.size());
  for (std::size_t i = 0; i < a.radii.size(); ++i) EXPECT_NEAR(a.radii[i], b.radii[i], 1e-6);
}

TEST(SupportSetup, OwnSupportsOfPointRadiusAndPointEllipsoid) {
  pcl::PointCloud<pss::PointRadius> radii;
  for (int i = 0; i < 20; ++i) {
    pss::PointRadius p;
    p.x = float(i % 5);
    p.y = float(i / 5);
    p.z = 0;
    p.radius = i == 7 ? -1.0f : 0.5f + 0.01f * float(i);  // one invalid support: skipped
    radii.push_back(p);
  }
  SampleExtraction ex;
  pss::SurfaceSamples s = pss::setupSupports(radii, nullptr, SupportSetup(), ex);
  EXPECT_EQ(s.mode, SupportMode::PerPoint);
  EXPECT_EQ(s.size(), 19u);
  EXPECT_EQ(ex.skipped, 1u);
  EXPECT_FLOAT_EQ(float(s.radii[0]), 0.5f);
  EXPECT_TRUE(pss::usesOwnSupports<pss::PointRadius>(SupportSetup()));
  EXPECT_FALSE(pss::usesOwnSupports<pcl::PointXYZ>(SupportSetup()));

  // A k or a radius, or use_point_supports = false, replaces the own supports.
  SupportSetup k;
  k.k = 4;
  EXPECT_FALSE(pss::usesOwnSupports<pss::PointRadius>(k));
  s = pss::setupSupports(radii, nullptr, k, ex);
  EXPECT_EQ(s.mode, SupportMode::PerPoint);
  EXPECT_EQ(s.size(), 20u);  // the bad radius no longer matters
  SupportSetup none;
  none.options.use_point_supports = false;
  none.options.select_scale = false;
  expectInvalid([&] { pss::setupSupports(radii, nullptr, none, ex); }, "set a positive radius or k >= 3");
  // With the scale selection (the default), such a request gets radii chosen from the data.
  none.options.select_scale = true;
  s = pss::setupSupports(radii, nullptr, none, ex);
  EXPECT_EQ(s.mode, SupportMode::PerPoint);
  EXPECT_EQ(s.radii.size(), 20u);

  pcl::PointCloud<pss::PointEllipsoid> ell;
  for (int i = 0; i < 10; ++i) {
    pss::PointEllipsoid p;
    p.x = float(i);
    p.y = p.z = 0;
    p.normal_x = p.normal_y = 0;
    p.normal_z = 1;
    p.t1_x = 1;
    p.t1_y = p.t1_z = 0;
    p.t2_y = 1;
    p.t2_x = p.t2_z = 0;
    p.a1 = 2;
    p.a2 = 1;
    p.a3 = 0.5;
    ell.push_back(p);
  }
  s = pss::setupSupports(ell, nullptr, SupportSetup(), ex);
  EXPECT_EQ(s.mode, SupportMode::Ellipsoid);
  EXPECT_EQ(s.inverse_transforms.size(), 10u);
}

TEST(SupportSetup, MedianReplacesZeroAndNonFiniteRadii) {
  const std::vector<double> d = {0.1, 0.0, 0.3, std::numeric_limits<double>::quiet_NaN(), 0.2,
                                 std::numeric_limits<double>::infinity(), 0.4};
  const std::vector<double> r = pss::perPointRadii(d, 4, 2.0);
  // Finite radii 0.2 0 0.6 0.4 0.8: median 0.4.
  const std::vector<double> expected = {0.2, 0.4, 0.6, 0.4, 0.4, 0.4, 0.8};
  ASSERT_EQ(r.size(), expected.size());
  for (std::size_t i = 0; i < r.size(); ++i) EXPECT_DOUBLE_EQ(r[i], expected[i]) << i;

  // Duplicated points in a cloud: their radius is the median.
  pcl::PointCloud<pcl::PointXYZ> cloud = grid(6, 0.1);
  for (int i = 0; i < 4; ++i) cloud.push_back(cloud[0]);
  SupportSetup setup;
  setup.k = 3;
  SampleExtraction ex;
  const pss::SurfaceSamples s = pss::setupSupports(cloud, nullptr, setup, ex);
  for (double h : s.radii) EXPECT_GT(h, 0.0);
  EXPECT_EQ(s.radii[0], s.radii[36]);

  expectInvalid([] { pss::perPointRadii({0.0, 0.0, 1.0}, 3, 1.5, "caller"); }, "caller: more than half");
  expectInvalid([] { pss::perPointRadii({1.0}, 3, 0.0); }, "radius_scale must be positive");
}

TEST(SupportSetup, RadiiDoNotDependOnTheThreadCount) {
  const auto c = pss::test::positionsOnly(pss::test::sphere(3000, 1.0, 0.01, 7));
  SupportSetup setup;
  setup.k = 12;
  SampleExtraction ex;
  setup.threads = 1;
  const pss::SurfaceSamples one = pss::setupSupports(c, nullptr, setup, ex);
  for (int t : {2, 3, 0}) {
    setup.threads = t;
    EXPECT_EQ(pss::setupSupports(c, nullptr, setup, ex).radii, one.radii) << t << " threads";
  }
}

TEST(SupportSetup, AGivenSearchGivesTheSameRadii) {
  const auto cloud = pss::test::sphere(500, 1.0, 0.0, 3);
  SupportSetup setup;
  setup.k = 10;
  SampleExtraction ex;
  const pss::SurfaceSamples a = pss::setupSupports(cloud, nullptr, setup, ex);
  pcl::search::Search<pcl::PointNormal>::Ptr search(new pcl::search::KdTree<pcl::PointNormal>);
  const pss::SurfaceSamples b = pss::setupSupports(cloud, nullptr, setup, search, ex);
  EXPECT_EQ(a.radii, b.radii);
  EXPECT_TRUE(b.hasNormals());
}

TEST(SupportSetup, Validation) {
  const auto cloud = grid(4, 0.1);
  SampleExtraction ex;
  SupportSetup setup;
  setup.caller = "Caller::run";
  setup.options.select_scale = false;
  expectInvalid([&] { pss::setupSupports(cloud, nullptr, setup, ex); },
                "Caller::run: search radius = 0.000000 and k = 0; set a positive radius or k >= 3");
  // An explicit request (setSearchRadius / setKSearch) that is not valid is an error even with
  // the scale selection on.
  setup.options.select_scale = true;
  setup.requested = true;
  expectInvalid([&] { pss::setupSupports(cloud, nullptr, setup, ex); }, "set a positive radius or k >= 3");
  setup.requested = false;
  setup.radius = -1.0;
  expectInvalid([&] { pss::setupSupports(cloud, nullptr, setup, ex); }, "search radius = -1");
  setup.radius = 0.0;
  // Scale selection needs 13 points.
  expectInvalid([&] { pss::setupSupports(grid(3, 0.1), nullptr, setup, ex); }, "scale selection needs at least 13 points, got 9");
  setup.k = 2;
  expectInvalid([&] { pss::setupSupports(cloud, nullptr, setup, ex); }, "k = 2 must be at least 3");
  setup.k = 16;
  expectInvalid([&] { pss::setupSupports(cloud, nullptr, setup, ex); }, "k = 16 needs more than k finite points, got 16");
  setup.k = 4;
  setup.options.radius_scale = -1;
  expectInvalid([&] { pss::setupSupports(cloud, nullptr, setup, ex); }, "radius_scale must be positive");

  pcl::PointCloud<pcl::PointXYZ> nan(3, 1, pcl::PointXYZ(std::numeric_limits<float>::quiet_NaN(), 0, 0));
  setup = SupportSetup();
  setup.radius = 1.0;
  expectInvalid([&] { pss::setupSupports(nan, nullptr, setup, ex); }, "no finite point (3 points)");
  setup.min_samples = 20;
  expectInvalid([&] { pss::setupSupports(cloud, nullptr, setup, ex); }, "the input has 16 finite points; a surface needs at least 20");
}

}  // namespace
