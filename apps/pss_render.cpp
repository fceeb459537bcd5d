// pss_render: ray-cast the point set surface of a cloud (Adamson & Alexa) into a PNG image,
// in the style of PCL's command-line tools. Primary rays from an orbit camera that frames
// the cloud upright (or the scan's sensor pose, or -from / -look_at), frontmost hits by plane
// iteration (math.md section 4), shaded by the exact surface normal; optionally lights with
// exact hard shadows, ambient occlusion, and colour by curvature or a field of the input.
#include <pss/common/detail/util.h>
#include <pss/common/exceptions.h>
#include <pss/common/point_types.h>
#include <pss/common/status.h>
#include <pss/common/weight_kernels.h>
#include <pss/io/cloud_io.h>
#include <pss/io/image_io.h>
#include <pss/surface/support_setup.h>
#include <pss/surface/pinhole_camera.h>
#include <pss/surface/point_set_surface.h>
#include <pss/surface/ray_intersection.h>
#include <pss/surface/ray_tracing.h>

#include "drawing.h"
#include "camera_options.h"
#include "support_options.h"
#include "complex_tools.h"
#include "tool_support.h"

#include <pcl/console/print.h>
#include <pcl/console/time.h>
#include <pcl/point_types.h>

#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

using namespace pcl::console;
using pss::tools::messageOf;
using pss::tools::parseDouble;
using pss::tools::parseInt;
using pss::tools::parseName;
using pss::tools::UsageError;
using pss::tools::coolWarm;
using pss::tools::drawText;
using pss::tools::parseNumbers;
using pss::tools::shortNumber;

namespace {

const char* const kTool = "pss_render";

constexpr double kAmbient = 0.15;
const unsigned char kBackground[3] = {32, 32, 40};
const double kBaseColour[3] = {0.85, 0.82, 0.75};

constexpr int kDefaultOcclusionRays = 16;  // with -ao and no count

struct Settings {
  std::string input, output;
  pss::tools::CameraSettings cam;  // -width -height -view -up -from -look_at -azimuth -elevation -fov
  pss::tools::SurfaceSettings support;  // -radius -k -radius_scale -normals -kernel -eps -no_off_center -threads
  pss::RayOperator method = pss::RayIntersectionOptions().method;
  std::vector<pss::DirectionalLight> lights;
  bool shadows = false;
  int occlusion_rays = 0;
  std::string colour;  // "", mean_curvature, gaussian_curvature or a field of the input
  bool has_range = false;
  double range_lo = 0, range_hi = 0;
  bool verbose = false;
  bool bias_correction = true;
};

void printHelp() {
  pss::tools::SurfaceHelp help;
  help.eps_text = "off-center limit: valid iff ||c'(x)|| < 1 - E, 0 <= E < 1";
  print_info("Syntax is: %s input.{pcd,ply} output.png [options]\n", kTool);
  print_info("  (a cell-complex PLY of pss_complex is ray-cast as pss_complex render does, with the camera options)\n");
  print_info(
      "  Ray-casts the point set surface of the input (Adamson & Alexa) and writes an 8-bit RGB\n"
      "  PNG: frontmost hits shaded by the exact surface normal (Lambert, two-sided, plus ambient;\n"
      "  a headlight unless -light is given), background elsewhere. The camera orbits the cloud's\n"
      "  bounding sphere upright under -up, or sits at the scan's sensor pose (-view sensor, the\n"
      "  default when the file's VIEWPOINT is not the identity), or at -from looking at -look_at.\n"
      "  Coordinates and directions are in the world frame of the file's VIEWPOINT (as pcl_viewer\n"
      "  shows the cloud). The image is identical for every thread count; it is written atomically.\n"
      "  Support as in pss_project: the file's own radius/ellipsoid fields when present, else\n"
      "  per-point radii chosen from the data, or -k / -radius.\n");
  print_info("  where options are:\n");
  pss::tools::CameraSettings::printHelp();
  print_info("    -light X,Y,Z[,I] = a directional light towards (X, Y, Z) with intensity I (default 1);\n"
             "                       repeat for more lights (default: one headlight)\n");
  print_info("    -shadows         = exact hard shadows: a shadow ray to every light from every hit (default: off;\n"
             "                       without -light, a key light from above left behind the camera)\n");
  print_info("    -ao N            = ambient occlusion with N rays per hit in a fixed pattern (default: off; ");
  print_value("%d", kDefaultOcclusionRays);
  print_info(" is a good start)\n");
  print_info("    -color F         = colour by mean_curvature, gaussian_curvature or any field of the input\n"
             "                       (interpolated with the surface's weights), with a colour bar and its range\n");
  print_info("    -color_range L,H = the range of the colour map (default: the 2nd to 98th percentile over the hits)\n");
  pss::tools::printSupportHelp(help);
  print_info("    -operator OP     = plane | sphere | march (default: ");
  print_value("%s", toString(pss::RayIntersectionOptions().method));
  print_info("; sphere tracing needs oriented normals; march is the reference: fine steps\n"
             "                       through every candidate segment, about ten times slower)\n");
  print_info("    -no_bias_correction = ray cast the plain surface f = 0 (default: the bias-corrected surface\n"
             "                       f + a = 0, a = -tr(II M) / 2 the smoothing bias, math.md 2b, as pss_project\n"
             "                       and pss_mesh put their points)\n");
  pss::tools::printNormalsHelp(help);
  pss::tools::printKernelHelp(help);
  pss::tools::printThreadsHelp(false);
  pss::tools::printHelpTail("also show PCL's own reader messages");
}

bool endsWithPng(const std::string& path) {
  if (path.size() < 4) return false;
  std::string ext = path.substr(path.size() - 4);
  ext = pss::detail::toLower(ext);
  return ext == ".png";
}

Settings parseCommandLine(int argc, char** argv, bool& help) {
  Settings s;
  pss::tools::OptionParser parser(kTool);
  s.support.addTo(parser);
  parser.flag("-v", [&] { s.verbose = true; });
  s.cam.addTo(parser);
  parser.value("-light", [&](const std::string& a, const std::string& v) {
    const std::vector<double> x = parseNumbers(a, v, 3, 4);
    pss::DirectionalLight l;
    l.direction = Eigen::Vector3d(x[0], x[1], x[2]);
    if (!(l.direction.norm() > 0)) throw UsageError("option " + a + ": '" + v + "' is the zero direction");
    l.intensity = x.size() == 4 ? x[3] : 1.0;
    if (!(l.intensity >= 0)) throw UsageError("option " + a + ": the intensity in '" + v + "' must be >= 0");
    if (s.lights.size() == 32) throw UsageError("option " + a + ": at most 32 lights");
    s.lights.push_back(l);
  });
  parser.flag("-shadows", [&] { s.shadows = true; });
  parser.flag("-no_bias_correction", [&] { s.bias_correction = false; });
  parser.value("-ao", [&](const std::string& a, const std::string& v) {
    s.occlusion_rays = parseInt(a, v);
    if (s.occlusion_rays < 1 || s.occlusion_rays > 1024) throw UsageError("option " + a + ": " + v + " must be in [1, 1024]");
  });
  parser.value("-color", [&](const std::string&, const std::string& v) { s.colour = v; });
  parser.value("-color_range", [&](const std::string& a, const std::string& v) {
    const std::vector<double> x = parseNumbers(a, v, 2, 2);
    if (!(x[0] < x[1])) throw UsageError("option " + a + ": '" + v + "' needs L < H");
    s.range_lo = x[0], s.range_hi = x[1], s.has_range = true;
  });
  parser.value("-operator", [&](const std::string& a, const std::string& v) {
    s.method = parseName(a, v, pss::rayOperatorFromString);
  });
  const std::vector<std::string> files = parser.parse(argc, argv, help);
  if (help) return s;
  parser.requireInputAndOutput(files);
  s.support.check();
  s.input = files[0];
  s.output = files[1];
  try {
    pss::io::formatFromPath(s.input);
  } catch (const pcl::PCLException&) {
    throw UsageError("'" + s.input + "': unknown extension (expected .pcd or .ply)");
  }
  if (!endsWithPng(s.output)) throw UsageError("'" + s.output + "': the output must be a .png file");
  return s;
}

// ---------------------------------------------------------------------------------------
// Colour: a colour bar and its range in the small pixel font (apps/drawing.h).

/** A vertical colour bar at the right edge, high at the top, its range written above and below. */
void drawColourBar(pss::io::RgbImage& image, double lo, double hi) {
  const int scale = image.height >= 400 ? 2 : 1;
  const int bar_w = 6 * scale, margin = 4 * scale, text_h = 6 * scale;
  const int y0 = margin + text_h + 2 * scale, y1 = image.height - margin - text_h - 2 * scale;
  const int x1 = image.width - margin, x0 = x1 - bar_w;
  if (y1 - y0 < 8 || x0 < 0) return;  // too small an image for a bar
  for (int y = y0; y < y1; ++y) {
    double rgb[3];
    coolWarm(1.0 - double(y - y0) / double(y1 - y0 - 1), rgb);
    for (int x = x0; x < x1; ++x)
      for (int c = 0; c < 3; ++c) image.pixel(x, y)[c] = static_cast<unsigned char>(std::lround(255.0 * rgb[c]));
  }
  const unsigned char white[3] = {235, 235, 235};
  const std::string top = shortNumber(hi), bottom = shortNumber(lo);
  drawText(image, x1 - static_cast<int>(top.size()) * 4 * scale + scale, margin, top, scale, white);
  drawText(image, x1 - static_cast<int>(bottom.size()) * 4 * scale + scale, y1 + 2 * scale, bottom, scale, white);
}

// ---------------------------------------------------------------------------------------
// Camera

/** The camera of the settings, in the frame the points are stored in. */
template <typename PointT>
pss::PinholeCamera makeCamera(const Settings& s, const pcl::PointCloud<PointT>& cloud, const pss::SurfaceSamples& samples,
                              const Eigen::Vector4f& origin, const Eigen::Quaternionf& orientation, std::string& described) {
  std::vector<Eigen::Vector3d> grid;
  if (cloud.height > 1) {
    grid.resize(cloud.size());
    for (std::size_t i = 0; i < cloud.size(); ++i) grid[i] = cloud[i].getVector3fMap().template cast<double>();
  }
  return s.cam.camera(grid, static_cast<int>(cloud.width), static_cast<int>(cloud.height), samples.positions, origin,
                      orientation, described);
}

template <typename PointT>
int run(const Settings& s, const pcl::PCLPointCloud2& blob, const char* type_name, const Eigen::Vector4f& origin,
        const Eigen::Quaternionf& orientation) {
  pcl::PointCloud<PointT> cloud;
  pss::io::fromCloud2(blob, cloud, s.input);
  const pss::tools::SurfaceSettings& st = s.support;
  st.checkK<PointT>(pss::tools::countFinite(cloud, s.input), s.input);
  pss::SampleExtraction extraction;
  const pss::SurfaceSamples samples = st.samples(cloud, s.input, &extraction);
  if (st.selectsScale<PointT>()) pss::tools::SurfaceSettings::printChosenRadii(samples.radii.data(), samples.radii.size());
  // The colour field's values per sample, before the long work (a wrong name is a usage error).
  const bool curvature_colour = s.colour == "mean_curvature" || s.colour == "gaussian_curvature";
  std::vector<double> sample_values;
  if (!s.colour.empty() && !curvature_colour) {
    std::vector<double> all;
    try {
      all = pss::io::fieldValues(blob, s.colour);
    } catch (const pcl::PCLException& e) {
      throw pss::InvalidInputError("-color: '" + s.input + "': " + messageOf(e) +
                                   "; or use mean_curvature or gaussian_curvature");
    }
    for (int i : extraction.kept) sample_values.push_back(all[i]);
  }
  pss::SurfaceOptions so = st.surface;
  so.bias_correction = s.bias_correction;
  TicToc tt;
  tt.tic();
  pss::PointSetSurface::ConstPtr surface;
  try {
    surface = std::make_shared<const pss::PointSetSurface>(samples, so);
  } catch (const pcl::PCLException& e) {
    throw pss::InvalidInputError("'" + s.input + "': " + messageOf(e));
  }
  pss::RayIntersectionOptions ro;
  ro.method = s.method;
  ro.threads = st.threads;
  std::unique_ptr<pss::RayIntersection> caster;
  try {
    caster.reset(new pss::RayIntersection(surface, ro));
  } catch (const pcl::PCLException& e) {
    throw pss::InvalidInputError("'" + s.input + "': " + messageOf(e));
  }
  const double build_ms = tt.toc();

  std::string camera_text;
  const pss::PinholeCamera camera = makeCamera(s, cloud, samples, origin, orientation, camera_text);
  const int width = camera.width, height = camera.height;
  const Eigen::Matrix3d R = orientation.normalized().toRotationMatrix().cast<double>();
  pss::RayTracingOptions to;
  for (pss::DirectionalLight l : s.lights) {
    l.direction = R.transpose() * l.direction.normalized();  // world to the stored frame
    to.lights.push_back(l);
  }
  if (s.shadows && to.lights.empty())  // a key light from above left, behind the camera
    to.lights.push_back({(1.0 * camera.up - 0.6 * camera.right - 0.8 * camera.forward).normalized(), 1.0});
  to.shadows = s.shadows;
  to.occlusion_rays = s.occlusion_rays;
  to.ambient = kAmbient;
  const pss::RayTracer tracer(*caster, to);

  const int threads = st.threadCount();
  print_info("Surface of ");
  print_value("%zu", samples.size());
  print_info(" samples as ");
  print_value("%s", type_name);
  print_info(" (support: ");
  print_value("%s", samples.mode == pss::SupportMode::Global     ? "global radius"
                    : samples.mode == pss::SupportMode::PerPoint ? "per-point radii"
                                                                 : "ellipsoids");
  print_info(", typical radius ");
  print_value("%g", surface->typicalRadius());
  print_info(", normals ");
  print_value("%s", toString(surface->normalMethod()));
  print_info(") built in ");
  print_value("%g", build_ms);
  print_info(" ms; rendering ");
  print_value("%d x %d", width, height);
  print_info(", camera ");
  print_value("%s", camera_text.c_str());
  print_info(", operator ");
  print_value("%s", toString(s.method));
  if (!to.lights.empty()) {
    print_info(", ");
    print_value("%zu", to.lights.size());
    print_info(to.lights.size() == 1 ? " light" : " lights");
  }
  if (s.shadows) print_info(", shadows");
  if (s.occlusion_rays > 0) {
    print_info(", ambient occlusion ");
    print_value("%d", s.occlusion_rays);
    print_info(" rays");
  }
  print_info(", threads ");
  print_value("%d\n", threads);

  // Rows in chunks, so that a long rendering reports progress; every pixel is computed from
  // its own ray alone, so the chunking changes nothing in the image.
  const std::size_t pixels = static_cast<std::size_t>(width) * height;
  std::vector<pss::RayHit> all_hits(pixels);
  std::vector<double> light(pixels, 0.0);
  std::size_t hits = 0;
  std::vector<int> iterations;
  const int chunk = std::max(1, 65536 / width);
  const auto start = std::chrono::steady_clock::now();
  auto last_report = start;
  tt.tic();
  std::vector<pss::Ray> rays;
  std::vector<pss::RayHit> results;
  std::vector<pss::TracedShade> shades;
  for (int y0 = 0; y0 < height; y0 += chunk) {
    const int y1 = std::min(height, y0 + chunk);
    rays.clear();
    for (int y = y0; y < y1; ++y)
      for (int x = 0; x < width; ++x) rays.push_back(camera.ray(x, y));
    tracer.trace(rays, results, shades);
    for (std::size_t i = 0; i < rays.size(); ++i) {
      const std::size_t k = static_cast<std::size_t>(y0) * width + i;
      all_hits[k] = results[i];
      light[k] = shades[i].light;
      if (results[i].hit()) {
        ++hits;
        iterations.push_back(results[i].iterations);
      }
    }
    const auto now = std::chrono::steady_clock::now();
    if (now - last_report > std::chrono::seconds(5) && y1 < height) {
      std::fprintf(stderr, "[%s] rendered %d of %d rows (%.0f%%) with %d thread%s ... %.0f s\n", kTool, y1, height,
                   100.0 * y1 / height, threads, threads == 1 ? "" : "s",
                   std::chrono::duration<double>(now - start).count());
      last_report = now;
    }
  }
  const double ms = tt.toc();

  // The colour field at every hit, in parallel (each pixel from its own hit).
  std::vector<double> field;
  double lo = 0, hi = 1;
  if (!s.colour.empty()) {
    field.assign(pixels, std::numeric_limits<double>::quiet_NaN());
    std::unique_ptr<pss::SampleFieldInterpolator> interp;
    if (!curvature_colour) interp.reset(new pss::SampleFieldInterpolator(*surface, sample_values));
    const bool mean = s.colour == "mean_curvature";
#pragma omp parallel for schedule(dynamic, 256) num_threads(threads)
    for (std::int64_t k = 0; k < static_cast<std::int64_t>(pixels); ++k) {
      if (!all_hits[k].hit()) continue;
      if (interp) {
        field[k] = interp->at(all_hits[k].point);
      } else {
        const pss::SurfaceCurvature c = surface->curvature(all_hits[k].point);
        if (c.status == pss::PointStatus::Ok) field[k] = mean ? 0.5 * (c.k1 + c.k2) : c.k1 * c.k2;
      }
    }
    std::vector<double> finite;
    for (double v : field)
      if (std::isfinite(v)) finite.push_back(v);
    if (s.has_range) {
      lo = s.range_lo, hi = s.range_hi;
    } else if (!finite.empty()) {
      std::sort(finite.begin(), finite.end());
      lo = finite[static_cast<std::size_t>(0.02 * (finite.size() - 1))];
      hi = finite[static_cast<std::size_t>(0.98 * (finite.size() - 1))];
      if (!(hi > lo)) lo -= 0.5 * std::abs(lo) + 0.5, hi += 0.5 * std::abs(hi) + 0.5;
    }
    print_info("Colour by ");
    print_value("%s", s.colour.c_str());
    print_info(": range [");
    print_value("%g, %g", lo, hi);
    print_info("]%s, ", s.has_range ? "" : " (2nd to 98th percentile)");
    print_value("%zu", finite.size());
    print_info(" of ");
    print_value("%zu", hits);
    print_info(" hits with a value\n");
  }

  pss::io::RgbImage image(width, height);
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x) {
      const std::size_t k = static_cast<std::size_t>(y) * width + x;
      unsigned char* rgb = image.pixel(x, y);
      if (!all_hits[k].hit()) {
        std::copy(kBackground, kBackground + 3, rgb);
        continue;
      }
      double base[3] = {kBaseColour[0], kBaseColour[1], kBaseColour[2]};
      if (!field.empty()) {
        if (std::isfinite(field[k]))
          coolWarm((field[k] - lo) / (hi - lo), base);
        else
          base[0] = base[1] = base[2] = 0.5;  // no value here: grey
      }
      const double v = std::clamp(light[k], 0.0, 1.0);
      for (int c = 0; c < 3; ++c)
        rgb[c] = static_cast<unsigned char>(std::lround(std::clamp(255.0 * base[c] * v, 0.0, 255.0)));
    }
  if (!field.empty()) drawColourBar(image, lo, hi);

  std::sort(iterations.begin(), iterations.end());
  print_info("Rendered ");
  print_value("%zu", pixels);
  print_info(" pixels in ");
  print_value("%g", ms);
  print_info(" ms (");
  print_value("%.4g", ms > 0 ? pixels / (ms * 1e-3) : 0.0);
  print_info(" pixels/s): ");
  print_value("%zu", hits);
  print_info(" hits");
  if (!iterations.empty()) {
    print_info(", median ");
    print_value("%d", iterations[iterations.size() / 2]);
    print_info(" iterations per hit");
  }
  print_info("\n");
  if (hits == 0)
    PCL_WARN("[%s] no ray hit the surface; the image is background only\n", kTool);

  tt.tic();
  pss::io::saveRgbPng(s.output, image);
  pss::tools::printSaved(s.output, tt.toc(), std::to_string(width) + " x " + std::to_string(height) + " RGB");
  return 0;
}

int runTool(const Settings& s) {
  // A point-sampled cell complex (pss_complex build): its frontmost hits, as pss_complex render.
  if (pss::tools::isCellComplexFile(s.input))
    return pss::tools::renderComplexFile(kTool, s.input, s.output, s.cam, false, s.support.threads);
  Eigen::Vector4f origin = Eigen::Vector4f::Zero();
  Eigen::Quaternionf orientation = Eigen::Quaternionf::Identity();
  return pss::tools::loadAndDispatch(
      s.input, s.output, s.verbose,
      [&](auto point, const pcl::PCLPointCloud2& blob, const pss::io::CloudFields& fields, const char* name) {
        s.support.checkNormals(fields, s.input);
        return run<decltype(point)>(s, blob, name, origin, orientation);
      },
      &origin, &orientation);
}

}  // namespace

int main(int argc, char** argv) {
  return pss::tools::toolMain(kTool, argc, argv, parseCommandLine, runTool, printHelp);
}
