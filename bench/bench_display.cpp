// Suite "display" (issue 15 section 2): the adaptive display sampling of seed ch. 10
// (pss::AdaptiveDisplaySampler) against per-pixel ray casting (pss_render's path:
// RayIntersection::intersect on every pixel's ray, the same surface and caster) at 512 x 512.
// Cases: milk (data/milk.pcd, the bundled Kinect scan, seen from its sensor's side as
// pss_render does by default, radii chosen from the data), bun0 (data/bun0.pcd, pss_render's
// orbit, azimuth 30, elevation 20, up +y) and the noisy sphere of the render suite (100 000
// samples, sigma 0.003, global radius 0.05, azimuth 30, elevation 20). The first frame starts
// from an empty queue; then the camera orbits the view's target about the image up axis in 36
// steps of 5 degrees, reusing the queue. rays counts every ray the sampler cast (corners,
// centres, lone pixels); pixel_rays = width x height; image_psnr_db compares the 8-bit RGB
// images shaded with pss_render's colours (headlight, ambient 0.15). orbit_mean averages the
// 36 orbit frames (rays, ratio and PSNR each); display_detail gives the worst orbit frame.
// For experiments (not for the record): -frames N, -step DEG, -size PX, the DisplayOptions
// -query_fraction, -whole_pixels, -near_miss_size, -max_queue, -gap, -normal_angle,
// -centre_normal_angle, -jump_angle, -epsilon_pixels, -max_stretch, -probe_spacing,
// -cull_by_bounds 0|1, -boundary_off_center, -boundary_size; -caster march (both the sampler and the per-pixel image cast by the
// ray-march reference of pss_render -operator march instead of the fast path);
// -v prints every frame (its rays by outcome, and its squared error by kind: shade, occluded,
// nearer, hole, overshoot, own ray), and with it PSS_DISPLAY_DUMP=prefix writes each frame's
// pixel sources, images (adaptive | per-pixel | 4 x difference) and error kinds as PPM files.
#include "bench_common.h"

#include <pss/display/adaptive_display.h>
#include <pss/io/cloud_io.h>
#include <pss/surface/pinhole_camera.h>
#include <pss/surface/point_set_surface.h>
#include <pss/surface/ray_intersection.h>
#include <pss/surface/support_setup.h>
#include "support/samplers.h"

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

namespace pss {
namespace bench {
namespace {

const double kBase[3] = {0.85, 0.82, 0.75};  // pss_render's colours
const unsigned char kBackground[3] = {32, 32, 40};

struct DisplayCase {
  std::string name;
  SurfaceSamples samples;
  PinholeCamera first;
  Eigen::Vector3d target;
};

/** The camera \a first turned by \a degrees about its up axis through \a target. */
PinholeCamera turned(const PinholeCamera& first, const Eigen::Vector3d& target, double degrees) {
  const Eigen::Matrix3d R = Eigen::AngleAxisd(degrees * M_PI / 180.0, first.up).toRotationMatrix();
  PinholeCamera c = first;
  c.eye = target + R * (first.eye - target);
  c.forward = R * first.forward, c.right = R * first.right, c.up = R * first.up;
  return c;
}

std::vector<std::uint8_t> perPixelImage(const RayIntersection& caster, const PinholeCamera& camera,
                                       std::vector<float>* depth = nullptr) {
  const std::vector<Ray> rays = camera.rays();
  std::vector<RayHit> hits;
  caster.intersect(rays, hits);
  if (depth) {
    depth->assign(rays.size(), std::numeric_limits<float>::infinity());
    for (std::size_t i = 0; i < rays.size(); ++i)
      if (hits[i].hit()) (*depth)[i] = float((hits[i].point - camera.eye).dot(camera.forward));
  }
  std::vector<float> light(rays.size(), std::nanf(""));
  for (std::size_t i = 0; i < rays.size(); ++i)
    if (hits[i].hit()) light[i] = float(0.15 + 0.85 * std::abs(hits[i].normal.dot(rays[i].direction)));
  return shadeRgb(light, kBase, kBackground);
}

bool g_march = false;  // -caster march (experiments): the sampler and the per-pixel image by the ray march

void runCase(const DisplayCase& c, int frames, double step, bool verbose, const DisplayOptions& options) {
  const double t0 = now();
  const PointSetSurface::ConstPtr surface = std::make_shared<const PointSetSurface>(c.samples);
  const RayIntersection caster(surface);
  RayIntersectionOptions march_options;
  march_options.method = RayOperator::Marching;
  const RayIntersection march_caster(surface, march_options);
  AdaptiveDisplaySampler sampler(g_march ? march_caster : caster, options);
  const double pixel_rays = double(c.first.width) * c.first.height;
  double sum_rays = 0, sum_ratio = 0, sum_db = 0, worst_ratio = 0, worst_db = 1e300;
  double adaptive_s = 0, pixel_s = 0;
  std::size_t sum_temp = 0, sum_reused = 0;
  for (int f = 0; f <= frames; ++f) {
    const PinholeCamera cam = turned(c.first, c.target, step * f);
    const double a0 = now();
    const DisplayFrame frame = sampler.render(cam);
    adaptive_s += now() - a0;
    const double p0 = now();
    std::vector<float> ref_depth;
    const std::vector<std::uint8_t> ref = perPixelImage(g_march ? march_caster : caster, cam, &ref_depth);
    pixel_s += now() - p0;
    const std::vector<std::uint8_t> mine_rgb = shadeRgb(frame.light, kBase, kBackground);
    const double db = psnr(mine_rgb, ref);
    if (verbose) {  // where the squared error comes from (experiments)
      const char* names[7] = {"shade", "occluded", "nearer", "hole", "overshoot", "ray", "temporary"};
      double se[7] = {0, 0, 0, 0, 0, 0, 0};
      std::size_t cnt[7] = {0, 0, 0, 0, 0, 0, 0};
      std::vector<std::uint8_t> cats(ref_depth.size(), 255);
      for (std::size_t k = 0; k < ref_depth.size(); ++k) {
        double e = 0;
        for (int ch = 0; ch < 3; ++ch) e += std::pow(double(mine_rgb[3 * k + ch]) - double(ref[3 * k + ch]), 2);
        if (e == 0) continue;
        const bool a = std::isfinite(frame.depth[k]), b = std::isfinite(ref_depth[k]);
        int cat = 0;
        if (frame.source[k] == PixelSource::Ray) cat = 5;
        else if (a && !b) cat = 4;
        else if (!a && b) cat = 3;
        else if (frame.depth[k] > ref_depth[k] * 1.01f) cat = 1;
        else if (frame.depth[k] < ref_depth[k] * 0.99f) cat = 2;
        se[cat] += e, ++cnt[cat];
        if (frame.source[k] == PixelSource::Temporary) se[6] += e, ++cnt[6];  // of the above, by temporary quads
        if (e > 300) cats[k] = std::uint8_t(cat);
      }
      if (std::getenv("PSS_DISPLAY_DUMP")) {
        const std::string path = std::string(std::getenv("PSS_DISPLAY_DUMP")) + "_" + std::to_string(f) + ".cat.ppm";
        if (FILE* out = std::fopen(path.c_str(), "wb")) {
          std::fprintf(out, "P6 %d %d 255\n", cam.width, cam.height);
          const unsigned char colours[6][3] = {{255, 255, 0}, {0, 255, 0}, {255, 0, 0}, {0, 128, 255}, {255, 0, 255}, {255, 255, 255}};
          for (std::size_t k = 0; k < cats.size(); ++k) {
            unsigned char g[3] = {0, 0, 0};
            if (std::isfinite(ref_depth[k])) g[0] = g[1] = g[2] = 60;
            std::fwrite(cats[k] < 6 ? colours[cats[k]] : g, 1, 3, out);
          }
          std::fclose(out);
        }
      }
      std::printf("  frame %d error:", f);
      for (int i = 0; i < 7; ++i) std::printf(" %s=%zu/%.3g", names[i], cnt[i], se[i] / (3.0 * ref_depth.size()));
      std::printf("\n");
    }
    if (verbose && std::getenv("PSS_DISPLAY_DUMP")) {  // the pixel sources as a PPM (experiments)
      const std::string path = std::string(std::getenv("PSS_DISPLAY_DUMP")) + "_" + std::to_string(f) + ".ppm";
      if (FILE* out = std::fopen(path.c_str(), "wb")) {
        std::fprintf(out, "P6 %d %d 255\n", cam.width, cam.height);
        const unsigned char colours[4][3] = {{0, 0, 0}, {255, 60, 60}, {200, 200, 200}, {60, 120, 255}};
        for (PixelSource src : frame.source) std::fwrite(colours[int(src)], 1, 3, out);
        std::fclose(out);
      }
      const std::vector<std::uint8_t> mine = shadeRgb(frame.light, kBase, kBackground);
      if (FILE* out = std::fopen((path + ".img.ppm").c_str(), "wb")) {  // adaptive | per-pixel | 4 x difference
        std::fprintf(out, "P6 %d %d 255\n", 3 * cam.width, cam.height);
        for (int y = 0; y < cam.height; ++y)
          for (int part = 0; part < 3; ++part)
            for (int x = 0; x < cam.width; ++x)
              for (int ch = 0; ch < 3; ++ch) {
                const std::size_t k = 3 * (std::size_t(y) * cam.width + x) + ch;
                const int v = part == 0 ? mine[k] : part == 1 ? ref[k] : std::min(255, 4 * std::abs(int(mine[k]) - int(ref[k])));
                std::fputc(v, out);
              }
        std::fclose(out);
      }
    }
    const double ratio = double(frame.rays.size()) / pixel_rays;
    if (f == 0) {
      std::printf("BENCH display case=%s frame=first rays=%zu pixel_rays=%.0f ratio=%s image_psnr_db=%s\n",
                  c.name.c_str(), frame.rays.size(), pixel_rays, fmt(ratio, 4).c_str(), fmt(db, 4).c_str());
      std::printf("BENCH display_detail case=%s frame=first quads=%zu query_quads=%zu temporary_pixels=%zu samples=%zu\n",
                  c.name.c_str(), frame.new_quads, frame.query_quads, frame.temporary_pixels, c.samples.size());
      std::fflush(stdout);
      continue;
    }
    sum_rays += frame.rays.size(), sum_ratio += ratio, sum_db += db;
    sum_temp += frame.temporary_pixels, sum_reused += frame.reused_quads;
    worst_ratio = std::max(worst_ratio, ratio), worst_db = std::min(worst_db, db);
    if (verbose) {
      std::size_t hit_rays = 0, near_misses = 0;  // misses that passed a volume, against clean misses
      for (const DisplayRay& r : frame.rays) hit_rays += r.hit.hit(), near_misses += !r.hit.hit() && r.hit.segments > 0;
      std::printf("  frame %d rays=%zu (hit %zu, near miss %zu, miss %zu) lone=%zu query_quads=%zu psnr=%.2f reused=%zu "
                  "new=%zu temporary=%zu queue=%zu\n", f, frame.rays.size(), hit_rays, near_misses,
                  frame.rays.size() - hit_rays - near_misses, frame.lone_rays, frame.query_quads, db,
                  frame.reused_quads, frame.new_quads, frame.temporary_pixels, sampler.queue().size());
    }
  }
  if (frames > 0) {
    std::printf("BENCH display case=%s frame=orbit_mean rays=%.0f pixel_rays=%.0f ratio=%s image_psnr_db=%s\n",
                c.name.c_str(), sum_rays / frames, pixel_rays, fmt(sum_ratio / frames, 4).c_str(),
                fmt(sum_db / frames, 4).c_str());
    std::printf("BENCH display_detail case=%s frame=orbit frames=%d worst_ratio=%s worst_psnr_db=%s "
                "mean_reused_quads=%.0f mean_temporary_pixels=%.0f queue=%zu adaptive_s=%s per_pixel_s=%s total_s=%s\n",
                c.name.c_str(), frames, fmt(worst_ratio, 4).c_str(), fmt(worst_db, 4).c_str(),
                double(sum_reused) / frames, double(sum_temp) / frames, sampler.queue().size(),
                fmt(adaptive_s).c_str(), fmt(pixel_s).c_str(), fmt(now() - t0).c_str());
  }
  std::fflush(stdout);
}

/** The smallest sphere about the box centre that holds the points (pss_render's framing). */
void bounds(const std::vector<Eigen::Vector3d>& positions, Eigen::Vector3d& centre, double& radius) {
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e300), hi = -lo;
  for (const Eigen::Vector3d& p : positions) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
  centre = 0.5 * (lo + hi);
  radius = 0.0;
  for (const Eigen::Vector3d& p : positions) radius = std::max(radius, (p - centre).norm());
}

SurfaceSamples scanSamples(const std::string& path) {
  pcl::PointCloud<pcl::PointXYZ> raw;
  pss::io::loadCloud(path, raw);
  pcl::PointCloud<pcl::PointXYZ> cloud;
  for (const auto& p : raw)
    if (std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z)) cloud.push_back(p);
  SupportSetup setup;
  SampleExtraction ex;
  return setupSupports(cloud, nullptr, setup, ex);
}

/** A bundled scan with pss_render's supports, its target (the box centre) and bounding \a radius. */
DisplayCase scanCase(const std::string& name, const std::string& path, double& radius) {
  DisplayCase c;
  c.name = name;
  c.samples = scanSamples(path);
  bounds(c.samples.positions, c.target, radius);
  return c;
}

}  // namespace

int runDisplay(int argc, char** argv) {
  const SuiteOptions so = parseSuiteOptions(argc, argv);
  int size = so.quick ? 128 : 512, frames = so.quick ? 4 : 36;
  double step = 5.0;
  bool verbose = false;
  DisplayOptions options;
  for (int i = 1; i + 1 < argc; ++i) {  // for experiments, not for the record
    if (!std::strcmp(argv[i], "-frames")) frames = std::max(0, std::atoi(argv[++i]));
    else if (!std::strcmp(argv[i], "-step")) step = std::atof(argv[++i]);
    else if (!std::strcmp(argv[i], "-size")) size = std::max(2, std::atoi(argv[++i]));
    else if (!std::strcmp(argv[i], "-query_fraction")) options.query_fraction = std::atof(argv[++i]);
    else if (!std::strcmp(argv[i], "-whole_pixels")) options.whole_pixels = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "-max_queue")) options.max_queue = std::size_t(std::max(1, std::atoi(argv[++i])));
    else if (!std::strcmp(argv[i], "-near_miss_size")) options.near_miss_size = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "-max_stretch")) options.max_stretch = std::atof(argv[++i]);
    else if (!std::strcmp(argv[i], "-probe_spacing")) options.probe_spacing = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "-gap")) options.gap_size = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "-normal_angle")) options.normal_angle = std::atof(argv[++i]);
    else if (!std::strcmp(argv[i], "-centre_normal_angle")) options.centre_normal_angle = std::atof(argv[++i]);
    else if (!std::strcmp(argv[i], "-jump_angle")) options.jump_angle = std::atof(argv[++i]);
    else if (!std::strcmp(argv[i], "-epsilon_pixels")) options.epsilon_pixels = std::atof(argv[++i]);
    else if (!std::strcmp(argv[i], "-cull_by_bounds")) options.cull_by_bounds = std::atoi(argv[++i]) != 0;
    else if (!std::strcmp(argv[i], "-boundary_off_center")) options.boundary_off_center = std::atof(argv[++i]);
    else if (!std::strcmp(argv[i], "-boundary_size")) options.boundary_size = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "-caster")) g_march = !std::strcmp(argv[++i], "march");
  }
  for (int i = 1; i < argc; ++i) verbose = verbose || !std::strcmp(argv[i], "-v");
  auto wanted = [&](const std::string& n) { return so.only.empty() || so.only == n; };
  const std::string data = PSS_SOURCE_DATA_DIR;
  if (wanted("milk")) {
    // pss_render's default for this scan (identity VIEWPOINT, sensor origin outside the box):
    // on the line from the box centre towards the sensor at the orbit's distance, up -y.
    double radius = 0;
    DisplayCase c = scanCase("milk", data + "/milk.pcd", radius);
    const Eigen::Vector3d up(0, -1, 0);
    const PinholeCamera o = PinholeCamera::orbit(c.target, radius, 0, 0, size, size, 30.0, up);
    const double distance = (o.eye - c.target).norm();
    c.first = PinholeCamera::lookAt(c.target + distance * (-c.target).normalized(), c.target, up, size, size);
    runCase(c, frames, step, verbose, options);
  }
  if (wanted("bun0")) {
    double radius = 0;
    DisplayCase c = scanCase("bun0", data + "/bun0.pcd", radius);
    c.first = PinholeCamera::orbit(c.target, radius, 30, 20, size, size, 30.0, Eigen::Vector3d::UnitY());
    runCase(c, frames, step, verbose, options);
  }
  if (wanted("sphere")) {
    DisplayCase c;
    c.name = "sphere";
    const auto cloud = pss::test::sphere(so.quick ? 10000 : 100000, 1.0, 0.003, 1);
    for (const auto& p : cloud) c.samples.positions.emplace_back(p.x, p.y, p.z);
    c.samples.mode = SupportMode::Global;
    c.samples.radius = 0.05;
    double radius = 0;
    bounds(c.samples.positions, c.target, radius);
    c.first = PinholeCamera::orbit(c.target, radius, 30, 20, size, size);
    runCase(c, frames, step, verbose, options);
  }
  return 0;
}

}  // namespace bench
}  // namespace pss
