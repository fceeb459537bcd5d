// pss_project: project a point cloud onto its point set surface (Adamson & Alexa), in the
// style of PCL's command-line tools (pcl_mls_smoothing and friends).
#include <pss/common/detail/util.h>
#include <pss/common/symmetric_eigen.h>
#include <pss/common/exceptions.h>
#include <pss/common/neighborhood.h>
#include <pss/common/point_types.h>
#include <pss/common/status.h>
#include <pss/common/weight_kernels.h>
#include <pss/io/cloud_io.h>

#include "tool_support.h"
#include <pss/surface/cloud_samples.h>
#include <pss/surface/pss_projection.h>

#include <pcl/common/io.h>
#include <pcl/console/print.h>
#include <pcl/console/time.h>
#include <pcl/point_types.h>

#include <omp.h>

#include <atomic>
#include <cerrno>
#include <chrono>
#include <climits>
#include <cmath>
#include <condition_variable>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <map>
#include <mutex>
#include <string>
#include <functional>
#include <thread>
#include <vector>

using namespace pcl::console;
using pss::tools::messageOf;
using pss::tools::parseDouble;
using pss::tools::parseInt;
using pss::tools::parseName;
using pss::tools::QuietPcl;
using pss::tools::UsageError;

namespace {

const char* const kTool = "pss_project";

// Defaults, shown by -h.
constexpr int kDefaultK = 16;
constexpr double kDefaultRadiusScale = 1.5;
constexpr double kDefaultEps = 0.15;
constexpr int kDefaultMaxIterations = 20;
constexpr double kDefaultTolerance = 1e-4;

struct Settings {
  std::string input, output, query;
  double radius = 0.0;  // > 0: global radius
  int k = 0;            // > 0: per-point radii from the k-th neighbour
  bool k_given = false;
  double radius_scale = kDefaultRadiusScale;
  pss::ProjectionOperator method = pss::ProjectionOperator::AlmostOrthogonal;
  pss::NormalMethod normals = pss::NormalMethod::Auto;
  pss::Kernel kernel = pss::Kernel::Poly4;
  double eps = kDefaultEps;
  bool off_center_limit = true;
  bool bias_correction = true;
  bool curvature = true;
  int threads = 0;  // 0: all (OMP_NUM_THREADS honoured)
  int max_iterations = kDefaultMaxIterations;
  double tolerance = kDefaultTolerance;
  bool drop_failed = false;
  bool ascii = false;
  bool verbose = false;
};

void printHelp() {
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
  print_info("    -radius R        = global support radius h (eq. 8.1)\n");
  print_info("    -k K             = per-point radii h_i = S x distance to the K-th neighbour (eq. 8.5), K >= 3\n");
  print_info("    -radius_scale S  = the factor S of -k (default: ");
  print_value("%g", kDefaultRadiusScale);
  print_info(")\n");
  print_info("                       support without -radius or -k: the file's own radius/ellipsoid fields\n");
  print_info("                       when present, else -k ");
  print_value("%d", kDefaultK);
  print_info(" -radius_scale ");
  print_value("%g", kDefaultRadiusScale);
  print_info("\n");
  print_info("    -query Q.{pcd,ply} = project the x y z of this cloud instead of the input's points\n");
  print_info("    -operator OP     = simple | almost | orthogonal (default: ");
  print_value("almost");
  print_info(")\n");
  print_info("    -normals N       = auto | covariance | normals | oriented (default: ");
  print_value("auto");
  print_info(": the file's normals when present, else covariance)\n");
  print_info("    -kernel K        = poly4 | wendland | gaussian (default: ");
  print_value("poly4");
  print_info(")\n");
  print_info("    -eps E           = off-center limit: a point is valid iff ||c'(x)|| < 1 - E, 0 <= E < 1 (default: ");
  print_value("%g", kDefaultEps);
  print_info(")\n");
  print_info("    -no_off_center   = do not apply the off-center limit (eq. 8.10)\n");
  print_info("    -no_bias_correction = points on the plain surface f = 0, not moved back by the smoothing\n");
  print_info("                       bias H m2 / 2 along the normal (default: corrected)\n");
  print_info("    -no_curvature    = skip curvature (faster); curvature fields are then not written\n");
  print_info("    -max_iterations M = iteration limit per point (default: ");
  print_value("%d", kDefaultMaxIterations);
  print_info(")\n");
  print_info("    -tolerance T     = stop when a step is below T x local support radius (default: ");
  print_value("%g", kDefaultTolerance);
  print_info(")\n");
  print_info("    -threads N       = OpenMP threads, N >= 1 (default: all cores, or OMP_NUM_THREADS); the\n");
  print_info("                       output is byte-identical for every N\n");
  print_info("    -drop_failed     = leave failed (NaN) points out of the output\n");
  print_info("    -ascii           = write ascii instead of binary\n");
  print_info("    -v               = also show PCL's own reader/writer messages\n");
  print_info("    -h, --help       = this help\n");
  print_info("  Exit status: 0 on success, 1 on bad input or failure, 2 on a bad command line;\n");
  print_info("  on failure no output file is written.\n");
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
      // Options without a value.
      if (a == "-no_curvature") { s.curvature = false; continue; }
      if (a == "-no_off_center") { s.off_center_limit = false; continue; }
      if (a == "-no_bias_correction") { s.bias_correction = false; continue; }
      if (a == "-drop_failed") { s.drop_failed = true; continue; }
      if (a == "-ascii") { s.ascii = true; continue; }
      if (a == "-v") { s.verbose = true; continue; }
      static const char* const with_value[] = {"-radius", "-k", "-radius_scale", "-query", "-operator", "-normals",
                                               "-kernel", "-eps", "-threads", "-max_iterations", "-tolerance"};
      bool known = false;
      for (const char* o : with_value) known = known || a == o;
      if (!known) throw UsageError("unknown option '" + a + "' (see " + std::string(kTool) + " -h)");
      if (i + 1 >= argc) throw UsageError("option " + a + " needs a value");
      const std::string v = argv[++i];
      if (a == "-radius") {
        s.radius = parseDouble(a, v);
        if (!(s.radius > 0.0)) throw UsageError("option -radius: " + v + " must be positive");
      } else if (a == "-k") {
        s.k = parseInt(a, v);
        s.k_given = true;
        if (s.k < 3) throw UsageError("option -k: " + v + " must be at least 3");
      } else if (a == "-radius_scale") {
        s.radius_scale = parseDouble(a, v);
        if (!(s.radius_scale > 0.0)) throw UsageError("option -radius_scale: " + v + " must be positive");
      } else if (a == "-query") {
        s.query = v;
      } else if (a == "-operator") {
        s.method = parseName(a, v, pss::projectionOperatorFromString);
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
      } else if (a == "-max_iterations") {
        s.max_iterations = parseInt(a, v);
        if (s.max_iterations < 1) throw UsageError("option -max_iterations: " + v + " must be at least 1");
      } else if (a == "-tolerance") {
        s.tolerance = parseDouble(a, v);
        if (!(s.tolerance > 0.0)) throw UsageError("option -tolerance: " + v + " must be positive");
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
  for (const std::string* f : {&s.input, &s.output, &s.query}) {
    if (f->empty()) continue;
    try {
      pss::io::formatFromPath(*f);
    } catch (const pcl::PCLException&) {
      throw UsageError("'" + *f + "': unknown extension (expected .pcd or .ply)");
    }
  }
  return s;
}

/** Prints "still projecting" to stderr every few seconds while the projection runs, so a long
 *  job is visibly alive. */
class Heartbeat {
public:
  /** \a done, when set, tells how many points are finished (read from this thread). */
  Heartbeat(std::size_t points, int threads, std::function<std::size_t()> done = nullptr) {
    worker_ = std::thread([this, points, threads, done] {
      const auto start = std::chrono::steady_clock::now();
      std::unique_lock<std::mutex> lock(mutex_);
      while (!cv_.wait_for(lock, std::chrono::seconds(5), [this] { return done_; })) {
        const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
        if (done) {
          const std::size_t d = std::min(done(), points);
          std::fprintf(stderr, "[%s] projected %zu of %zu points (%.0f%%) with %d thread%s ... %.0f s\n", kTool, d,
                       points, points ? 100.0 * double(d) / double(points) : 100.0, threads, threads == 1 ? "" : "s",
                       s);
        } else {
          std::fprintf(stderr, "[%s] projecting %zu points with %d thread%s ... %.0f s\n", kTool, points, threads,
                       threads == 1 ? "" : "s", s);
        }
      }
    });
  }
  ~Heartbeat() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      done_ = true;
    }
    cv_.notify_all();
    worker_.join();
  }

private:
  std::mutex mutex_;
  std::condition_variable cv_;
  bool done_ = false;
  std::thread worker_;
};

/** A packed blob without the field \a name. */
pcl::PCLPointCloud2 withoutField(const pcl::PCLPointCloud2& in, const std::string& name) {
  pcl::PCLPointCloud2 out = in;
  out.fields.clear();
  std::vector<std::pair<std::size_t, std::size_t>> spans;  // offset, size in the input record
  std::uint32_t step = 0;
  for (const pcl::PCLPointField& f : in.fields) {
    if (f.name == name) continue;
    const std::size_t size = pcl::getFieldSize(f.datatype) * std::max<std::uint32_t>(f.count, 1);
    pcl::PCLPointField g = f;
    g.offset = step;
    out.fields.push_back(g);
    spans.emplace_back(f.offset, size);
    step += static_cast<std::uint32_t>(size);
  }
  const std::size_t n = static_cast<std::size_t>(in.width) * in.height;
  out.point_step = step;
  out.row_step = step * in.width;
  out.data.assign(n * step, 0);
  std::uint8_t* dst = out.data.data();
  for (std::size_t i = 0; i < n; ++i)
    for (const auto& [offset, size] : spans) {
      std::memcpy(dst, &in.data[i * in.point_step + offset], size);
      dst += size;
    }
  return out;
}

/** The output blob: the PointNormal fields, then the principal curvatures, packed. Without
 *  curvature the (all NaN) curvature field is left out. */
pcl::PCLPointCloud2 outputBlob(const pcl::PointCloud<pcl::PointNormal>& points,
                               const pcl::PointCloud<pcl::PrincipalCurvatures>& curvatures, bool with_curvature) {
  pcl::PCLPointCloud2 a;
  pss::io::toPackedCloud2(points, a);
  if (!with_curvature) return withoutField(a, "curvature");
  pcl::PCLPointCloud2 b;
  pss::io::toPackedCloud2(curvatures, b);
  // The fields of a, then those of b (pcl::concatenateFields does not keep this order).
  pcl::PCLPointCloud2 out = a;
  for (pcl::PCLPointField f : b.fields) {
    f.offset += a.point_step;
    out.fields.push_back(f);
  }
  out.point_step = a.point_step + b.point_step;
  out.row_step = out.point_step * out.width;
  const std::size_t n = static_cast<std::size_t>(a.width) * a.height;
  out.data.resize(n * out.point_step);
  for (std::size_t i = 0; i < n; ++i) {
    std::memcpy(&out.data[i * out.point_step], &a.data[i * a.point_step], a.point_step);
    std::memcpy(&out.data[i * out.point_step + a.point_step], &b.data[i * b.point_step], b.point_step);
  }
  out.is_dense = a.is_dense && b.is_dense;
  return out;
}

template <typename PointT>
int run(const Settings& s, const pcl::PCLPointCloud2& blob, const pss::io::CloudFields& fields, const char* type_name) {
  typename pcl::PointCloud<PointT>::Ptr cloud(new pcl::PointCloud<PointT>);
  pss::io::fromCloud2(blob, *cloud, s.input);

  std::size_t finite = 0;
  for (const PointT& p : *cloud)
    if (std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z)) ++finite;
  if (finite == 0)
    throw pss::InvalidInputError("'" + s.input + "' has no finite point (all " + std::to_string(cloud->size()) +
                                 " points are NaN or Inf)");
  // The whole cloud's spread: a point set surface needs a two-dimensional one. Checked here
  // with a tolerance that suits float coordinates, so a rounded line is still a line.
  {
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    const PointT* first = nullptr;
    for (const PointT& p : *cloud)
      if (std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z)) {
        if (!first) first = &p;
        mean += Eigen::Vector3d(p.x - first->x, p.y - first->y, p.z - first->z);
      }
    mean /= static_cast<double>(finite);
    Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
    for (const PointT& p : *cloud)
      if (std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z)) {
        const Eigen::Vector3d d = Eigen::Vector3d(p.x - first->x, p.y - first->y, p.z - first->z) - mean;
        cov += d * d.transpose();
      }
    cov /= static_cast<double>(finite);
    if (finite > 1 && !(cov.trace() > 0.0))
      throw pss::InvalidInputError("'" + s.input + "': all " + std::to_string(finite) + " finite points are identical");
    // Spread off the main axis, measured directly (the small eigenvalues of a nearly rank-one
    // matrix are not accurate enough to decide this).
    const Eigen::Vector3d axis = pss::eigenSymmetric3(cov).vectors.col(2);
    double off_axis = 0.0;
    for (const PointT& p : *cloud)
      if (std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z)) {
        const Eigen::Vector3d d = Eigen::Vector3d(p.x - first->x, p.y - first->y, p.z - first->z) - mean;
        off_axis += (d - d.dot(axis) * axis).squaredNorm();
      }
    off_axis /= static_cast<double>(finite);
    if (finite > 2 && !(off_axis > 1e-10 * cov.trace()))
      throw pss::InvalidInputError("'" + s.input + "': the " + std::to_string(finite) +
                                   " finite points are collinear; a surface needs a two-dimensional spread");
  }
  const bool needs_normals = s.normals == pss::NormalMethod::InputNormals || s.normals == pss::NormalMethod::OrientedAverage;
  if (needs_normals && !fields.has_normals)
    throw pss::InvalidInputError(std::string("option -normals ") + toString(s.normals) + " needs input normals but '" +
                                 s.input + "' has no normal_x normal_y normal_z fields");

  const bool own_support = pss::hasOwnSupport<PointT>() && !(s.radius > 0.0) && !s.k_given;
  const int k = s.k_given ? s.k : kDefaultK;
  if (!own_support && !(s.radius > 0.0) && static_cast<int>(finite) <= k)
    throw pss::InvalidInputError("'" + s.input + "' has only " + std::to_string(finite) + (finite == 1 ? " finite point; -k " : " finite points; -k ") +
                                 std::to_string(k) + (s.k_given ? "" : " (the default)") + " needs at least " +
                                 std::to_string(k + 1) + " (pass a smaller -k or -radius)");

  pcl::PointCloud<pcl::PointXYZ>::Ptr query;
  if (!s.query.empty()) {
    query.reset(new pcl::PointCloud<pcl::PointXYZ>);
    pcl::PCLPointCloud2 qblob;
    pss::tools::loadInput(s.query, s.verbose, qblob, "query");
    pss::io::fromCloud2(qblob, *query, s.query);
  }

  pss::PSSProjection<PointT> proj;
  proj.setInputCloud(cloud);
  if (s.radius > 0.0)
    proj.setSearchRadius(s.radius);
  else if (!own_support)
    proj.setKSearch(k);
  if (query) proj.setQueryPoints(query);
  pss::PSSProjectionOptions o;
  o.surface.kernel = s.kernel;
  o.surface.normal_method = s.normals;
  o.surface.off_center_limit = s.off_center_limit;
  o.surface.off_center_epsilon = s.eps;
  o.surface.bias_correction = s.bias_correction;
  o.projection.method = s.method;
  o.projection.max_iterations = s.max_iterations;
  o.projection.tolerance = s.tolerance;
  o.projection.compute_curvature = s.curvature;
  o.radius_scale = s.radius_scale;
  o.threads = s.threads;
  o.use_point_supports = own_support;
  proj.setOptions(o);

  const int threads = pss::detail::threadCount(s.threads);
  const std::size_t queries = query ? query->size() : cloud->size();
  print_info("Input as ");
  print_value("%s", type_name);
  print_info(", support: ");
  if (s.radius > 0.0) {
    print_info("global radius ");
    print_value("%g", s.radius);
  } else if (own_support) {
    print_value("the file's own %s", fields.has_ellipsoid ? "ellipsoids" : "radii");
  } else {
    print_info("per-point radii ");
    print_value("%g", s.radius_scale);
    print_info(" x distance to neighbour ");
    print_value("%d", k);
  }
  print_info(", operator ");
  print_value("%s", toString(s.method));
  print_info(", kernel ");
  print_value("%s", toString(s.kernel));
  print_info(", normals ");
  print_value("%s", toString(s.normals));
  print_info(", eps ");
  if (s.off_center_limit)
    print_value("%g", s.eps);
  else
    print_value("off");
  print_info(", threads ");
  print_value("%d\n", threads);

  pcl::PointCloud<pcl::PointNormal> out;
  TicToc tt;
  tt.tic();
  {
    Heartbeat heartbeat(queries, threads, [&proj] { return proj.getProcessedCount(); });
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
    throw pss::InvalidInputError("'" + s.input + "': all " + std::to_string(queries) + " points failed to project (" +
                                 breakdown + ")" +
                                 (domain ? "; the support is too small (raise -radius or -k)" : ""));
  }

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

  pcl::PCLPointCloud2 result = outputBlob(out, curv, s.curvature);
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
  pss::tools::checkOutputPath(s.output);

  pcl::PCLPointCloud2 blob;
  const pss::io::CloudFields fields = pss::tools::loadInput(s.input, s.verbose, blob);

  if (fields.has_ellipsoid) return run<pss::PointEllipsoid>(s, blob, fields, "pss::PointEllipsoid");
  if (fields.has_radius) return run<pss::PointRadius>(s, blob, fields, "pss::PointRadius");
  if (fields.has_normals) return run<pcl::PointNormal>(s, blob, fields, "pcl::PointNormal");
  return run<pcl::PointXYZ>(s, blob, fields, "pcl::PointXYZ");
}

}  // namespace

int main(int argc, char** argv) {
  return pss::tools::toolMain(kTool, argc, argv, parseCommandLine, runTool, printHelp);
}
