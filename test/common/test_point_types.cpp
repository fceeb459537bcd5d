// Tests of pss/common/point_types.h and pss/common/ellipsoid.h: registration with PCL (PCD round
// trips through pcl::io), the ellipsoid transform, its inverse and its bounding box.
#define PCL_NO_PRECOMPILE  // custom point types need PCL's template bodies
#include <pss/common/point_types.h>
#include <pss/common/ellipsoid.h>

#include "support/samplers.h"

#include <pcl/io/pcd_io.h>
#include <pcl/PCLPointCloud2.h>

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <Eigen/LU>

#include <cstdio>
#include <string>
#include <utility>
#include <unistd.h>

namespace {

using pss::test::Rng;

std::string tempPath(const std::string& name) {
  return ::testing::TempDir() + "pss_" + std::to_string(::getpid()) + "_" + name;
}

Eigen::Matrix3d randomRotation(Rng& rng) {
  Eigen::Quaterniond q(rng.normal(), rng.normal(), rng.normal(), rng.normal());
  q.normalize();
  return q.toRotationMatrix();
}

pss::Ellipsoid randomEllipsoid(Rng& rng) {
  const Eigen::Matrix3d R = randomRotation(rng);
  pss::Ellipsoid e;
  e.center = Eigen::Vector3d(rng.uniform(-5, 5), rng.uniform(-5, 5), rng.uniform(-5, 5));
  e.t1 = R.col(0);
  e.t2 = R.col(1);
  e.normal = R.col(2);  // right-handed: t1 x t2 = n
  e.a1 = rng.uniform(0.5, 3.0);
  e.a2 = rng.uniform(0.2, e.a1);
  e.a3 = rng.uniform(0.01, 0.5);
  return e;
}

std::vector<std::string> fieldNames(const std::string& path) {
  pcl::PCLPointCloud2 blob;
  EXPECT_EQ(pcl::io::loadPCDFile(path, blob), 0);
  std::vector<std::string> names;
  for (const auto& f : blob.fields) names.push_back(f.name);
  return names;
}

template <typename PointT>
void saveAndLoad(const pcl::PointCloud<PointT>& cloud, const std::string& path, bool binary,
                 pcl::PointCloud<PointT>& loaded) {
  ASSERT_EQ(pcl::io::savePCDFile(path, cloud, binary), 0);
  ASSERT_EQ(pcl::io::loadPCDFile(path, loaded), 0);
}

TEST(PointTypes, PointRadiusRoundTripsThroughPCD) {
  Rng rng(1);
  pcl::PointCloud<pss::PointRadius> cloud;
  for (int i = 0; i < 100; ++i) {
    pss::PointRadius p;
    p.x = float(rng.uniform(-1, 1));
    p.y = float(rng.uniform(-1, 1));
    p.z = float(rng.uniform(-1, 1));
    const Eigen::Vector3d n = Eigen::Vector3d(rng.normal(), rng.normal(), rng.normal()).normalized();
    p.normal_x = float(n.x());
    p.normal_y = float(n.y());
    p.normal_z = float(n.z());
    p.radius = float(rng.uniform(0.01, 0.5));
    cloud.push_back(p);
  }
  for (bool binary : {false, true}) {
    const std::string path = tempPath(binary ? "radius_bin.pcd" : "radius_ascii.pcd");
    pcl::PointCloud<pss::PointRadius> loaded;
    saveAndLoad(cloud, path, binary, loaded);
    ASSERT_EQ(loaded.size(), cloud.size());
    // Binary PCD stores the float bits (exact); ASCII PCD writes 8 significant digits
    // (PCL's default precision), which reads back within 1 ulp of the float.
    for (std::size_t i = 0; i < cloud.size(); ++i) {
      const auto &a = cloud[i], &b = loaded[i];
      const std::pair<float, float> fields[] = {{a.x, b.x},
                                                {a.y, b.y},
                                                {a.z, b.z},
                                                {a.normal_x, b.normal_x},
                                                {a.normal_y, b.normal_y},
                                                {a.normal_z, b.normal_z},
                                                {a.radius, b.radius}};
      for (const auto& [u, v] : fields) {
        if (binary)
          EXPECT_EQ(u, v);
        else
          EXPECT_FLOAT_EQ(u, v);
      }
    }
    const std::vector<std::string> expected = {"x", "y", "z", "normal_x", "normal_y", "normal_z", "radius"};
    EXPECT_EQ(fieldNames(path), expected);
    std::remove(path.c_str());
  }
}

TEST(PointTypes, PointEllipsoidRoundTripsThroughPCD) {
  Rng rng(2);
  pcl::PointCloud<pss::PointEllipsoid> cloud;
  for (int i = 0; i < 100; ++i) cloud.push_back(pss::toPointEllipsoid(randomEllipsoid(rng)));
  for (bool binary : {false, true}) {
    const std::string path = tempPath(binary ? "ellipsoid_bin.pcd" : "ellipsoid_ascii.pcd");
    pcl::PointCloud<pss::PointEllipsoid> loaded;
    saveAndLoad(cloud, path, binary, loaded);
    ASSERT_EQ(loaded.size(), cloud.size());
    for (std::size_t i = 0; i < cloud.size(); ++i) {
      const auto &a = cloud[i], &b = loaded[i];
      const std::pair<float, float> fields[] = {{a.x, b.x},       {a.y, b.y},       {a.z, b.z},
                                                {a.normal_x, b.normal_x}, {a.normal_y, b.normal_y},
                                                {a.normal_z, b.normal_z}, {a.t1_x, b.t1_x}, {a.t1_y, b.t1_y},
                                                {a.t1_z, b.t1_z}, {a.t2_x, b.t2_x}, {a.t2_y, b.t2_y},
                                                {a.t2_z, b.t2_z}, {a.a1, b.a1},     {a.a2, b.a2},
                                                {a.a3, b.a3}};
      for (const auto& [u, v] : fields) {
        if (binary)
          EXPECT_EQ(u, v);  // binary PCD: the float bits
        else
          EXPECT_FLOAT_EQ(u, v);  // ASCII PCD: 8 significant digits, within 1 ulp
      }
    }
    const std::vector<std::string> expected = {"x",    "y",    "z",    "normal_x", "normal_y",
                                               "normal_z", "t1_x", "t1_y", "t1_z", "t2_x",
                                               "t2_y", "t2_z", "a1",   "a2",       "a3"};
    EXPECT_EQ(fieldNames(path), expected);
    std::remove(path.c_str());
  }
}

// A PCD written with another type (x y z only) loads into PointRadius with the fields PCL can
// match; the loader warns about the missing ones. Mainly checks that the registration lets
// pcl::io convert between types.
TEST(PointTypes, PointRadiusLoadsFromXYZFile) {
  pcl::PointCloud<pcl::PointXYZ> xyz;
  xyz.push_back(pcl::PointXYZ(1, 2, 3));
  xyz.push_back(pcl::PointXYZ(4, 5, 6));
  const std::string path = tempPath("xyz.pcd");
  ASSERT_EQ(pcl::io::savePCDFileBinary(path, xyz), 0);
  pcl::PointCloud<pss::PointRadius> loaded;
  ASSERT_EQ(pcl::io::loadPCDFile(path, loaded), 0);
  ASSERT_EQ(loaded.size(), 2u);
  EXPECT_EQ(loaded[1].x, 4.0f);
  EXPECT_EQ(loaded[1].z, 6.0f);
  std::remove(path.c_str());
}

TEST(Ellipsoid, TransformAndInverse) {
  Rng rng(3);
  for (int t = 0; t < 500; ++t) {
    const pss::Ellipsoid e = randomEllipsoid(rng);
    ASSERT_TRUE(e.isValid());
    const Eigen::Matrix3d H = e.transform();
    const Eigen::Matrix3d M = e.inverseTransform();
    // H^{-1} H = I (condition number a1/a3 <= 300: error ~ 300 eps).
    EXPECT_LT((M * H - Eigen::Matrix3d::Identity()).norm(), 1e-12);
    EXPECT_LT((H * M - Eigen::Matrix3d::Identity()).norm(), 1e-12);
    EXPECT_LT((M - H.inverse()).norm(), 1e-12 * M.norm());
    // H maps the unit axes to the half-axes: H e_k = a_k axis_k.
    EXPECT_LT((H * Eigen::Vector3d::UnitX() - e.a1 * e.t1).norm(), 1e-15 * 8);
    EXPECT_LT((H * Eigen::Vector3d::UnitY() - e.a2 * e.t2).norm(), 1e-15 * 8);
    EXPECT_LT((H * Eigen::Vector3d::UnitZ() - e.a3 * e.normal).norm(), 1e-15 * 8);
    // Points on the ellipsoid surface have normalised distance 1.
    const Eigen::Vector3d u = Eigen::Vector3d(rng.normal(), rng.normal(), rng.normal()).normalized();
    EXPECT_NEAR((M * (H * u)).norm(), 1.0, 1e-12);
  }
}

// math.md section 1: the box half-extent along world axis k is sqrt((H H^T)_kk). Check against
// the extreme coordinates of many surface points H u (||u|| = 1): the max over u of e_k^T H u is
// exactly ||row_k(H)||, and a dense sampling of directions gets within 1e-3 of it.
TEST(Ellipsoid, BoundingHalfExtent) {
  Rng rng(4);
  for (int t = 0; t < 50; ++t) {
    const pss::Ellipsoid e = randomEllipsoid(rng);
    const Eigen::Vector3d ext = e.boundingHalfExtent();
    const Eigen::Matrix3d H = e.transform();
    const Eigen::Matrix3d HHt = H * H.transpose();
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(ext(k), std::sqrt(HHt(k, k)), 1e-14 * 4);
    Eigen::Vector3d seen = Eigen::Vector3d::Zero();
    for (int i = 0; i < 20000; ++i) {
      const Eigen::Vector3d u = Eigen::Vector3d(rng.normal(), rng.normal(), rng.normal()).normalized();
      seen = seen.cwiseMax((H * u).cwiseAbs());
    }
    for (int k = 0; k < 3; ++k) {
      EXPECT_LE(seen(k), ext(k) * (1 + 1e-12));  // the box contains the ellipsoid
      EXPECT_GT(seen(k), ext(k) * 0.97);         // and is tight (random directions reach 3 %)
    }
    // Exact maximiser: u = H^T e_k / ||H^T e_k|| attains ext(k).
    for (int k = 0; k < 3; ++k) {
      const Eigen::Vector3d u = (H.transpose() * Eigen::Vector3d::Unit(k)).normalized();
      EXPECT_NEAR((H * u)(k), ext(k), 1e-13);
    }
  }
}

TEST(Ellipsoid, SphereSpecialCase) {
  pss::Ellipsoid e;
  e.a1 = e.a2 = e.a3 = 0.5;
  EXPECT_TRUE(e.isValid());
  EXPECT_LT((e.inverseTransform() - 2.0 * Eigen::Matrix3d::Identity()).norm(), 1e-15);
  EXPECT_LT((e.boundingHalfExtent() - Eigen::Vector3d::Constant(0.5)).norm(), 1e-15);
}

TEST(Ellipsoid, PointConversionRoundTrip) {
  Rng rng(5);
  for (int t = 0; t < 200; ++t) {
    const pss::Ellipsoid e = randomEllipsoid(rng);
    const pss::Ellipsoid back = pss::toEllipsoid(pss::toPointEllipsoid(e));
    // Float storage: 6e-8 relative per component; toEllipsoid re-orthonormalises in double.
    EXPECT_LT((back.center - e.center).norm(), 1e-6);
    EXPECT_LT((back.normal - e.normal).norm(), 1e-6);
    EXPECT_LT((back.t1 - e.t1).norm(), 1e-6);
    EXPECT_LT((back.t2 - e.t2).norm(), 1e-6);
    EXPECT_NEAR(back.a1, e.a1, 1e-6 * e.a1);
    EXPECT_NEAR(back.a2, e.a2, 1e-6 * e.a2);
    EXPECT_NEAR(back.a3, e.a3, 1e-6 * e.a3);
    ASSERT_TRUE(back.isValid());
    // Re-orthonormalised to double precision, so H^{-1} is a proper inverse.
    const Eigen::Matrix3d R = (Eigen::Matrix3d() << back.t1, back.t2, back.normal).finished();
    EXPECT_LT((R.transpose() * R - Eigen::Matrix3d::Identity()).norm(), 1e-14);
    EXPECT_NEAR(R.determinant(), 1.0, 1e-14);
  }
}

TEST(Ellipsoid, InvalidShapesDetected) {
  pss::Ellipsoid e;
  EXPECT_TRUE(e.isValid());
  pss::Ellipsoid bad = e;
  bad.a3 = 0.0;
  EXPECT_FALSE(bad.isValid());
  bad = e;
  bad.a1 = -1.0;
  EXPECT_FALSE(bad.isValid());
  bad = e;
  bad.a2 = std::numeric_limits<double>::infinity();
  EXPECT_FALSE(bad.isValid());
  bad = e;
  bad.t2 = Eigen::Vector3d(1, 0, 0);  // parallel to t1
  EXPECT_FALSE(bad.isValid());
  bad = e;
  bad.normal = Eigen::Vector3d(0, 0, 2);  // not unit
  EXPECT_FALSE(bad.isValid());
  bad = e;
  bad.center.x() = std::nan("");
  EXPECT_FALSE(bad.isValid());
}

}  // namespace
