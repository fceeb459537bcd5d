// pss_ellipsoids: one covariance ellipsoid per point of a clean cloud (seed 8.3.1), written as
// pss::PointEllipsoid for pss_project, in the style of PCL's command-line tools.
#include <pss/common/detail/util.h>
#include <pss/common/exceptions.h>
#include <pss/common/point_types.h>
#include <pss/ellipsoids/covariance_ellipsoid_estimation.h>
#include <pss/io/cloud_io.h>

#include "tool_support.h"

#include <pcl/common/io.h>
#include <pcl/console/print.h>
#include <pcl/console/time.h>
#include <pcl/point_types.h>

#include <omp.h>

#include <cmath>
#include <string>
#include <vector>

using namespace pcl::console;
using pss::tools::messageOf;
using pss::tools::parseDouble;
using pss::tools::parseInt;
using pss::tools::QuietPcl;
using pss::tools::UsageError;

namespace {

const char* const kTool = "pss_ellipsoids";

/** The tool's -sectors default: the sector neighbourhood [recon], the better estimate where it
 *  was measured (pss_bench compact: on the cylinder and torus grids the error target needs 768
 *  instead of more samples with it, and every best ellipsoid representation used it). The
 *  library keeps the seed's kNN covariance (CovarianceEllipsoidOptions::sectors 0). */
constexpr int kDefaultSectors = 8;

/** The library's options with the tool's defaults. */
pss::CovarianceEllipsoidOptions toolDefaults() {
  pss::CovarianceEllipsoidOptions o;
  o.sectors = kDefaultSectors;
  return o;
}

struct Settings {
  std::string input, output;
  int k = 16;
  pss::CovarianceEllipsoidOptions options = toolDefaults();
  bool ascii = false;
  bool verbose = false;
};

void printHelp() {
  const pss::CovarianceEllipsoidOptions d = toolDefaults();
  print_info("Syntax is: %s input.{pcd,ply} output.{pcd,ply} [options]\n", kTool);
  print_info(
      "  Estimates one ellipsoidal support per input point from its symmetrised k-nearest-neighbour\n"
      "  set (Adamson & Alexa, seed 8.3.1): covariance about the point (eq. 8.11), gamma_k\n"
      "  correction (eq. 8.13), H = gamma^-1/2 R Lambda^1/2 (eq. 8.14), the normal axis clamped to\n"
      "  max(sqrt(lambda3/gamma), eta a2, c sagitta), spheres where a2/a1 >= the sphere ratio.\n"
      "  Output fields: x y z normal_x normal_y normal_z t1_x t1_y t1_z t2_x t2_y t2_z a1 a2 a3\n"
      "  (pss::PointEllipsoid; pss_project uses them as the supports). Normals are oriented by the\n"
      "  input normals when present, else by propagation along a minimum spanning tree.\n"
      "  Points with non-finite coordinates are left out; points whose neighbours are collinear\n"
      "  are NaN. Written atomically (binary unless -ascii).\n");
  print_info("  where options are:\n");
  print_info("    -k K             = neighbours per point, K >= 3 (default: ");
  print_value("%d", Settings().k);
  print_info(")\n    -eta E           = normal half-axis >= E x a2, E >= 0 (default: ");
  print_value("%g", d.normal_axis_ratio);
  print_info(")\n    -sagitta C       = normal half-axis >= C x sagitta of the tangential ellipse, C >= 0 (default: ");
  print_value("%g", d.sagitta_factor);
  print_info(")\n    -sphere_ratio Q  = a2/a1 >= Q gives a sphere of radius a1, Q >= 0, > 1 never (default: ");
  print_value("%g", d.sphere_ratio);
  print_info(")\n    -scale S         = global overlap scale of every half-axis, S > 0 (default: ");
  print_value("%g", d.scale);
  print_info(")\n    -coverage F      = enlarge until at least F of the neighbours are inside, 0 <= F <= 1 (default: ");
  print_value("%g", d.min_coverage);
  print_info(")\n    -sectors S       = estimate from the nearest neighbours in each of S tangent sectors, S >= 3:\n");
  print_info("                       ellipses that span the local spacing in every direction, for\n");
  print_info("                       anisotropic samplings; 0 = the whole neighbourhood (default: ");
  print_value("%d", d.sectors);
  print_info(")\n    -sector_count C  = neighbours kept per sector, C >= 1 (default: ");
  print_value("%d", d.sector_count);
  print_info(")\n    -no_symmetrize   = use the plain kNN lists (default: symmetrised)\n");
  print_info("    -no_orient       = without input normals, leave the normal signs arbitrary\n");
  pss::tools::printThreadsHelp();
  print_info("    -ascii           = write ascii instead of binary\n");
  pss::tools::printHelpTail();
}

Settings parseCommandLine(int argc, char** argv, bool& help) {
  Settings s;
  pss::CovarianceEllipsoidOptions& o = s.options;
  pss::tools::OptionParser parser(kTool);
  parser.flag("-no_symmetrize", [&] { o.symmetrize = false; });
  parser.flag("-no_orient", [&] { o.orient = false; });
  parser.flag("-ascii", [&] { s.ascii = true; });
  parser.flag("-v", [&] { s.verbose = true; });
  auto nonNegative = [](const std::string& a, const std::string& v) {
    const double x = parseDouble(a, v);
    if (!(x >= 0.0)) throw UsageError("option " + a + ": " + v + " must be >= 0");
    return x;
  };
  parser.value("-k", [&](const std::string& a, const std::string& v) { s.k = pss::tools::parseIntAtLeast(a, v, 3); });
  parser.value("-eta", [&](const std::string& a, const std::string& v) { o.normal_axis_ratio = nonNegative(a, v); });
  parser.value("-sagitta", [&](const std::string& a, const std::string& v) { o.sagitta_factor = nonNegative(a, v); });
  parser.value("-sphere_ratio", [&](const std::string& a, const std::string& v) { o.sphere_ratio = nonNegative(a, v); });
  parser.value("-scale", [&](const std::string& a, const std::string& v) { o.scale = pss::tools::parsePositive(a, v); });
  parser.value("-coverage", [&](const std::string& a, const std::string& v) {
    o.min_coverage = nonNegative(a, v);
    if (o.min_coverage > 1.0) throw UsageError("option -coverage: " + v + " must be at most 1");
  });
  parser.value("-threads", [&](const std::string& a, const std::string& v) { o.threads = pss::tools::parseIntAtLeast(a, v, 1); });
  parser.value("-sectors", [&](const std::string& a, const std::string& v) {
    o.sectors = parseInt(a, v);
    if (o.sectors < 0 || o.sectors == 1 || o.sectors == 2) throw UsageError("option -sectors: " + v + " must be 0 or at least 3");
  });
  parser.value("-sector_count", [&](const std::string& a, const std::string& v) {
    o.sector_count = pss::tools::parseIntAtLeast(a, v, 1);
  });
  const std::vector<std::string> files = parser.parse(argc, argv, help);
  if (help) return s;
  parser.requireInputAndOutput(files);
  s.input = files[0];
  s.output = files[1];
  pss::tools::requireCloudPaths({&s.input, &s.output});
  return s;
}

template <typename PointT>
int run(const Settings& s, const pcl::PCLPointCloud2& blob, const char* type) {
  typename pcl::PointCloud<PointT>::Ptr raw(new pcl::PointCloud<PointT>);
  pss::io::fromCloud2(blob, *raw, s.input);
  typename pcl::PointCloud<PointT>::Ptr cloud(new pcl::PointCloud<PointT>);
  cloud->reserve(raw->size());
  for (const auto& p : *raw)
    if (std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z)) cloud->push_back(p);
  cloud->sensor_origin_ = raw->sensor_origin_;
  cloud->sensor_orientation_ = raw->sensor_orientation_;
  const std::size_t skipped = raw->size() - cloud->size();
  if (cloud->empty()) throw pss::InvalidInputError("'" + s.input + "' has no finite point");
  if (static_cast<std::size_t>(s.k) >= cloud->size())
    throw pss::InvalidInputError("option -k: " + std::to_string(s.k) + " needs more than " + std::to_string(s.k) +
                                 " finite points, '" + s.input + "' has " + std::to_string(cloud->size()));
  const int threads = pss::detail::threadCount(s.options.threads);
  print_info("Estimating ellipsoids as ");
  print_value("%s", type);
  print_info(": k ");
  print_value("%d", s.k);
  print_info(", eta ");
  print_value("%g", s.options.normal_axis_ratio);
  print_info(", sphere ratio ");
  print_value("%g", s.options.sphere_ratio);
  print_info(", coverage ");
  print_value("%g", s.options.min_coverage);
  if (s.options.sectors > 0) {
    print_info(", sectors ");
    print_value("%d x %d", s.options.sectors, s.options.sector_count);
  }
  print_info(", threads ");
  print_value("%d\n", threads);

  pss::CovarianceEllipsoidEstimation<PointT> est;
  est.setInputCloud(cloud);
  est.setKSearch(s.k);
  est.setOptions(s.options);
  pcl::PointCloud<pss::PointEllipsoid> out;
  TicToc tt;
  tt.tic();
  try {
    est.compute(out);
  } catch (const pcl::PCLException& e) {
    throw pss::InvalidInputError("'" + s.input + "': " + messageOf(e));
  }
  const double ms = tt.toc();
  std::size_t spheres = 0, degenerate = 0;
  for (auto st : est.getStatus()) {
    spheres += st == pss::EllipsoidStatus::Sphere;
    degenerate += st == pss::EllipsoidStatus::Degenerate;
  }
  if (degenerate == out.size())
    throw pss::InvalidInputError("'" + s.input + "': every neighbourhood is collinear or degenerate (raise -k)");
  print_info("Estimated ");
  print_value("%zu", out.size());
  print_info(" ellipsoids in ");
  print_value("%g", ms);
  print_info(" ms: ");
  print_value("%zu", out.size() - spheres - degenerate);
  print_info(" anisotropic, ");
  print_value("%zu", spheres);
  print_info(" spheres, ");
  print_value("%zu", degenerate);
  print_info(" degenerate (NaN); normals oriented by %s\n",
             est.usedInputNormals() ? "the input normals" : (s.options.orient ? "MST propagation" : "nothing"));
  if (skipped > 0) {
    print_info("Skipped ");
    print_value("%zu", skipped);
    print_info(" input points with non-finite coordinates\n");
  }
  out.sensor_origin_ = cloud->sensor_origin_;
  out.sensor_orientation_ = cloud->sensor_orientation_;
  tt.tic();
  {
    QuietPcl quiet(s.verbose);
    pss::io::saveCloud(s.output, out, !s.ascii);
  }
  pss::tools::printSaved(s.output, tt.toc(), std::to_string(out.size()) + " points");
  return 0;
}

int runTool(const Settings& s) {
  pss::tools::checkOutputPath(s.output);

  pcl::PCLPointCloud2 blob;
  const pss::io::CloudFields fields = pss::tools::loadInput(s.input, s.verbose, blob);
  if (fields.has_normals) return run<pcl::PointNormal>(s, blob, "pcl::PointNormal");
  return run<pcl::PointXYZ>(s, blob, "pcl::PointXYZ");
}

}  // namespace

int main(int argc, char** argv) {
  return pss::tools::toolMain(kTool, argc, argv, parseCommandLine, runTool, printHelp);
}
