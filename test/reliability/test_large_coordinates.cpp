// Large coordinates: a cloud far from the origin is processed with the same relative accuracy
// as the same cloud moved to the origin.
//
// The surface works in double, relative to the centre of the bounding box of its samples, so
// an offset costs only the rounding of the offset positions themselves. Three checks:
//  1. The airborne LIDAR tile data/samp11-utm.pcd (UTM, x ~ 5.1e5, y ~ 5.4e6 m, stored as
//     float, so y is quantised to 0.5 m) through pss::PointSetSurface in double: the tile as
//     it is and translated to the origin (exactly, in double) give the same projections after
//     translating back, to a few double ulps of the UTM coordinates.
//  2. The same tile through pss::PSSProjection (float clouds in and out, k-neighbour radii):
//     the far result agrees with the origin result moved back to within one float ulp at the
//     UTM coordinates, i.e. the far result is the origin result rounded to float: the
//     quantisation of the output format is the only loss.
//  3. A synthetic sphere and a tilted plane, sampled in double at an offset of about 1e6,
//     reproduce the origin results to ~1e-9 relative to their size.
#include <pss/common/exceptions.h>
#include <pss/io/cloud_io.h>
#include <pss/surface/point_set_surface.h>
#include <pss/surface/pss_projection.h>
#include <pss/surface/surface_samples.h>

#include <support/samplers.h>

#include <pcl/point_types.h>

#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>
#include <vector>

namespace {

const std::string kTile = std::string(PSS_DATA_DIR) + "/samp11-utm.pcd";

// Near the centre of the tile; round numbers, so subtracting it is exact in float and double.
const Eigen::Vector3d kTileShift(512767.0, 5403699.0, 350.0);

/** One float ulp at magnitude |v|. */
double floatUlp(double v) {
  const float f = static_cast<float>(std::abs(v));
  return static_cast<double>(std::nextafter(f, std::numeric_limits<float>::infinity()) - f);
}

pcl::PointCloud<pcl::PointXYZ> loadTile() {
  pcl::PointCloud<pcl::PointXYZ> c;
  pss::io::loadCloud(kTile, c);
  return c;
}

TEST(LargeCoordinates, TileIsStoredAsFloatFarFromTheOrigin) {
  pcl::PCLPointCloud2 blob;
  pss::io::loadCloud(kTile, blob);
  ASSERT_EQ(blob.width * blob.height, 38010u);
  for (const auto& f : blob.fields) EXPECT_EQ(f.datatype, pcl::PCLPointField::FLOAT32) << f.name;
  const auto c = loadTile();
  double ymin = 1e300;
  for (const auto& p : c) ymin = std::min<double>(ymin, p.y);
  EXPECT_GT(ymin, 5.4e6);
  EXPECT_EQ(floatUlp(ymin), 0.5);  // the quantisation of the stored coordinates
}

struct ProjectionRun {
  std::vector<pss::ProjectionResult> results;
  std::size_t ok = 0;
};

ProjectionRun projectAll(const pss::SurfaceSamples& samples, const std::vector<Eigen::Vector3d>& queries) {
  const pss::PointSetSurface surface(samples);
  ProjectionRun r;
  for (const Eigen::Vector3d& q : queries) {
    r.results.push_back(surface.project(q));
    r.ok += r.results.back().ok();
  }
  return r;
}

/** Far and origin results agree: the same status everywhere; position to pos_tol after moving
 *  back, normal to normal_tol, principal curvatures to curv_tol x (1 + |k|). */
void expectSameResults(const ProjectionRun& far, const ProjectionRun& near, const Eigen::Vector3d& shift, double pos_tol, double normal_tol,
                       double curv_tol) {
  ASSERT_EQ(far.results.size(), near.results.size());
  double worst_pos = 0.0, worst_normal = 0.0, worst_curv = 0.0;
  for (std::size_t i = 0; i < far.results.size(); ++i) {
    const pss::ProjectionResult& a = far.results[i];
    const pss::ProjectionResult& b = near.results[i];
    ASSERT_EQ(a.status, b.status) << "query " << i;
    if (!a.ok()) continue;
    worst_pos = std::max(worst_pos, (a.point - shift - b.point).cwiseAbs().maxCoeff());
    worst_normal = std::max(worst_normal, (a.normal - b.normal).cwiseAbs().maxCoeff());
    worst_curv = std::max(worst_curv, std::abs(a.k1 - b.k1) / (1.0 + std::abs(b.k1)));
    worst_curv = std::max(worst_curv, std::abs(a.k2 - b.k2) / (1.0 + std::abs(b.k2)));
  }
  EXPECT_LE(worst_pos, pos_tol);
  EXPECT_LE(worst_normal, normal_tol);
  EXPECT_LE(worst_curv, curv_tol);
  ::testing::Test::RecordProperty("worst_position", std::to_string(worst_pos));
  ::testing::Test::RecordProperty("worst_normal", std::to_string(worst_normal));
  ::testing::Test::RecordProperty("worst_curvature", std::to_string(worst_curv));
  std::printf("worst differences: position %.3g, normal %.3g, curvature %.3g\n", worst_pos, worst_normal, worst_curv);
}

TEST(LargeCoordinates, TileInDoubleMatchesTheTileAtTheOrigin) {
  const auto tile = loadTile();
  pss::SurfaceSamples far, near;
  far.mode = near.mode = pss::SupportMode::Global;
  far.radius = near.radius = 4.0;  // metres; the point spacing is about 1 m
  for (const auto& p : tile) {
    const Eigen::Vector3d x(p.x, p.y, p.z);
    far.positions.push_back(x);
    near.positions.push_back(x - kTileShift);  // exact: both are multiples of 2^-6 below 2^23
  }
  std::vector<Eigen::Vector3d> qfar, qnear;
  for (std::size_t i = 0; i < far.size(); i += 19) {
    const Eigen::Vector3d lift(0.0, 0.0, 0.3);
    qfar.push_back(far.positions[i] + lift);
    qnear.push_back(near.positions[i] + lift);
  }
  const ProjectionRun a = projectAll(far, qfar);
  const ProjectionRun b = projectAll(near, qnear);
  EXPECT_GT(b.ok, qnear.size() * 9 / 10);
  // Both build the same local samples (bounding-box centres differ by exactly the shift); the
  // queries and results cross to and from world coordinates, which rounds at the double ulp of
  // 5.4e6 (1e-9 m): positions agree to a few such ulps, normals to that over the 4 m support,
  // curvature (central differences with a step of 1e-3 h) to about 1e3 times more.
  const double ulp = 5.5e6 * std::numeric_limits<double>::epsilon();
  expectSameResults(a, b, kTileShift, 4 * ulp, 1e-9, 1e-6);
}

TEST(LargeCoordinates, TileThroughPSSProjectionMatchesToFloatQuantisation) {
  const auto tile = loadTile();
  pcl::PointCloud<pcl::PointXYZ>::Ptr far(new pcl::PointCloud<pcl::PointXYZ>(tile));
  pcl::PointCloud<pcl::PointXYZ>::Ptr near(new pcl::PointCloud<pcl::PointXYZ>);
  const Eigen::Vector3f shift = kTileShift.cast<float>();
  for (const auto& p : tile) {
    // Exact in float (Sterbenz: the shift is within a factor 2 of every coordinate).
    near->push_back(pcl::PointXYZ(p.x - shift.x(), p.y - shift.y(), p.z - shift.z()));
  }
  const auto run = [](const pcl::PointCloud<pcl::PointXYZ>::Ptr& cloud, pss::PSSProjection<pcl::PointXYZ>& proj,
                      pcl::PointCloud<pcl::PointNormal>& out) {
    proj.setInputCloud(cloud);
    proj.setKSearch(16);
    proj.process(out);
  };
  pss::PSSProjection<pcl::PointXYZ> pa, pb;
  pcl::PointCloud<pcl::PointNormal> a, b;
  run(far, pa, a);
  run(near, pb, b);
  ASSERT_EQ(a.size(), tile.size());
  ASSERT_EQ(b.size(), tile.size());
  ASSERT_EQ(pa.getStatus(), pb.getStatus());
  EXPECT_LT(pb.getFailedCount(), tile.size() / 10);
  std::size_t compared = 0;
  double worst_ulps = 0.0, worst_normal = 0.0, worst_curv = 0.0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (pa.getStatus()[i] != pss::PointStatus::Ok) continue;
    ++compared;
    const double back[3] = {b[i].x + kTileShift.x(), b[i].y + kTileShift.y(), b[i].z + kTileShift.z()};
    const double got[3] = {a[i].x, a[i].y, a[i].z};
    for (int d = 0; d < 3; ++d) worst_ulps = std::max(worst_ulps, std::abs(got[d] - back[d]) / floatUlp(got[d]));
    const Eigen::Vector3d na(a[i].normal_x, a[i].normal_y, a[i].normal_z), nb(b[i].normal_x, b[i].normal_y, b[i].normal_z);
    worst_normal = std::max(worst_normal, (na - nb).cwiseAbs().maxCoeff());
    worst_curv = std::max(worst_curv, std::abs(double(a[i].curvature) - double(b[i].curvature)) / (1.0 + std::abs(double(b[i].curvature))));
  }
  EXPECT_GT(compared, tile.size() / 2);
  // The far output is the origin output rounded to float at the UTM coordinates: within one ulp.
  EXPECT_LE(worst_ulps, 1.0);
  // Normals and curvature do not depend on the position, so they agree to float rounding.
  EXPECT_LE(worst_normal, 1e-6);
  EXPECT_LE(worst_curv, 1e-5);
  RecordProperty("worst_position_float_ulps", std::to_string(worst_ulps));
  std::printf("worst differences: position %.3g float ulps, normal %.3g, curvature %.3g\n", worst_ulps, worst_normal, worst_curv);
}

/** Far (offset) and origin copies of a synthetic cloud, projected from points 1 % of the size
 *  off the samples, agree to ~1e-9 of the size. */
void checkSynthetic(const pcl::PointCloud<pcl::PointNormal>& cloud, double radius, double size) {
  const Eigen::Vector3d offset(1.0e6, -1.25e6, 0.75e6);
  pss::SurfaceSamples far, near;
  far.mode = near.mode = pss::SupportMode::Global;
  far.radius = near.radius = radius;
  std::vector<Eigen::Vector3d> qfar, qnear;
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const Eigen::Vector3d p(cloud[i].x, cloud[i].y, cloud[i].z);
    far.positions.push_back(p + offset);
    near.positions.push_back(p);
    if (i % 7 == 0) {
      const Eigen::Vector3d q = p + 0.01 * size * Eigen::Vector3d(cloud[i].normal_x, cloud[i].normal_y, cloud[i].normal_z);
      qfar.push_back(q + offset);
      qnear.push_back(q);
    }
  }
  const ProjectionRun a = projectAll(far, qfar);
  const ProjectionRun b = projectAll(near, qnear);
  EXPECT_GT(b.ok, qnear.size() * 9 / 10);
  // Positions and normals: the offset costs the rounding of the sample positions (1.2e-10 at
  // 1e6). Curvature comes from central differences of gradients with a step of 1e-3 h, which
  // amplifies that rounding by about 1 / step.
  expectSameResults(a, b, offset, 1e-9 * size, 1e-8, 1e-5);
}

TEST(LargeCoordinates, SphereAtOffsetOneMillionReproducesTheOriginResults) {
  checkSynthetic(pss::test::sphere(3000, 1.0, 0.002, 17), 0.3, 1.0);
}

TEST(LargeCoordinates, TiltedPlaneAtOffsetOneMillionReproducesTheOriginResults) {
  const pcl::PointCloud<pcl::PointNormal> grid = pss::test::planeGrid(-1.0, 1.0, -1.0, 1.0, 0.04);
  const Eigen::Matrix3d R = (Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitX()) * Eigen::AngleAxisd(-0.7, Eigen::Vector3d::UnitY())).toRotationMatrix();
  pcl::PointCloud<pcl::PointNormal> tilted;
  for (const auto& p : grid) {
    const Eigen::Vector3d x = R * Eigen::Vector3d(p.x, p.y, p.z);
    const Eigen::Vector3d n = R * Eigen::Vector3d(p.normal_x, p.normal_y, p.normal_z);
    pcl::PointNormal q;
    q.x = static_cast<float>(x.x()), q.y = static_cast<float>(x.y()), q.z = static_cast<float>(x.z());
    q.normal_x = static_cast<float>(n.x()), q.normal_y = static_cast<float>(n.y()), q.normal_z = static_cast<float>(n.z());
    tilted.push_back(q);
  }
  checkSynthetic(tilted, 0.15, 2.0);
}

}  // namespace
