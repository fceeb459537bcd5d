// pss_resample: floater resampling of a point set surface (seed 8.3.3): an even sampling whose
// spacing follows a curvature-based local feature size, written as pss::PointRadius for
// pss_project / pss_mesh / pss_render.
#include <pss/common/detail/util.h>
#include <pss/common/exceptions.h>
#include <pss/common/point_types.h>
#include <pss/floaters/floater_resampling.h>
#include <pss/io/cloud_io.h>

#include "support_options.h"
#include "tool_support.h"

#include <pcl/console/print.h>
#include <pcl/console/time.h>
#include <pcl/point_types.h>

#include <atomic>
#include <cmath>
#include <string>
#include <vector>

using namespace pcl::console;
using pss::detail::formatNumber;
using pss::tools::messageOf;
using pss::tools::parseDouble;
using pss::tools::printOption;
using pss::tools::parseIntAtLeast;
using pss::tools::QuietPcl;
using pss::tools::UsageError;

namespace {

const char* const kTool = "pss_resample";

struct Settings {
  std::string input, output;
  pss::tools::SurfaceSettings support;  // -radius -k -radius_scale -normals -kernel -eps -no_off_center -threads
  pss::FloaterOptions options;
  bool ascii = false;
  bool verbose = false;
};

void printHelp() {
  const pss::FloaterOptions d;
  print_info("Syntax is: %s input.{pcd,ply} output.{pcd,ply} [-rho 0.3] [-initial 10000] [-dt 0.2] [options]\n", kTool);
  print_info(
      "  Resamples the point set surface of the input with floaters (Witkin-Heckbert particles that\n"
      "  stay on the surface and repel each other; seed 8.3.3): spacing rho x the local feature size\n"
      "  1 / k_max, limited in its rate of increase, so dense where the surface bends and sparse where\n"
      "  it is flat. Output fields: x y z normal_x normal_y normal_z (exact normal) radius (support\n"
      "  radius, proportional to the spacing): pss::PointRadius, which pss_project, pss_mesh and\n"
      "  pss_render read as it is. Written atomically (binary unless -ascii).\n");
  print_info("  where options are:\n");
  printOption("    -rho R           = target spacing as a fraction of the local feature size, R > 0", formatNumber(d.rho));
  printOption("    -initial N       = initial floaters, a random subset of the input, N >= 1", std::to_string(d.initial_count));
  printOption("    -dt T            = Euler step, T > 0 (halved while the energy rises)", formatNumber(d.dt));
  printOption("    -lipschitz L     = the lfs grows by at most L per unit distance, 0 < L <= 1", formatNumber(d.lipschitz));
  printOption("    -lfs_min V       = smallest lfs, V > 0", "2 x the median sample spacing");
  printOption("    -lfs_max V       = largest lfs, V > 0", "half the bounding-box diagonal");
  printOption("    -iterations N    = iteration limit, N >= 1", std::to_string(d.max_iterations));
  printOption("    -tolerance T     = converged when the steps are below T x the particle size, T > 0",
              formatNumber(d.tolerance));
  printOption("    -energy_tolerance E = ... or the energy falls by less than E per iteration, E >= 0",
              formatNumber(d.energy_tolerance));
  printOption("    -support_scale S = output support radius S x the local spacing, S >= 1", formatNumber(d.support_scale));
  printOption("    -seed S          = seed of the initial subset, fission and death", std::to_string(d.seed));
  print_info("  support of the input surface:\n");
  pss::tools::SurfaceHelp help;
  help.select_scale = false;  // the floaters keep -k 16: their lfs is set from the curvature of that surface
  pss::tools::printSupportHelp(help);
  pss::tools::printNormalsHelp(help);
  pss::tools::printKernelHelp(help);
  pss::tools::printThreadsHelp();
  printOption("    -ascii           = write ascii instead of binary");
  pss::tools::printHelpTail();
}

Settings parseCommandLine(int argc, char** argv, bool& help) {
  Settings s;
  s.support.select_scale = false;
  pss::FloaterOptions& o = s.options;
  pss::tools::OptionParser parser(kTool);
  using Text = const std::string&;
  parser.flag("-ascii", [&] { s.ascii = true; });
  parser.flag("-v", [&] { s.verbose = true; });
  s.support.addTo(parser);
  auto positive = [](Text a, Text v) { return pss::tools::parsePositive(a, v); };
  parser.value("-rho", [&](Text a, Text v) { o.rho = positive(a, v); });
  parser.value("-initial", [&](Text a, Text v) { o.initial_count = parseIntAtLeast(a, v, 1); });
  parser.value("-dt", [&](Text a, Text v) { o.dt = positive(a, v); });
  parser.value("-lipschitz", [&](Text a, Text v) {
    o.lipschitz = parseDouble(a, v);
    if (!(o.lipschitz > 0.0 && o.lipschitz <= 1.0)) throw UsageError("option -lipschitz: " + v + " must be in (0, 1]");
  });
  parser.value("-lfs_min", [&](Text a, Text v) { o.lfs_min = positive(a, v); });
  parser.value("-lfs_max", [&](Text a, Text v) { o.lfs_max = positive(a, v); });
  parser.value("-iterations", [&](Text a, Text v) { o.max_iterations = parseIntAtLeast(a, v, 1); });
  parser.value("-tolerance", [&](Text a, Text v) { o.tolerance = positive(a, v); });
  parser.value("-energy_tolerance", [&](Text a, Text v) {
    o.energy_tolerance = parseDouble(a, v);
    if (!(o.energy_tolerance >= 0.0)) throw UsageError("option -energy_tolerance: " + v + " must be >= 0");
  });
  parser.value("-support_scale", [&](Text a, Text v) {
    o.support_scale = parseDouble(a, v);
    if (!(o.support_scale >= 1.0)) throw UsageError("option -support_scale: " + v + " must be >= 1");
  });
  parser.value("-seed", [&](Text a, Text v) { o.seed = static_cast<std::uint64_t>(parseIntAtLeast(a, v, 0)); });
  const std::vector<std::string> files = parser.parse(argc, argv, help);
  if (help) return s;
  if (files.size() != 2) throw UsageError("need an input and an output file, got " + std::to_string(files.size()) + " names");
  s.support.check();
  if (o.lfs_min > 0.0 && o.lfs_max > 0.0 && o.lfs_max < o.lfs_min)
    throw UsageError("options -lfs_min and -lfs_max: " + formatNumber(o.lfs_min) + " is above " + formatNumber(o.lfs_max));
  s.input = files[0];
  s.output = files[1];
  pss::tools::requireCloudPaths({&s.input, &s.output});
  return s;
}

template <typename PointT>
int run(const Settings& s, const pcl::PCLPointCloud2& blob, const char* type) {
  typename pcl::PointCloud<PointT>::Ptr cloud(new pcl::PointCloud<PointT>);
  pss::io::fromCloud2(blob, *cloud, s.input);
  const std::size_t finite = pss::tools::countFinite(*cloud, s.input);
  const pss::tools::SurfaceSettings& st = s.support;
  pss::FloaterOptions o = s.options;
  o.threads = st.threads;
  const int threads = st.threadCount();
  std::atomic<int> iteration{0};
  std::atomic<std::size_t> population{0};
  o.progress = [&](int it, std::size_t n) {
    iteration = it;
    population = n;
  };
  st.printInputSupport(type, st.ownSupport<PointT>(), std::is_same<PointT, pss::PointEllipsoid>::value);
  print_info(", rho ");
  print_value("%g", o.rho);
  print_info(", initial ");
  print_value("%d", o.initial_count);
  print_info(", threads ");
  print_value("%d\n", threads);

  pss::FloaterResampling<PointT> fr;
  fr.setInputCloud(cloud);
  const pss::SupportSetup setup = st.setup<PointT>();
  if (setup.radius > 0.0)
    fr.setSearchRadius(setup.radius);
  else if (setup.k > 0)
    fr.setKSearch(setup.k);
  fr.setSurfaceOptions(st.surface);
  fr.setOptions(o);
  pcl::PointCloud<pss::PointRadius> out;
  const double ms = pss::tools::runTimed(
      kTool,
      [&] {
        return "resampling " + std::to_string(finite) + " points: iteration " + std::to_string(iteration.load()) + ", " +
               std::to_string(population.load()) + " floaters " + pss::tools::withThreads(threads);
      },
      s.input, [&] { fr.process(out); });
  const pss::FloaterResult& r = fr.getResult();
  print_info("Resampled ");
  print_value("%zu", finite);
  print_info(" points to ");
  print_value("%zu", out.size());
  print_info(" samples in ");
  print_value("%g", ms);
  print_info(" ms: %d iterations (%s); lfs ", r.iterations, pss::toString(r.stop));
  print_value("%g", r.lfs_min);
  print_info(" .. ");
  print_value("%g", r.lfs_max);
  print_info(" (median ");
  print_value("%g", r.lfs_median);
  print_info(") from %zu sites\n", r.lfs_sites);
  pss::tools::printSkipped(fr.getSkippedCount());
  TicToc tt;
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
  s.support.checkNormals(fields, s.input);
  return pss::tools::dispatchPointType(fields, [&](auto point, const char* type) {
    return run<decltype(point)>(s, blob, type);
  });
}

}  // namespace

int main(int argc, char** argv) {
  return pss::tools::toolMain(kTool, argc, argv, parseCommandLine, runTool, printHelp);
}
