// Tests of pss/surface/cloud_samples.h: which points samplesFromCloud keeps (finite ones, in
// cloud or index order), the normals it takes (all usable, normalised) or drops (one unusable),
// the per-point supports of pss::PointRadius and pss::PointEllipsoid (invalid ones skipped,
// ignored without use_point_supports) and hasOwnSupport.
#include <pss/common/ellipsoid.h>
#include <pss/common/point_types.h>
#include <pss/surface/cloud_samples.h>

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <vector>

namespace {

using pss::SampleExtraction;
using pss::SupportMode;
using pss::SurfaceSamples;

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
constexpr float kInf = std::numeric_limits<float>::infinity();

template <typename PointT>
void setXYZ(PointT& p, float x, float y, float z) {
  p.x = x;
  p.y = y;
  p.z = z;
}

template <typename PointT>
pcl::PointCloud<PointT> line(int n) {
  pcl::PointCloud<PointT> c;
  for (int i = 0; i < n; ++i) {
    PointT p;
    setXYZ(p, float(i), 0.5f * float(i), -1.0f);
    c.push_back(p);
  }
  return c;
}

TEST(CloudSamples, FinitePointsKeptInOrder) {
  pcl::PointCloud<pcl::PointXYZ> c = line<pcl::PointXYZ>(6);
  c[1].x = kNaN;
  c[4].z = kInf;
  SampleExtraction ex;
  ex.skipped = 99;  // reset by the call
  const SurfaceSamples s = pss::samplesFromCloud(c, nullptr, ex);
  EXPECT_EQ(ex.skipped, 2u);
  EXPECT_EQ(ex.kept, (std::vector<int>{0, 2, 3, 5}));
  EXPECT_FALSE(ex.normals_used);
  ASSERT_EQ(s.size(), 4u);
  for (std::size_t k = 0; k < s.size(); ++k) {
    const auto& p = c[ex.kept[k]];
    EXPECT_EQ(s.positions[k], Eigen::Vector3d(p.x, p.y, p.z));
  }
  EXPECT_FALSE(s.hasNormals());
  EXPECT_EQ(s.mode, SupportMode::Global);  // the support is left to the caller
  EXPECT_EQ(s.radius, 0.0);
  EXPECT_TRUE(s.radii.empty());
  EXPECT_TRUE(s.inverse_transforms.empty());
}

TEST(CloudSamples, IndicesSelectAndOrder) {
  pcl::PointCloud<pcl::PointXYZ> c = line<pcl::PointXYZ>(5);
  c[2].y = kNaN;
  const pcl::Indices idx = {4, 2, 0, -1, 7, 0};
  SampleExtraction ex;
  const SurfaceSamples s = pss::samplesFromCloud(c, &idx, ex);
  EXPECT_EQ(ex.kept, (std::vector<int>{4, 0, 0}));  // index order; repeats kept
  EXPECT_EQ(ex.skipped, 3u);                        // the NaN point and the two out-of-range indices
  ASSERT_EQ(s.size(), 3u);
  EXPECT_EQ(s.positions[0], Eigen::Vector3d(4, 2, -1));
  const pcl::Indices none;
  EXPECT_EQ(pss::samplesFromCloud(c, &none, ex).size(), 0u);
  EXPECT_TRUE(ex.kept.empty());
}

TEST(CloudSamples, NormalsUsedWhenEveryKeptNormalIsUsable) {
  pcl::PointCloud<pcl::PointNormal> c = line<pcl::PointNormal>(4);
  for (auto& p : c) {
    p.normal_x = 0;
    p.normal_y = 3;  // not unit: normalised
    p.normal_z = 4;
  }
  c[3].x = kNaN;
  c[3].normal_x = kNaN;  // on a skipped point: does not matter
  SampleExtraction ex;
  SurfaceSamples s = pss::samplesFromCloud(c, nullptr, ex);
  EXPECT_TRUE(ex.normals_used);
  ASSERT_EQ(s.normals.size(), s.positions.size());
  ASSERT_EQ(s.size(), 3u);
  for (const auto& n : s.normals) EXPECT_LT((n - Eigen::Vector3d(0, 0.6, 0.8)).norm(), 1e-7);
  // One zero normal among the kept points: no normals at all, every point still kept.
  c[1].normal_y = 0;
  c[1].normal_z = 0;
  s = pss::samplesFromCloud(c, nullptr, ex);
  EXPECT_FALSE(ex.normals_used);
  EXPECT_TRUE(s.normals.empty());
  EXPECT_EQ(s.size(), 3u);
  c[1].normal_z = kNaN;  // a non-finite normal likewise
  s = pss::samplesFromCloud(c, nullptr, ex);
  EXPECT_FALSE(ex.normals_used);
  EXPECT_EQ(s.size(), 3u);
  // Another normal-carrying type.
  pcl::PointCloud<pcl::PointXYZRGBNormal> rgb = line<pcl::PointXYZRGBNormal>(3);
  for (auto& p : rgb) {
    p.normal_x = 1;
    p.normal_y = 0;
    p.normal_z = 0;
  }
  s = pss::samplesFromCloud(rgb, nullptr, ex);
  EXPECT_TRUE(ex.normals_used);
  EXPECT_EQ(s.normals.size(), 3u);
}

TEST(CloudSamples, PointRadiusGivesPerPointSupports) {
  pcl::PointCloud<pss::PointRadius> c = line<pss::PointRadius>(5);
  for (std::size_t i = 0; i < c.size(); ++i) {
    c[i].normal_x = 0;
    c[i].normal_y = 0;
    c[i].normal_z = 1;
    c[i].radius = 0.1f * float(i + 1);
  }
  c[1].radius = 0;     // invalid support
  c[3].radius = kNaN;  // invalid support
  SampleExtraction ex;
  SurfaceSamples s = pss::samplesFromCloud(c, nullptr, ex);
  EXPECT_EQ(s.mode, SupportMode::PerPoint);
  EXPECT_EQ(ex.kept, (std::vector<int>{0, 2, 4}));
  EXPECT_EQ(ex.skipped, 2u);
  ASSERT_EQ(s.radii.size(), 3u);
  EXPECT_FLOAT_EQ(float(s.radii[0]), 0.1f);
  EXPECT_FLOAT_EQ(float(s.radii[1]), 0.3f);
  EXPECT_FLOAT_EQ(float(s.radii[2]), 0.5f);
  EXPECT_TRUE(ex.normals_used);
  // Without use_point_supports the radius field is ignored: every point kept, no radii.
  s = pss::samplesFromCloud(c, nullptr, ex, false);
  EXPECT_EQ(s.mode, SupportMode::Global);
  EXPECT_TRUE(s.radii.empty());
  EXPECT_EQ(s.size(), 5u);
  EXPECT_EQ(ex.skipped, 0u);
}

TEST(CloudSamples, PointEllipsoidGivesEllipsoidSupports) {
  pss::Ellipsoid e;
  e.a1 = 0.4;
  e.a2 = 0.2;
  e.a3 = 0.05;
  pcl::PointCloud<pss::PointEllipsoid> c;
  for (int i = 0; i < 4; ++i) {
    e.center = Eigen::Vector3d(i, 0, 0);
    c.push_back(pss::toPointEllipsoid(e));
  }
  c[2].a2 = -1.0f;  // invalid ellipsoid
  SampleExtraction ex;
  SurfaceSamples s = pss::samplesFromCloud(c, nullptr, ex);
  EXPECT_EQ(s.mode, SupportMode::Ellipsoid);
  EXPECT_EQ(ex.kept, (std::vector<int>{0, 1, 3}));
  ASSERT_EQ(s.inverse_transforms.size(), 3u);
  const Eigen::Matrix3d want = pss::toEllipsoid(c[0]).inverseTransform();
  EXPECT_LT((s.inverse_transforms[0] - want).norm(), 1e-12);
  EXPECT_NEAR(s.inverse_transforms[0].row(0).norm(), 1.0 / 0.4, 1e-5);  // rows: axes over half-lengths
  EXPECT_NEAR(s.inverse_transforms[0].row(2).norm(), 1.0 / 0.05, 1e-4);
  EXPECT_TRUE(ex.normals_used);
  s = pss::samplesFromCloud(c, nullptr, ex, false);
  EXPECT_EQ(s.mode, SupportMode::Global);
  EXPECT_TRUE(s.inverse_transforms.empty());
  EXPECT_EQ(s.size(), 4u);
}

TEST(CloudSamples, HasOwnSupport) {
  EXPECT_TRUE(pss::hasOwnSupport<pss::PointRadius>());
  EXPECT_TRUE(pss::hasOwnSupport<pss::PointEllipsoid>());
  EXPECT_FALSE(pss::hasOwnSupport<pcl::PointXYZ>());
  EXPECT_FALSE(pss::hasOwnSupport<pcl::PointNormal>());
  static_assert(pss::hasOwnSupport<pss::PointRadius>(), "constexpr");
}

}  // namespace
