// pss_reduce: variational proxy reduction of a dense, noisy cloud to a few ellipsoids (seed
// 8.3.2), written as pss::PointEllipsoid for pss_project / pss_mesh / pss_render.
#include <pss/common/detail/util.h>
#include <pss/common/exceptions.h>
#include <pss/common/point_types.h>
#include <pss/io/cloud_io.h>
#include <pss/reduction/proxy_reduction.h>

#include "support_options.h"
#include "tool_support.h"

#include <pcl/common/io.h>
#include <pcl/conversions.h>
#include <pcl/console/print.h>
#include <pcl/console/time.h>
#include <pcl/point_types.h>

#include <cmath>
#include <cstdint>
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

const char* const kTool = "pss_reduce";
const double kDefaultRatio = 0.01;

struct Settings {
  std::string input, output, labels;
  int target = 0;
  double ratio = 0.0;  // 0: not given
  pss::ProxyReductionOptions options;
  bool ascii = false;
  bool verbose = false;
};

void printHelp() {
  const pss::ProxyReductionOptions d;
  print_info("Syntax is: %s input.{pcd,ply} output.{pcd,ply} [-target N | -ratio R | -error E] [options]\n", kTool);
  print_info(
      "  Reduces a dense, noisy cloud to a few proxy ellipsoids (Adamson & Alexa, seed 8.3.2): VSA\n"
      "  flooding over the symmetrised kNN graph by normal deviation and elliptical distance, refit of\n"
      "  every proxy from its region and the region's neighbours, new proxies in batches at the worst\n"
      "  regions. Output fields: x y z normal_x normal_y normal_z t1_x t1_y t1_z t2_x t2_y t2_z a1 a2 a3\n"
      "  (pss::PointEllipsoid: pss_project, pss_mesh and pss_render read it as it is). Inputs without\n"
      "  normals get PCA normals with a consistent orientation. Written atomically (binary unless -ascii).\n");
  print_info("  where options are:\n");
  printOption("    -target N        = number of proxies, 1 <= N <= points");
  printOption("    -ratio R         = number of proxies as a fraction of the points, 0 < R <= 1",
              formatNumber(kDefaultRatio));
  printOption("    -error E         = stop when the largest region's mean distance to its proxy plane is <= E\n"
              "                       (model units; with -target/-ratio that count is the most)");
  printOption("    -k K             = neighbours of the kNN graph, K >= 3", std::to_string(d.k));
  printOption("    -lambda L        = weight of the elliptical distance in the assignment, L >= 0",
              formatNumber(d.lambda));
  printOption("    -overlap S       = tangential half-axes times S once they cover the region, S >= 1",
              formatNumber(d.overlap));
  printOption("    -coverage C      = every input point inside at least C proxies, C >= 0", std::to_string(d.min_coverage));
  printOption("    -max_scale S     = the -coverage enlargement scales a proxy by at most S, S >= 1",
              formatNumber(d.max_coverage_scale));
  printOption("    -eta E           = normal half-axis >= E x a2, E > 0", formatNumber(d.normal_axis_ratio));
  printOption("    -initial N       = proxies of the first round, N >= 1", std::to_string(d.initial_proxies));
  printOption("    -growth G        = proxy count per round times at most G, G > 1", formatNumber(d.growth));
  printOption("    -iterations N    = Lloyd iterations of the last round, N >= 1", std::to_string(d.max_iterations));
  printOption("    -teleport N      = per round, proxies moved from the cheapest to the worst regions, N >= 0",
              std::to_string(d.teleport));
  printOption("    -rank_weight W   = what the insertion ranks weigh each point by: points (every point alike)\n"
              "                       or area (its kNN area, VSA)",
              d.rank_weight == pss::RankWeight::Area ? "area" : "points");
  printOption("    -seeding S       = first proxies: farthest or random",
              d.seeding == pss::ProxySeeding::Random ? "random" : "farthest");
  printOption("    -seed S          = seed of -seeding random", std::to_string(d.seed));
  printOption("    -labels FILE     = also write the input with a 'label' field: the proxy of every point\n"
              "                       (4294967295 for points with a non-finite coordinate)");
  pss::tools::printThreadsHelp();
  printOption("    -ascii           = write ascii instead of binary");
  pss::tools::printHelpTail();
}

Settings parseCommandLine(int argc, char** argv, bool& help) {
  Settings s;
  pss::ProxyReductionOptions& o = s.options;
  pss::tools::OptionParser parser(kTool);
  using Text = const std::string&;
  parser.flag("-ascii", [&] { s.ascii = true; });
  parser.flag("-v", [&] { s.verbose = true; });
  auto atLeastDouble = [](Text a, Text v, double lo, bool strict, const char* says) {
    const double x = parseDouble(a, v);
    if (strict ? !(x > lo) : !(x >= lo)) throw UsageError("option " + a + ": " + v + " " + says);
    return x;
  };
  parser.value("-target", [&](Text a, Text v) { s.target = parseIntAtLeast(a, v, 1); });
  parser.value("-ratio", [&](Text a, Text v) {
    s.ratio = parseDouble(a, v);
    if (!(s.ratio > 0.0 && s.ratio <= 1.0)) throw UsageError("option -ratio: " + v + " must be in (0, 1]");
  });
  parser.value("-error", [&](Text a, Text v) { o.target_error = pss::tools::parsePositive(a, v); });
  parser.value("-k", [&](Text a, Text v) { o.k = parseIntAtLeast(a, v, 3); });
  parser.value("-lambda", [&](Text a, Text v) { o.lambda = atLeastDouble(a, v, 0.0, false, "must be >= 0"); });
  parser.value("-overlap", [&](Text a, Text v) { o.overlap = atLeastDouble(a, v, 1.0, false, "must be >= 1"); });
  parser.value("-coverage", [&](Text a, Text v) { o.min_coverage = parseIntAtLeast(a, v, 0); });
  parser.value("-max_scale", [&](Text a, Text v) { o.max_coverage_scale = atLeastDouble(a, v, 1.0, false, "must be >= 1"); });
  parser.value("-eta", [&](Text a, Text v) { o.normal_axis_ratio = pss::tools::parsePositive(a, v); });
  parser.value("-initial", [&](Text a, Text v) { o.initial_proxies = parseIntAtLeast(a, v, 1); });
  parser.value("-growth", [&](Text a, Text v) { o.growth = atLeastDouble(a, v, 1.0, true, "must be above 1"); });
  parser.value("-iterations", [&](Text a, Text v) { o.max_iterations = parseIntAtLeast(a, v, 1); });
  parser.value("-teleport", [&](Text a, Text v) { o.teleport = parseIntAtLeast(a, v, 0); });
  parser.value("-rank_weight", [&](Text, Text v) {
    if (v == "points")
      o.rank_weight = pss::RankWeight::Points;
    else if (v == "area")
      o.rank_weight = pss::RankWeight::Area;
    else
      throw UsageError("option -rank_weight: unknown value '" + v + "' (points or area)");
  });
  parser.value("-seeding", [&](Text a, Text v) {
    if (v == "farthest")
      o.seeding = pss::ProxySeeding::FarthestPoint;
    else if (v == "random")
      o.seeding = pss::ProxySeeding::Random;
    else
      throw UsageError("option -seeding: unknown value '" + v + "' (farthest or random)");
  });
  parser.value("-seed", [&](Text a, Text v) { o.seed = static_cast<std::uint64_t>(parseIntAtLeast(a, v, 0)); });
  parser.value("-threads", [&](Text a, Text v) { o.threads = parseIntAtLeast(a, v, 1); });
  parser.value("-labels", [&](Text, Text v) { s.labels = v; });
  const std::vector<std::string> files = parser.parse(argc, argv, help);
  if (help) return s;
  parser.requireInputAndOutput(files);
  if (s.target > 0 && s.ratio > 0.0) throw UsageError("options -target and -ratio exclude each other");
  s.input = files[0];
  s.output = files[1];
  pss::tools::requireCloudPaths({&s.input, &s.output, &s.labels});
  return s;
}

/** The input blob with a uint32 'label' field appended (the proxy of every point). */
void saveLabels(const Settings& s, const pcl::PCLPointCloud2& blob, const std::vector<std::uint32_t>& labels) {
  pcl::PointCloud<pcl::Label> lc;
  lc.resize(labels.size());
  for (std::size_t i = 0; i < labels.size(); ++i) lc[i].label = labels[i];
  lc.width = blob.width;
  lc.height = blob.height;
  pcl::PCLPointCloud2 lb, out;
  pcl::toPCLPointCloud2(lc, lb);  // one uint32 field, no padding
  pcl::concatenateFields(lb, blob, out);  // fields of the second first: x y z ... label
  QuietPcl quiet(s.verbose);
  pss::io::SaveOptions so;
  so.binary = !s.ascii;
  pss::io::saveCloud(s.labels, out, so);
}

template <typename PointT>
int run(const Settings& s, const pcl::PCLPointCloud2& blob, const char* type) {
  typename pcl::PointCloud<PointT>::Ptr cloud(new pcl::PointCloud<PointT>);
  pss::io::fromCloud2(blob, *cloud, s.input);
  const std::size_t finite = pss::tools::countFinite(*cloud, s.input);
  pss::ProxyReductionOptions o = s.options;
  if (s.target > 0) {
    if (static_cast<std::size_t>(s.target) > finite)
      throw pss::InvalidInputError("option -target: " + std::to_string(s.target) + " is above the " +
                                   std::to_string(finite) + " finite points of '" + s.input + "'");
    o.target_count = s.target;
  } else if (s.ratio > 0.0 || o.target_error == 0.0) {
    const double r = s.ratio > 0.0 ? s.ratio : kDefaultRatio;
    o.target_count = std::max(1, static_cast<int>(std::lround(r * static_cast<double>(finite))));
  }
  const int threads = pss::detail::threadCount(o.threads);
  print_info("Reducing as ");
  print_value("%s", type);
  print_info(": ");
  if (o.target_count > 0) {
    print_info("target ");
    print_value("%d", o.target_count);
    print_info(" proxies, ");
  }
  if (o.target_error > 0.0) {
    print_info("error ");
    print_value("%g", o.target_error);
    print_info(", ");
  }
  print_info("k ");
  print_value("%d", o.k);
  print_info(", lambda ");
  print_value("%g", o.lambda);
  print_info(", threads ");
  print_value("%d\n", threads);

  pss::ProxyReduction<PointT> red;
  red.setInputCloud(cloud);
  red.setOptions(o);
  pcl::PointCloud<pss::PointEllipsoid> out;
  const int proxies = o.target_count;
  const double ms = pss::tools::runTimed(
      kTool,
      [finite, proxies, threads] {
        return "reducing " + std::to_string(finite) + " points" +
               (proxies > 0 ? " to " + std::to_string(proxies) + " proxies " : " ") + pss::tools::withThreads(threads);
      },
      s.input, [&] { red.process(out); });
  const pss::ProxyReductionResult& r = red.getResult();
  print_info("Reduced ");
  print_value("%zu", finite);
  print_info(" points to ");
  print_value("%zu", out.size());
  print_info(" proxies in ");
  print_value("%g", ms);
  print_info(" ms: %d iterations in %d rounds, stopped at the %s; L21 ", r.iterations, r.rounds, pss::toString(r.stop));
  print_value("%g", r.l21_error);
  print_info(", L2 ");
  print_value("%g", r.l2_error);
  print_info(", largest region error ");
  print_value("%g", r.max_region_error);
  print_info("; normals %s\n", r.estimated_normals ? "estimated (PCA, oriented)" : "from the input");
  pss::tools::printSkipped(red.getSkippedCount());
  TicToc tt;
  tt.tic();
  {
    QuietPcl quiet(s.verbose);
    pss::io::saveCloud(s.output, out, !s.ascii);
  }
  pss::tools::printSaved(s.output, tt.toc(), std::to_string(out.size()) + " points");
  if (!s.labels.empty()) {
    std::vector<std::uint32_t> labels(red.getLabels().size());
    for (std::size_t i = 0; i < labels.size(); ++i)
      labels[i] = red.getLabels()[i] < 0 ? 0xFFFFFFFFu : static_cast<std::uint32_t>(red.getLabels()[i]);
    tt.tic();
    saveLabels(s, blob, labels);
    pss::tools::printSaved(s.labels, tt.toc(), std::to_string(labels.size()) + " points");
  }
  return 0;
}

int runTool(const Settings& s) {
  pss::tools::checkOutputPath(s.output);
  if (!s.labels.empty()) pss::tools::checkOutputPath(s.labels);
  pcl::PCLPointCloud2 blob;
  const pss::io::CloudFields fields = pss::tools::loadInput(s.input, s.verbose, blob);
  return pss::tools::dispatchPointType(fields, [&](auto point, const char* type) {
    return run<decltype(point)>(s, blob, type);
  });
}

}  // namespace

int main(int argc, char** argv) {
  return pss::tools::toolMain(kTool, argc, argv, parseCommandLine, runTool, printHelp);
}
