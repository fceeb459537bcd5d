// Tests of pss/surface/pinhole_camera.h: the default camera, an orthonormal right-handed frame,
// rays through pixel centres (unit directions, the image-plane coordinates of every pixel, the
// mirror symmetry of the image), the projection of known points back to their pixel, the
// orbit's eye position for azimuth and elevation, and the framing of the bounding sphere.
#include <pss/surface/pinhole_camera.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

namespace {

using pss::PinholeCamera;
using pss::Ray;

// Pixel coordinates (column, row; centres at half-integers) of point p seen from the camera,
// by the inverse of the ray map: image-plane coordinates x, y at unit distance along forward.
Eigen::Vector2d project(const PinholeCamera& c, const Eigen::Vector3d& p) {
  const Eigen::Vector3d v = p - c.eye;
  const double z = v.dot(c.forward);
  const double x = v.dot(c.right) / z, y = v.dot(c.up) / z;
  const double aspect = double(c.width) / double(c.height);
  return Eigen::Vector2d((x / (c.tan_half_fov * aspect) + 1.0) * 0.5 * c.width,
                         (1.0 - y / c.tan_half_fov) * 0.5 * c.height);
}

// Whether the line of a ray meets the sphere (c, r) in front of the eye.
bool meetsSphere(const Ray& ray, const Eigen::Vector3d& c, double r) {
  const Eigen::Vector3d oc = c - ray.origin;
  const double t = oc.dot(ray.direction);
  return t > 0 && (oc - t * ray.direction).squaredNorm() <= r * r;
}

void expectFrame(const PinholeCamera& c) {
  EXPECT_NEAR(c.forward.norm(), 1.0, 1e-12);
  EXPECT_NEAR(c.right.norm(), 1.0, 1e-12);
  EXPECT_NEAR(c.up.norm(), 1.0, 1e-12);
  EXPECT_NEAR(c.forward.dot(c.right), 0.0, 1e-12);
  EXPECT_NEAR(c.forward.dot(c.up), 0.0, 1e-12);
  EXPECT_NEAR(c.right.dot(c.up), 0.0, 1e-12);
  EXPECT_LT((c.right.cross(c.up) + c.forward).norm(), 1e-12);  // right-handed: right x up = -forward
}

TEST(PinholeCamera, DefaultLooksDownTheZAxis) {
  const PinholeCamera c;
  expectFrame(c);
  const Ray r = c.ray(0, 0);  // the one pixel's centre is the image centre
  EXPECT_EQ(r.origin, Eigen::Vector3d(0, 0, 1));
  EXPECT_LT((r.direction - Eigen::Vector3d(0, 0, -1)).norm(), 1e-15);
  EXPECT_NEAR(c.tan_half_fov, std::tan(M_PI / 12), 1e-15);  // 30 degrees vertically
}

TEST(PinholeCamera, RaysThroughPixelCentres) {
  const PinholeCamera c = PinholeCamera::orbit(Eigen::Vector3d(1, 2, 3), 0.5, 40, 25, 16, 10, 50);
  expectFrame(c);
  const double aspect = 16.0 / 10.0;
  for (int j = 0; j < c.height; ++j)
    for (int i = 0; i < c.width; ++i) {
      const Ray r = c.ray(i, j);
      EXPECT_EQ(r.origin, c.eye);
      EXPECT_NEAR(r.direction.norm(), 1.0, 1e-12);
      const double z = r.direction.dot(c.forward);
      ASSERT_GT(z, 0);
      // Image-plane coordinates at unit distance: the pixel centre ((i + 1/2) / w, (j + 1/2) / h)
      // mapped to [-tan * aspect, tan * aspect] x [tan, -tan].
      EXPECT_NEAR(r.direction.dot(c.right) / z, (2.0 * (i + 0.5) / c.width - 1.0) * c.tan_half_fov * aspect, 1e-12);
      EXPECT_NEAR(r.direction.dot(c.up) / z, (1.0 - 2.0 * (j + 0.5) / c.height) * c.tan_half_fov, 1e-12);
      // Mirror images about the vertical and horizontal centre lines.
      const Ray m = c.ray(c.width - 1 - i, c.height - 1 - j);
      EXPECT_NEAR(m.direction.dot(c.right), -r.direction.dot(c.right), 1e-12);
      EXPECT_NEAR(m.direction.dot(c.up), -r.direction.dot(c.up), 1e-12);
      EXPECT_NEAR(m.direction.dot(c.forward), z, 1e-12);
    }
  // rays(): row by row from the top.
  const std::vector<Ray> all = c.rays();
  ASSERT_EQ(all.size(), std::size_t(c.width * c.height));
  for (int j = 0; j < c.height; ++j)
    for (int i = 0; i < c.width; ++i) EXPECT_EQ(all[std::size_t(j) * c.width + i].direction, c.ray(i, j).direction);
  // The vertical field of view: the top and bottom edges of the image are 50 degrees apart.
  const double top = std::atan(c.tan_half_fov), want = 25.0 * M_PI / 180.0;
  EXPECT_NEAR(top, want, 1e-12);
}

TEST(PinholeCamera, KnownPointsProjectToTheirPixels) {
  const Eigen::Vector3d centre(0.5, -1, 2);
  const PinholeCamera c = PinholeCamera::orbit(centre, 1.0, 0, 0, 200, 100);
  // Azimuth 0, elevation 0: the eye on +x of the centre, z up, so image right is +y.
  EXPECT_LT(((c.eye - centre).normalized() - Eigen::Vector3d::UnitX()).norm(), 1e-12);
  EXPECT_LT((c.up - Eigen::Vector3d::UnitZ()).norm(), 1e-12);
  EXPECT_LT((c.right - Eigen::Vector3d::UnitY()).norm(), 1e-12);
  const Eigen::Vector2d mid = project(c, centre);
  EXPECT_NEAR(mid.x(), 100.0, 1e-9);  // the centre is the image centre
  EXPECT_NEAR(mid.y(), 50.0, 1e-9);
  const Eigen::Vector2d above = project(c, centre + 0.5 * Eigen::Vector3d::UnitZ());
  EXPECT_NEAR(above.x(), 100.0, 1e-9);
  EXPECT_LT(above.y(), 50.0);  // rows count from the top
  const Eigen::Vector2d right = project(c, centre + 0.5 * Eigen::Vector3d::UnitY());
  EXPECT_GT(right.x(), 100.0);
  EXPECT_NEAR(right.y(), 50.0, 1e-9);
  // Points along the ray of a pixel project into that pixel's centre, at any depth.
  for (int i : {0, 17, 199})
    for (int j : {0, 42, 99})
      for (double s : {0.5, 3.0, 10.0}) {
        const Ray r = c.ray(i, j);
        const Eigen::Vector2d px = project(c, r.origin + s * r.direction);
        EXPECT_NEAR(px.x(), i + 0.5, 1e-9);
        EXPECT_NEAR(px.y(), j + 0.5, 1e-9);
      }
}

TEST(PinholeCamera, OrbitAzimuthAndElevation) {
  const Eigen::Vector3d centre(0, 0, 0);
  const PinholeCamera a = PinholeCamera::orbit(centre, 1.0, 90, 0, 64, 64);
  EXPECT_LT(((a.eye - centre).normalized() - Eigen::Vector3d::UnitY()).norm(), 1e-12);  // azimuth from +x towards +y
  const PinholeCamera e = PinholeCamera::orbit(centre, 1.0, 0, 30, 64, 64);
  EXPECT_NEAR((e.eye - centre).normalized().z(), std::sin(M_PI / 6), 1e-12);
  EXPECT_GT(e.up.z(), 0.0);                                                    // up stays on the side of world up
  const PinholeCamera top = PinholeCamera::orbit(centre, 1.0, 0, 90, 64, 64);  // looking straight down
  expectFrame(top);
  EXPECT_LT((top.forward + Eigen::Vector3d::UnitZ()).norm(), 1e-12);
  for (const PinholeCamera& c : {a, e, top}) {
    expectFrame(c);
    EXPECT_LT((c.forward - (centre - c.eye).normalized()).norm(), 1e-12);  // aimed at the centre
  }
}

TEST(PinholeCamera, FramesTheSphereInTheNarrowerSide) {
  const Eigen::Vector3d centre(3, 1, -2);
  const double radius = 2.0;
  for (const auto& wh : {std::pair<int, int>(240, 120), std::pair<int, int>(90, 180)}) {
    const PinholeCamera c = PinholeCamera::orbit(centre, radius, 30, 20, wh.first, wh.second, 40);
    // The eye is 1.05 r / sin(half) away, half the narrower side's angle: the silhouette's
    // angular radius asin(sin(half) / 1.05) just fits.
    const double aspect = double(wh.first) / wh.second;
    const double half = std::atan(c.tan_half_fov * std::min(1.0, aspect));
    EXPECT_NEAR((c.eye - centre).norm(), 1.05 * radius / std::sin(half), 1e-9);
    // Along the middle row and column count the pixels whose rays meet the sphere.
    int across = 0, down = 0;
    for (int i = 0; i < c.width; ++i) across += meetsSphere(c.ray(i, c.height / 2), centre, radius);
    for (int j = 0; j < c.height; ++j) down += meetsSphere(c.ray(c.width / 2, j), centre, radius);
    const double silhouette = std::tan(std::asin(std::sin(half) / 1.05));  // image-plane radius
    const double want_across = c.width * silhouette / (c.tan_half_fov * aspect);
    const double want_down = c.height * silhouette / c.tan_half_fov;
    std::printf("[ measured ] %dx%d: sphere %d px across (expected %.1f), %d px down (expected %.1f)\n", c.width,
                c.height, across, want_across, down, want_down);
    EXPECT_NEAR(across, want_across, 2.0);
    EXPECT_NEAR(down, want_down, 2.0);
    const int narrow = std::min(c.width, c.height);
    EXPECT_LT(std::max(across, down), narrow);        // fits, with a margin on both sides
    EXPECT_GT(std::min(across, down), 0.9 * narrow);  // and fills most of it
    // The corners of the image see past the sphere.
    EXPECT_FALSE(meetsSphere(c.ray(0, 0), centre, radius));
    EXPECT_FALSE(meetsSphere(c.ray(c.width - 1, c.height - 1), centre, radius));
  }
}

// The orbit under each up axis: image up is the projection of the axis, the eye sits at the
// elevation above the plane normal to it, and azimuth 0 / elevation 0 looks from the next
// cyclic axis (y up: from +z; x up: from +y), so that z up is the classic orbit.
TEST(PinholeCamera, OrbitUnderEveryUpAxis) {
  const Eigen::Vector3d centre(1, -2, 0.5);
  for (int k = 0; k < 3; ++k)
    for (int sign : {1, -1}) {
      const Eigen::Vector3d u = PinholeCamera::axis(k, sign);
      for (double elevation : {0.0, 20.0, -35.0, 80.0}) {
        const PinholeCamera c = PinholeCamera::orbit(centre, 1.0, 30, elevation, 32, 24, 30, u);
        expectFrame(c);
        const Eigen::Vector3d toward = (c.eye - centre).normalized();
        EXPECT_NEAR(std::asin(toward.dot(u)) * 180 / M_PI, elevation, 1e-9) << k << sign;
        // Image up is the up axis with its component along the view removed.
        const Eigen::Vector3d want = (u - u.dot(c.forward) * c.forward).normalized();
        EXPECT_LT((c.up - want).norm(), 1e-12) << k << sign << elevation;
      }
      const PinholeCamera front = PinholeCamera::orbit(centre, 1.0, 0, 0, 32, 24, 30, u);
      const Eigen::Vector3d from = (front.eye - centre).normalized();
      EXPECT_LT((from - PinholeCamera::axis((k + 1) % 3, 1)).norm(), 1e-12) << k << sign;
    }
  // z up is the default and the classic orbit.
  const PinholeCamera a = PinholeCamera::orbit(centre, 1.0, 40, 25, 32, 24, 30);
  const PinholeCamera b = PinholeCamera::orbit(centre, 1.0, 40, 25, 32, 24, 30, Eigen::Vector3d::UnitZ());
  EXPECT_EQ(a.eye, b.eye);
  EXPECT_EQ(a.up, b.up);
}

TEST(PinholeCamera, LookAtAimsAtTheTarget) {
  const Eigen::Vector3d eye(2, 3, 4), target(-1, 0.5, 1);
  const PinholeCamera c = PinholeCamera::lookAt(eye, target, Eigen::Vector3d::UnitY(), 33, 21, 45);
  expectFrame(c);
  EXPECT_LT((c.forward - (target - eye).normalized()).norm(), 1e-12);
  EXPECT_GT(c.up.y(), 0.5);
  EXPECT_NEAR(c.right.y(), 0.0, 1e-12);  // no roll about the view
  // The centre of an odd-sized image looks straight at the target.
  EXPECT_LT((c.ray(16, 10).direction - c.forward).norm(), 1e-12);
  // Looking straight along the up axis still gives a frame.
  expectFrame(PinholeCamera::lookAt(Eigen::Vector3d(0, 5, 0), Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitY(), 8, 8));
}

// A synthetic organized scan with known intrinsics: the fit recovers them, and the ray of
// every pixel passes through that pixel's point (the grid maps to the image in order).
TEST(PinholeCamera, SensorIntrinsicsFromTheOrganizedGrid) {
  const int w = 40, h = 30;
  const double fx = 52.0, fy = 50.5, cx = 19.25, cy = 14.75;
  std::vector<Eigen::Vector3d> pts(w * h);
  for (int j = 0; j < h; ++j)
    for (int i = 0; i < w; ++i) {
      const double z = 1.0 + 0.3 * std::sin(0.3 * i) + 0.2 * std::cos(0.2 * j);
      pts[j * w + i] = Eigen::Vector3d((i - cx) / fx * z, (j - cy) / fy * z, z);
      if ((i * 7 + j * 3) % 11 == 0) pts[j * w + i] = Eigen::Vector3d::Constant(std::nan(""));
    }
  PinholeCamera c;
  ASSERT_TRUE(PinholeCamera::sensor(pts, w, h, c));
  expectFrame(c);
  EXPECT_NEAR(c.fx, fx, 1e-9);
  EXPECT_NEAR(c.fy, fy, 1e-9);
  EXPECT_NEAR(c.cx, cx, 1e-9);
  EXPECT_NEAR(c.cy, cy, 1e-9);
  EXPECT_EQ(c.eye, Eigen::Vector3d::Zero());
  for (int j = 0; j < h; ++j)
    for (int i = 0; i < w; ++i) {
      const Eigen::Vector3d& p = pts[j * w + i];
      if (!p.allFinite()) continue;
      EXPECT_LT((c.ray(i, j).direction - p.normalized()).norm(), 1e-12) << i << " " << j;
    }
  // Too few points: false, and a usable default camera.
  std::vector<Eigen::Vector3d> none(w * h, Eigen::Vector3d::Constant(std::nan("")));
  EXPECT_FALSE(PinholeCamera::sensor(none, w, h, c));
  EXPECT_EQ(c.fx, 0.0);
  expectFrame(c);
}

}  // namespace
