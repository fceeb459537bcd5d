// Tests of pss/display/adaptive_display.h on the point set surface of a Fibonacci sphere
// against per-pixel ray casting of the same frames: the shaded image to a PSNR derived
// below, far fewer rays than pixels in the first view and fewer again in a second view that
// reuses the quad queue, the same output for any thread count, quads that straddle the
// silhouette split down to one pixel, the stricter backface rule, and the queue's limit.
#include <pss/display/adaptive_display.h>

#include <pss/common/exceptions.h>

#include <pcl/point_types.h>

#include "support/expect_invalid.h"
#include "support/samplers.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <memory>
#include <vector>

namespace {

const double kBase[3] = {0.85, 0.82, 0.75};  // pss_render's colours
const unsigned char kBackground[3] = {32, 32, 40};

struct Sphere {
  pss::PointSetSurface::ConstPtr surface;
  std::unique_ptr<pss::RayIntersection> caster;
  explicit Sphere(int threads = 0) {
    // 4000 samples on the unit sphere, about 0.056 apart; supports 0.2 (r* = 1 - h^2 / (12 R)).
    surface = std::make_shared<const pss::PointSetSurface>(
        pss::test::globalSamples(pss::test::fibonacciSphere(4000, 1.0), 0.2));
    pss::RayIntersectionOptions o;
    o.threads = threads;
    caster.reset(new pss::RayIntersection(surface, o));
  }
};

pss::PinholeCamera view(double azimuth, int size = 160) {
  return pss::PinholeCamera::orbit(Eigen::Vector3d::Zero(), 1.0, azimuth, 20.0, size, size);
}

/** The per-pixel rendering (pss_render's path) shaded as the sampler shades. */
std::vector<float> perPixel(const pss::RayIntersection& caster, const pss::PinholeCamera& camera,
                            std::vector<pss::RayHit>& hits) {
  const std::vector<pss::Ray> rays = camera.rays();
  caster.intersect(rays, hits);
  std::vector<float> light(rays.size(), std::nanf(""));
  for (std::size_t i = 0; i < rays.size(); ++i)
    if (hits[i].hit()) light[i] = float(0.15 + 0.85 * std::abs(hits[i].normal.dot(rays[i].direction)));
  return light;
}

/** The first view of the sphere from azimuth 30, with the per-pixel rendering of the same frame. */
struct FirstView {
  Sphere s;
  pss::PinholeCamera cam = view(30.0);
  pss::AdaptiveDisplaySampler sampler{*s.caster};
  pss::DisplayFrame f;
  std::vector<pss::RayHit> ref_hits;
  std::vector<float> ref;
  FirstView() : f(sampler.render(cam)), ref(perPixel(*s.caster, cam, ref_hits)) {}
};

double psnrOf(const std::vector<float>& a, const std::vector<float>& b) {
  return pss::psnr(pss::shadeRgb(a, kBase, kBackground), pss::shadeRgb(b, kBase, kBackground));
}

// The PSNR bound, from the validity rules alone. A pixel with its own ray is exact; one inside
// a valid quad takes the normal interpolated over the quad. The quad's centre normal is within
// centre_normal_angle (8 degrees) of the interpolation, and the interpolation error of a smooth
// surface is a bump that peaks at the centre: 16 u (1 - u) v (1 - v) times the peak, whose RMS
// over the quad is 16 / 30 of it. The grey level 255 b (a + (1 - a) |n . d|) (b <= 0.85, a =
// 0.15) moves by at most 255 x 0.85 x 0.85 sin(8 deg) = 25.6 levels, so the RMS over the image
// is at most 25.6 x 16 / 30 x sqrt(f), f the fraction of pixels drawn from quads. Shading each
// quad flat instead (each triangle with its first corner's normal) gave 34.3 dB on the first
// view: below kMinPsnr and far below kSpherePsnr, so both checks catch it.
double psnrBound(const pss::DisplayFrame& f) {
  double quad = 0;
  for (pss::PixelSource s : f.source) quad += s == pss::PixelSource::Quad || s == pss::PixelSource::Temporary;
  const double rms = 255.0 * 0.85 * 0.85 * std::sin(8.0 * M_PI / 180.0) * 16.0 / 30.0 * std::sqrt(quad / f.source.size());
  return 20.0 * std::log10(255.0 / rms);
}
constexpr double kMinPsnr = 35.0;  // the goal of issue 15, above the bound on these frames
// On this sphere the surface itself bounds more tightly: a drawn point q errs from the hit p on
// its ray by at most about epsilon (half a pixel footprint; the sagitta peaks at the centre,
// where the rule checks it), and the interpolated normal is near the radial direction of q, so
// the normal errs by |q - p| / R <= 0.5 / 75 rad (the sphere's radius is ~75 px here): at most
// 255 x 0.85 x 0.85 x 0.0067 = 1.2 levels, RMS <= 1.2 x 16 / 30 = 0.66: >= 51.7 dB.
constexpr double kSpherePsnr = 51.7;

TEST(AdaptiveDisplaySampler, FirstViewMatchesPerPixelRayCastingWithFarFewerRays) {
  const FirstView v;
  const pss::PinholeCamera& cam = v.cam;
  const pss::DisplayFrame& f = v.f;
  const std::vector<pss::RayHit>& ref_hits = v.ref_hits;
  const std::vector<float>& ref = v.ref;
  const double db = psnrOf(f.light, ref);
  const std::size_t pixels = std::size_t(cam.width) * cam.height;
  std::printf("first view: %zu rays for %zu pixels, PSNR %.2f dB (bound %.2f dB), %zu quads\n", f.rays.size(), pixels, db,
              psnrBound(f), f.new_quads);
  EXPECT_GE(db, psnrBound(f));
  EXPECT_GE(db, kMinPsnr);
  EXPECT_GE(db, kSpherePsnr);
  EXPECT_LT(f.rays.size() * 4, pixels) << f.rays.size() << " rays for " << pixels << " pixels";
  EXPECT_GT(f.new_quads, 0u);
  EXPECT_EQ(f.reused_quads, 0u);
  EXPECT_EQ(v.sampler.queue().size(), f.new_quads);
  // Every ray was cast once, at its own pixel, and agrees with the per-pixel rendering.
  std::vector<int> seen(pixels, 0);
  for (const pss::DisplayRay& r : f.rays) {
    const std::size_t k = std::size_t(r.y) * cam.width + r.x;
    EXPECT_EQ(++seen[k], 1);
    EXPECT_EQ(r.hit.hit(), ref_hits[k].hit());
    if (r.hit.hit()) EXPECT_NEAR(r.hit.t, ref_hits[k].t, 1e-9);
  }
  // Background agrees pixel for pixel: no quad reaches beyond the silhouette.
  std::size_t hit_miss = 0;
  for (std::size_t k = 0; k < pixels; ++k) hit_miss += std::isnan(f.light[k]) != std::isnan(ref[k]);
  EXPECT_EQ(hit_miss, 0u);
}

TEST(AdaptiveDisplaySampler, ASecondViewReusesTheQueueAndCastsFewerRays) {
  const Sphere s;
  pss::AdaptiveDisplaySampler sampler(*s.caster);
  const pss::DisplayFrame first = sampler.render(view(30.0));
  const pss::PinholeCamera cam = view(35.0);
  const pss::DisplayFrame second = sampler.render(cam);
  std::vector<pss::RayHit> ref_hits;
  const std::vector<float> ref = perPixel(*s.caster, cam, ref_hits);
  EXPECT_GT(second.reused_quads, first.new_quads / 2);
  EXPECT_LT(second.rays.size() * 2, first.rays.size()) << second.rays.size() << " vs " << first.rays.size();
  const double db = psnrOf(second.light, ref);
  std::printf("second view: %zu rays (first %zu), PSNR %.2f dB (bound %.2f dB), %zu reused quads\n", second.rays.size(),
              first.rays.size(), db, psnrBound(second), second.reused_quads);
  EXPECT_GE(db, psnrBound(second));
  EXPECT_GE(db, kMinPsnr);
  EXPECT_GE(db, kSpherePsnr);
  EXPECT_EQ(sampler.queue().size(), first.new_quads + second.new_quads);
}

TEST(AdaptiveDisplaySampler, TheOutputIsTheSameForOneAndTwoThreads) {
  const Sphere s1(1), s2(2);
  pss::DisplayOptions o1, o2;
  o1.threads = 1, o2.threads = 2;
  pss::AdaptiveDisplaySampler a(*s1.caster, o1), b(*s2.caster, o2);
  for (double azimuth : {30.0, 40.0}) {
    const pss::DisplayFrame fa = a.render(view(azimuth)), fb = b.render(view(azimuth));
    ASSERT_EQ(fa.rays.size(), fb.rays.size());
    for (std::size_t i = 0; i < fa.rays.size(); ++i) {
      EXPECT_EQ(fa.rays[i].x, fb.rays[i].x);
      EXPECT_EQ(fa.rays[i].y, fb.rays[i].y);
      EXPECT_EQ(std::memcmp(&fa.rays[i].hit.t, &fb.rays[i].hit.t, sizeof(double)), 0);
    }
    ASSERT_EQ(fa.quads.size(), fb.quads.size());
    for (std::size_t i = 0; i < fa.quads.size(); ++i)
      for (int k = 0; k < 4; ++k) EXPECT_EQ(fa.quads[i].corner[k], fb.quads[i].corner[k]);
    ASSERT_EQ(fa.light.size(), fb.light.size());
    EXPECT_EQ(std::memcmp(fa.light.data(), fb.light.data(), fa.light.size() * sizeof(float)), 0);
  }
}

TEST(AdaptiveDisplaySampler, QuadsThatStraddleTheSilhouetteSplitDownToOnePixel) {
  const FirstView v;
  const pss::PinholeCamera& cam = v.cam;
  const pss::DisplayFrame& f = v.f;
  const std::vector<pss::RayHit>& ref_hits = v.ref_hits;
  std::size_t one_pixel = 0, largest = 0;
  for (const pss::DisplayQuad& q : f.quads) {
    // No valid quad holds a pixel whose own ray misses.
    for (int y = q.y0; y <= q.y1; ++y)
      for (int x = q.x0; x <= q.x1; ++x) ASSERT_TRUE(ref_hits[std::size_t(y) * cam.width + x].hit());
    const int side = std::max(q.x1 - q.x0, q.y1 - q.y0);
    one_pixel += side == 1;
    largest = std::max<std::size_t>(largest, side);
  }
  EXPECT_GT(one_pixel, 0u);
  EXPECT_GE(largest, 8u);  // the sagitta of a 16 px diagonal on this 75 px sphere is 0.85 px > epsilon
  // Every hit pixel next to a missed one has its own ray: the silhouette was refined to pixels.
  std::vector<char> cast(ref_hits.size(), 0);
  for (const pss::DisplayRay& r : f.rays) cast[std::size_t(r.y) * cam.width + r.x] = 1;
  for (int y = 1; y + 1 < cam.height; ++y)
    for (int x = 1; x + 1 < cam.width; ++x) {
      const std::size_t k = std::size_t(y) * cam.width + x;
      if (ref_hits[k].hit() && (!ref_hits[k - 1].hit() || !ref_hits[k + 1].hit())) EXPECT_TRUE(cast[k]) << x << " " << y;
    }
}

TEST(AdaptiveDisplaySampler, QuadsWithACornerNormalFacingAwayAreNotDrawn) {
  const Sphere s;
  pss::AdaptiveDisplaySampler sampler(*s.caster);
  sampler.render(view(30.0));
  const pss::PinholeCamera back = view(120.0);  // 90 degrees on: part of the queue now faces away
  std::size_t away = 0;
  for (const pss::DisplayQuad& q : sampler.queue()) away += pss::facesAway(q, back.eye);
  ASSERT_GT(away, 0u);
  const pss::DisplayFrame f = sampler.render(back);
  for (std::size_t i = 0; i < f.reused_quads; ++i) EXPECT_FALSE(pss::facesAway(f.quads[i], back.eye));
  std::vector<pss::RayHit> ref_hits;
  EXPECT_GE(psnrOf(f.light, perPixel(*s.caster, back, ref_hits)), kMinPsnr);
}

TEST(AdaptiveDisplaySampler, TheQueueKeepsItsSizeLimit) {
  const Sphere s;
  pss::DisplayOptions o;
  o.max_queue = 50;
  pss::AdaptiveDisplaySampler sampler(*s.caster, o);
  const pss::DisplayFrame f = sampler.render(view(30.0));
  EXPECT_GT(f.new_quads, 50u);
  EXPECT_EQ(sampler.queue().size(), 50u);
  sampler.clear();
  EXPECT_TRUE(sampler.queue().empty());
}

// The bounds of the supports (their screen rectangles) make the rays outside them
// known misses: the same image, the same hits, and no ray cast where every volume is missed.
TEST(AdaptiveDisplaySampler, RaysOutsideTheBoundsOfTheSupportsAreNotCast) {
  const Sphere s;
  // Framed as a sphere of radius 3: the unit sphere (supports to 1.2) fills the middle ninth.
  const pss::PinholeCamera cam = pss::PinholeCamera::orbit(Eigen::Vector3d::Zero(), 3.0, 30.0, 20.0, 160, 160);
  pss::DisplayOptions off;
  off.cull_by_bounds = false;
  pss::AdaptiveDisplaySampler culled(*s.caster), plain(*s.caster, off);
  const pss::DisplayFrame a = culled.render(cam), b = plain.render(cam);
  std::vector<pss::RayHit> ref_hits;
  const std::vector<float> ref = perPixel(*s.caster, cam, ref_hits);
  // Rays that meet no volume (misses with no segment) are what the culling drops.
  std::size_t hits_a = 0, hits_b = 0, clean_a = 0, clean_b = 0;
  for (const pss::DisplayRay& r : a.rays) {
    hits_a += r.hit.hit(), clean_a += !r.hit.hit() && r.hit.segments == 0;
    EXPECT_EQ(r.hit.hit(), ref_hits[std::size_t(r.y) * cam.width + r.x].hit());
  }
  for (const pss::DisplayRay& r : b.rays) hits_b += r.hit.hit(), clean_b += !r.hit.hit() && r.hit.segments == 0;
  std::printf("bounds culling: %zu rays (%zu meeting no volume), %zu (%zu) without\n", a.rays.size(), clean_a,
              b.rays.size(), clean_b);
  EXPECT_EQ(hits_a, hits_b);  // only misses were dropped
  EXPECT_EQ(a.rays.size() + (clean_b - clean_a), b.rays.size());
  // Most of this view is background: the rays outside the support balls' rectangles go; those
  // inside that miss the caster's volumes (slab-cut, thinner than the balls) stay (238 of 436
  // when this was written).
  EXPECT_GT(clean_b, 100u);
  EXPECT_LT(clean_a * 10, clean_b * 7) << clean_a << " vs " << clean_b;
  ASSERT_EQ(a.light.size(), b.light.size());
  for (std::size_t k = 0; k < a.light.size(); ++k) {
    EXPECT_EQ(std::isnan(a.light[k]), std::isnan(ref[k])) << k;
    if (!std::isnan(a.light[k])) EXPECT_EQ(a.light[k], b.light[k]) << k;
  }
  // Looking away, every box is behind the eye: no ray at all.
  pss::PinholeCamera away = view(30.0, 64);
  away.forward = -away.forward, away.right = -away.right;
  pss::AdaptiveDisplaySampler fresh(*s.caster);
  EXPECT_EQ(fresh.render(away).rays.size(), 0u);
}

// A square patch of the plane z = 0 ends where its off-center value reaches the limit
// (section 6): quads with a ray near that boundary stay at most boundary_size pixels, so they
// do not reach past the surface; without the rule larger ones form there.
TEST(AdaptiveDisplaySampler, QuadsNearTheBoundaryOfABoundedSurfaceStaySmall) {
  const pss::PointSetSurface::ConstPtr patch =
      std::make_shared<const pss::PointSetSurface>(pss::test::globalSamples(pss::test::planeGrid(-1, 1, -1, 1, 0.05), 0.15));
  const pss::RayIntersection caster(patch);
  const pss::PinholeCamera cam = pss::PinholeCamera::orbit(Eigen::Vector3d::Zero(), 1.3, 30.0, 50.0, 160, 160);
  const double limit = 0.6 * (1.0 - patch->options().off_center_epsilon);
  pss::DisplayOptions off;
  off.boundary_off_center = 1.5;  // above the limit itself: off
  std::size_t large_boundary[2] = {0, 0}, overshoot[2] = {0, 0};
  std::vector<pss::RayHit> ref_hits;
  const std::vector<float> ref = perPixel(caster, cam, ref_hits);
  for (int rule = 0; rule < 2; ++rule) {
    pss::AdaptiveDisplaySampler sampler(caster, rule ? pss::DisplayOptions() : off);
    const pss::DisplayFrame f = sampler.render(cam);
    for (const pss::DisplayQuad& q : f.quads) {
      double top = 0;  // the largest off-center value of the quad's corners
      for (int k = 0; k < 4; ++k) top = std::max(top, patch->evaluate(q.corner[k]).off_center);
      large_boundary[rule] += top > limit && std::max(q.x1 - q.x0, q.y1 - q.y0) > 2;
    }
    for (std::size_t k = 0; k < ref.size(); ++k) overshoot[rule] += !std::isnan(f.light[k]) && std::isnan(ref[k]);
  }
  std::printf("quads > 2 px near the boundary: %zu without the rule, %zu with; overshooting pixels %zu, %zu\n",
              large_boundary[0], large_boundary[1], overshoot[0], overshoot[1]);
  EXPECT_GT(large_boundary[0], 0u);
  EXPECT_EQ(large_boundary[1], 0u);
  EXPECT_LE(overshoot[1], overshoot[0]);
}

TEST(AdaptiveDisplaySampler, AViewWithoutTheSurfaceIsBackgroundOnly) {
  const Sphere s;
  pss::AdaptiveDisplaySampler sampler(*s.caster);
  pss::PinholeCamera cam = view(30.0, 64);
  cam.forward = -cam.forward, cam.right = -cam.right;  // looking away
  const pss::DisplayFrame f = sampler.render(cam);
  EXPECT_EQ(f.new_quads, 0u);
  for (float v : f.light) EXPECT_TRUE(std::isnan(v));
  EXPECT_LT(f.rays.size(), 64u * 64u / 16u);
}

TEST(AdaptiveDisplaySampler, InvalidOptionsAndImagesThrow) {
  const Sphere s;
  pss::DisplayOptions o;
  o.root_size = 0;
  pss::test::expectInvalid([&] { pss::AdaptiveDisplaySampler(*s.caster, o); }, "root_size");
  o = pss::DisplayOptions();
  o.epsilon_pixels = 0;
  pss::test::expectInvalid([&] { pss::AdaptiveDisplaySampler(*s.caster, o); }, "epsilon_pixels");
  o = pss::DisplayOptions();
  o.max_queue = 0;
  pss::test::expectInvalid([&] { pss::AdaptiveDisplaySampler(*s.caster, o); }, "max_queue");
  pss::AdaptiveDisplaySampler sampler(*s.caster);
  pss::test::expectInvalid([&] { sampler.render(view(0.0, 1)); }, "1 x 1");
  pss::test::expectInvalid([&] { pss::psnr({1, 2}, {1}); }, "psnr");
}

}  // namespace
