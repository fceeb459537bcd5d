// pss_mesh: a welded triangle mesh of the point set surface of a cloud (Adamson & Alexa) by sparse
// marching cubes, in the style of PCL's command-line tools (pcl_marching_cubes_reconstruction).
#include <pss/common/detail/util.h>
#include <pss/common/exceptions.h>
#include <pss/common/point_types.h>
#include <pss/common/weight_kernels.h>
#include <pss/io/cloud_io.h>
#include <pss/io/mesh_io.h>
#include <pss/surface/cloud_samples.h>
#include <pss/surface/orient_normals.h>
#include <pss/surface/pss_reconstruction.h>

#include "tool_support.h"

#include <pcl/console/print.h>
#include <pcl/console/time.h>
#include <pcl/point_types.h>

#include <omp.h>

#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <map>
#include <mutex>
#include <string>
#include <thread>
#include <utility>
#include <vector>

using namespace pcl::console;
using pss::tools::messageOf;
using pss::tools::parseDouble;
using pss::tools::parseInt;
using pss::tools::parseName;
using pss::tools::QuietPcl;
using pss::tools::UsageError;

namespace {

const char* const kTool = "pss_mesh";

// Defaults, shown by -h.
constexpr int kDefaultK = 16;
constexpr double kDefaultRadiusScale = 1.5;
constexpr double kDefaultCellScale = 0.5;
constexpr double kDefaultEps = 0.15;
constexpr int kDefaultBand = 1;
constexpr int kDefaultNormalK = 16;
constexpr int kDefaultOrientK = 10;

struct Settings {
  std::string input, output;
  double radius = 0.0;  // > 0: global radius
  int k = 0;
  bool k_given = false;
  double radius_scale = kDefaultRadiusScale;
  int grid_res = 0;     // > 0: cell = longest bbox side / grid_res
  double cell = 0.0;    // > 0: cell edge
  double iso = 0.0;
  bool project = false;
  int band = kDefaultBand;
  pss::NormalMethod normals = pss::NormalMethod::Auto;
  pss::Kernel kernel = pss::Kernel::Poly4;
  double eps = kDefaultEps;
  bool off_center_limit = true;
  bool orient = false;
  int normal_k = kDefaultNormalK;
  int orient_k = kDefaultOrientK;
  int threads = 0;
  bool ascii = false;
  bool verbose = false;
};

void printHelp() {
  print_info("Syntax is: %s input.{pcd,ply} output.{ply,vtk,obj} [options]\n", kTool);
  print_info(
      "  Meshes the point set surface of the input (Adamson & Alexa) by marching cubes over the\n"
      "  cells near the samples only. The mesh is welded (indexed, shared vertices), a 2-manifold\n"
      "  where the surface is closed, and open where the samples end (cells with a corner outside\n"
      "  the surface's domain or past the off-center limit are skipped). Vertices carry x y z and\n"
      "  the exact outward normal. The output format follows the extension: binary PLY, legacy\n"
      "  VTK or Wavefront OBJ, written atomically.\n"
      "  Normals: f needs a consistent sign. Input normals are used as they are (pass -orient if\n"
      "  their signs are arbitrary); an input without normals gets PCA normals oriented by Hoppe's\n"
      "  minimum spanning tree (reported on stderr).\n");
  print_info("  where options are:\n");
  print_info("    -grid_res N      = cell = longest side of the bounding box / N\n");
  print_info("    -cell S          = cell edge length S\n");
  print_info("                       neither: cell = ");
  print_value("%g", kDefaultCellScale);
  print_info(" x median support radius (h/2, math.md section 11; ellipsoids: smallest half-axis)\n");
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
  print_info("    -iso V           = mesh the level set -f = V; negative moves inwards (default: ");
  print_value("0");
  print_info(")\n");
  print_info("    -project 0/1     = project the vertices onto the surface (default: ");
  print_value("0");
  print_info("; needs -iso 0)\n");
  print_info("    -band B          = examine cells within B cells of a sample's cell, 0..8 (default: ");
  print_value("%d", kDefaultBand);
  print_info(")\n");
  print_info("    -normals N       = auto | normals | oriented (default: ");
  print_value("auto");
  print_info("; covariance has no sign and is refused)\n");
  print_info("    -orient          = orient the file's own normals first (Hoppe MST, -orient_k neighbours)\n");
  print_info("    -normal_k K      = neighbours of the PCA normals of an input without normals (default: ");
  print_value("%d", kDefaultNormalK);
  print_info(")\n");
  print_info("    -orient_k K      = neighbours of the orientation graph (default: ");
  print_value("%d", kDefaultOrientK);
  print_info(")\n");
  print_info("    -kernel K        = poly4 | wendland | gaussian (default: ");
  print_value("poly4");
  print_info(")\n");
  print_info("    -eps E           = off-center limit ||c'|| < 1 - E, 0 <= E < 1 (default: ");
  print_value("%g", kDefaultEps);
  print_info(")\n");
  print_info("    -no_off_center   = do not apply the off-center limit (eq. 8.10)\n");
  print_info("    -threads N       = OpenMP threads, N >= 1 (default: all cores, or OMP_NUM_THREADS); the\n");
  print_info("                       output is byte-identical for every N\n");
  print_info("    -ascii           = ascii PLY (VTK and OBJ are always ascii)\n");
  print_info("    -v               = also show PCL's own reader/writer messages\n");
  print_info("    -h, --help       = this help\n");
  print_info("  Exit status: 0 on success, 1 on bad input or failure, 2 on a bad command line;\n");
  print_info("  on failure no output file is written.\n");
}

Settings parseCommandLine(int argc, char** argv, bool& help) {
  Settings s;
  std::vector<std::string> files;
  help = false;
  bool grid_given = false, cell_given = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "-h" || a == "--help" || a == "-help") {
      help = true;
      return s;
    }
    if (a.size() > 1 && a[0] == '-' && !std::isdigit(static_cast<unsigned char>(a[1])) && a[1] != '.') {
      if (a == "-no_off_center") { s.off_center_limit = false; continue; }
      if (a == "-orient") { s.orient = true; continue; }
      if (a == "-ascii") { s.ascii = true; continue; }
      if (a == "-v") { s.verbose = true; continue; }
      static const char* const with_value[] = {"-grid_res", "-cell",   "-radius",   "-k",        "-radius_scale",
                                               "-iso",      "-project", "-band",    "-normals",  "-kernel",
                                               "-eps",      "-threads", "-normal_k", "-orient_k"};
      bool known = false;
      for (const char* o : with_value) known = known || a == o;
      if (!known) throw UsageError("unknown option '" + a + "' (see " + std::string(kTool) + " -h)");
      if (i + 1 >= argc) throw UsageError("option " + a + " needs a value");
      const std::string v = argv[++i];
      if (a == "-grid_res") {
        s.grid_res = parseInt(a, v);
        grid_given = true;
        if (s.grid_res < 1) throw UsageError("option -grid_res: " + v + " must be at least 1");
      } else if (a == "-cell") {
        s.cell = parseDouble(a, v);
        cell_given = true;
        if (!(s.cell > 0.0)) throw UsageError("option -cell: " + v + " must be positive");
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
      } else if (a == "-iso") {
        s.iso = parseDouble(a, v);
      } else if (a == "-project") {
        const int p = parseInt(a, v);
        if (p != 0 && p != 1) throw UsageError("option -project: " + v + " must be 0 or 1");
        s.project = p == 1;
      } else if (a == "-band") {
        s.band = parseInt(a, v);
        if (s.band < 0 || s.band > 8) throw UsageError("option -band: " + v + " must be in [0, 8]");
      } else if (a == "-normals") {
        s.normals = parseName(a, v, pss::normalMethodFromString);
        if (s.normals == pss::NormalMethod::Covariance)
          throw UsageError("option -normals: covariance has no consistent sign; marching cubes needs auto, normals or oriented");
      } else if (a == "-kernel") {
        s.kernel = parseName(a, v, pss::kernelFromString);
      } else if (a == "-eps") {
        s.eps = parseDouble(a, v);
        if (!(s.eps >= 0.0 && s.eps < 1.0)) throw UsageError("option -eps: " + v + " must be in [0, 1)");
      } else if (a == "-threads") {
        s.threads = parseInt(a, v);
        if (s.threads < 1) throw UsageError("option -threads: " + v + " must be at least 1");
      } else if (a == "-normal_k") {
        s.normal_k = parseInt(a, v);
        if (s.normal_k < 3) throw UsageError("option -normal_k: " + v + " must be at least 3");
      } else if (a == "-orient_k") {
        s.orient_k = parseInt(a, v);
        if (s.orient_k < 1) throw UsageError("option -orient_k: " + v + " must be at least 1");
      }
      continue;
    }
    files.push_back(a);
  }
  if (files.size() != 2)
    throw UsageError("expected an input and an output file, got " + std::to_string(files.size()) + " file argument" +
                     (files.size() == 1 ? "" : "s") + " (see " + kTool + " -h)");
  if (s.radius > 0.0 && s.k_given) throw UsageError("options -radius and -k exclude each other");
  if (grid_given && cell_given) throw UsageError("options -grid_res and -cell exclude each other");
  if (s.project && s.iso != 0.0) throw UsageError("option -project 1 needs -iso 0 (the projection goes to f = 0)");
  s.input = files[0];
  s.output = files[1];
  try {
    pss::io::formatFromPath(s.input);
  } catch (const pcl::PCLException&) {
    throw UsageError("input '" + s.input + "': unknown extension (expected .pcd or .ply)");
  }
  try {
    pss::io::meshFormatFromPath(s.output);
  } catch (const pcl::PCLException&) {
    throw UsageError("output '" + s.output + "': unknown extension (expected .ply, .vtk or .obj)");
  }
  return s;
}

/** Prints "still meshing" to stderr every few seconds, so a long job is visibly alive. */
class Heartbeat {
public:
  Heartbeat(std::size_t points, int threads) {
    worker_ = std::thread([this, points, threads] {
      const auto start = std::chrono::steady_clock::now();
      std::unique_lock<std::mutex> lock(mutex_);
      while (!cv_.wait_for(lock, std::chrono::seconds(5), [this] { return done_; })) {
        const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
        std::fprintf(stderr, "[%s] meshing the surface of %zu points with %d thread%s ... %.0f s\n", kTool, points,
                     threads, threads == 1 ? "" : "s", s);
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

/** Edges in one triangle only (open boundary) and in more than two. */
std::pair<std::size_t, std::size_t> edgeCounts(const pcl::PolygonMesh& mesh) {
  std::map<std::pair<pcl::index_t, pcl::index_t>, int> edges;
  for (const auto& p : mesh.polygons)
    for (std::size_t c = 0; c < p.vertices.size(); ++c) {
      pcl::index_t a = p.vertices[c], b = p.vertices[(c + 1) % p.vertices.size()];
      if (a > b) std::swap(a, b);
      ++edges[{a, b}];
    }
  std::size_t boundary = 0, over = 0;
  for (const auto& e : edges) {
    boundary += e.second == 1;
    over += e.second > 2;
  }
  return {boundary, over};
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
  const bool own_support = pss::hasOwnSupport<PointT>() && !(s.radius > 0.0) && !s.k_given;
  const int k = s.k_given ? s.k : kDefaultK;
  const int need = std::max(own_support || s.radius > 0.0 ? 4 : k + 1, fields.has_normals ? 4 : s.normal_k + 1);
  if (static_cast<int>(finite) < need)
    throw pss::InvalidInputError("'" + s.input + "' has only " + std::to_string(finite) + " finite point" +
                                 (finite == 1 ? "" : "s") + "; meshing it needs at least " + std::to_string(need) +
                                 " (pass a smaller -k, -normal_k or a -radius)");

  pss::PSSReconstruction<PointT> rec;
  rec.setInputCloud(cloud);
  if (s.radius > 0.0)
    rec.setSearchRadius(s.radius);
  else if (!own_support)
    rec.setKSearch(k);
  pss::PSSReconstructionOptions o;
  o.surface.kernel = s.kernel;
  o.surface.normal_method = s.normals;
  o.surface.off_center_limit = s.off_center_limit;
  o.surface.off_center_epsilon = s.eps;
  o.radius_scale = s.radius_scale;
  o.grid_resolution = s.grid_res;
  o.cell_size = s.cell;
  o.cell_scale = kDefaultCellScale;
  o.iso_level = s.iso;
  o.project_vertices = s.project;
  o.band = s.band;
  o.orient_normals = s.orient;
  o.normal_k = s.normal_k;
  o.orientation.k = s.orient_k;
  o.orientation.threads = s.threads;
  o.threads = s.threads;
  o.use_point_supports = own_support;
  rec.setOptions(o);

  const int threads = pss::detail::threadCount(s.threads);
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
  print_info(", normals ");
  print_value("%s", toString(s.normals));
  print_info(", iso ");
  print_value("%g", s.iso);
  print_info(", project ");
  print_value("%d", s.project ? 1 : 0);
  print_info(", threads ");
  print_value("%d\n", threads);

  pcl::PolygonMesh mesh;
  TicToc tt;
  tt.tic();
  {
    Heartbeat heartbeat(finite, threads);
    try {
      rec.reconstruct(mesh);
    } catch (const pcl::PCLException& e) {
      throw pss::InvalidInputError("'" + s.input + "': " + messageOf(e));
    }
  }
  const double ms = tt.toc();
  const pss::MarchingCubesStats& st = rec.getStats();
  const std::size_t nv = std::size_t(mesh.cloud.width) * mesh.cloud.height;
  if (mesh.polygons.empty())
    throw pss::InvalidInputError("'" + s.input + "': no surface found (" + std::to_string(st.cells) + " cells, " +
                                 std::to_string(st.invalid_corners) + " of " + std::to_string(st.corners) +
                                 " corners outside the domain or off center); raise -radius or -k, or check the normals");
  // Said only once the run has succeeded, so that a failure stays one line on stderr.
  if (rec.getNormalsEstimated())
    print_warn("[%s] '%s' has no usable normals: estimated PCA normals (%d neighbours) and oriented them "
               "(%zu components, %zu flipped)\n",
               kTool, s.input.c_str(), s.normal_k, rec.getOrientation().components, rec.getOrientation().flipped);
  else if (s.orient)
    print_info("Oriented the input normals: %zu components, %zu flipped\n", rec.getOrientation().components,
               rec.getOrientation().flipped);
  const auto [boundary, over] = edgeCounts(mesh);
  print_info("Meshed in ");
  print_value("%g", ms);
  print_info(" ms: cell ");
  print_value("%g", rec.getCellSize());
  print_info(", ");
  print_value("%zu", st.cells);
  print_info(" cells (");
  print_value("%zu", st.skipped_cells);
  print_info(" skipped), ");
  print_value("%zu", nv);
  print_info(" vertices, ");
  print_value("%zu", mesh.polygons.size());
  print_info(" triangles, ");
  if (boundary == 0) {
    print_value("closed");
  } else {
    print_value("%zu", boundary);
    print_info(" boundary edges");
  }
  if (over > 0) {
    print_info(", ");
    print_value("%zu", over);
    print_info(" edges in more than two triangles");
  }
  print_info("\n");
  if (st.projection_failures > 0) {
    print_value("%zu", st.projection_failures);
    print_info(" vertices failed to project and stay at their interpolated position\n");
  }
  if (rec.getSkippedInputCount() > 0) {
    print_info("Skipped ");
    print_value("%zu", rec.getSkippedInputCount());
    print_info(" input points with non-finite coordinates or supports\n");
  }

  pss::io::SaveMeshOptions so;
  so.binary = !s.ascii;
  tt.tic();
  {
    QuietPcl quiet(s.verbose);
    pss::io::saveMesh(s.output, mesh, so);
  }
  pss::tools::printSaved(s.output, tt.toc());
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
