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
//
// render_quality (issue 17): the same frame rendered by the fast path (the defaults: plane
// iteration over the occupancy grid) and by the reference (RayOperator::Marching: fine steps
// of RayIntersectionOptions::march_step (0.05) x the 10 % quantile of the smallest support
// half-axes, through every merged segment of the hierarchy,
// bracketed refinement, the same validity rules), on the sphere and the torus (global radius
// 0.05) and on bun_zipper and cturtle from the shared data (radii chosen from the data, as
// pss_render), each also with the covariance ellipsoids of pss_ellipsoids (k 16, 8 sectors).
// -no_safeguards: the fast path without march_failed_runs and front_restart (the state before
// issue 17). A pixel differs when hit and miss differ, when both hit at depths more than 1e-3 h apart
// (h the typical support radius; both paths refine to 1e-4 of the local radius), or when the
// grey level of pss_render's shading (255 (0.15 + 0.85 |n^T d|)) differs by more than 4.
#include "bench_common.h"

#include <pss/ellipsoids/covariance_ellipsoid_estimation.h>
#include <pss/io/cloud_io.h>
#include <pss/surface/pinhole_camera.h>
#include <pss/surface/point_set_surface.h>
#include <pss/surface/ray_intersection.h>
#include <pss/surface/ray_tracing.h>
#include <pss/surface/support_setup.h>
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

PinholeCamera frame(const std::vector<Eigen::Vector3d>& positions, int width, int height) {
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e300), hi = -lo;
  for (const Eigen::Vector3d& p : positions) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
  // Framing as pss_render: the smallest sphere about the box centre that holds the cloud.
  const Eigen::Vector3d centre = 0.5 * (lo + hi);
  double bound = 0.0;
  for (const Eigen::Vector3d& p : positions) bound = std::max(bound, (p - centre).norm());
  return PinholeCamera::orbit(centre, bound, 30.0, 20.0, width, height);
}

/** The grey level of pss_render's headlight shading (base colour white). */
int grey(const RayHit& h, const Eigen::Vector3d& d) {
  if (!h.hit()) return -1;
  return int(std::lround(255.0 * (0.15 + 0.85 * std::abs(h.normal.dot(d.normalized())))));
}

/** One render_quality case: the fast path against the reference on the same frame. */
void renderQuality(const std::string& name, const SurfaceSamples& samples, int width, int height, int repeats,
                   int diagnose, bool safeguards) {
  const PointSetSurface::ConstPtr surface = std::make_shared<const PointSetSurface>(samples);
  const PinholeCamera camera = frame(samples.positions, width, height);
  const std::vector<Ray> rays = camera.rays();
  RayIntersectionOptions fast_o, ref_o;
  if (!safeguards) fast_o.march_failed_runs = fast_o.front_restart = false;
  ref_o.method = RayOperator::Marching;
  const RayIntersection fast(surface, fast_o), ref(surface, ref_o);
  std::vector<RayHit> a, b;
  double best = 1e300, best_ref = 1e300;
  double best_cpu = 1e300;
  for (int k = 0; k < repeats; ++k) {
    const double t0 = now(), c0 = cpuSeconds();
    fast.intersect(rays, a);
    best = std::min(best, now() - t0);
    best_cpu = std::min(best_cpu, cpuSeconds() - c0);
  }
  {
    const double t0 = now();
    ref.intersect(rays, b);
    best_ref = now() - t0;
  }
  const double h = surface->typicalRadius();
  std::size_t hit_miss = 0, fast_only = 0, depth = 0, shade = 0, hits = 0;
  double evaluations = 0.0;  // RayHit::iterations: the hit's segment, or all segments of a miss
  for (std::size_t i = 0; i < rays.size(); ++i) {
    evaluations += a[i].iterations;
    hits += b[i].hit();
    if (a[i].hit() != b[i].hit()) {
      ++hit_miss;
      fast_only += a[i].hit();
    } else if (a[i].hit() && std::abs(a[i].t - b[i].t) > 1e-3 * h) {
      ++depth;
    } else if (std::abs(grey(a[i], rays[i].direction) - grey(b[i], rays[i].direction)) > 4) {
      ++shade;
    }
  }
  const double n = double(rays.size());
  if (diagnose > 0) {
    // Which heuristic of the fast path makes the difference: the differing pixels again with
    // one of them switched off.
    auto differs = [&](const RayHit& x, const RayHit& y, const Eigen::Vector3d& d) {
      if (x.hit() != y.hit()) return true;
      if (x.hit() && std::abs(x.t - y.t) > 1e-3 * h) return true;
      return std::abs(grey(x, d) - grey(y, d)) > 4;
    };
    RayIntersectionOptions no_skip, no_grid, no_estimate;
    no_skip.skip_far_runs = false;
    no_grid.use_grid = false;
    no_estimate.start_from_estimate = false;
    const RayIntersection c_skip(surface, no_skip), c_grid(surface, no_grid), c_est(surface, no_estimate);
    int shown_hm = 0, shown_depth = 0;
    std::size_t fixed_skip = 0, fixed_grid = 0, fixed_est = 0, total = 0, nearer = 0;
    for (std::size_t i = 0; i < rays.size(); ++i) {
      const Eigen::Vector3d& d = rays[i].direction;
      if (!differs(a[i], b[i], d)) continue;
      ++total;
      const RayHit hs = c_skip.intersect(rays[i]), hg = c_grid.intersect(rays[i]), he = c_est.intersect(rays[i]);
      fixed_skip += !differs(hs, b[i], d);
      fixed_grid += !differs(hg, b[i], d);
      fixed_est += !differs(he, b[i], d);
      nearer += a[i].hit() && b[i].hit() && a[i].t < b[i].t;
      int& shown = a[i].hit() == b[i].hit() ? shown_depth : shown_hm;
      if (shown < diagnose) {
        // What the surface says at both hits: samples, total weight W and off-center value
        // (isolated roots in the outermost shell of the supports have W << 1, math.md section 6).
        auto at = [&](const RayHit& x) {
          if (!x.hit()) return std::string("none");
          const SurfaceEvaluation e = surface->evaluate(x.point);
          char buf[96];
          std::snprintf(buf, sizeof(buf), "neighbours %d W %.3g off-center %.3f", e.neighbors, e.weight_sum, e.off_center);
          return std::string(buf);
        };
        std::printf("  at the hits: fast %s | ref %s\n", at(a[i]).c_str(), at(b[i]).c_str());
      }
      if (shown++ < diagnose)
        std::printf("  pixel %zu %zu: cos fast %.3f ref %.3f fast %s t=%.9g seg=%d it=%d | ref %s t=%.9g | no_skip %s t=%.9g | bvh %s t=%.9g | "
                    "t_in %s t=%.9g\n",
                    i % std::size_t(width), i / std::size_t(width), a[i].hit() ? std::abs(a[i].normal.dot(d)) : -1.0,
                    b[i].hit() ? std::abs(b[i].normal.dot(d)) : -1.0, toString(a[i].status), a[i].t, a[i].segments,
                    a[i].iterations, toString(b[i].status), b[i].t, toString(hs.status), hs.t, toString(hg.status),
                    hg.t, toString(he.status), he.t);
    }
    std::printf("  differing %zu (fast nearer %zu): agree without skip_far_runs %zu, with the hierarchy %zu, from t_in %zu\n",
                total, nearer, fixed_skip, fixed_grid, fixed_est);
  }
  std::printf("BENCH render_quality case=%s width=%d height=%d differing_pixels=%s reference=march rays_per_s=%s "
              "reference_rays_per_s=%s\n",
              name.c_str(), width, height, fmt(double(hit_miss + depth + shade) / n, 3).c_str(),
              fmt(n / best, 6).c_str(), fmt(n / best_ref, 6).c_str());
  std::printf("BENCH render_quality_detail case=%s points=%zu reference_hits=%zu hit_miss=%zu (fast only %zu) "
              "depth=%zu grey=%zu threads=%d cpu_s=%s evaluations_per_ray=%s\n",
              name.c_str(), samples.size(), hits, hit_miss, fast_only, depth, shade, omp_get_max_threads(), fmt(best_cpu).c_str(),
              fmt(evaluations / n).c_str());
  std::fflush(stdout);
}

/** The samples of \a cloud as pss_render takes them: the file's own supports (ellipsoids), or
 *  radii chosen from the data (or the global \a radius when > 0). */
template <typename PointT>
SurfaceSamples toolSamples(const pcl::PointCloud<PointT>& cloud, double radius) {
  SupportSetup setup;
  setup.radius = radius;
  SampleExtraction ex;
  return setupSupports(cloud, nullptr, setup, ex);
}

/** The covariance ellipsoids of pss_ellipsoids (k 16, 8 sectors) of \a cloud. */
pcl::PointCloud<PointEllipsoid>::Ptr ellipsoidsOf(const pcl::PointCloud<pcl::PointXYZ>::Ptr& cloud) {
  CovarianceEllipsoidEstimation<pcl::PointXYZ> est;
  est.setInputCloud(cloud);
  est.setKSearch(16);
  CovarianceEllipsoidOptions o;
  o.sectors = 8;
  est.setOptions(o);
  pcl::PointCloud<PointEllipsoid>::Ptr out(new pcl::PointCloud<PointEllipsoid>);
  est.compute(*out);
  return out;
}

void runRenderQuality(const std::string& only, bool quick, int repeats, int diagnose, bool safeguards) {
  const int size = quick ? 128 : 512;
  struct Scan {
    std::string name;
    pcl::PointCloud<pcl::PointXYZ>::Ptr cloud;
    double radius;
  };
  std::vector<Scan> scans;
  const std::size_t scale = quick ? 10 : 1;
  auto positions = [](const pcl::PointCloud<pcl::PointNormal>& c) {
    pcl::PointCloud<pcl::PointXYZ>::Ptr out(new pcl::PointCloud<pcl::PointXYZ>);
    for (const auto& p : c) out->push_back(pcl::PointXYZ(p.x, p.y, p.z));
    return out;
  };
  scans.push_back({"sphere", positions(pss::test::sphere(100000 / scale, 1.0, 0.003, 1)), 0.05});
  scans.push_back({"torus", positions(pss::test::torus(200000 / scale, 1.0, 0.3, 0.003, 2)), 0.05});
  const std::string shared = sharedDataDir();
  for (const std::string file : {"stanford/bun_zipper.ply", "pcl/cturtle.pcd"}) {
    const std::string name = file.substr(file.find('/') + 1, file.find('.') - file.find('/') - 1);
    if (!only.empty() && only != name && only != name + "_ellipsoids") continue;
    if (shared.empty()) {
      std::printf("BENCH render_quality case=%s skipped (no shared data directory)\n", name.c_str());
      continue;
    }
    try {
      pcl::PointCloud<pcl::PointXYZ> raw;
      pss::io::loadCloud(shared + "/" + file, raw);
      pcl::PointCloud<pcl::PointXYZ>::Ptr finite(new pcl::PointCloud<pcl::PointXYZ>);
      for (const auto& p : raw)
        if (std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z)) finite->push_back(p);
      scans.push_back({name, finite, 0.0});
    } catch (const std::exception& e) {
      std::printf("BENCH render_quality case=%s skipped (%s)\n", name.c_str(), e.what());
    }
  }
  for (const Scan& s : scans) {
    if (only.empty() || only == s.name) renderQuality(s.name, toolSamples(*s.cloud, s.radius), size, size, repeats, diagnose, safeguards);
    const std::string en = s.name + "_ellipsoids";
    if (only.empty() || only == en)
      renderQuality(en, toolSamples(*ellipsoidsOf(s.cloud), 0.0), size, size, repeats, diagnose, safeguards);
  }
}

}  // namespace

int runRender(int argc, char** argv) {
  const SuiteOptions so = parseSuiteOptions(argc, argv);
  const bool quick = so.quick;
  const std::string only = so.only;
  const int repeats = so.repeats;
  bool quality = true, speed = true;
  int diagnose = 0;
  bool safeguards = true;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "-no_quality")) quality = false;
    if (!std::strcmp(argv[i], "-quality_only")) speed = false;
    if (!std::strcmp(argv[i], "-diagnose") && i + 1 < argc) diagnose = std::atoi(argv[++i]);
    if (!std::strcmp(argv[i], "-no_safeguards")) safeguards = false;
  }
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
    if (!speed || (!only.empty() && c.name != only)) continue;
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
      if (!safeguards) o.march_failed_runs = o.front_restart = false;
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
  if (quality) runRenderQuality(only, quick, repeats, diagnose, safeguards);
  return 0;
}

}  // namespace bench
}  // namespace pss
