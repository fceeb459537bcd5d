// pss_project: project a point cloud onto its point set surface (Adamson & Alexa), in the
// style of PCL's command-line tools (pcl_mls_smoothing and friends).
#include <pss/common/detail/util.h>
#include <pss/common/symmetric_eigen.h>
#include <pss/common/exceptions.h>
#include <pss/common/point_types.h>
#include <pss/common/weight_kernels.h>
#include <pss/io/cloud_io.h>

#include "projection_output.h"
#include "support_options.h"
#include "tool_support.h"
#include <pss/surface/pss_projection.h>

#include <pcl/common/io.h>
#include <pcl/console/print.h>
#include <pcl/console/time.h>
#include <pcl/point_types.h>

#include <omp.h>

#include <algorithm>
#include <cstdio>
#include <cmath>
#include <cstring>
#include <map>
#include <string>
#include <vector>

using namespace pcl::console;
using pss::tools::messageOf;
using pss::tools::outputBlob;
using pss::tools::checkSpread;
using pss::tools::parseDouble;
using pss::tools::parseInt;
using pss::tools::parseName;
using pss::tools::QuietPcl;
using pss::tools::UsageError;

namespace {

const char* const kTool = "pss_project";

struct Settings {
  std::string input, output, query;
  pss::tools::SurfaceSettings support;  // -radius -k -radius_scale -normals -kernel -eps -no_off_center -threads
  pss::ProjectionOptions projection;    // -operator -max_iterations -tolerance -no_curvature
  bool bias_correction = pss::PSSProjectionOptions().bias_correction;
  bool drop_failed = false;
  bool ascii = false;
  bool verbose = false;
};

void printHelp() {
  const pss::ProjectionOptions d;
  pss::tools::SurfaceHelp help;
  help.normals_note = ": the file's normals when present, else covariance";
  print_info("Syntax is: %s input.{pcd,ply} output.{pcd,ply} [options]\n", kTool);
  print_info(
      "  Projects every point of the input (or of -query) onto the point set surface of the input\n"
      "  (Adamson & Alexa) and writes one point per query point, in query order: x y z on the\n"
      "  surface, normal_x normal_y normal_z (exact surface normal), curvature (mean curvature\n"
      "  (k1 + k2) / 2), and principal_curvature_x..z pc1 pc2 (direction of k1, k1 >= k2).\n"
      "  Points that fail are NaN (kept, so the order and organized layout survive) unless\n"
      "  -drop_failed. Output is a binary PCD or binary PLY, written atomically; it opens in\n"
      "  pcl_viewer and reads as pcl::PointNormal.\n"
      "  Input fields pick the point type: pss::PointEllipsoid (normals, t1_*, t2_*, a1 a2 a3) or\n"
      "  pss::PointRadius (radius) use their own supports; pcl::PointNormal when there are normals;\n"
      "  else pcl::PointXYZ.\n");
  print_info("  where options are:\n");
  pss::tools::printSupportHelp(help);
  print_info("    -query Q.{pcd,ply} = project the x y z of this cloud instead of the input's points\n");
  print_info("    -operator OP     = simple | almost | orthogonal (default: ");
  print_value("%s", toString(d.method));
  print_info(")\n");
  pss::tools::printNormalsHelp(help);
  pss::tools::printKernelHelp(help);
  print_info("    -no_bias_correction = points on the plain surface f = 0, not moved back by the smoothing\n");
  print_info("                       bias H m2 / 2 along the normal (default: corrected)\n");
  print_info("    -no_curvature    = skip curvature (faster); curvature fields are then not written\n");
  print_info("    -max_iterations M = iteration limit per point (default: ");
  print_value("%d", d.max_iterations);
  print_info(")\n");
  print_info("    -tolerance T     = stop when a step is below T x local support radius (default: ");
  print_value("%g", d.tolerance);
  print_info(")\n");
  pss::tools::printThreadsHelp();
  print_info("    -drop_failed     = leave failed (NaN) points out of the output\n");
  print_info("    -ascii           = write ascii instead of binary\n");
  pss::tools::printHelpTail();
}

Settings parseCommandLine(int argc, char** argv, bool& help) {
  Settings s;
  pss::tools::OptionParser parser(kTool);
  s.support.addTo(parser);
  parser.flag("-no_curvature", [&] { s.projection.compute_curvature = false; });
  parser.flag("-no_bias_correction", [&] { s.bias_correction = false; });
  parser.flag("-drop_failed", [&] { s.drop_failed = true; });
  parser.flag("-ascii", [&] { s.ascii = true; });
  parser.flag("-v", [&] { s.verbose = true; });
  parser.value("-query", [&](const std::string&, const std::string& v) { s.query = v; });
  pss::tools::addProjectionOptions(parser, s.projection);
  const std::vector<std::string> files = parser.parse(argc, argv, help);
  if (help) return s;
  parser.requireInputAndOutput(files);
  s.support.check();
  s.input = files[0];
  s.output = files[1];
  pss::tools::requireCloudPaths({&s.input, &s.output, &s.query});
  return s;
}

/** Prints what the projection did ("Projected N points in ..."); refuses a run in which every
 *  point failed. */
template <typename PointT>
void reportProjection(const pss::PSSProjection<PointT>& proj, std::size_t queries, double ms, const std::string& input) {
  std::map<pss::PointStatus, std::size_t> by_status;
  long long iterations = 0;
  for (std::size_t i = 0; i < proj.getStatus().size(); ++i) {
    ++by_status[proj.getStatus()[i]];
    iterations += proj.getIterations()[i];
  }
  const std::size_t failed = proj.getFailedCount();
  print_info("Projected ");
  print_value("%zu", queries);
  print_info(" points in ");
  print_value("%g", ms);
  print_info(" ms (");
  print_value("%.3g", queries > 0 ? ms * 1000.0 / static_cast<double>(queries) : 0.0);
  print_info(" us per point, ");
  print_value("%.3g", queries > 0 ? static_cast<double>(iterations) / static_cast<double>(queries) : 0.0);
  print_info(" iterations per point): ");
  print_value("%zu", queries - failed);
  print_info(" ok, ");
  print_value("%zu", failed);
  print_info(" failed (NaN)");
  if (failed > 0) {
    print_info(":");
    bool first = true;
    for (const auto& [status, count] : by_status) {
      if (status == pss::PointStatus::Ok) continue;
      print_info(first ? " " : ", ");
      print_value("%zu", count);
      print_info(" %s", toString(status));
      first = false;
    }
  }
  print_info("\n");
  if (proj.getFallbackCount() > 0) {
    print_value("%zu", proj.getFallbackCount());
    print_info(" of the ok points were finished by the simple operator (the chosen one did not converge there)\n");
  }
  if (proj.getSkippedInputCount() > 0) {
    print_info("Skipped ");
    print_value("%zu", proj.getSkippedInputCount());
    print_info(" input points with non-finite coordinates or supports as samples\n");
  }
  if (failed == queries) {
    std::string breakdown;
    for (const auto& [status, count] : by_status)
      breakdown += (breakdown.empty() ? "" : ", ") + std::to_string(count) + " " + toString(status);
    const bool domain = by_status[pss::PointStatus::OutOfDomain] == queries;
    throw pss::InvalidInputError("'" + input + "': all " + std::to_string(queries) + " points failed to project (" +
                                 breakdown + ")" +
                                 (domain ? "; the support is too small (raise -radius or -k)" : ""));
  }
}

template <typename PointT>
int run(const Settings& s, const pcl::PCLPointCloud2& blob, const pss::io::CloudFields& fields, const char* type_name) {
  typename pcl::PointCloud<PointT>::Ptr cloud(new pcl::PointCloud<PointT>);
  pss::io::fromCloud2(blob, *cloud, s.input);

  const std::size_t finite = pss::tools::countFinite(*cloud, s.input);
  checkSpread(*cloud, finite, s.input);
  const pss::tools::SurfaceSettings& st = s.support;
  st.checkNormals(fields, s.input);
  st.checkK<PointT>(finite, s.input);

  pcl::PointCloud<pcl::PointXYZ>::Ptr query;
  if (!s.query.empty()) {
    query.reset(new pcl::PointCloud<pcl::PointXYZ>);
    pcl::PCLPointCloud2 qblob;
    pss::tools::loadInput(s.query, s.verbose, qblob, "query");
    pss::io::fromCloud2(qblob, *query, s.query);
  }

  pss::PSSProjection<PointT> proj;
  proj.setInputCloud(cloud);
  st.configure<PointT>(proj);
  if (query) proj.setQueryPoints(query);
  pss::PSSProjectionOptions o;
  o.surface = st.surface;
  o.projection = s.projection;
  o.support = st.setup<PointT>().options;
  o.bias_correction = s.bias_correction;
  o.threads = st.threads;
  proj.setOptions(o);

  const int threads = st.threadCount();
  const std::size_t queries = query ? query->size() : cloud->size();
  st.printInputSupport(type_name, st.ownSupport<PointT>(), fields.has_ellipsoid);
  print_info(", operator ");
  print_value("%s", toString(s.projection.method));
  print_info(", kernel ");
  print_value("%s", toString(st.surface.kernel));
  print_info(", normals ");
  print_value("%s", toString(st.surface.normal_method));
  print_info(", eps ");
  if (st.surface.off_center_limit)
    print_value("%g", st.surface.off_center_epsilon);
  else
    print_value("off");
  print_info(", threads ");
  print_value("%d\n", threads);

  pcl::PointCloud<pcl::PointNormal> out;
  TicToc tt;
  tt.tic();
  {
    pss::tools::Heartbeat heartbeat(kTool, [&proj, queries, threads] {
      const std::size_t d = std::min(proj.getProcessedCount(), queries);
      char line[96];
      std::snprintf(line, sizeof(line), "projected %zu of %zu points (%.0f%%) ", d, queries,
                    queries ? 100.0 * double(d) / double(queries) : 100.0);
      return line + pss::tools::withThreads(threads);
    });
    try {
      proj.process(out);
    } catch (const pcl::PCLException& e) {
      throw pss::InvalidInputError("'" + s.input + "': " + messageOf(e));
    }
  }
  const double ms = tt.toc();
  if (out.size() != queries)
    throw pss::InvalidInputError("the projection produced " + std::to_string(out.size()) + " points for " +
                                 std::to_string(queries) + " queries");

  if (st.selectsScale<PointT>() && proj.getSurface()) {
    const auto samples = proj.getSurface()->samples();
    pss::tools::SurfaceSettings::printChosenRadii(samples.radius, samples.size);
  }
  reportProjection(proj, queries, ms, s.input);
  const std::size_t failed = proj.getFailedCount();

  pcl::PointCloud<pcl::PrincipalCurvatures> curv = proj.getPrincipalCurvatures();
  out.sensor_origin_ = cloud->sensor_origin_;
  out.sensor_orientation_ = cloud->sensor_orientation_;
  if (s.drop_failed && failed > 0) {
    pcl::PointCloud<pcl::PointNormal> kept;
    pcl::PointCloud<pcl::PrincipalCurvatures> kept_curv;
    for (std::size_t i = 0; i < out.size(); ++i) {
      if (proj.getStatus()[i] != pss::PointStatus::Ok) continue;
      kept.push_back(out[i]);
      kept_curv.push_back(curv[i]);
    }
    kept.header = out.header;
    kept.sensor_origin_ = out.sensor_origin_;
    kept.sensor_orientation_ = out.sensor_orientation_;
    kept.is_dense = kept_curv.is_dense = true;
    out.swap(kept);
    curv.swap(kept_curv);
  }

  pcl::PCLPointCloud2 result = outputBlob(out, curv, s.projection.compute_curvature);
  pss::io::SaveOptions so;
  so.binary = !s.ascii;
  so.origin = out.sensor_origin_;
  so.orientation = out.sensor_orientation_;
  tt.tic();
  {
    QuietPcl quiet(s.verbose);
    pss::io::saveCloud(s.output, result, so);
  }
  pss::tools::printSaved(s.output, tt.toc(), std::to_string(out.size()) + " points: " + pcl::getFieldsList(result));
  return 0;
}

int runTool(const Settings& s) {
  return pss::tools::loadAndDispatch(s.input, s.output, s.verbose,
                                     [&](auto point, const pcl::PCLPointCloud2& blob, const pss::io::CloudFields& fields,
                                         const char* name) {
    return run<decltype(point)>(s, blob, fields, name);
  });
}

}  // namespace

int main(int argc, char** argv) {
  return pss::tools::toolMain(kTool, argc, argv, parseCommandLine, runTool, printHelp);
}
