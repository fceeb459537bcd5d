// pss_render: ray-cast the point set surface of a cloud (Adamson & Alexa) into a PNG image,
// in the style of PCL's command-line tools. Primary rays from an orbit camera that frames
// the cloud, frontmost hits by plane iteration (math.md section 4), shaded by the exact
// surface normal.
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

#include "support_options.h"
#include "tool_support.h"

#include <pcl/console/print.h>
#include <pcl/console/time.h>
#include <pcl/point_types.h>

#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

using namespace pcl::console;
using pss::tools::messageOf;
using pss::tools::parseDouble;
using pss::tools::parseInt;
using pss::tools::parseName;
using pss::tools::UsageError;

namespace {

const char* const kTool = "pss_render";

// Defaults of the camera, shown by -h.
constexpr int kDefaultSize = 512;
constexpr double kDefaultAzimuth = 30.0;
constexpr double kDefaultElevation = 20.0;
constexpr double kDefaultFov = 30.0;
constexpr double kAmbient = 0.15;
const unsigned char kBackground[3] = {32, 32, 40};
const double kBaseColour[3] = {0.85, 0.82, 0.75};

struct Settings {
  std::string input, output;
  int width = kDefaultSize, height = kDefaultSize;
  double azimuth = kDefaultAzimuth, elevation = kDefaultElevation, fov = kDefaultFov;
  pss::tools::SurfaceSettings support;  // -radius -k -radius_scale -normals -kernel -eps -no_off_center -threads
  pss::RayOperator method = pss::RayIntersectionOptions().method;
  bool verbose = false;
};

void printHelp() {
  pss::tools::SurfaceHelp help;
  help.eps_text = "off-center limit: valid iff ||c'(x)|| < 1 - E, 0 <= E < 1";
  print_info("Syntax is: %s input.{pcd,ply} output.png [options]\n", kTool);
  print_info(
      "  Ray-casts the point set surface of the input (Adamson & Alexa) from a camera on an orbit\n"
      "  around the cloud's bounding sphere and writes an 8-bit RGB PNG: frontmost hits shaded by\n"
      "  the exact surface normal (headlight, Lambert, two-sided, plus ambient), background\n"
      "  elsewhere. The image is identical for every thread count; it is written atomically.\n"
      "  Support as in pss_project: the file's own radius/ellipsoid fields when present, else\n"
      "  per-point radii chosen from the data, or -k / -radius.\n");
  print_info("  where options are:\n");
  print_info("    -width W         = image width in pixels (default: ");
  print_value("%d", kDefaultSize);
  print_info(")\n    -height H        = image height in pixels (default: ");
  print_value("%d", kDefaultSize);
  print_info(")\n    -azimuth A       = camera azimuth in degrees, from +x towards +y (default: ");
  print_value("%g", kDefaultAzimuth);
  print_info(")\n    -elevation E     = camera elevation in degrees above the x-y plane (default: ");
  print_value("%g", kDefaultElevation);
  print_info(")\n    -fov F           = vertical field of view in degrees, 0 < F < 180 (default: ");
  print_value("%g", kDefaultFov);
  print_info(")\n");
  pss::tools::printSupportHelp(help);
  print_info("    -operator OP     = plane | sphere | march (default: ");
  print_value("%s", toString(pss::RayIntersectionOptions().method));
  print_info("; sphere tracing needs oriented normals; march is the reference: fine steps\n"
             "                       through every candidate segment, about ten times slower)\n");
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
  for (const char* size : {"-width", "-height"})
    parser.value(size, [&](const std::string& a, const std::string& v) {
      const int n = parseInt(a, v);
      if (n < 1 || n > 16384) throw UsageError("option " + a + ": " + v + " must be in [1, 16384]");
      (a == "-width" ? s.width : s.height) = n;
    });
  parser.value("-azimuth", [&](const std::string& a, const std::string& v) { s.azimuth = parseDouble(a, v); });
  parser.value("-elevation", [&](const std::string& a, const std::string& v) {
    s.elevation = parseDouble(a, v);
    if (!(std::abs(s.elevation) <= 90.0)) throw UsageError("option -elevation: " + v + " must be in [-90, 90]");
  });
  parser.value("-fov", [&](const std::string& a, const std::string& v) {
    s.fov = parseDouble(a, v);
    if (!(s.fov > 0.0 && s.fov < 180.0)) throw UsageError("option -fov: " + v + " must be in (0, 180)");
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

/** Headlight Lambert, two-sided, plus ambient. */
void shade(const pss::RayHit& hit, const Eigen::Vector3d& direction, unsigned char* rgb) {
  if (!hit.hit()) {
    std::copy(kBackground, kBackground + 3, rgb);
    return;
  }
  const double lambert = std::abs(hit.normal.dot(direction));
  const double v = kAmbient + (1.0 - kAmbient) * lambert;
  for (int c = 0; c < 3; ++c)
    rgb[c] = static_cast<unsigned char>(std::lround(std::clamp(255.0 * kBaseColour[c] * v, 0.0, 255.0)));
}

template <typename PointT>
int run(const Settings& s, const pcl::PCLPointCloud2& blob, const char* type_name) {
  pcl::PointCloud<PointT> cloud;
  pss::io::fromCloud2(blob, cloud, s.input);
  const pss::tools::SurfaceSettings& st = s.support;
  st.checkK<PointT>(pss::tools::countFinite(cloud, s.input), s.input);
  const pss::SurfaceSamples samples = st.samples(cloud, s.input);
  if (st.selectsScale<PointT>()) pss::tools::SurfaceSettings::printChosenRadii(samples.radii.data(), samples.radii.size());
  const pss::SurfaceOptions& so = st.surface;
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

  // Bounding sphere about the box centre.
  Eigen::Vector3d lo = samples.positions[0], hi = lo;
  for (const Eigen::Vector3d& p : samples.positions) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
  const Eigen::Vector3d centre = 0.5 * (lo + hi);
  double radius = 0.0;
  for (const Eigen::Vector3d& p : samples.positions) radius = std::max(radius, (p - centre).norm());
  const pss::PinholeCamera camera =
      pss::PinholeCamera::orbit(centre, radius, s.azimuth, s.elevation, s.width, s.height, s.fov);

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
  print_value("%d x %d", s.width, s.height);
  print_info(", operator ");
  print_value("%s", toString(s.method));
  print_info(", threads ");
  print_value("%d\n", threads);

  // Rows in chunks, so that a long rendering reports progress; every pixel is computed from
  // its own ray alone, so the chunking changes nothing in the image.
  pss::io::RgbImage image(s.width, s.height);
  std::size_t hits = 0;
  std::vector<int> iterations;
  const int chunk = std::max(1, 65536 / s.width);
  const auto start = std::chrono::steady_clock::now();
  auto last_report = start;
  tt.tic();
  std::vector<pss::Ray> rays;
  std::vector<pss::RayHit> results;
  for (int y0 = 0; y0 < s.height; y0 += chunk) {
    const int y1 = std::min(s.height, y0 + chunk);
    rays.clear();
    for (int y = y0; y < y1; ++y)
      for (int x = 0; x < s.width; ++x) rays.push_back(camera.ray(x, y));
    caster->intersect(rays, results);
    for (int y = y0; y < y1; ++y)
      for (int x = 0; x < s.width; ++x) {
        const std::size_t i = static_cast<std::size_t>(y - y0) * s.width + x;
        shade(results[i], rays[i].direction, image.pixel(x, y));
        if (results[i].hit()) {
          ++hits;
          iterations.push_back(results[i].iterations);
        }
      }
    const auto now = std::chrono::steady_clock::now();
    if (now - last_report > std::chrono::seconds(5) && y1 < s.height) {
      std::fprintf(stderr, "[%s] rendered %d of %d rows (%.0f%%) with %d thread%s ... %.0f s\n", kTool, y1,
                   s.height, 100.0 * y1 / s.height, threads, threads == 1 ? "" : "s",
                   std::chrono::duration<double>(now - start).count());
      last_report = now;
    }
  }
  const double ms = tt.toc();
  const std::size_t pixels = static_cast<std::size_t>(s.width) * s.height;
  std::sort(iterations.begin(), iterations.end());
  print_info("Rendered ");
  print_value("%zu", pixels);
  print_info(" rays in ");
  print_value("%g", ms);
  print_info(" ms (");
  print_value("%.4g", ms > 0 ? pixels / (ms * 1e-3) : 0.0);
  print_info(" rays/s): ");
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
  pss::tools::printSaved(s.output, tt.toc(), std::to_string(s.width) + " x " + std::to_string(s.height) + " RGB");
  return 0;
}

int runTool(const Settings& s) {
  return pss::tools::loadAndDispatch(s.input, s.output, s.verbose,
                                     [&](auto point, const pcl::PCLPointCloud2& blob, const pss::io::CloudFields& fields,
                                         const char* name) {
    s.support.checkNormals(fields, s.input);
    return run<decltype(point)>(s, blob, name);
  });
}

}  // namespace

int main(int argc, char** argv) {
  return pss::tools::toolMain(kTool, argc, argv, parseCommandLine, runTool, printHelp);
}
