// Suite "render": primary rays against the point set surface (pss::RayIntersection, plane
// iteration) at 512 x 512, on the noisy sphere and torus of the projection suite (same samplers,
// sigma 0.003, support radius 0.05). Rays per second count every primary ray cast, misses
// included; the camera frames the cloud's bounding sphere as pss_render does (azimuth 30,
// elevation 20 degrees, field of view 30 degrees): about 60 % of the rays hit the sphere,
// 30 % the torus. Cases without a suffix use positions only, as the projection
// suite (support spheres as volumes); "_normals" cases keep the samplers' normals (slab-cut
// discs as volumes). At the largest thread count, render_shadows repeats the frame with one
// key light (pss_render -shadows: from above left, behind the camera) and a shadow ray from
// every lit hit (pss::RayTracer); rays_per_s counts primary rays, as above, and ratio is that
// speed over the plain frame's (the goal of issue 17: at least 0.6).
#include "bench_common.h"

#include <pss/surface/pinhole_camera.h>
#include <pss/surface/point_set_surface.h>
#include <pss/surface/ray_intersection.h>
#include <pss/surface/ray_tracing.h>
#include "support/samplers.h"

#include <omp.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

namespace pss {
namespace bench {
namespace {

struct RenderCase {
  std::string name;
  pcl::PointCloud<pcl::PointNormal> cloud;
  bool normals;
};

PointSetSurface::ConstPtr surfaceOf(const RenderCase& c, double radius) {
  SurfaceSamples s;
  for (const auto& p : c.cloud) {
    s.positions.emplace_back(p.x, p.y, p.z);
    if (c.normals) s.normals.emplace_back(p.normal_x, p.normal_y, p.normal_z);
  }
  s.mode = SupportMode::Global;
  s.radius = radius;
  return std::make_shared<const PointSetSurface>(s);
}

}  // namespace

int runRender(int argc, char** argv) {
  const SuiteOptions so = parseSuiteOptions(argc, argv);
  const bool quick = so.quick;
  const std::string only = so.only;
  const int repeats = so.repeats;
  const double radius = 0.05;
  const double sigma = 0.003;
  const std::size_t scale = quick ? 10 : 1;
  const int width = 512, height = 512;
  std::vector<RenderCase> cases;
  const auto sphere = pss::test::sphere(100000 / scale, 1.0, sigma, 1);
  const auto torus = pss::test::torus(200000 / scale, 1.0, 0.3, sigma, 2);
  cases.push_back({"sphere", sphere, false});
  cases.push_back({"torus", torus, false});
  cases.push_back({"sphere_normals", sphere, true});
  cases.push_back({"torus_normals", torus, true});

  const int all = omp_get_num_procs();
  std::vector<int> thread_counts = {1};
  if (all > 1) thread_counts.push_back(all);
  for (const RenderCase& c : cases) {
    if (!only.empty() && c.name != only) continue;
    const double b0 = now();
    const PointSetSurface::ConstPtr surface = surfaceOf(c, radius);
    const RayIntersection probe(surface);
    const double build_s = now() - b0;
    Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e300), hi = -lo;
    for (const auto& p : c.cloud) {
      lo = lo.cwiseMin(Eigen::Vector3d(p.x, p.y, p.z));
      hi = hi.cwiseMax(Eigen::Vector3d(p.x, p.y, p.z));
    }
    // Framing as pss_render: the smallest sphere about the box centre that holds the cloud.
    const Eigen::Vector3d centre = 0.5 * (lo + hi);
    double bound = 0.0;
    for (const auto& p : c.cloud) bound = std::max(bound, (Eigen::Vector3d(p.x, p.y, p.z) - centre).norm());
    const PinholeCamera camera = PinholeCamera::orbit(centre, bound, 30.0, 20.0, width, height);
    const std::vector<Ray> rays = camera.rays();
    for (int t : thread_counts) {
      RayIntersectionOptions o;
      o.threads = t;
      const RayIntersection caster(surface, o);
      std::vector<RayHit> hits;
      // The best of the repeats, in seconds.
      const auto bestTime = [&](auto&& work) {
        double b = 1e300;
        for (int k = 0; k < repeats; ++k) {
          const double t0 = now();
          work();
          b = std::min(b, now() - t0);
        }
        return b;
      };
      const double best = bestTime([&] { caster.intersect(rays, hits); });
      std::vector<int> iterations;
      for (const RayHit& h : hits)
        if (h.hit()) iterations.push_back(h.iterations);
      std::sort(iterations.begin(), iterations.end());
      const double med = iterations.empty() ? std::nan("") : double(iterations[iterations.size() / 2]);
      std::printf("BENCH render case=%s width=%d height=%d rays_per_s=%s median_iterations=%s threads=%d\n",
                  c.name.c_str(), width, height, fmt(double(rays.size()) / best, 6).c_str(), fmt(med, 3).c_str(), t);
      std::printf("BENCH render_detail case=%s threads=%d points=%zu hits=%zu build_s=%s render_s=%s\n", c.name.c_str(),
                  t, c.cloud.size(), iterations.size(), fmt(build_s).c_str(), fmt(best).c_str());
      std::fflush(stdout);
      if (t != thread_counts.back()) continue;
      RayTracingOptions to;
      to.lights = {{(1.0 * camera.up - 0.6 * camera.right - 0.8 * camera.forward).normalized(), 1.0}};
      to.shadows = true;
      const RayTracer tracer(caster, to);
      std::vector<TracedShade> shades;
      const double best_shadow = bestTime([&] { tracer.trace(rays, hits, shades); });
      std::size_t lit_hits = 0, shadowed = 0;
      for (std::size_t k = 0; k < hits.size(); ++k)
        if (hits[k].hit()) ++lit_hits, shadowed += shades[k].shadowed != 0;
      std::printf("BENCH render_shadows case=%s width=%d height=%d rays_per_s=%s ratio=%s shadowed=%s threads=%d\n",
                  c.name.c_str(), width, height, fmt(double(rays.size()) / best_shadow, 6).c_str(),
                  fmt(best / best_shadow, 3).c_str(), fmt(lit_hits ? double(shadowed) / lit_hits : 0.0, 3).c_str(), t);
      std::fflush(stdout);
    }
  }
  return 0;
}

}  // namespace bench
}  // namespace pss
