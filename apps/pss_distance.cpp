// pss_distance: "how far did it move?" The distance of every point of a compared cloud to a
// reference cloud (nearest point), mesh (nearest triangle) or the reference's point set
// surface (projection distance), with statistics, a coloured PLY and a histogram PNG.
#include <pss/common/exceptions.h>
#include <pss/common/point_types.h>
#include <pss/io/cloud_io.h>
#include <pss/io/image_io.h>
#include <pss/io/mesh_io.h>
#include <pss/surface/distance.h>
#include <pss/surface/point_set_surface.h>

#include "drawing.h"
#include "support_options.h"
#include "tool_support.h"

#include <pcl/console/print.h>
#include <pcl/console/time.h>
#include <pcl/point_types.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

using namespace pcl::console;
using pss::tools::messageOf;
using pss::tools::parseDouble;
using pss::tools::parseName;
using pss::tools::UsageError;

namespace {

const char* const kTool = "pss_distance";
constexpr int kHistogramWidth = 800;
constexpr int kHistogramHeight = 480;
constexpr int kDefaultBins = 40;

struct Settings {
  std::string reference;
  std::string input;  // the compared cloud
  std::string out, histogram;
  bool to_surface = false;
  pss::tools::SurfaceSettings support;  // -radius -k -radius_scale -normals -kernel -eps -no_off_center -threads
  pss::ProjectionOptions projection;    // -operator -max_iterations -tolerance
  bool bias_correction = true;
  bool has_range = false;
  double lo = 0.0, hi = 0.0;
  int bins = kDefaultBins;
  bool ascii = false;
  bool verbose = false;
};

pss::ProjectionOptions defaultProjection() {
  pss::ProjectionOptions p;
  p.method = pss::ProjectionOperator::Orthogonal;  // the distance to the foot point
  p.compute_curvature = false;
  p.compute_normal = false;
  return p;
}

void printHelp() {
  const pss::ProjectionOptions d = defaultProjection();
  pss::tools::SurfaceHelp help;
  help.normals_note = ": the file's normals when present, else covariance";
  print_info("Syntax is: %s reference.{pcd,ply} compared.{pcd,ply} [-out colored.ply] [-histogram hist.png]\n"
             "           [-to_surface] [options]\n",
             kTool);
  print_info(
      "  How far did it move? The distance of every compared point to the reference:\n"
      "    a cloud     the nearest reference point;\n"
      "    a mesh      (a PLY with faces) the nearest triangle, exact point-triangle distance;\n"
      "    -to_surface the reference's point set surface (Adamson & Alexa): |x - P(x)|, P the\n"
      "                projection, built with the support options below (a mesh's vertices\n"
      "                are its samples).\n"
      "  Prints the mean, RMS, max and the 50/90/95/99th percentiles on stdout, one per line, and\n"
      "  the count of points without a distance (NaN: non-finite coordinates, failed projection).\n"
      "  Inputs are never modified; outputs are written atomically (temporary file + rename).\n");
  print_info("  where options are:\n");
  print_info("    -out F.ply       = the compared points coloured by distance: x y z, red green blue and a\n"
             "                       float property distance (NaN and black where there is none); the colour\n"
             "                       map and its range are written as header comments\n");
  print_info("    -histogram F.png = a histogram of the distances over the colour range (%d x %d pixels,\n"
             "                       bars coloured like -out, labelled distance and count axes)\n",
             kHistogramWidth, kHistogramHeight);
  print_info("    -range LO,HI     = the range of the colour map and the histogram (default: 0 to the 99th\n"
             "                       percentile, or the max when that is 0)\n");
  pss::tools::printOption("    -bins N          = histogram bars", std::to_string(kDefaultBins));
  print_info("    -to_surface      = distance to the reference's point set surface (else its points or faces)\n");
  print_info("  surface options (with -to_surface):\n");
  pss::tools::printSupportHelp(help);
  pss::tools::printNormalsHelp(help);
  pss::tools::printKernelHelp(help);
  print_info("    -operator OP     = simple | almost | orthogonal (default: ");
  print_value("%s", toString(d.method));
  print_info(")\n");
  print_info("    -no_bias_correction = distance to the plain surface f = 0, not moved back by the smoothing\n"
             "                       bias H m2 / 2 along the normal (default: corrected)\n");
  print_info("    -max_iterations M = iteration limit per point (default: ");
  print_value("%d", d.max_iterations);
  print_info(")\n");
  print_info("    -tolerance T     = stop when a step is below T x local support radius (default: ");
  print_value("%g", d.tolerance);
  print_info(")\n");
  pss::tools::printThreadsHelp();
  print_info("    -ascii           = write an ascii PLY instead of binary\n");
  pss::tools::printHelpTail();
}

bool endsWith(const std::string& path, const char* ext) {
  std::string e = std::filesystem::path(path).extension().string();
  std::transform(e.begin(), e.end(), e.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return e == ext;
}

bool samePath(const std::string& a, const std::string& b) {
  std::error_code ec;
  if (std::filesystem::exists(a, ec) && std::filesystem::exists(b, ec)) return std::filesystem::equivalent(a, b, ec);
  return std::filesystem::weakly_canonical(a, ec) == std::filesystem::weakly_canonical(b, ec);
}

Settings parseCommandLine(int argc, char** argv, bool& help) {
  Settings s;
  s.projection = defaultProjection();
  pss::tools::OptionParser parser(kTool);
  s.support.addTo(parser);
  parser.flag("-to_surface", [&] { s.to_surface = true; });
  parser.flag("-no_bias_correction", [&] { s.bias_correction = false; });
  parser.flag("-ascii", [&] { s.ascii = true; });
  parser.flag("-v", [&] { s.verbose = true; });
  parser.value("-out", [&](const std::string&, const std::string& v) { s.out = v; });
  parser.value("-histogram", [&](const std::string&, const std::string& v) { s.histogram = v; });
  parser.value("-range", [&](const std::string& a, const std::string& v) {
    const std::size_t comma = v.find(',');
    if (comma == std::string::npos) throw UsageError("option " + a + ": '" + v + "' is not LO,HI");
    s.lo = parseDouble(a, v.substr(0, comma));
    s.hi = parseDouble(a, v.substr(comma + 1));
    if (!(s.lo < s.hi)) throw UsageError("option " + a + ": LO " + v.substr(0, comma) + " must be below HI " + v.substr(comma + 1));
    s.has_range = true;
  });
  parser.value("-bins", [&](const std::string& a, const std::string& v) { s.bins = pss::tools::parseIntAtLeast(a, v, 1); });
  pss::tools::addProjectionOptions(parser, s.projection);
  const std::vector<std::string> files = parser.parse(argc, argv, help);
  if (help) return s;
  if (files.size() != 2)
    throw UsageError("expected a reference and a compared cloud, got " + std::to_string(files.size()) +
                     " file argument" + (files.size() == 1 ? "" : "s"));
  s.support.check();
  s.reference = files[0];
  s.input = files[1];
  pss::tools::requireCloudPaths({&s.reference, &s.input});
  if (!s.out.empty() && !endsWith(s.out, ".ply")) throw UsageError("option -out: '" + s.out + "' must be a .ply file");
  if (!s.histogram.empty() && !endsWith(s.histogram, ".png"))
    throw UsageError("option -histogram: '" + s.histogram + "' must be a .png file");
  for (const std::string* o : {&s.out, &s.histogram})
    for (const std::string* in : {&s.reference, &s.input})
      if (!o->empty() && samePath(*o, *in)) throw UsageError("refusing to overwrite the input '" + *in + "'");
  if (!s.to_surface && (s.support.radius > 0.0 || s.support.k_given))
    throw UsageError("-radius and -k describe the surface of -to_surface; without it the reference is a cloud or mesh");
  return s;
}

/** The heartbeat line of the distance loop. */
std::function<std::string()> progressMessage(const std::atomic<std::size_t>& done, std::size_t n, int threads) {
  return [&done, n, threads] {
    const std::size_t d = std::min(done.load(), n);
    char line[96];
    std::snprintf(line, sizeof(line), "measured %zu of %zu points (%.0f%%) ", d, n, n ? 100.0 * double(d) / double(n) : 100.0);
    return line + pss::tools::withThreads(threads);
  };
}

/** Distances to the point set surface of the reference, read as PointT. */
template <typename PointT>
std::vector<double> surfaceDistances(const Settings& s, const pcl::PCLPointCloud2& blob, const pss::io::CloudFields& fields,
                                     const char* type_name, const Eigen::Matrix3Xd& q, std::string& mode) {
  const pss::tools::SurfaceSettings& st = s.support;
  pcl::PointCloud<PointT> cloud;
  pss::io::fromCloud2(blob, cloud, s.reference);
  const std::size_t finite = pss::tools::countFinite(cloud, s.reference);
  st.checkNormals(fields, s.reference);
  st.checkK<PointT>(finite, s.reference);
  st.printInputSupport(type_name, st.ownSupport<PointT>(), fields.has_ellipsoid);
  print_info(", operator ");
  print_value("%s", toString(s.projection.method));
  print_info(", bias correction ");
  print_value("%s\n", s.bias_correction ? "on" : "off");
  const pss::SurfaceSamples samples = st.samples(cloud, s.reference);
  if (st.selectsScale<PointT>()) pss::tools::SurfaceSettings::printChosenRadii(samples.radii.data(), samples.radii.size());
  pss::SurfaceOptions so = st.surface;
  so.bias_correction = s.bias_correction;
  so.threads = st.threads;
  std::atomic<std::size_t> done{0};
  std::vector<double> d;
  const int threads = st.threadCount();
  pss::tools::runTimed(kTool, progressMessage(done, q.cols(), threads), s.reference, [&] {
    const pss::PointSetSurface surface(samples, so);
    pss::distance::DistanceOptions o;
    o.threads = st.threads;
    o.progress = &done;
    d = pss::distance::cloudToSurface(surface, q, s.projection, o);
  });
  mode = "point set surface";
  return d;
}

std::vector<double> niceTicks(double lo, double hi, int target, double min_step = 0.0) {
  const double raw = (hi - lo) / target;
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  const double f = raw / mag;
  double step = (f < 1.5 ? 1.0 : f < 3.5 ? 2.0 : f < 7.5 ? 5.0 : 10.0) * mag;
  step = std::max(step, min_step);
  std::vector<double> t;
  for (long k = static_cast<long>(std::ceil(lo / step - 1e-9)); k * step <= hi + 1e-9 * step; ++k) t.push_back(k * step);
  return t;
}

/** The histogram picture: white background, bars coloured by the colour map at their centre,
 *  distance ticks below, count ticks on the left, the axis names, the points beyond HI. */
pss::io::RgbImage drawHistogram(const pss::distance::Histogram& h) {
  using pss::tools::drawText;
  using pss::tools::textWidth;
  pss::io::RgbImage img(kHistogramWidth, kHistogramHeight, 255, 255, 255);
  const int scale = 2, L = 100, R = 30, T = 50, B = 80;
  const int x0 = L, x1 = kHistogramWidth - R, y0 = T, y1 = kHistogramHeight - B;  // plot box, y1 = zero line
  const unsigned char black[3] = {0, 0, 0}, grey[3] = {215, 215, 215};
  std::size_t top = 1;
  for (std::size_t c : h.counts) top = std::max(top, c);
  const std::vector<double> yt = niceTicks(0.0, static_cast<double>(top), 5, 1.0);
  const double ymax = std::max(static_cast<double>(top), yt.back());
  auto yOf = [&](double c) { return y1 - static_cast<int>(std::lround(c / ymax * (y1 - y0))); };
  for (double c : yt) {  // grid lines and count labels
    const int y = yOf(c);
    if (c > 0) pss::tools::fillRect(img, x0 + 1, y, x1, y + 1, grey);
    pss::tools::fillRect(img, x0 - 6, y, x0, y + 1, black);
    const std::string label = pss::tools::shortNumber(c);
    drawText(img, x0 - 10 - textWidth(label, scale), y - 5, label, scale, black);
  }
  const int bins = static_cast<int>(h.counts.size());
  for (int b = 0; b < bins; ++b) {
    const int bx0 = x0 + static_cast<int>(std::lround(double(b) * (x1 - x0) / bins));
    const int bx1 = x0 + static_cast<int>(std::lround(double(b + 1) * (x1 - x0) / bins));
    double rgb[3];
    pss::tools::coolWarm((b + 0.5) / bins, rgb);
    const unsigned char col[3] = {static_cast<unsigned char>(std::lround(255 * rgb[0])),
                                  static_cast<unsigned char>(std::lround(255 * rgb[1])),
                                  static_cast<unsigned char>(std::lround(255 * rgb[2]))};
    pss::tools::fillRect(img, bx0 + (bx1 - bx0 > 3 ? 1 : 0), yOf(static_cast<double>(h.counts[b])), bx1, y1, col);
  }
  pss::tools::fillRect(img, x0, y0, x0 + 1, y1 + 1, black);  // axes
  pss::tools::fillRect(img, x0, y1, x1, y1 + 1, black);
  for (double v : niceTicks(h.lo, h.hi, 6)) {  // distance ticks
    const int x = x0 + static_cast<int>(std::lround((v - h.lo) / (h.hi - h.lo) * (x1 - x0)));
    pss::tools::fillRect(img, x, y1, x + 1, y1 + 7, black);
    const std::string label = pss::tools::shortNumber(std::abs(v) < 1e-12 * (h.hi - h.lo) ? 0.0 : v);
    drawText(img, x - textWidth(label, scale) / 2, y1 + 12, label, scale, black);
  }
  drawText(img, (x0 + x1 - textWidth("distance", scale)) / 2, kHistogramHeight - 30, "distance", scale, black);
  drawText(img, x0 - textWidth("count", scale) / 2, y0 - 30, "count", scale, black);
  if (h.above > 0) {
    const std::string note = "above range: " + std::to_string(h.above);
    drawText(img, x1 - textWidth(note, scale), y0 - 30, note, scale, black);
  }
  return img;
}

/** x y z, rgb (PCL's packed float, written as red green blue) and distance, packed. */
pcl::PCLPointCloud2 colouredBlob(const Eigen::Matrix3Xd& q, const std::vector<double>& d, double lo, double hi) {
  pcl::PCLPointCloud2 b;
  const char* names[5] = {"x", "y", "z", "rgb", "distance"};
  for (int k = 0; k < 5; ++k) {
    pcl::PCLPointField f;
    f.name = names[k];
    f.offset = 4 * k;
    f.datatype = pcl::PCLPointField::FLOAT32;
    f.count = 1;
    b.fields.push_back(f);
  }
  b.point_step = 20;
  b.width = static_cast<std::uint32_t>(q.cols());
  b.height = 1;
  b.row_step = b.point_step * b.width;
  b.data.resize(static_cast<std::size_t>(b.row_step));
  bool dense = true;
  for (Eigen::Index i = 0; i < q.cols(); ++i) {
    float v[5] = {static_cast<float>(q(0, i)), static_cast<float>(q(1, i)), static_cast<float>(q(2, i)), 0.0f,
                  static_cast<float>(d[i])};
    std::uint32_t rgb = 0;  // black without a distance
    if (std::isfinite(d[i])) {
      double c[3];
      pss::tools::coolWarm((d[i] - lo) / (hi - lo), c);
      rgb = (static_cast<std::uint32_t>(std::lround(255 * c[0])) << 16) |
            (static_cast<std::uint32_t>(std::lround(255 * c[1])) << 8) | static_cast<std::uint32_t>(std::lround(255 * c[2]));
    }
    std::memcpy(&v[3], &rgb, 4);
    dense = dense && q.col(i).allFinite();
    std::memcpy(&b.data[static_cast<std::size_t>(i) * 20], v, 20);
  }
  b.is_dense = dense;
  return b;
}

void printStatistics(const pss::distance::DistanceStatistics& st) {
  std::printf("points        %zu\n", st.count);
  std::printf("no distance   %zu (NaN)\n", st.invalid);
  std::printf("mean          %.6g\n", st.mean);
  std::printf("rms           %.6g\n", st.rms);
  std::printf("max           %.6g\n", st.max);
  std::printf("p50           %.6g\n", st.p50);
  std::printf("p90           %.6g\n", st.p90);
  std::printf("p95           %.6g\n", st.p95);
  std::printf("p99           %.6g\n", st.p99);
  std::fflush(stdout);
}

int runTool(const Settings& s) {
  if (!s.out.empty()) pss::tools::checkOutputPath(s.out);
  if (!s.histogram.empty()) pss::tools::checkOutputPath(s.histogram);

  pcl::PCLPointCloud2 ref_blob, cmp_blob;
  const pss::io::CloudFields ref_fields = pss::tools::loadInput(s.reference, s.verbose, ref_blob, "reference");
  pss::tools::loadInput(s.input, s.verbose, cmp_blob, "compared");
  pcl::PointCloud<pcl::PointXYZ> compared;
  pss::io::fromCloud2(cmp_blob, compared, s.input);
  const Eigen::Matrix3Xd q = pss::distance::positionsOf(compared);
  const int threads = s.support.threadCount();

  std::vector<double> d;
  std::string mode;
  TicToc tt;
  tt.tic();
  if (s.to_surface) {
    pss::tools::dispatchPointType(ref_fields, [&](auto point, const char* name) {
      d = surfaceDistances<decltype(point)>(s, ref_blob, ref_fields, name, q, mode);
      return 0;
    });
  } else {
    pcl::PointCloud<pcl::PointXYZ> ref;
    pss::io::fromCloud2(ref_blob, ref, s.reference);
    const Eigen::Matrix3Xd rv = pss::distance::positionsOf(ref);
    pss::distance::DistanceOptions o;
    o.threads = s.support.threads;
    std::atomic<std::size_t> done{0};
    o.progress = &done;
    const std::size_t faces = pss::io::plyFaceCount(s.reference);
    if (faces > 0) {
      pcl::PolygonMesh mesh;
      {
        pss::tools::QuietPcl quiet(s.verbose);
        pss::io::loadMesh(s.reference, mesh);
      }
      Eigen::Matrix3Xd mv;
      Eigen::Matrix3Xi t;
      pss::distance::meshTriangles(mesh, mv, t);
      print_info("Reference is a mesh: ");
      print_value("%zu", mesh.polygons.size());
      print_info(" faces, ");
      print_value("%ld", static_cast<long>(t.cols()));
      print_info(" triangles\n");
      pss::tools::runTimed(kTool, progressMessage(done, q.cols(), threads), s.reference,
                           [&] { d = pss::distance::cloudToMesh(mv, t, q, o); });
      mode = "mesh, nearest triangle";
    } else {
      pss::tools::runTimed(kTool, progressMessage(done, q.cols(), threads), s.reference,
                           [&] { d = pss::distance::cloudToCloud(rv, q, o); });
      mode = "cloud, nearest point";
    }
  }
  const double ms = tt.toc();
  print_info("Measured ");
  print_value("%zu", d.size());
  print_info(" points against the reference (%s) in ", mode.c_str());
  print_value("%g", ms);
  print_info(" ms with ");
  print_value("%d", threads);
  print_info(" thread(s)\n");

  const pss::distance::DistanceStatistics st = pss::distance::summarize(d);
  if (st.valid() == 0)
    throw pss::InvalidInputError("no compared point of '" + s.input + "' got a distance (all " +
                                 std::to_string(st.count) + " are NaN)" +
                                 (s.to_surface ? "; they are outside the surface's support (raise -radius or -k)" : ""));
  printStatistics(st);

  double lo = s.lo, hi = s.hi;
  if (!s.has_range) {
    lo = 0.0;
    hi = st.p99 > 0.0 ? st.p99 : st.max;
    if (!(hi > lo)) hi = 1.0;  // every distance 0: any range shows them at the low end
  }
  if (!s.out.empty() || !s.histogram.empty()) {
    print_info("Colour range ");
    print_value("[%g, %g]", lo, hi);
    print_info("%s\n", s.has_range ? " (-range)" : " (0 to the 99th percentile)");
  }
  pss::io::RgbImage picture;
  if (!s.histogram.empty()) picture = drawHistogram(pss::distance::histogram(d, lo, hi, s.bins));
  if (!s.out.empty()) {
    pss::io::SaveOptions so;
    so.binary = !s.ascii;
    char range[96];
    std::snprintf(range, sizeof range, "pss_distance colour range: %.9g %.9g (clamped outside)", lo, hi);
    so.comments = {"pss_distance: distance of each point to '" + s.reference + "' (" + mode + ")",
                   "pss_distance colour map: " + pss::tools::coolWarmDescription(), range,
                   "pss_distance: points without a distance have distance nan and colour 0 0 0"};
    tt.tic();
    {
      pss::tools::QuietPcl quiet(s.verbose);
      pss::io::saveCloud(s.out, colouredBlob(q, d, lo, hi), so);
    }
    pss::tools::printSaved(s.out, tt.toc(), std::to_string(d.size()) + " points: x y z red green blue distance");
  }
  if (!s.histogram.empty()) {
    tt.tic();
    pss::io::saveRgbPng(s.histogram, picture);
    pss::tools::printSaved(s.histogram, tt.toc(),
                           std::to_string(kHistogramWidth) + " x " + std::to_string(kHistogramHeight) + " histogram");
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  return pss::tools::toolMain(kTool, argc, argv, parseCommandLine, runTool, printHelp);
}
