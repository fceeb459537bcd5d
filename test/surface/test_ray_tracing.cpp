// Tests of pss/surface/ray_tracing.h: the hard shadow of a sphere on a plane against the
// analytic shadow (to one pixel), ambient occlusion where it is known exactly (outside and
// inside a closed sphere), independence of the thread count, and the interpolation of
// per-sample values with the surface's weights. With them, the cameras of a rendering on real
// data: the sensor camera of an organized scan sees the scanned side where the grid has it,
// and an orbit under an up axis shows the model's highest point in its first row of hits.
#include <pss/surface/ray_tracing.h>

#include <pss/common/exceptions.h>
#include <pss/io/cloud_io.h>
#include <pss/surface/cloud_samples.h>
#include <pss/surface/support_setup.h>

#include <pcl/point_types.h>

#include "support/expect_invalid.h"
#include "support/samplers.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <vector>

namespace {

using pss::PinholeCamera;

pss::PointSetSurface::ConstPtr surfaceOf(const pcl::PointCloud<pcl::PointNormal>& cloud, double h) {
  return std::make_shared<const pss::PointSetSurface>(pss::test::globalSamples(cloud, h));
}

// A plane patch z = 0 and a sphere of radius r above it, sampled 0.05 apart, supports 0.15.
struct SphereOverPlane {
  double r = 0.5;
  Eigen::Vector3d c = Eigen::Vector3d(0, 0, 1.0);
  pss::PointSetSurface::ConstPtr surface;
  SphereOverPlane() {
    pcl::PointCloud<pcl::PointNormal> cloud = pss::test::planeGrid(-3, 3, -3, 3, 0.05);
    pcl::PointCloud<pcl::PointNormal> ball = pss::test::fibonacciSphere(1300, r);
    for (pcl::PointNormal& p : ball) p.z += static_cast<float>(c.z());
    cloud += ball;
    surface = surfaceOf(cloud, 0.15);
  }
  // Whether the ray from p towards the light meets the true sphere.
  bool inShadow(const Eigen::Vector3d& p, const Eigen::Vector3d& light) const {
    const Eigen::Vector3d v = c - p;
    const double t = v.dot(light);
    return t > 0 && (v - t * light).squaredNorm() < r * r;
  }
};

TEST(RayTracer, ShadowOfASphereOnAPlaneMatchesTheAnalyticShadowToAPixel) {
  const SphereOverPlane scene;
  pss::RayIntersection caster(scene.surface);
  pss::RayTracingOptions o;
  const Eigen::Vector3d light = Eigen::Vector3d(1, 0.3, 1.2).normalized();
  o.lights = {{light, 1.0}};
  o.shadows = true;
  pss::RayTracer tracer(caster, o);
  const int w = 160, h = 160;
  const PinholeCamera cam =
      PinholeCamera::lookAt(Eigen::Vector3d(-0.6, 0, 9), Eigen::Vector3d(-0.6, 0, 0), Eigen::Vector3d::UnitY(), w, h, 20);
  std::vector<pss::RayHit> hits;
  std::vector<pss::TracedShade> shades;
  tracer.trace(cam.rays(), hits, shades);
  // Classify the plane pixels by the analytic shadow; a disagreement is allowed only next to
  // the analytic boundary (a 4-neighbour on the plane classified the other way).
  std::vector<int> truth(w * h, -1);
  for (int k = 0; k < w * h; ++k)
    if (hits[k].hit() && std::abs(hits[k].point.z()) < 0.05) truth[k] = scene.inShadow(hits[k].point, light);
  int shadowed = 0, lit = 0, wrong = 0, near_boundary = 0;
  for (int j = 0; j < h; ++j)
    for (int i = 0; i < w; ++i) {
      const int k = j * w + i;
      if (truth[k] < 0) continue;
      const bool computed = shades[k].shadowed & 1u;
      (truth[k] ? shadowed : lit)++;
      if (computed == bool(truth[k])) continue;
      bool boundary = false;
      for (const auto& d : {std::pair<int, int>(1, 0), {-1, 0}, {0, 1}, {0, -1}}) {
        const int ii = i + d.first, jj = j + d.second;
        if (ii >= 0 && ii < w && jj >= 0 && jj < h && truth[jj * w + ii] >= 0 && truth[jj * w + ii] != truth[k])
          boundary = true;
      }
      (boundary ? near_boundary : wrong)++;
    }
  std::printf("[ measured ] plane pixels: %d in the analytic shadow, %d lit; %d disagree next to the boundary, %d "
              "elsewhere\n",
              shadowed, lit, near_boundary, wrong);
  EXPECT_GT(shadowed, 1500);  // the shadow is well inside the image
  EXPECT_GT(lit, 10000);
  EXPECT_EQ(wrong, 0);
  // Lit plane pixels get the light's Lambert term, shadowed ones only the ambient.
  for (int k = 0; k < w * h; ++k) {
    if (truth[k] != 0 || (shades[k].shadowed & 1u)) continue;
    EXPECT_NEAR(shades[k].light, o.ambient + (1 - o.ambient) * light.z(), 1e-3);
    break;
  }
}

TEST(RayTracer, OcclusionIsZeroOutsideAndOneInsideAClosedSphere) {
  const auto surface = surfaceOf(pss::test::fibonacciSphere(4000, 1.0), 0.12);
  pss::RayIntersection caster(surface);
  pss::RayTracingOptions o;
  o.occlusion_rays = 12;
  o.occlusion_distance = 100;  // x typical radius: every ray that meets the sphere counts
  pss::RayTracer tracer(caster, o);
  ASSERT_EQ(tracer.occlusionPattern().size(), 12u);
  for (const Eigen::Vector3d& d : tracer.occlusionPattern()) {
    EXPECT_NEAR(d.norm(), 1.0, 1e-12);
    EXPECT_GT(d.z(), 0.0);
  }
  std::vector<pss::RayHit> hits;
  std::vector<pss::TracedShade> shades;
  // From outside: a convex surface never occludes its own outer side.
  tracer.trace(PinholeCamera::orbit(Eigen::Vector3d::Zero(), 1.0, 30, 20, 48, 48).rays(), hits, shades);
  // (Only hits on the near side: a primary ray that passes the front root at the silhouette
  // and hits the far side from within is a fault of the primary hit, not of the occlusion.)
  const std::vector<pss::Ray> rays = PinholeCamera::orbit(Eigen::Vector3d::Zero(), 1.0, 30, 20, 48, 48).rays();
  int outside = 0, far_side = 0;
  for (std::size_t k = 0; k < hits.size(); ++k)
    if (hits[k].hit()) {
      if (hits[k].point.dot(rays[k].direction) > 0) {
        ++far_side;
        continue;
      }
      ++outside;
      EXPECT_EQ(shades[k].occlusion, 0.0) << k;
    }
  std::printf("[ measured ] %d near-side hits, %d primary hits on the far side\n", outside, far_side);
  EXPECT_GT(outside, 1500);
  // From the centre: every occlusion ray meets the sphere. Two limits of today's root search
  // show here (issue 17): a secondary ray that stays inside the band of supports it starts
  // in, as a grazing chord does, is one run with its own start, and its root there is not
  // searched; and skip_far_runs drops about 0.5 % of the runs through the far wall (no cell
  // plane estimate near the ray). Denser samples and smaller supports keep even the most
  // grazing ray of the pattern (78 degrees from the normal, 0.022 deep) out of its band for
  // most of its way, and the runs are not skipped.
  const auto dense = surfaceOf(pss::test::fibonacciSphere(40000, 1.0), 0.04);
  pss::RayIntersectionOptions every_run;
  every_run.skip_far_runs = false;
  pss::RayIntersection dense_caster(dense, every_run);
  const pss::RayTracer inner_tracer(dense_caster, o);
  inner_tracer.trace(PinholeCamera::lookAt(Eigen::Vector3d::Zero(), Eigen::Vector3d(1, 0.2, 0.1), Eigen::Vector3d::UnitZ(), 32,
                                     32, 90)
                   .rays(),
               hits, shades);
  const std::vector<pss::Ray> inner =
      PinholeCamera::lookAt(Eigen::Vector3d::Zero(), Eigen::Vector3d(1, 0.2, 0.1), Eigen::Vector3d::UnitZ(), 32, 32, 90)
          .rays();
  int inside = 0;
  for (std::size_t k = 0; k < hits.size(); ++k) {
    ASSERT_TRUE(hits[k].hit()) << k;
    ++inside;
    EXPECT_EQ(shades[k].occlusion, 1.0) << k;
    // No ambient left; the headlight's Lambert term.
    EXPECT_NEAR(shades[k].light, (1 - o.ambient) * std::abs(hits[k].normal.dot(inner[k].direction.normalized())), 1e-12);
  }
  EXPECT_EQ(inside, 32 * 32);
}

TEST(RayTracer, IdenticalForOneAndTwoThreads) {
  const SphereOverPlane scene;
  const PinholeCamera cam = PinholeCamera::orbit(Eigen::Vector3d(0, 0, 0.5), 2.0, 20, 35, 64, 48);
  std::vector<pss::TracedShade> first;
  for (int threads : {1, 2}) {
    pss::RayIntersectionOptions ro;
    ro.threads = threads;
    pss::RayIntersection caster(scene.surface, ro);
    pss::RayTracingOptions o;
    o.lights = {{Eigen::Vector3d(1, 0.3, 1.2), 0.7}, {Eigen::Vector3d(-1, 1, 2), 0.3}};
    o.shadows = true;
    o.occlusion_rays = 6;
    pss::RayTracer tracer(caster, o);
    std::vector<pss::RayHit> hits;
    std::vector<pss::TracedShade> shades;
    tracer.trace(cam.rays(), hits, shades);
    if (threads == 1) {
      first = shades;
      continue;
    }
    ASSERT_EQ(shades.size(), first.size());
    for (std::size_t k = 0; k < shades.size(); ++k) {
      ASSERT_EQ(shades[k].light, first[k].light) << k;
      ASSERT_EQ(shades[k].occlusion, first[k].occlusion) << k;
      ASSERT_EQ(shades[k].shadowed, first[k].shadowed) << k;
    }
  }
}

TEST(RayTracer, RejectsBadOptions) {
  const auto surface = surfaceOf(pss::test::fibonacciSphere(500, 1.0), 0.3);
  pss::RayIntersection caster(surface);
  pss::RayTracingOptions o;
  o.occlusion_rays = -1;
  pss::test::expectInvalid([&] { pss::RayTracer t(caster, o); }, "occlusion_rays");
  o = pss::RayTracingOptions();
  o.lights = {{Eigen::Vector3d::Zero(), 1.0}};
  pss::test::expectInvalid([&] { pss::RayTracer t(caster, o); }, "light direction");
}

// On a regular grid the weighted average of a linear field at a grid node is the field there
// (the weights are symmetric about it); a constant is kept everywhere; NaN values are skipped
// and no support gives NaN.
TEST(SampleFieldInterpolator, LinearFieldOnAPlaneGrid) {
  const pcl::PointCloud<pcl::PointNormal> grid = pss::test::planeGrid(-1, 1, -1, 1, 0.1);
  const auto surface = surfaceOf(grid, 0.35);
  std::vector<double> linear, constant, holes;
  for (std::size_t i = 0; i < grid.size(); ++i) {
    linear.push_back(2.0 * grid[i].x - 3.0 * grid[i].y + 1.0);
    constant.push_back(4.5);
    holes.push_back(i % 3 == 0 ? std::nan("") : 4.5);
  }
  const pss::SampleFieldInterpolator lin(*surface, linear), con(*surface, constant), hol(*surface, holes);
  for (const Eigen::Vector3d x : {Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(0.3, -0.2, 0), Eigen::Vector3d(-0.5, 0.4, 0)}) {
    EXPECT_NEAR(lin.at(x), 2.0 * x.x() - 3.0 * x.y() + 1.0, 1e-6);  // float grid nodes: symmetric to ~1e-7
    EXPECT_NEAR(con.at(x + Eigen::Vector3d(0.013, 0.027, 0.05)), 4.5, 1e-12);
    EXPECT_NEAR(hol.at(x), 4.5, 1e-12);
  }
  EXPECT_TRUE(std::isnan(lin.at(Eigen::Vector3d(5, 5, 0))));
  pss::test::expectInvalid([&] { pss::SampleFieldInterpolator bad(*surface, std::vector<double>(3, 1.0)); }, "3 values");
}

// The sensor camera fitted to the bundled organized scan (every fourth row and column): the
// hit of pixel (i, j) lies near the scan's point (i, j), i.e. the camera sees the scanned side
// in the grid's order.
TEST(RayTracerCameras, SensorCameraSeesTheScannedSideInGridOrder) {
  pcl::PCLPointCloud2 blob;
  pss::io::loadCloud(std::string(PSS_DATA_DIR) + "/table_scene_mug_stereo_textured.pcd", blob);
  pcl::PointCloud<pcl::PointXYZ> full;
  pss::io::fromCloud2(blob, full, "table scene");
  const int w = 160, h = 120;
  pcl::PointCloud<pcl::PointXYZ>::Ptr grid(new pcl::PointCloud<pcl::PointXYZ>);
  std::vector<Eigen::Vector3d> pts;
  for (int r = 0; r < h; ++r)
    for (int c = 0; c < w; ++c) {
      grid->push_back(full.at(4 * c, 4 * r));
      pts.push_back(grid->back().getVector3fMap().cast<double>());
    }
  PinholeCamera cam;
  ASSERT_TRUE(PinholeCamera::sensor(pts, w, h, cam));
  pss::SupportSetup setup;
  setup.k = 16;
  pss::SampleExtraction ex;
  const auto surface = std::make_shared<const pss::PointSetSurface>(pss::setupSupports(*grid, nullptr, setup, ex));
  pss::RayIntersection caster(surface);
  std::vector<pss::RayHit> hits;
  caster.intersect(cam.rays(), hits);
  // The hit's depth against the point's, relative. The upper half of the image is the wall at
  // 2 to 2.6 m, where the stereo points form a layer thicker than the supports: the frontmost
  // root lies at the front of that layer, nearer than most of its points. The lower half (the
  // table and the mug, within 1.2 m) is measured well; there the hits must be the points.
  int both = 0, lower = 0, close = 0, behind = 0;
  std::vector<double> rel;
  for (int k = 0; k < w * h; ++k) {
    if (!hits[k].hit() || !pts[k].allFinite()) continue;
    ++both;
    const double d = (hits[k].point.z() - pts[k].z()) / pts[k].z();
    rel.push_back(std::abs(d));
    if (k / w < h / 2) continue;
    ++lower;
    close += std::abs(d) < 0.02;
    behind += d > 0.02;  // a hit on a sheet behind the scanned one
  }
  std::sort(rel.begin(), rel.end());
  std::printf("[ measured ] sensor camera: %d pixels with a hit and a point, |depth difference| / depth median %.5f; "
              "lower half: %.4f within 2 %%, %.4f behind\n",
              both, rel[rel.size() / 2], double(close) / lower, double(behind) / lower);
  EXPECT_GT(both, 10000);
  EXPECT_LT(rel[rel.size() / 2], 0.005);
  EXPECT_GT(double(close) / lower, 0.95);
  EXPECT_LT(double(behind) / lower, 0.01);
}

// A cylinder along y seen from an orbit under up y: its first row of hits is at the top rim.
TEST(RayTracerCameras, OrbitUnderTheUpAxisShowsTheTopFirst) {
  pcl::PointCloud<pcl::PointNormal> cyl = pss::test::cylinder(12000, 0.3, -1.0, 1.0, 0.0, 3);
  for (pcl::PointNormal& p : cyl) {  // the sampler's axis is z: turn it to y
    std::swap(p.y, p.z);
    std::swap(p.normal_y, p.normal_z);
  }
  const auto surface = surfaceOf(cyl, 0.08);
  pss::RayIntersection caster(surface);
  for (double elevation : {20.0, -20.0}) {
    const PinholeCamera cam =
        PinholeCamera::orbit(Eigen::Vector3d::Zero(), 1.05, 30, elevation, 64, 64, 30, Eigen::Vector3d::UnitY());
    std::vector<pss::RayHit> hits;
    caster.intersect(cam.rays(), hits);
    int first = -1;
    double top = -1e9, highest_in_first = -1e9;
    for (int k = 0; k < 64 * 64; ++k)
      if (hits[k].hit()) {
        top = std::max(top, hits[k].point.y());
        if (first < 0) first = k / 64;
        if (k / 64 == first) highest_in_first = std::max(highest_in_first, hits[k].point.y());
      }
    ASSERT_GE(first, 0);
    std::printf("[ measured ] elevation %g: first row of hits %d at y = %.3f, highest hit y = %.3f\n", elevation, first,
                highest_in_first, top);
    EXPECT_GT(highest_in_first, top - 0.05);
    EXPECT_GT(top, 0.9);
  }
}

}  // namespace
