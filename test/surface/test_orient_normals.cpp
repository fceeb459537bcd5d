// Tests of pss/surface/orient_normals.h: Hoppe's MST orientation on randomly flipped normals of
// analytic surfaces (closed and open), on a real scan with PCL-estimated normals, the PCL step on
// several point types, thread-count independence and input validation.
#define PCL_NO_PRECOMPILE  // pcl::NormalEstimation on the test's own clouds
#include <pss/common/exceptions.h>
#include <pss/common/point_types.h>
#include <pss/surface/orient_normals.h>

#include "support/samplers.h"

#include <pcl/features/normal_3d.h>
#include <pcl/io/pcd_io.h>
#include <pcl/search/kdtree.h>

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <string>
#include <vector>

namespace {

using pss::OrientNormalsOptions;
using pss::OrientNormalsResult;
using pss::OrientationSeed;
using pss::test::Rng;

struct Data {
  std::vector<Eigen::Vector3d> p, n, truth;
};

// Positions and exact (outward) normals, then every normal flipped with probability 1/2.
Data flipped(const pcl::PointCloud<pcl::PointNormal>& c, std::uint64_t seed) {
  Data d;
  Rng rng(seed);
  for (const auto& q : c) {
    d.p.emplace_back(q.x, q.y, q.z);
    d.truth.emplace_back(q.normal_x, q.normal_y, q.normal_z);
    d.n.push_back(rng.uniform() < 0.5 ? -d.truth.back() : d.truth.back());
  }
  return d;
}

std::size_t wrong(const Data& d) {
  std::size_t w = 0;
  for (std::size_t i = 0; i < d.n.size(); ++i)
    if (d.n[i].dot(d.truth[i]) <= 0.0) ++w;
  return w;
}

TEST(OrientNormals, SphereTorusCylinderAllOutward) {
  struct Case {
    const char* name;
    pcl::PointCloud<pcl::PointNormal> cloud;
  };
  const Case cases[] = {
      {"sphere", pss::test::sphere(5000, 1.0, 0.0, 11)},
      {"noisy sphere", pss::test::sphere(5000, 1.0, 0.003, 12)},
      {"torus", pss::test::torus(20000, 1.0, 0.3, 0.0, 13)},
      {"cylinder (open)", pss::test::cylinder(8000, 0.5, 0.0, 2.0, 0.0, 14)},
  };
  for (const Case& c : cases) {
    Data d = flipped(c.cloud, 21);
    const std::vector<Eigen::Vector3d> before = d.n;
    const OrientNormalsResult r = pss::orientNormals(d.p, d.n);
    EXPECT_EQ(wrong(d), 0u) << c.name;
    EXPECT_EQ(r.components, 1u) << c.name;
    EXPECT_EQ(r.skipped, 0u) << c.name;
    std::size_t changed = 0;
    for (std::size_t i = 0; i < d.n.size(); ++i) {
      if (d.n[i] != before[i]) ++changed;
      EXPECT_TRUE(d.n[i] == before[i] || d.n[i] == -before[i]);  // only the sign changes
    }
    EXPECT_EQ(r.flipped, changed) << c.name;
    EXPECT_NEAR(pss::orientationConsistency(d.p, d.n), 1.0, 1e-12) << c.name;
  }
}

TEST(OrientNormals, ComponentsAreSeededSeparately) {
  // Two spheres far apart: two components, both outward about their own centre.
  auto a = pss::test::sphere(3000, 1.0, 0.0, 31);
  auto b = pss::test::sphere(3000, 0.5, 0.0, 32, Eigen::Vector3d(5, 0, 0));
  a += b;
  Data d = flipped(a, 33);
  const OrientNormalsResult r = pss::orientNormals(d.p, d.n);
  EXPECT_EQ(r.components, 2u);
  EXPECT_EQ(wrong(d), 0u);
}

TEST(OrientNormals, SeedStrategies) {
  // Plane patch z = 0: farthest-from-centroid is tangent there, so it falls back to +z; the
  // viewpoint below the plane gives -z.
  const auto plane = pss::test::planeGrid(0, 1, 0, 1, 0.02);
  for (int mode = 0; mode < 3; ++mode) {
    Data d = flipped(plane, 41);
    OrientNormalsOptions o;
    o.seed = mode == 0 ? OrientationSeed::FarthestFromCentroid : mode == 1 ? OrientationSeed::MaxZ : OrientationSeed::Viewpoint;
    o.viewpoint = Eigen::Vector3d(0.5, 0.5, -3.0);
    pss::orientNormals(d.p, d.n, o);
    const double want = mode == 2 ? -1.0 : 1.0;
    std::size_t bad = 0;
    for (const auto& n : d.n)
      if (!(n.z() * want > 0.0)) ++bad;
    EXPECT_EQ(bad, 0u) << "mode " << mode;
  }
}

TEST(OrientNormals, SkipsUnusableAndKeepsThem) {
  Data d = flipped(pss::test::sphere(2000, 1.0, 0.0, 51), 52);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  d.n[3] = Eigen::Vector3d::Zero();
  d.n[7] = Eigen::Vector3d(nan, 0, 0);
  d.p[9] = Eigen::Vector3d(nan, nan, nan);
  const Eigen::Vector3d n9 = d.n[9];
  const OrientNormalsResult r = pss::orientNormals(d.p, d.n);
  EXPECT_EQ(r.skipped, 3u);
  EXPECT_EQ(d.n[3], Eigen::Vector3d::Zero());
  EXPECT_TRUE(std::isnan(d.n[7].x()));
  EXPECT_EQ(d.n[9], n9);
  std::size_t bad = 0;
  for (std::size_t i = 0; i < d.n.size(); ++i)
    if (i != 3 && i != 7 && i != 9 && d.n[i].dot(d.truth[i]) <= 0) ++bad;
  EXPECT_EQ(bad, 0u);
}

TEST(OrientNormals, IdenticalForOneAndTwoThreads) {
  const Data d0 = flipped(pss::test::torus(20000, 1.0, 0.3, 0.01, 61), 62);
  Data d[2] = {d0, d0};
  OrientNormalsResult r[2];
  for (int t = 0; t < 2; ++t) {
    OrientNormalsOptions o;
    o.threads = t + 1;
    r[t] = pss::orientNormals(d[t].p, d[t].n, o);
  }
  EXPECT_EQ(r[0].flipped, r[1].flipped);
  EXPECT_TRUE(d[0].n == d[1].n);
}

// A real scan: PCL's normal estimation (unoriented, flipped towards the viewpoint by PCL, so we
// scramble them), then Hoppe. The criterion of the issue: >= 99 % consistent kNN edges.
TEST(OrientNormals, RealScansWithPclNormals) {
  for (const char* name : {"milk.pcd", "bun0.pcd"}) {
    pcl::PointCloud<pcl::PointXYZ>::Ptr xyz(new pcl::PointCloud<pcl::PointXYZ>);
    ASSERT_EQ(pcl::io::loadPCDFile(std::string(PSS_DATA_DIR) + "/" + name, *xyz), 0) << name;
    pcl::NormalEstimation<pcl::PointXYZ, pcl::PointNormal> ne;
    ne.setInputCloud(xyz);
    ne.setSearchMethod(pcl::search::KdTree<pcl::PointXYZ>::Ptr(new pcl::search::KdTree<pcl::PointXYZ>));
    ne.setKSearch(16);
    pcl::PointCloud<pcl::PointNormal> cloud;
    ne.compute(cloud);
    Rng rng(71);
    for (std::size_t i = 0; i < cloud.size(); ++i) {
      cloud[i].x = (*xyz)[i].x;
      cloud[i].y = (*xyz)[i].y;
      cloud[i].z = (*xyz)[i].z;
      if (rng.uniform() < 0.5) {
        cloud[i].normal_x = -cloud[i].normal_x;
        cloud[i].normal_y = -cloud[i].normal_y;
        cloud[i].normal_z = -cloud[i].normal_z;
      }
    }
    std::vector<Eigen::Vector3d> p, n;
    auto collect = [&] {
      p.clear();
      n.clear();
      for (const auto& q : cloud) {
        p.emplace_back(q.x, q.y, q.z);
        n.emplace_back(q.normal_x, q.normal_y, q.normal_z);
      }
    };
    collect();
    const double before = pss::orientationConsistency(p, n);
    const OrientNormalsResult r = pss::orientNormals(cloud);
    collect();
    const double after = pss::orientationConsistency(p, n);
    std::printf("[ measured ] %s: %zu points, %zu components, %zu flipped; consistent kNN edges %.4f -> %.4f\n", name,
                cloud.size(), r.components, r.flipped, before, after);
    EXPECT_GE(after, 0.99) << name;
  }
}

TEST(OrientNormals, PointTypes) {
  const auto ref = pss::test::sphere(3000, 1.0, 0.0, 81);
  Rng rng(82);
  pcl::PointCloud<pcl::PointXYZRGBNormal> rgb;
  pcl::PointCloud<pss::PointEllipsoid> ell;
  for (const auto& q : ref) {
    const float s = rng.uniform() < 0.5 ? -1.0f : 1.0f;
    pcl::PointXYZRGBNormal a;
    a.x = q.x, a.y = q.y, a.z = q.z;
    a.normal_x = s * q.normal_x, a.normal_y = s * q.normal_y, a.normal_z = s * q.normal_z;
    rgb.push_back(a);
    pss::PointEllipsoid e;
    e.x = q.x, e.y = q.y, e.z = q.z;
    const Eigen::Vector3f n = s * Eigen::Vector3f(q.normal_x, q.normal_y, q.normal_z);
    const Eigen::Vector3f t1 = n.unitOrthogonal(), t2 = n.cross(t1);
    e.normal_x = n.x(), e.normal_y = n.y(), e.normal_z = n.z();
    e.t1_x = t1.x(), e.t1_y = t1.y(), e.t1_z = t1.z();
    e.t2_x = t2.x(), e.t2_y = t2.y(), e.t2_z = t2.z();
    e.a1 = e.a2 = 0.1f, e.a3 = 0.03f;
    ell.push_back(e);
  }
  pss::orientNormals(rgb);
  pss::orientNormals(ell);
  for (std::size_t i = 0; i < ref.size(); ++i) {
    const Eigen::Vector3f out(ref[i].x, ref[i].y, ref[i].z);
    EXPECT_GT(Eigen::Vector3f(rgb[i].normal_x, rgb[i].normal_y, rgb[i].normal_z).dot(out), 0.0f);
    const Eigen::Vector3f n(ell[i].normal_x, ell[i].normal_y, ell[i].normal_z);
    EXPECT_GT(n.dot(out), 0.0f);
    const Eigen::Vector3f t1(ell[i].t1_x, ell[i].t1_y, ell[i].t1_z), t2(ell[i].t2_x, ell[i].t2_y, ell[i].t2_z);
    EXPECT_GT(t1.cross(t2).dot(n), 0.99f);  // still right-handed
  }
}

TEST(OrientNormals, EstimateNormalsArePlaneFits) {
  const auto c = pss::test::sphere(5000, 1.0, 0.0, 91);
  std::vector<Eigen::Vector3d> p;
  for (const auto& q : c) p.emplace_back(q.x, q.y, q.z);
  std::vector<Eigen::Vector3d> n = pss::estimateNormals(p, 16);
  double worst = 1.0;
  for (std::size_t i = 0; i < p.size(); ++i) worst = std::min(worst, std::abs(n[i].dot(p[i].normalized())));
  EXPECT_GT(worst, 0.99);
  pss::orientNormals(p, n);
  for (std::size_t i = 0; i < p.size(); ++i) EXPECT_GT(n[i].dot(p[i]), 0.0);
}

TEST(OrientNormals, InvalidInput) {
  std::vector<Eigen::Vector3d> p(10, Eigen::Vector3d::Zero()), n(9, Eigen::Vector3d::UnitZ());
  EXPECT_THROW(pss::orientNormals(p, n), pss::InvalidInputError);
  n.resize(10);
  OrientNormalsOptions o;
  o.k = 0;
  EXPECT_THROW(pss::orientNormals(p, n, o), pss::InvalidInputError);
  std::vector<Eigen::Vector3d> one(1, Eigen::Vector3d::Zero()), n1(1, Eigen::Vector3d::UnitZ());
  EXPECT_THROW(pss::orientNormals(one, n1), pss::InvalidInputError);
  EXPECT_THROW(pss::estimateNormals(p, 1), pss::InvalidInputError);
  EXPECT_THROW(pss::estimateNormals(p, 10), pss::InvalidInputError);
}

}  // namespace
