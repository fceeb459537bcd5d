// Tests of pss/display/quad_raster.h: projection inverts PinholeCamera::ray, a quad made in a
// view covers exactly the pixel centres of its footprint with perspective-correct depth, a quad
// seen from behind is culled by its winding, and the stricter rule drops a quad as soon as one
// corner normal faces away.
#include <pss/display/quad_raster.h>

#include <gtest/gtest.h>

#include <cmath>

namespace {

pss::PinholeCamera camera() {
  return pss::PinholeCamera::lookAt(Eigen::Vector3d(0, 0, 5), Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitY(), 64, 48);
}

/** The quad of pixel centres x0..x1, y0..y1 of \a cam on the plane z = 0, normals +z. */
pss::DisplayQuad planeQuad(const pss::PinholeCamera& cam, int x0, int y0, int x1, int y1) {
  pss::DisplayQuad q;
  const int xs[4] = {x0, x1, x1, x0}, ys[4] = {y0, y0, y1, y1};
  for (int k = 0; k < 4; ++k) {
    const pss::Ray r = cam.ray(xs[k], ys[k]);
    q.corner[k] = r.origin + (-r.origin.z() / r.direction.z()) * r.direction;
    q.normal[k] = Eigen::Vector3d::UnitZ();
  }
  q.x0 = x0, q.y0 = y0, q.x1 = x1, q.y1 = y1;
  return q;
}

TEST(QuadRaster, ProjectionInvertsTheCameraRays) {
  pss::PinholeCamera cams[2] = {camera(), camera()};
  cams[1].fx = 50, cams[1].fy = 52, cams[1].cx = 30.5, cams[1].cy = 20.25;  // intrinsics
  for (const pss::PinholeCamera& c : cams)
    for (int j : {0, 7, 47})
      for (int i : {0, 13, 63}) {
        const pss::Ray r = c.ray(i, j);
        Eigen::Vector2d px;
        double depth = 0;
        ASSERT_TRUE(pss::projectPoint(c, r.origin + 3.0 * r.direction, px, depth));
        EXPECT_NEAR(px.x(), i, 1e-9);
        EXPECT_NEAR(px.y(), j, 1e-9);
        EXPECT_NEAR(depth, 3.0 * r.direction.dot(c.forward), 1e-12);
      }
  Eigen::Vector2d px;
  double depth = 0;
  EXPECT_FALSE(pss::projectPoint(cams[0], Eigen::Vector3d(0, 0, 6), px, depth));  // behind the eye
}

TEST(QuadRaster, AQuadCoversItsFootprintWithPerspectiveCorrectDepth) {
  const pss::PinholeCamera cam = camera();
  const pss::DisplayQuad q = planeQuad(cam, 10, 5, 26, 21);
  pss::TestMap map(cam.width, cam.height);
  EXPECT_EQ(pss::rasterizeQuad(q, cam, 7, map), 17u * 17u);  // the diagonal once: a tie keeps the first triangle
  for (int y = 0; y < cam.height; ++y)
    for (int x = 0; x < cam.width; ++x) {
      const bool inside = x >= 10 && x <= 26 && y >= 5 && y <= 21;
      ASSERT_EQ(map.covered(x, y), inside) << x << " " << y;
      if (!inside) continue;
      const std::size_t k = std::size_t(y) * cam.width + x;
      EXPECT_EQ(map.quad[k], 7);
      const pss::Ray r = cam.ray(x, y);
      const double exact = 5.0 / -r.direction.z() * r.direction.dot(cam.forward);  // the plane along the ray
      EXPECT_NEAR(map.depth[k], exact, 1e-5);
      EXPECT_NEAR(map.normal[k].z(), 1.0f, 1e-6f);
    }
}

TEST(QuadRaster, BackFacingWindingIsCulledAndTheStricterRuleDropsOneBadCorner) {
  const pss::PinholeCamera cam = camera();
  pss::DisplayQuad q = planeQuad(cam, 10, 5, 26, 21);
  EXPECT_FALSE(pss::facesAway(q, cam.eye));
  // Seen from below the plane the winding reverses: nothing is drawn.
  const pss::PinholeCamera below =
      pss::PinholeCamera::lookAt(Eigen::Vector3d(0, 0, -5), Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitY(), 64, 48);
  pss::TestMap map(cam.width, cam.height);
  EXPECT_EQ(pss::rasterizeQuad(q, below, 0, map), 0u);
  EXPECT_TRUE(pss::facesAway(q, below.eye));
  // One corner normal turned away (the other three face the eye): the stricter rule drops it,
  // while the winding alone would draw it.
  q.normal[2] = Eigen::Vector3d(0, 0.3, -1).normalized();
  EXPECT_TRUE(pss::facesAway(q, cam.eye));
  EXPECT_GT(pss::rasterizeQuad(q, cam, 0, map), 0u);
}

TEST(QuadRaster, TheNearerQuadWins) {
  const pss::PinholeCamera cam = camera();
  pss::DisplayQuad far = planeQuad(cam, 0, 0, 40, 40), near = planeQuad(cam, 20, 20, 30, 30);
  for (Eigen::Vector3d& c : near.corner) c = cam.eye + 0.5 * (c - cam.eye);
  pss::TestMap map(cam.width, cam.height);
  pss::rasterizeQuad(near, cam, 1, map);
  pss::rasterizeQuad(far, cam, 0, map);
  EXPECT_EQ(map.quad[std::size_t(25) * cam.width + 25], 1);
  EXPECT_EQ(map.quad[std::size_t(10) * cam.width + 10], 0);
}

}  // namespace
