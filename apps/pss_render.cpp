// pss_render: ray-cast the point set surface of a cloud (Adamson & Alexa) into a PNG image,
// in the style of PCL's command-line tools. Primary rays from an orbit camera that frames
// the cloud, frontmost hits by plane iteration (math.md section 4), shaded by the exact
// surface normal.
#include <pss/common/detail/util.h>
#include <pss/common/exceptions.h>
#include <pss/common/neighborhood.h>
#include <pss/common/point_types.h>
#include <pss/common/status.h>
#include <pss/common/weight_kernels.h>
#include <pss/io/cloud_io.h>
#include <pss/io/image_io.h>
#include <pss/surface/cloud_samples.h>
#include <pss/surface/pinhole_camera.h>
#include <pss/surface/point_set_surface.h>
#include <pss/surface/ray_intersection.h>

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

// Defaults, shown by -h.
constexpr int kDefaultSize = 512;
constexpr double kDefaultAzimuth = 30.0;
constexpr double kDefaultElevation = 20.0;
constexpr double kDefaultFov = 30.0;
constexpr int kDefaultK = 16;
constexpr double kDefaultRadiusScale = 1.5;
constexpr double kDefaultEps = 0.15;
constexpr double kAmbient = 0.15;
const unsigned char kBackground[3] = {32, 32, 40};
const double kBaseColour[3] = {0.85, 0.82, 0.75};

struct Settings {
  std::string input, output;
  int width = kDefaultSize, height = kDefaultSize;
  double azimuth = kDefaultAzimuth, elevation = kDefaultElevation, fov = kDefaultFov;
  double radius = 0.0;  // > 0: global radius
  int k = 0;
  bool k_given = false;
  double radius_scale = kDefaultRadiusScale;
  pss::RayOperator method = pss::RayOperator::PlaneIteration;
  pss::NormalMethod normals = pss::NormalMethod::Auto;
  pss::Kernel kernel = pss::Kernel::Poly4;
  double eps = kDefaultEps;
  bool off_center_limit = true;
  int threads = 0;
  bool verbose = false;
};

void printHelp() {
  print_info("Syntax is: %s input.{pcd,ply} output.png [options]\n", kTool);
  print_info(
      "  Ray-casts the point set surface of the input (Adamson & Alexa) from a camera on an orbit\n"
      "  around the cloud's bounding sphere and writes an 8-bit RGB PNG: frontmost hits shaded by\n"
      "  the exact surface normal (headlight, Lambert, two-sided, plus ambient), background\n"
      "  elsewhere. The image is identical for every thread count; it is written atomically.\n"
      "  Support as in pss_project: the file's own radius/ellipsoid fields when present, else\n"
      "  per-point radii from the K-th neighbour, or -radius.\n");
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
  print_info(")\n    -radius R        = global support radius h (eq. 8.1)\n");
  print_info("    -k K             = per-point radii h_i = S x distance to the K-th neighbour (eq. 8.5), K >= 3 (default: ");
  print_value("%d", kDefaultK);
  print_info(")\n    -radius_scale S  = the factor S of -k (default: ");
  print_value("%g", kDefaultRadiusScale);
  print_info(")\n    -operator OP     = plane | sphere | march (default: ");
  print_value("plane");
  print_info("; sphere tracing needs oriented normals)\n");
  print_info("    -normals N       = auto | covariance | normals | oriented (default: ");
  print_value("auto");
  print_info(")\n    -kernel K        = poly4 | wendland | gaussian (default: ");
  print_value("poly4");
  print_info(")\n    -eps E           = off-center limit: valid iff ||c'(x)|| < 1 - E, 0 <= E < 1 (default: ");
  print_value("%g", kDefaultEps);
  print_info(")\n    -no_off_center   = do not apply the off-center limit (eq. 8.10)\n");
  print_info("    -threads N       = OpenMP threads, N >= 1 (default: all cores, or OMP_NUM_THREADS)\n");
  print_info("    -v               = also show PCL's own reader messages\n");
  print_info("    -h, --help       = this help\n");
  print_info("  Exit status: 0 on success, 1 on bad input or failure, 2 on a bad command line;\n");
  print_info("  on failure no output file is written.\n");
}

bool endsWithPng(const std::string& path) {
  if (path.size() < 4) return false;
  std::string ext = path.substr(path.size() - 4);
  ext = pss::detail::toLower(ext);
  return ext == ".png";
}

Settings parseCommandLine(int argc, char** argv, bool& help) {
  Settings s;
  std::vector<std::string> files;
  help = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "-h" || a == "--help" || a == "-help") {
      help = true;
      return s;
    }
    if (a.size() > 1 && a[0] == '-' && !std::isdigit(static_cast<unsigned char>(a[1])) && a[1] != '.') {
      if (a == "-no_off_center") { s.off_center_limit = false; continue; }
      if (a == "-v") { s.verbose = true; continue; }
      static const char* const with_value[] = {"-width", "-height", "-azimuth", "-elevation", "-fov",
                                               "-radius", "-k", "-radius_scale", "-operator", "-normals",
                                               "-kernel", "-eps", "-threads"};
      bool known = false;
      for (const char* o : with_value) known = known || a == o;
      if (!known) throw UsageError("unknown option '" + a + "' (see " + std::string(kTool) + " -h)");
      if (i + 1 >= argc) throw UsageError("option " + a + " needs a value");
      const std::string v = argv[++i];
      if (a == "-width" || a == "-height") {
        const int n = parseInt(a, v);
        if (n < 1 || n > 16384) throw UsageError("option " + a + ": " + v + " must be in [1, 16384]");
        (a == "-width" ? s.width : s.height) = n;
      } else if (a == "-azimuth") {
        s.azimuth = parseDouble(a, v);
      } else if (a == "-elevation") {
        s.elevation = parseDouble(a, v);
        if (!(std::abs(s.elevation) <= 90.0)) throw UsageError("option -elevation: " + v + " must be in [-90, 90]");
      } else if (a == "-fov") {
        s.fov = parseDouble(a, v);
        if (!(s.fov > 0.0 && s.fov < 180.0)) throw UsageError("option -fov: " + v + " must be in (0, 180)");
      } else if (a == "-radius") {
        s.radius = parseDouble(a, v);
        if (!(s.radius > 0.0)) throw UsageError("option -radius: " + v + " must be positive");
      } else if (a == "-k") {
        s.k = parseInt(a, v);
        s.k_given = true;
        if (s.k < 3) throw UsageError("option -k: " + v + " must be at least 3");
      } else if (a == "-radius_scale") {
        s.radius_scale = parseDouble(a, v);
        if (!(s.radius_scale > 0.0)) throw UsageError("option -radius_scale: " + v + " must be positive");
      } else if (a == "-operator") {
        s.method = parseName(a, v, pss::rayOperatorFromString);
      } else if (a == "-normals") {
        s.normals = parseName(a, v, pss::normalMethodFromString);
      } else if (a == "-kernel") {
        s.kernel = parseName(a, v, pss::kernelFromString);
      } else if (a == "-eps") {
        s.eps = parseDouble(a, v);
        if (!(s.eps >= 0.0 && s.eps < 1.0)) throw UsageError("option -eps: " + v + " must be in [0, 1)");
      } else if (a == "-threads") {
        s.threads = parseInt(a, v);
        if (s.threads < 1) throw UsageError("option -threads: " + v + " must be at least 1");
      }
      continue;
    }
    files.push_back(a);
  }
  if (files.size() != 2)
    throw UsageError("expected an input and an output file, got " + std::to_string(files.size()) + " file argument" +
                     (files.size() == 1 ? "" : "s") + " (see " + kTool + " -h)");
  if (s.radius > 0.0 && s.k_given) throw UsageError("options -radius and -k exclude each other");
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

/** The samples of the cloud with the support chosen on the command line. */
template <typename PointT>
pss::SurfaceSamples samplesOf(const Settings& s, const pcl::PointCloud<PointT>& cloud) {
  pss::SampleExtraction ex;
  const bool own = pss::hasOwnSupport<PointT>() && !(s.radius > 0.0) && !s.k_given;
  pss::SurfaceSamples samples = pss::samplesFromCloud(cloud, nullptr, ex, own);
  if (samples.positions.empty())
    throw pss::InvalidInputError("'" + s.input + "' has no finite point (all " + std::to_string(cloud.size()) +
                                 " points are NaN or Inf)");
  if (own) return samples;
  if (s.radius > 0.0) {
    samples.mode = pss::SupportMode::Global;
    samples.radius = s.radius;
    return samples;
  }
  const int k = s.k_given ? s.k : kDefaultK;
  if (static_cast<int>(samples.size()) <= k)
    throw pss::InvalidInputError("'" + s.input + "' has only " + std::to_string(samples.size()) +
                                 " finite points; -k " + std::to_string(k) + " needs at least " +
                                 std::to_string(k + 1) + " (pass a smaller -k or -radius)");
  pcl::PointCloud<pcl::PointXYZ> finite;
  finite.reserve(samples.size());
  for (const Eigen::Vector3d& p : samples.positions)
    finite.push_back(pcl::PointXYZ(static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z())));
  const std::vector<double> dk = pss::kthNeighborDistances(finite, k, nullptr, s.threads);
  samples.mode = pss::SupportMode::PerPoint;
  samples.radii.resize(dk.size());
  for (std::size_t i = 0; i < dk.size(); ++i) samples.radii[i] = s.radius_scale * dk[i];
  std::vector<double> sorted(samples.radii);
  std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
  const double med = sorted[sorted.size() / 2];
  if (!(med > 0.0))
    throw pss::InvalidInputError("'" + s.input + "': more than half of the points coincide with their k = " +
                                 std::to_string(k) + " nearest neighbours");
  for (double& r : samples.radii)
    if (!(r > 0.0)) r = med;  // duplicated points
  return samples;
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
  pss::SurfaceSamples samples = samplesOf(s, cloud);
  pss::SurfaceOptions so;
  so.kernel = s.kernel;
  so.normal_method = s.normals;
  so.off_center_limit = s.off_center_limit;
  so.off_center_epsilon = s.eps;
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
  ro.threads = s.threads;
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

  const int threads = pss::detail::threadCount(s.threads);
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
  pss::tools::checkOutputPath(s.output);
  pcl::PCLPointCloud2 blob;
  const pss::io::CloudFields fields = pss::tools::loadInput(s.input, s.verbose, blob);
  const bool needs_normals =
      s.normals == pss::NormalMethod::InputNormals || s.normals == pss::NormalMethod::OrientedAverage;
  if (needs_normals && !fields.has_normals)
    throw pss::InvalidInputError(std::string("option -normals ") + toString(s.normals) + " needs input normals but '" +
                                 s.input + "' has no normal_x normal_y normal_z fields");
  if (fields.has_ellipsoid) return run<pss::PointEllipsoid>(s, blob, "pss::PointEllipsoid");
  if (fields.has_radius) return run<pss::PointRadius>(s, blob, "pss::PointRadius");
  if (fields.has_normals) return run<pcl::PointNormal>(s, blob, "pcl::PointNormal");
  return run<pcl::PointXYZ>(s, blob, "pcl::PointXYZ");
}

}  // namespace

int main(int argc, char** argv) {
  return pss::tools::toolMain(kTool, argc, argv, parseCommandLine, runTool, printHelp);
}
