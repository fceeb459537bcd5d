// pss_tiles: tiled, out-of-core processing on MPI (issue 16). Rank 0 reads the input in chunks
// and cuts it into tiles with halos on disk; every rank takes tiles from a dynamic queue;
// rank 0 merges the parts in input order. The output equals that of the single-process tool
// byte for byte (pss::tiles, tile_processing.h); without mpirun it runs as one process.
#include <pss/common/detail/util.h>
#include <pss/common/exceptions.h>
#include <pss/common/point_types.h>
#include <pss/ellipsoids/covariance_ellipsoid_options.h>
#include <pss/floaters/floater_resampling.h>
#include <pss/io/cloud_io.h>
#include <pss/io/cloud_reader.h>
#include <pss/io/mesh_io.h>
#include <pss/reduction/proxy_reduction.h>
#include <pss/surface/pss_projection.h>
#include <pss/surface/scale_selection_graph.h>
#include <pss/tiles/tile_ellipsoids.h>
#include <pss/tiles/tile_processing.h>
#include <pss/tiles/tile_scales.h>
#include <pss/tiles/tiling.h>

#include "projection_output.h"
#include "support_options.h"
#include "tiles_mesh.h"
#include "tool_support.h"

#include <pcl/common/io.h>
#include <pcl/console/print.h>
#include <pcl/console/time.h>
#include <pcl/kdtree/kdtree_flann.h>

#include <malloc.h>
#include <mpi.h>
#include <fcntl.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdlib>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <memory>
#include <string>
#include <thread>
#include <vector>

using namespace pcl::console;
using pss::tools::UsageError;

namespace {

const char* const kTool = "pss_tiles";
int g_rank = 0;  // this process's rank
constexpr int kTagRequest = 11, kTagTask = 12;
constexpr int kStatusCount = 8;

struct Settings {
  std::string operation, input, output, tmpdir;
  pss::tools::SurfaceSettings support;
  pss::ProjectionOptions projection;
  bool bias_correction = pss::PSSProjectionOptions().bias_correction;
  bool drop_failed = false;
  bool ascii = false;
  bool verbose = false;
  double tile = 0.0;              // 0: chosen from the data
  std::size_t tile_points = 1000000;  // target of the automatic tile size
  std::size_t chunk = 1 << 16;  // points per read: a chunk and its conversions stay in the caches
  bool keep = false;
  pss::CovarianceEllipsoidOptions ellipsoid_options;  // ellipsoids: pss_ellipsoids' options
  int ellipsoid_k = 16;
  pss::tools::TilesMeshOptions mesh;  // pss_tiles mesh: pss_mesh's options (tiles_mesh.h)
  pss::ProxyReductionOptions reduction;  // reduce: pss_reduce's options (tiles_reduce.inc)
  int reduce_target = 0;                 // reduce: -target (0: not given)
  double reduce_ratio = 0.0;             // reduce: -ratio (0: not given)
  double reduce_halo = 0.0;              // reduce / resample: -halo (0: from the math)
  pss::FloaterOptions floaters;          // resample: pss_resample's options
};

// pss_tiles reduce and resample (tiles_reduce.inc).
constexpr double kTilesReduceRatio = 0.01;  // pss_reduce's default -ratio
void printReduceHelp();
Settings parseReduceCommandLine(int argc, char** argv, bool& help);

// pss_tiles ellipsoids (tiles_ellipsoids.inc).
void printEllipsoidsHelp();
Settings parseEllipsoidsCommandLine(int argc, char** argv, bool& help);

void printHelp() {
  pss::tools::SurfaceHelp help;
  help.select_scale = true;  // project's default (mesh needs -radius or -k)
  print_info("Syntax is: [mpirun -np N] %s project input.{pcd,ply} output.{pcd,ply} [options]\n", kTool);
  print_info("       or: [mpirun -np N] %s mesh input.{pcd,ply} output.{ply,vtk,obj} [options]\n", kTool);
  print_info(
      "  Tiled, out-of-core pss_project: rank 0 reads the input in chunks (binary and ascii PCD;\n"
      "  binary_compressed PCD and PLY are read whole) and cuts it into square columns in x and y\n"
      "  (tiles) with halos, in a temporary directory; the ranks take tiles from a dynamic queue\n"
      "  and rank 0 merges the parts in input order. The output is byte for byte that of\n"
      "  pss_project with the same options, for any tile size and rank count: every halo is\n"
      "  checked per point against the math (support reach + drift of the projection; the k-th\n"
      "  neighbour distance for -k; for radii chosen from the data, the neighbour lists within\n"
      "  2 x d_64 of a point, the reach of the rate limit) and a tile that needs more is cut\n"
      "  again with a wider one. Exact (and accepted) here: -radius R, -k K, or neither (radii\n"
      "  chosen from the data, pss_project's default: median over all tiles), with\n"
      "  -no_bias_correction or input normals (the bias field without normals is global); the\n"
      "  file's own radius / ellipsoid supports are refused.\n"
      "  Without mpirun it runs as one process. A failing rank fails the run: no output file.\n"
      "  mesh: tiled pss_mesh, the same mesh (same vertices bit for bit, same triangles, same\n"
      "  order) for any tile size and rank count: every tile meshes the cells it owns of the whole\n"
      "  cloud's cell grid (cells by their centre's column), its halo checked against every point\n"
      "  where it evaluates or projects; the seams are welded by grid-edge keys. Needs input\n"
      "  normals (an input without them gets normals oriented over the whole cloud in pss_mesh);\n"
      "  -orient is refused. -radius R or -k K (mesh: no radii chosen from the data yet). The\n"
      "  cell size from the data (the default) is\n"
      "  the median spacing over all tiles. Memory: one tile's surface per rank, and the whole\n"
      "  mesh on rank 0 while it welds and writes it (the merge is not out of core yet).\n");
  print_info("  where options are pss_project's:\n");
  pss::tools::printSupportHelp(help);
  print_info("    -operator OP     = simple | almost | orthogonal (default: ");
  print_value("%s", toString(pss::ProjectionOptions().method));
  print_info(")\n");
  pss::tools::printNormalsHelp(help);
  pss::tools::printKernelHelp(help);
  print_info("    -no_bias_correction = points on the plain surface f = 0 (default: corrected; needs normals here)\n");
  print_info("    -no_curvature    = skip curvature (faster); curvature fields are then not written\n");
  print_info("    -max_iterations M = iteration limit per point (default: ");
  print_value("%d", pss::ProjectionOptions().max_iterations);
  print_info(")\n    -tolerance T     = stop when a step is below T x local support radius (default: ");
  print_value("%g", pss::ProjectionOptions().tolerance);
  print_info(")\n");
  pss::tools::printThreadsHelp();
  print_info("    -drop_failed     = leave failed (NaN) points out of the output\n");
  print_info("    -ascii           = write ascii instead of binary\n");
  pss::tools::printTilesMeshHelp();
  print_info("  and the tiling's:\n");
  print_info("    -tile S          = tile edge in x and y, in the cloud's units (default: about ");
  print_value("%d", 1000000);
  print_info(" points per tile,\n                       at least 8 tiles per rank, at least 20000 points)\n");
  print_info("    -tmpdir D        = directory of the temporary tile directory, shared by all ranks\n"
             "                       (default: the output's directory); removed at the end\n");
  print_info("    -chunk N         = points per read of the input (default: ");
  print_value("%d", 1 << 16);
  print_info(")\n");
  print_info("    -keep_tiles      = keep the temporary directory and its tile files (for debugging)\n");
  printEllipsoidsHelp();
  printReduceHelp();
  pss::tools::printHelpTail();
}

Settings parseCommandLine(int argc, char** argv, bool& help) {
  if (argc > 1 && std::string(argv[1]) == "ellipsoids") return parseEllipsoidsCommandLine(argc, argv, help);
  if (argc > 1 && (std::string(argv[1]) == "reduce" || std::string(argv[1]) == "resample"))
    return parseReduceCommandLine(argc, argv, help);
  Settings s;
  pss::tools::OptionParser parser(kTool);
  s.support.addTo(parser);
  s.support.select_scale = false;
  parser.flag("-no_curvature", [&] { s.projection.compute_curvature = false; });
  parser.flag("-no_bias_correction", [&] { s.bias_correction = false; });
  parser.flag("-drop_failed", [&] { s.drop_failed = true; });
  parser.flag("-ascii", [&] { s.ascii = true; });
  parser.flag("-v", [&] { s.verbose = true; });
  parser.flag("-keep_tiles", [&] { s.keep = true; });
  parser.value("-tile", [&](const std::string& a, const std::string& v) { s.tile = pss::tools::parsePositive(a, v); });
  parser.value("-tmpdir", [&](const std::string&, const std::string& v) { s.tmpdir = v; });
  parser.value("-chunk", [&](const std::string& a, const std::string& v) {
    s.chunk = static_cast<std::size_t>(pss::tools::parseIntAtLeast(a, v, 1));
  });
  pss::tools::addProjectionOptions(parser, s.projection);
  pss::tools::addTilesMeshOptions(parser, s.mesh);
  std::vector<std::string> files = parser.parse(argc, argv, help);
  if (help) return s;
  if (files.empty()) throw UsageError("missing the operation (project, ellipsoids, mesh, reduce or resample)");
  s.operation = files.front();
  files.erase(files.begin());
  if (s.operation != "project" && s.operation != "mesh")
    throw UsageError("unknown operation '" + s.operation + "' (this version tiles: project, ellipsoids, mesh, reduce, resample)");
  parser.requireInputAndOutput(files);
  s.support.check();
  s.input = files[0];
  s.output = files[1];
  if (s.operation == "mesh") {
    const pss::ProjectionOptions d;
    if (s.drop_failed || !s.projection.compute_curvature || s.projection.method != d.method ||
        s.projection.max_iterations != d.max_iterations || s.projection.tolerance != d.tolerance)
      throw UsageError("options -drop_failed -no_curvature -operator -max_iterations -tolerance are pss_project's, not mesh's");
    if (s.support.surface.normal_method == pss::NormalMethod::Covariance)
      throw UsageError("option -normals covariance has no consistent sign; marching cubes needs oriented normals");
    pss::tools::checkTilesMeshOptions(s.mesh);
    s.mesh.mesh.bias_correction = s.bias_correction;
    pss::tools::requireCloudPaths({&s.input});
    try {
      pss::io::meshFormatFromPath(s.output);
    } catch (const pcl::PCLException&) {
      throw UsageError("output '" + s.output + "': unknown extension (expected .ply, .vtk or .obj)");
    }
  } else {
    if (s.mesh.mesh_option) throw UsageError("options -grid_res -cell -iso -project -band -orient -normal_k -orient_k are mesh's, not project's");
    pss::tools::requireCloudPaths({&s.input, &s.output});
  }
  if (!(s.support.radius > 0.0) && !s.support.k_given && s.operation == "mesh")
    throw UsageError("pass -radius R or -k K: radii chosen from the data (pss_mesh's default) are not tiled yet for mesh");
  return s;
}

// --- What rank 0 tells every rank -------------------------------------------------------

/** The plan of a run, broadcast by rank 0 (plain data). */
struct Plan {
  int ok = 0;          // 0: rank 0 failed before the tiles (it printed why), with exit code `code`
  int code = 0;
  int normals = 0;     // samples carry normals
  double lo[3] = {0, 0, 0}, hi[3] = {0, 0, 0};  // the whole cloud's box
  double x0 = 0, y0 = 0, size = 1;  // the grid
  int nx = 1, ny = 1;
  /** Input ranges cut and merged in parallel, one per rank (binary PCD under mpirun), else 1:
   *  rank 0 reads and writes everything. */
  int pieces = 1;
  int pad = 0;
  unsigned long long points = 0;  // points in the input
  char dir[4096] = {0};  // the temporary directory
  unsigned long long finite = 0;  // finite points (mesh: the max_cells check)
  double first[3] = {0, 0, 0};    // the first finite point (mesh: the origin of its neighbour searches)
};

/** One round: cmd 1 = run the tasks of a phase (1 = k-th distances, 2 = projection), 2 = cut
 *  the tiles of a phase (each rank its piece of the input), 3 = write the output's records
 *  (each rank its piece), 0 = done, -1 = failed. */
struct RoundHeader {
  int cmd = 0;
  int phase = 0;
  int tasks = 0;
  int pad = 0;
  double typical = 0, min_radius = 0, max_radius = 0;
  double cell = 0;  // mesh (phase 4): the cell size
  int band = 0;     // mesh (phase 4): the band as PSSReconstruction widens it
  int pad2 = 0;
};

struct Task {
  int tile = 0;
  int pad = 0;
  double halo = 0.0;
};

/** What a rank reports on one task. code 0: done, 1: the halo must widen to `needed`, 2: error. */
struct TaskResult {
  int task = -1;
  int code = 0;
  double needed = 0.0;
  long long counts[kStatusCount] = {0};  // points by pss::PointStatus
  long long iterations = 0;
  long long fallback = 0;
  char message[480] = {0};
};

bool g_mpi = false;  // started by mpirun / srun (else one process without MPI)

/** What a rank reports on its piece of a parallel step (cmd 2 or 3). code 0: done, 2: error. */
struct StepReport {
  int code = 0;
  int pad = 0;
  unsigned long long count = 0;  // cmd 3: records written
  char message[480] = {0};
};

/** What the ranks need to cut their pieces of the tiles (cmd 2), after the requests. */
struct BucketHeader {
  int support_halo = 0;
  int radii = 0;    // read <dir>/radii.bin
  int normals = 0;
  int requests = 0;
  double radius = 0.0, margin = 0.0;
  unsigned long long chunk = 1 << 16;
};

/** Rank 0's wall time by stage (seconds), printed at the end of a run. */
struct StageTimes {
  double summary = 0, tiling = 0, tasks = 0, radii = 0, output = 0;
};
StageTimes g_times;

/** Waits for \a request without spinning a core (OpenMPI's blocking calls poll). */
void waitQuietly(MPI_Request& request) {
  int done = 0;
  while (true) {
    MPI_Test(&request, &done, MPI_STATUS_IGNORE);
    if (done) return;
    std::this_thread::sleep_for(std::chrono::microseconds(300));
  }
}

void bcastQuietly(void* data, int bytes) {
  if (!g_mpi) return;
  MPI_Request r;
  MPI_Ibcast(data, bytes, MPI_BYTE, 0, MPI_COMM_WORLD, &r);
  waitQuietly(r);
}

/** Gathers \a bytes at \a mine from every rank into \a all on rank 0 (rank order). */
void gatherQuietly(const void* mine, int bytes, void* all) {
  if (!g_mpi) {
    if (all && bytes > 0) std::memcpy(all, mine, static_cast<std::size_t>(bytes));
    return;
  }
  MPI_Request r;
  MPI_Igather(mine, bytes, MPI_BYTE, all, bytes, MPI_BYTE, 0, MPI_COMM_WORLD, &r);
  waitQuietly(r);
}

/** The input points [begin, end) of piece \a p of \a pieces: consecutive ranges in input order. */
void pieceRange(std::uint64_t points, int pieces, int p, std::uint64_t& begin, std::uint64_t& end) {
  begin = points / pieces * p + std::min<std::uint64_t>(p, points % pieces);
  end = begin + points / pieces + (static_cast<std::uint64_t>(p) < points % pieces ? 1 : 0);
}

pss::tiles::TileGrid gridOf(const Plan& p) {
  pss::tiles::TileGrid g;
  g.x0 = p.x0, g.y0 = p.y0, g.size = p.size, g.nx = p.nx, g.ny = p.ny;
  return g;
}

pss::tiles::CloudSummary summaryOf(const Plan& p) {
  pss::tiles::CloudSummary s;
  s.lo = Eigen::Vector3d(p.lo[0], p.lo[1], p.lo[2]);
  s.hi = Eigen::Vector3d(p.hi[0], p.hi[1], p.hi[2]);
  s.finite = p.finite;
  s.first = Eigen::Vector3d(p.first[0], p.first[1], p.first[2]);
  return s;
}

std::string knnPath(const std::string& dir, int tile) { return dir + "/knn_" + std::to_string(tile) + ".bin"; }
std::string partPath(const std::string& dir, int tile) { return dir + "/part_" + std::to_string(tile) + ".bin"; }
std::string spacingPath(const std::string& dir, int tile) { return dir + "/spacing_" + std::to_string(tile) + ".bin"; }
std::string meshPartPath(const std::string& dir, int tile) { return dir + "/mesh_" + std::to_string(tile) + ".bin"; }
std::string ownerPath(const std::string& dir, int piece) { return dir + "/owners." + std::to_string(piece) + ".bin"; }
std::string slicePath(const std::string& dir, int piece) { return dir + "/slice." + std::to_string(piece) + ".bin"; }
void removeTile(const Plan& plan, int tile) {
  for (int p = 0; p < plan.pieces; ++p) std::remove(pss::tiles::tilePath(plan.dir, tile, p).c_str());
}

void writeFile(const std::string& path, const void* data, std::size_t bytes) {
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) throw pss::IOError("cannot write '" + path + "'");
  const bool ok = (bytes == 0 || std::fwrite(data, 1, bytes, f) == bytes);
  if (std::fclose(f) != 0 || !ok) throw pss::IOError("writing '" + path + "' failed (disk full?)");
}

TaskResult runEllipsoidsTask(const Settings& s, const Plan& plan, const RoundHeader& round, const Task& task);
TaskResult runReduceTask(const Settings& s, const Plan& plan, const RoundHeader& round, const Task& task);

// pss_tiles project with radii chosen from the data (tiles_scales.cpp).
pss::ScaleSelectionOptions scaleOptions(const Settings& s);
std::vector<double> tileScales(const Settings& s, const std::vector<pss::tiles::TilePoint>& pts,
                               const pss::tiles::TileGrid& grid, const Task& task, const pss::tiles::CloudSummary& summary,
                               TaskResult& res);

/** The whole cloud's frame of a tile's surface (pss::SurfaceFrame): its box and the radii of
 *  the round, so that a tile's surface values are the whole cloud's bit for bit. */
pss::SurfaceFrame frameOf(const pss::tiles::CloudSummary& summary, const RoundHeader& round) {
  pss::SurfaceFrame f;
  f.enabled = true;
  f.lo = summary.lo;
  f.hi = summary.hi;
  f.typical_radius = round.typical;
  f.min_radius = round.min_radius;
  f.max_radius = round.max_radius;
  return f;
}

/** One task of a round, on any rank. */
TaskResult runTask(const Settings& s, const Plan& plan, const RoundHeader& round, const Task& task) {
  if (s.operation == "ellipsoids") return runEllipsoidsTask(s, plan, round, task);
  if (s.operation == "reduce" || s.operation == "resample") return runReduceTask(s, plan, round, task);
  TaskResult res;
  try {
    // Fault injection for the tests: a failing rank (an error) and a crashing one (abort).
    if (const char* f = std::getenv("PSS_TILES_FAIL_TILE"); f && std::atoi(f) == task.tile)
      throw std::runtime_error("tile " + std::to_string(task.tile) + ": injected failure (PSS_TILES_FAIL_TILE)");
    if (const char* f = std::getenv("PSS_TILES_ABORT_RANK"); f && std::atoi(f) == g_rank) std::abort();
    const pss::tiles::TileGrid grid = gridOf(plan);
    const pss::tiles::CloudSummary summary = summaryOf(plan);
    const std::vector<pss::tiles::TilePoint> pts = pss::tiles::readTile(plan.dir, task.tile, plan.pieces);
    if (round.phase == 1 || round.phase == 3) {
      // mesh: in coordinates relative to the first point, as PSSReconstruction searches; phase
      // 3: the median spacing's d_8 (pss::medianSampleSpacing).
      const bool mesh = s.operation == "mesh";
      const int k = round.phase == 3 ? 8 : s.support.k;
      const pss::tiles::TileKnn r = pss::tiles::kthDistancesOfTile(
          pts, grid, task.tile, task.halo, k, summary, mesh ? summary.first : Eigen::Vector3d::Zero(), round.phase == 3,
          s.support.threads);
      if (r.ambiguous > 0)
        throw pss::InvalidInputError("tile " + std::to_string(task.tile) + ": " + std::to_string(r.ambiguous) +
                                     " points have a k-th neighbour tied with another at a different distance "
                                     "(the single-process search breaks such ties by its own order): not exact");
      if (r.needed_halo > task.halo) {
        res.code = 1;
        res.needed = r.needed_halo;
        return res;
      }
      writeFile(round.phase == 3 ? spacingPath(plan.dir, task.tile) : knnPath(plan.dir, task.tile), r.kth.data(),
                r.kth.size() * sizeof(double));
      return res;
    }
    if (round.phase == 9) {
      // project without -radius or -k: the radii chosen from the data (tiles_scales.cpp).
      const std::vector<double> radii = tileScales(s, pts, grid, task, summary, res);
      if (res.code == 0) writeFile(knnPath(plan.dir, task.tile), radii.data(), radii.size() * sizeof(double));
      return res;
    }
    if (round.phase == 4) {
      pss::tiles::TileMeshSettings ms;
      ms.surface = s.support.surface;
      ms.surface.bias_correction = s.mesh.mesh.bias_correction && s.mesh.mesh.mesh.iso_level == 0.0;
      ms.surface.threads = s.support.threads;
      ms.surface.frame = frameOf(summary, round);
      ms.mesh = s.mesh.mesh.mesh;
      ms.mesh.band = round.band;
      ms.mesh.cell_size = round.cell;
      if (ms.surface.bias_correction) ms.mesh.project_vertices = true;
      ms.mesh.threads = s.support.threads;
      ms.radius = s.support.radius;
      ms.normals = plan.normals != 0;
      const pss::tiles::TileMesh m = pss::tiles::meshTile(pts, grid, task.tile, task.halo, ms, summary);
      if (m.needed_halo > task.halo) {
        res.code = 1;
        res.needed = m.needed_halo;
        return res;
      }
      pss::tools::writeMeshPart(meshPartPath(plan.dir, task.tile), m);
      // counts: cells, skipped cells, projection failures, centre vertices
      res.counts[0] = static_cast<long long>(m.stats.cells);
      res.counts[1] = static_cast<long long>(m.stats.skipped_cells);
      res.counts[2] = static_cast<long long>(m.stats.projection_failures);
      res.counts[3] = static_cast<long long>(m.stats.invalid_corners);
      res.counts[4] = static_cast<long long>(m.stats.corners);
      res.counts[5] = 1;  // a part was written
      return res;
    }
    pss::tiles::TileProjectionSettings ts;
    ts.surface = s.support.surface;
    ts.surface.bias_correction = s.bias_correction;
    ts.surface.threads = s.support.threads;
    ts.surface.frame = frameOf(summary, round);
    ts.projection = s.projection;
    ts.radius = s.support.radius;
    ts.normals = plan.normals != 0;
    const pss::tiles::TileProjection r = pss::tiles::projectTile(pts, grid, task.tile, task.halo, ts, summary);
    if (r.needed_halo > task.halo) {
      res.code = 1;
      res.needed = r.needed_halo;
      return res;
    }
    pcl::PointCloud<pcl::PointNormal> points;
    pcl::PointCloud<pcl::PrincipalCurvatures> curv;
    points.resize(r.points.size());
    curv.resize(r.points.size());
    for (std::size_t i = 0; i < r.points.size(); ++i) points[i] = r.points[i], curv[i] = r.curvatures[i];
    const pcl::PCLPointCloud2 blob = pss::tools::outputBlob(points, curv, s.projection.compute_curvature);
    // The part: per point its status byte, then its record.
    std::vector<std::uint8_t> part(r.points.size() * (1 + blob.point_step));
    for (std::size_t i = 0; i < r.points.size(); ++i) {
      std::uint8_t* dst = &part[i * (1 + blob.point_step)];
      dst[0] = static_cast<std::uint8_t>(r.status[i]);
      std::memcpy(dst + 1, &blob.data[i * blob.point_step], blob.point_step);
      ++res.counts[std::min<int>(kStatusCount - 1, static_cast<int>(r.status[i]))];
      res.iterations += r.iterations[i];
      res.fallback += r.fallback[i];
    }
    writeFile(partPath(plan.dir, task.tile), part.data(), part.size());
  } catch (const pcl::PCLException& e) {
    res.code = 2;
    std::snprintf(res.message, sizeof(res.message), "%s", pss::tools::messageOf(e).c_str());
  } catch (const std::exception& e) {
    res.code = 2;
    std::snprintf(res.message, sizeof(res.message), "%s", e.what());
  }
  return res;
}

/** Rank 0: runs the tasks of one round over all ranks (a dynamic queue: each rank asks for
 *  the next task when it is done with one), rank 0 working on them too. */
std::vector<TaskResult> runRound(const Settings& s, const Plan& plan, const RoundHeader& round,
                                 const std::vector<Task>& tasks, int ranks, std::atomic<int>& done) {
  std::vector<TaskResult> results(tasks.size());
  std::atomic<int> next{0};
  std::thread dispatcher;
  if (ranks > 1) {
    // Only this thread calls MPI while the round runs (MPI_THREAD_SERIALIZED).
    dispatcher = std::thread([&] {
      int active = ranks - 1;
      while (active > 0) {
        int flag = 0;
        MPI_Status st;
        MPI_Iprobe(MPI_ANY_SOURCE, kTagRequest, MPI_COMM_WORLD, &flag, &st);
        if (!flag) {
          std::this_thread::sleep_for(std::chrono::milliseconds(2));
          continue;
        }
        TaskResult r;
        MPI_Recv(&r, sizeof(r), MPI_BYTE, st.MPI_SOURCE, kTagRequest, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
        if (r.task >= 0) {
          results[r.task] = r;
          ++done;
        }
        int t = next.fetch_add(1);
        if (t >= static_cast<int>(tasks.size())) {
          t = -1;
          --active;
        }
        MPI_Send(&t, 1, MPI_INT, st.MPI_SOURCE, kTagTask, MPI_COMM_WORLD);
      }
    });
  }
  for (int t; (t = next.fetch_add(1)) < static_cast<int>(tasks.size());) {
    results[t] = runTask(s, plan, round, tasks[t]);
    results[t].task = t;
    ++done;
  }
  if (dispatcher.joinable()) dispatcher.join();
  return results;
}

/** Ranks > 0: asks rank 0 for tasks until the round is over. */
void workRound(const Settings& s, const Plan& plan, const RoundHeader& round, const std::vector<Task>& tasks) {
  TaskResult r;  // task -1: nothing to report yet
  while (true) {
    MPI_Send(&r, sizeof(r), MPI_BYTE, 0, kTagRequest, MPI_COMM_WORLD);
    int t = -1;
    MPI_Request req;
    MPI_Irecv(&t, 1, MPI_INT, 0, kTagTask, MPI_COMM_WORLD, &req);
    waitQuietly(req);
    if (t < 0) return;
    r = runTask(s, plan, round, tasks[t]);
    r.task = t;
  }
}

void raiseFileLimit() {
  rlimit rl;
  if (getrlimit(RLIMIT_NOFILE, &rl) == 0 && rl.rlim_cur < rl.rlim_max) {
    rl.rlim_cur = rl.rlim_max;
    setrlimit(RLIMIT_NOFILE, &rl);
  }
}

/** Sequential readers of the per-tile files, one per tile, for the merges in input order;
 *  with \a start, tile t's file is read from its byte start[t] on. */
class PartReaders {
public:
  PartReaders(int tiles, std::function<std::string(int)> path, std::vector<std::uint64_t> start = {})
      : files_(tiles, nullptr), path_(std::move(path)), start_(std::move(start)) {}
  ~PartReaders() {
    for (std::FILE* f : files_)
      if (f) std::fclose(f);
  }
  void read(int tile, void* dst, std::size_t bytes) {
    std::FILE*& f = files_[tile];
    if (!f) {
      f = std::fopen(path_(tile).c_str(), "rb");
      if (!f) throw pss::IOError("cannot read '" + path_(tile) + "' (too many open files?)");
      std::setvbuf(f, nullptr, _IOFBF, 1 << 16);
      if (!start_.empty() && start_[tile] > 0 && fseeko(f, static_cast<off_t>(start_[tile]), SEEK_SET) != 0)
        throw pss::IOError("'" + path_(tile) + "' is truncated");
    }
    // Unlocked reads: the per-record locking of fread was most of the merge's time.
    if (fread_unlocked(dst, 1, bytes, f) != bytes) throw pss::IOError("'" + path_(tile) + "' is truncated");
  }

private:
  std::vector<std::FILE*> files_;
  std::function<std::string(int)> path_;
  std::vector<std::uint64_t> start_;
};

/** The owners of every input point in input order: the owner files of the pieces one after
 *  the other. */
class OwnerReader {
public:
  OwnerReader(const std::string& dir, int pieces) : dir_(dir), pieces_(pieces) {}
  /** The next \a n owners. */
  void read(std::uint32_t* dst, std::size_t n) {
    while (n > 0) {
      if (!file_) {
        if (next_ >= pieces_) throw pss::IOError("'" + ownerPath(dir_, pieces_ - 1) + "' is truncated");
        file_.reset(std::fopen(ownerPath(dir_, next_).c_str(), "rb"));
        if (!file_) throw pss::IOError("cannot read '" + ownerPath(dir_, next_) + "'");
        ++next_;
      }
      const std::size_t got = std::fread(dst, sizeof(std::uint32_t), n, file_.get());
      dst += got;
      n -= got;
      if (n > 0) file_.reset();
    }
  }

private:
  std::string dir_;
  int pieces_;
  int next_ = 0;
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> file_{nullptr, &std::fclose};
};

/** One rank's piece of a cut (cmd 2): the input range of piece \a piece into its piece files
 *  and its owner file; \a counts gets the points owned and loaded per request. Errors are
 *  reported, not thrown, so that every rank reaches the gather. */
StepReport bucketPiece(const Plan& plan, pss::io::CloudChunkReader& reader,
                       const std::vector<pss::tiles::TileRequest>& requests, pss::tiles::BucketOptions options,
                       int piece, std::vector<unsigned long long>& counts) {
  StepReport rep;
  counts.assign(2 * requests.size(), 0);
  try {
    pieceRange(plan.points, plan.pieces, piece, options.begin, options.end);
    options.piece = piece;
    options.owner_path = ownerPath(plan.dir, piece);
    const pss::tiles::BucketResult b = pss::tiles::bucketPoints(reader, gridOf(plan), requests, plan.dir, options);
    for (std::size_t r = 0; r < requests.size(); ++r) counts[r] = b.interior[r], counts[requests.size() + r] = b.loaded[r];
  } catch (const std::exception& e) {
    rep.code = 2;
    std::snprintf(rep.message, sizeof(rep.message), "%s", e.what());
  }
  return rep;
}

/** The options of a cut that every rank needs. */
BucketHeader headerOf(const pss::tiles::BucketOptions& b, std::size_t requests) {
  BucketHeader h;
  h.support_halo = b.support_halo ? 1 : 0;
  h.radii = b.radii_path.empty() ? 0 : 1;
  h.normals = b.normals ? 1 : 0;
  h.requests = static_cast<int>(requests);
  h.radius = b.radius;
  h.margin = b.margin;
  h.chunk = b.chunk;
  return h;
}

pss::tiles::BucketOptions optionsOf(const BucketHeader& h, const Plan& plan) {
  pss::tiles::BucketOptions b;
  b.support_halo = h.support_halo != 0;
  b.radii_path = h.radii ? std::string(plan.dir) + "/radii.bin" : std::string();
  b.normals = h.normals != 0;
  b.radius = h.radius;
  b.margin = h.margin;
  b.chunk = static_cast<std::size_t>(h.chunk);
  return b;
}

/** Rank 0: a cut of the requested tiles over all pieces (each rank cuts its own; one piece:
 *  rank 0 alone). Adds the points each piece owns of each tile to \a piece_interior (pieces x
 *  tiles, set on the first cut of every tile: ownership does not depend on the halo). */
pss::tiles::BucketResult bucketAll(const Plan& plan, pss::io::CloudChunkReader& reader,
                                   const std::vector<pss::tiles::TileRequest>& requests,
                                   const pss::tiles::BucketOptions& options, std::vector<std::uint64_t>& piece_interior) {
  const std::size_t n = requests.size();
  const int tiles = plan.nx * plan.ny;
  std::vector<unsigned long long> mine;
  std::vector<StepReport> reports(static_cast<std::size_t>(plan.pieces));
  std::vector<unsigned long long> counts(static_cast<std::size_t>(plan.pieces) * 2 * n);
  if (plan.pieces > 1) {
    RoundHeader round;
    round.cmd = 2;
    round.tasks = static_cast<int>(n);
    bcastQuietly(&round, sizeof(round));
    BucketHeader h = headerOf(options, n);
    bcastQuietly(&h, sizeof(h));
    std::vector<pss::tiles::TileRequest> copy(requests);
    bcastQuietly(copy.data(), static_cast<int>(n * sizeof(pss::tiles::TileRequest)));
  }
  const StepReport own = bucketPiece(plan, reader, requests, options, 0, mine);
  if (plan.pieces > 1) {
    gatherQuietly(&own, sizeof(own), reports.data());
    gatherQuietly(mine.data(), static_cast<int>(mine.size() * sizeof(unsigned long long)), counts.data());
  } else {
    reports[0] = own;
    std::copy(mine.begin(), mine.end(), counts.begin());
  }
  for (const StepReport& r : reports)
    if (r.code != 0) throw pss::IOError(r.message);
  pss::tiles::BucketResult result;
  result.interior.assign(n, 0);
  result.loaded.assign(n, 0);
  piece_interior.resize(static_cast<std::size_t>(plan.pieces) * tiles, 0);
  for (int p = 0; p < plan.pieces; ++p)
    for (std::size_t r = 0; r < n; ++r) {
      const unsigned long long owned = counts[p * 2 * n + r], loaded = counts[p * 2 * n + n + r];
      result.interior[r] += owned;
      result.loaded[r] += loaded;
      piece_interior[static_cast<std::size_t>(p) * tiles + requests[r].tile] = owned;
    }
  return result;
}

/** Rank 0: the rounds of one phase, widening halos until every tile is exact. */
void runPhase(const Settings& s, const Plan& plan, RoundHeader round, pss::io::CloudChunkReader& reader,
              const std::vector<pss::tiles::TileRequest>& first, const pss::tiles::BucketOptions& bucket, int ranks,
              std::vector<TaskResult>& per_tile, std::vector<std::uint64_t>& piece_interior) {
  std::vector<pss::tiles::TileRequest> requests = first;
  const char* what = round.phase == 1   ? "k-th neighbour distances"
                     : round.phase == 3 ? "sample spacing"
                     : round.phase == 4 ? "meshing"
                     : round.phase == 5 ? "ellipsoids"
                     : round.phase == 6 ? "reduction"
                     : round.phase == 7 ? "nearest spacing"
                     : round.phase == 8 ? "floaters"
                     : round.phase == 9 ? "radii chosen from the data"
                                        : "projection";
  for (int pass = 0; !requests.empty(); ++pass) {
    if (pass >= 8) throw pss::InvalidInputError(std::string("the halos of the ") + what + " did not settle in 8 passes");
    pcl::console::TicToc tt;
    tt.tic();
    const pss::tiles::BucketResult b = bucketAll(plan, reader, requests, bucket, piece_interior);
    std::vector<Task> tasks;
    std::vector<std::uint64_t> task_points;
    for (std::size_t r = 0; r < requests.size(); ++r) {
      // A tile without points of its own may still own cells of the mesh near its border.
      if (b.interior[r] == 0 && (round.phase != 4 || b.loaded[r] == 0)) {
        removeTile(plan, requests[r].tile);
        continue;
      }
      tasks.push_back({requests[r].tile, 0, requests[r].halo});
      task_points.push_back(b.loaded[r]);
    }
    {
      // The largest tiles first (the queue then ends on small ones: less idle time at the end).
      std::vector<std::size_t> order(tasks.size());
      for (std::size_t t = 0; t < order.size(); ++t) order[t] = t;
      std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t c) { return task_points[a] > task_points[c]; });
      std::vector<Task> sorted;
      for (std::size_t t : order) sorted.push_back(tasks[t]);
      tasks.swap(sorted);
    }
    std::uint64_t loaded = 0, interior = 0;
    for (std::size_t r = 0; r < requests.size(); ++r) loaded += b.loaded[r], interior += b.interior[r];
    print_info("%s: ", what);
    print_value("%zu", tasks.size());
    print_info(" tiles, ");
    print_value("%.3g", interior ? double(loaded) / double(interior) : 0.0);
    const double tiling_ms = tt.toc();
    g_times.tiling += tiling_ms / 1000.0;
    print_info(" points loaded per point owned (tiling %g ms)\n", tiling_ms);
    round.cmd = 1;
    round.tasks = static_cast<int>(tasks.size());
    bcastQuietly(&round, sizeof(round));
    bcastQuietly(tasks.data(), static_cast<int>(tasks.size() * sizeof(Task)));
    std::atomic<int> done{0};
    std::vector<TaskResult> results;
    {
      const std::size_t n = tasks.size();
      pss::tools::Heartbeat heartbeat(kTool, [&done, n, what, ranks] {
        char line[160];
        std::snprintf(line, sizeof(line), "%s: %d of %zu tiles done on %d rank%s", what, done.load(), n, ranks,
                      ranks == 1 ? "" : "s");
        return std::string(line);
      });
      pcl::console::TicToc tasks_time;
      tasks_time.tic();
      results = runRound(s, plan, round, tasks, ranks, done);
      g_times.tasks += tasks_time.toc() / 1000.0;
    }
    requests.clear();
    for (std::size_t t = 0; t < tasks.size(); ++t) {
      const TaskResult& r = results[t];
      if (r.code == 2) throw pss::InvalidInputError(std::string(r.message));
      if (r.code == 1) {
        // Not exact with this halo: cut the tile again with the halo its points need.
        requests.push_back({tasks[t].tile, std::max(r.needed * 1.05, tasks[t].halo * 1.25)});
        continue;
      }
      per_tile[tasks[t].tile] = r;
      removeTile(plan, tasks[t].tile);
    }
    if (!requests.empty()) {
      print_info("%s: ", what);
      print_value("%zu", requests.size());
      print_info(" tiles need a wider halo (largest ");
      double m = 0.0;
      for (const auto& q : requests) m = std::max(m, q.halo);
      print_value("%g", m);
      print_info("): cut again\n");
    }
  }
}

/** Runs \a visit over the doubles of \a path (a file of doubles) in blocks. */
void streamDoubles(const std::string& path, const std::function<void(const double*, std::size_t)>& visit) {
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> f(std::fopen(path.c_str(), "rb"), &std::fclose);
  if (!f) throw pss::IOError("cannot read '" + path + "'");
  std::vector<double> buf(1 << 16);
  for (std::size_t m; (m = std::fread(buf.data(), sizeof(double), buf.size(), f.get())) > 0;) visit(buf.data(), m);
}

/** The element at \a rank (0-based) of the finite values of the file of doubles \a path, as
 *  std::nth_element would put it there, without holding the values: a radix selection on the
 *  bits of the doubles (non-negative: their bit patterns sort as the values), 16 bits a pass
 *  over the file, until at most 2^20 candidates are left (then selected in memory). */
double selectFinite(const std::string& path, std::uint64_t rank) {
  std::uint64_t prefix = 0;  // the bits above `shift` decided so far
  int shift = 64;
  std::uint64_t below = 0;  // finite values under the prefix's range
  while (shift > 0) {
    const int next = shift - 16;
    const std::uint64_t mask = shift == 64 ? 0 : ~std::uint64_t(0) << shift;
    std::vector<std::uint64_t> count(1 << 16, 0);
    streamDoubles(path, [&](const double* v, std::size_t m) {
      for (std::size_t i = 0; i < m; ++i) {
        if (!std::isfinite(v[i])) continue;
        std::uint64_t bits;
        std::memcpy(&bits, &v[i], sizeof bits);
        if ((bits & mask) == prefix) ++count[(bits >> next) & 0xffff];
      }
    });
    std::uint64_t digit = 0, acc = below;
    while (acc + count[digit] <= rank) acc += count[digit++];
    prefix |= digit << next;
    below = acc;
    shift = next;
    if (count[digit] <= (1u << 20) || shift == 0) break;
  }
  // The candidates with this prefix, selected in memory.
  const std::uint64_t mask = shift == 0 ? ~std::uint64_t(0) : ~std::uint64_t(0) << shift;
  std::vector<double> cand;
  streamDoubles(path, [&](const double* v, std::size_t m) {
    for (std::size_t i = 0; i < m; ++i) {
      if (!std::isfinite(v[i])) continue;
      std::uint64_t bits;
      std::memcpy(&bits, &v[i], sizeof bits);
      if ((bits & mask) == prefix) cand.push_back(v[i]);
    }
  });
  const std::size_t k = static_cast<std::size_t>(rank - below);
  if (k >= cand.size()) throw pss::IOError("'" + path + "' changed while it was read");
  std::nth_element(cand.begin(), cand.begin() + static_cast<std::ptrdiff_t>(k), cand.end());
  return cand[k];
}

/** Rank 0, after phase 1: the radius of every point in input order into <dir>/radii.bin (NaN
 *  where not finite), as pss::setupSupports derives them (eq. 8.5: h_i = radius_scale x d_i,
 *  zero distances the median, pss::perPointRadii), and their median (the surface's typical
 *  radius), smallest and largest. Out of core: passes over the tile files and radii.bin, and
 *  the medians by selectFinite (a few MB, whatever the input's size). */
void mergeRadii(const Settings& s, const std::string& dir, int tiles, int pieces, const pss::tiles::CloudSummary& summary,
                double& typical, double& rmin, double& rmax) {
  const std::string radii_path = dir + "/radii.bin";
  // Radii chosen from the data (the tiles wrote h_i): only the positive ones count for the
  // median that the zero ones get (pss::selectScales); else h_i = radius_scale x d_i.
  const bool selected = !s.support.k_given;
  const double scale = s.support.support.radius_scale;
  const double inf = std::numeric_limits<double>::infinity(), nan = std::numeric_limits<double>::quiet_NaN();
  std::vector<std::uint32_t> own(1 << 16);
  std::uint64_t finite = 0, owned = 0;
  {
    // h_i = radius_scale x d_i in input order (NaN: no owner; an owned non-finite one: inf).
    PartReaders knn(tiles, [&](int t) { return knnPath(dir, t); });
    OwnerReader owners(dir, pieces);
    std::unique_ptr<std::FILE, int (*)(std::FILE*)> out(std::fopen(radii_path.c_str(), "wb"), &std::fclose);
    if (!out) throw pss::IOError("cannot write '" + radii_path + "'");
    std::vector<double> buf;
    for (std::uint64_t done = 0; done < summary.points;) {
      const std::size_t m = static_cast<std::size_t>(std::min<std::uint64_t>(own.size(), summary.points - done));
      owners.read(own.data(), m);
      buf.resize(m);
      for (std::size_t i = 0; i < m; ++i) {
        if (own[i] == pss::tiles::kNoTile) {
          buf[i] = nan;
          continue;
        }
        double d;
        knn.read(static_cast<int>(own[i]), &d, sizeof d);
        const double r = selected ? (d > 0.0 ? d : inf) : scale * d;
        buf[i] = std::isfinite(r) ? r : inf;
        ++owned;
        if (std::isfinite(r)) ++finite;
      }
      if (std::fwrite(buf.data(), sizeof(double), m, out.get()) != m)
        throw pss::IOError("writing '" + radii_path + "' failed (disk full?)");
      done += m;
    }
    if (std::fflush(out.get()) != 0) throw pss::IOError("writing '" + radii_path + "' failed (disk full?)");
  }
  for (int t = 0; t < tiles; ++t) std::remove(knnPath(dir, t).c_str());
  // Duplicated points give d_k = 0: they get the median radius of the finite ones.
  const double med = finite > 0 ? selectFinite(radii_path, finite / 2) : 0.0;
  if (!(med > 0.0) && selected)
    throw pss::InvalidInputError("pss_tiles: more than half of the points coincide with their " +
                                 std::to_string(pss::scaleNeighborCounts(scaleOptions(s), summary.finite).K) +
                                 " nearest neighbours");
  if (!(med > 0.0))
    throw pss::InvalidInputError("pss_tiles: more than half of the points coincide with their k = " +
                                 std::to_string(s.support.k) + " nearest neighbours");
  rmin = inf, rmax = -inf;
  {
    std::unique_ptr<std::FILE, int (*)(std::FILE*)> f(std::fopen(radii_path.c_str(), "r+b"), &std::fclose);
    if (!f) throw pss::IOError("cannot write '" + radii_path + "'");
    std::vector<double> buf(1 << 16);
    for (long at = 0;;) {
      if (std::fseek(f.get(), at, SEEK_SET) != 0) throw pss::IOError("'" + radii_path + "' is truncated");
      const std::size_t m = std::fread(buf.data(), sizeof(double), buf.size(), f.get());
      if (m == 0) break;
      bool changed = false;
      for (std::size_t i = 0; i < m; ++i) {
        double& r = buf[i];
        if (std::isnan(r)) continue;  // no owner
        if (!(r > 0.0) || !std::isfinite(r)) r = med, changed = true;
        rmin = std::min(rmin, r);
        rmax = std::max(rmax, r);
      }
      if (changed) {
        if (std::fseek(f.get(), at, SEEK_SET) != 0 || std::fwrite(buf.data(), sizeof(double), m, f.get()) != m)
          throw pss::IOError("writing '" + radii_path + "' failed (disk full?)");
      }
      at += static_cast<long>(m * sizeof(double));
    }
    if (std::fflush(f.get()) != 0) throw pss::IOError("writing '" + radii_path + "' failed (disk full?)");
  }
  // The surface's typical radius: the median of all the radii (PointSetSurface).
  typical = selectFinite(radii_path, owned / 2);
}

/** The output's layout (no data) and the record of a point that is not finite; the same on
 *  every rank. */
struct OutputRecord {
  pcl::PCLPointCloud2 layout;
  std::vector<std::uint8_t> nan_record;
  std::size_t step = 0;
};

OutputRecord ellipsoidOutputRecord();

OutputRecord outputRecord(const Settings& s) {
  if (s.operation == "ellipsoids") return ellipsoidOutputRecord();
  OutputRecord o;
  pcl::PointCloud<pcl::PointNormal> nan_point(1, 1);
  pcl::PointCloud<pcl::PrincipalCurvatures> nan_curv(1, 1);
  pss::detail::storeProjection(pss::ProjectionResult(), s.projection.compute_curvature, nan_point[0], nan_curv[0]);
  o.layout = pss::tools::outputBlob(nan_point, nan_curv, s.projection.compute_curvature);
  o.nan_record = o.layout.data;
  o.step = o.layout.point_step;
  o.layout.data.clear();
  return o;
}

/** The output records of piece \a piece's input range in input order, through \a emit
 *  (emit(records, count), in blocks; NaN
 *  records for points that are not finite, failed ones left out with -drop_failed): its owner
 *  file and, per tile, the part from the records of the earlier pieces on
 *  (\a piece_interior, pieces x tiles). Returns the records emitted. */
template <typename Emit>
std::uint64_t emitPiece(const Settings& s, const Plan& plan, const std::vector<std::uint64_t>& piece_interior, int piece,
                        const OutputRecord& o, Emit&& emit) {
  const int tiles = plan.nx * plan.ny;
  std::vector<std::uint64_t> start(static_cast<std::size_t>(tiles), 0);
  for (int p = 0; p < piece; ++p)
    for (int t = 0; t < tiles; ++t) start[t] += piece_interior[static_cast<std::size_t>(p) * tiles + t] * (1 + o.step);
  std::uint64_t begin = 0, end = 0;
  pieceRange(plan.points, plan.pieces, piece, begin, end);
  const std::string dir = plan.dir;
  PartReaders parts(tiles, [&](int t) { return partPath(dir, t); }, std::move(start));
  const std::string owner_path = ownerPath(dir, piece);
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> owners(std::fopen(owner_path.c_str(), "rb"), &std::fclose);
  if (!owners) throw pss::IOError("cannot read '" + owner_path + "'");
  std::vector<std::uint32_t> own(1 << 16);
  std::vector<std::uint8_t> rec(1 + o.step);
  std::uint64_t emitted = 0;
  // Records are handed on in blocks of up to 2^16.
  std::vector<std::uint8_t> block;
  block.reserve((std::size_t(1) << 16) * o.step);
  auto put = [&](const std::uint8_t* r) {
    block.insert(block.end(), r, r + o.step);
    ++emitted;
    if (block.size() == block.capacity()) {
      emit(block.data(), block.size() / o.step);
      block.clear();
    }
  };
  for (std::uint64_t done = begin; done < end;) {
    const std::size_t m = static_cast<std::size_t>(std::min<std::uint64_t>(own.size(), end - done));
    if (std::fread(own.data(), sizeof(std::uint32_t), m, owners.get()) != m)
      throw pss::IOError("'" + owner_path + "' is truncated");
    for (std::size_t i = 0; i < m; ++i) {
      if (own[i] == pss::tiles::kNoTile) {
        if (!s.drop_failed) put(o.nan_record.data());
        continue;
      }
      parts.read(static_cast<int>(own[i]), rec.data(), rec.size());
      if (s.drop_failed && rec[0] != static_cast<std::uint8_t>(pss::PointStatus::Ok)) continue;
      put(rec.data() + 1);
    }
    done += m;
  }
  if (!block.empty()) emit(block.data(), block.size() / o.step);
  return emitted;
}

/** Where the ranks write their pieces of the output (cmd 3): slice files (mode 0), or in place
 *  in the output's temporary file from its point data's offset on (mode 1: a binary PCD
 *  without -drop_failed, whose records have known places). */
struct OutputTarget {
  int mode = 0;
  int pad = 0;
  unsigned long long offset = 0;
  char path[4096] = {0};
};

/** A worker's piece of the output (cmd 3). Errors are reported. */
StepReport writeSlice(const Settings& s, const Plan& plan, const std::vector<std::uint64_t>& piece_interior, int piece,
                      const OutputTarget& target) {
  StepReport rep;
  try {
    const OutputRecord o = outputRecord(s);
    if (target.mode == 1) {
      std::uint64_t begin = 0, end = 0;
      pieceRange(plan.points, plan.pieces, piece, begin, end);
      const int fd = ::open(target.path, O_WRONLY);
      if (fd < 0) throw pss::IOError(std::string("cannot write '") + target.path + "'");
      off_t at = static_cast<off_t>(target.offset + begin * o.step);
      bool ok = true;
      rep.count = emitPiece(s, plan, piece_interior, piece, o, [&](const std::uint8_t* r, std::size_t n) {
        const std::size_t bytes = n * o.step;
        for (std::size_t done = 0; ok && done < bytes;) {
          const ssize_t w = ::pwrite(fd, r + done, bytes - done, at);
          if (w <= 0) ok = false;
          else done += static_cast<std::size_t>(w), at += w;
        }
      });
      if (::close(fd) != 0 || !ok) throw pss::IOError(std::string("writing '") + target.path + "' failed (disk full?)");
      return rep;
    }
    const std::string path = slicePath(plan.dir, piece);
    std::unique_ptr<std::FILE, int (*)(std::FILE*)> f(std::fopen(path.c_str(), "wb"), &std::fclose);
    if (!f) throw pss::IOError("cannot write '" + path + "'");
    std::setvbuf(f.get(), nullptr, _IOFBF, 1 << 20);
    bool ok = true;
    rep.count = emitPiece(s, plan, piece_interior, piece, o, [&](const std::uint8_t* r, std::size_t n) {
      ok = ok && std::fwrite(r, o.step, n, f.get()) == n;
    });
    if (!ok || std::fflush(f.get()) != 0) throw pss::IOError("writing '" + path + "' failed (disk full?)");
  } catch (const std::exception& e) {
    rep.code = 2;
    std::snprintf(rep.message, sizeof(rep.message), "%s", e.what());
  }
  return rep;
}

/** Rank 0: tells the other ranks to write their pieces of the output to \a target. */
void startPieces(const Plan& plan, const std::vector<std::uint64_t>& piece_interior, OutputTarget target) {
  RoundHeader round;
  round.cmd = 3;
  round.tasks = static_cast<int>(piece_interior.size());
  bcastQuietly(&round, sizeof(round));
  bcastQuietly(&target, sizeof(target));
  std::vector<std::uint64_t> copy(piece_interior);
  bcastQuietly(copy.data(), static_cast<int>(copy.size() * sizeof(std::uint64_t)));
}

/** Rank 0, after phase 2: the parts merged in input order into the output, atomically: a
 *  binary PCD streamed, ascii or PLY assembled in memory and written by pss_project's writer.
 *  With several pieces, the other ranks write the records of their pieces meanwhile: in place
 *  into the binary PCD's temporary file (without -drop_failed), else into slice files that
 *  rank 0 appends after its own. */
void writeOutput(const Settings& s, const Plan& plan, const pss::io::CloudFields& fields,
                 const std::vector<std::uint64_t>& piece_interior, std::uint64_t ok) {
  const OutputRecord o = outputRecord(s);
  const std::size_t step = o.step;
  pcl::PCLPointCloud2 layout = o.layout;
  const std::uint64_t kept = s.drop_failed ? ok : plan.points;
  const bool organized = !s.drop_failed && fields.height > 1;
  layout.width = organized ? fields.width : static_cast<std::uint32_t>(kept);
  layout.height = organized ? fields.height : 1;
  layout.row_step = layout.width * layout.point_step;
  pss::io::SaveOptions so;
  so.binary = !s.ascii;
  const bool streamed = so.binary && pss::io::formatFromPath(s.output) == pss::io::CloudFormat::Pcd;
  const bool in_place = plan.pieces > 1 && streamed && !s.drop_failed;
  bool started = false;
  if (plan.pieces > 1 && !in_place) {
    startPieces(plan, piece_interior, OutputTarget());
    started = true;
  }
  // Rank 0's piece first, then (once every rank has reported; rank 0 reaches the gather also
  // when its own piece failed) the others' slices.
  bool gathered = plan.pieces == 1;
  auto gather = [&](std::vector<StepReport>& reports) {
    gathered = true;
    StepReport none;
    reports.resize(static_cast<std::size_t>(plan.pieces));
    gatherQuietly(&none, sizeof(none), reports.data());
  };
  auto body = [&](auto&& emit) {
    std::exception_ptr failure;
    try {
      emitPiece(s, plan, piece_interior, 0, o, emit);
    } catch (...) {
      failure = std::current_exception();
    }
    if (!gathered) {
      std::vector<StepReport> reports;
      gather(reports);
      if (failure) std::rethrow_exception(failure);
      for (int p = 1; p < plan.pieces; ++p)
        if (reports[p].code != 0) throw pss::IOError(reports[p].message);
      if (in_place) return;
      std::vector<std::uint8_t> buf((1 << 16) * step);
      for (int p = 1; p < plan.pieces; ++p) {
        const std::string path = slicePath(plan.dir, p);
        std::unique_ptr<std::FILE, int (*)(std::FILE*)> f(std::fopen(path.c_str(), "rb"), &std::fclose);
        if (!f) throw pss::IOError("cannot read '" + path + "'");
        std::uint64_t got = 0;
        for (std::size_t m; (m = std::fread(buf.data(), step, 1 << 16, f.get())) > 0; got += m) emit(buf.data(), m);
        if (got != reports[p].count) throw pss::IOError("'" + path + "' is truncated");
        f.reset();
        std::remove(path.c_str());
      }
    }
    if (failure) std::rethrow_exception(failure);
  };
  pcl::console::TicToc tt;
  tt.tic();
  try {
    if (streamed) {
      pss::io::saveBinaryPcdStreamed(s.output, layout, so, [&](std::ostream& out, const std::string& temporary) {
        const std::streamoff data = out.tellp();
        if (in_place) {
          OutputTarget target;
          target.mode = 1;
          target.offset = static_cast<unsigned long long>(data);
          if (temporary.size() >= sizeof(target.path)) throw pss::IOError("the output path is too long");
          std::snprintf(target.path, sizeof(target.path), "%s", temporary.c_str());
          out.flush();
          startPieces(plan, piece_interior, target);
          started = true;
        }
        body([&](const std::uint8_t* r, std::size_t n) {
          out.write(reinterpret_cast<const char*>(r), static_cast<std::streamsize>(n * step));
        });
        // The other ranks wrote the rest in place: the stream continues after the point data.
        if (in_place) out.seekp(data + static_cast<std::streamoff>(plan.points * step));
      });
    } else {
      // ascii or PLY: assembled in memory, written by the same writer as pss_project.
      pcl::PCLPointCloud2 blob = layout;
      blob.data.reserve(kept * step);
      body([&](const std::uint8_t* r, std::size_t n) { blob.data.insert(blob.data.end(), r, r + n * step); });
      pss::tools::QuietPcl quiet(s.verbose);
      pss::io::saveCloud(s.output, blob, so);
    }
  } catch (...) {
    if (started && !gathered) {  // the writer failed before the gather: the workers still report
      std::vector<StepReport> reports;
      gather(reports);
    }
    throw;
  }
  const double output_ms = tt.toc();
  g_times.output += output_ms / 1000.0;
  pss::tools::printSaved(s.output, output_ms, std::to_string(kept) + " points: " + pcl::getFieldsList(layout));
}

/** Where the other ranks wait: 0 for the plan, 1 for a round header. */
int g_stage = 0;

/** The temporary directory, for the signal handler: mpirun ends the other ranks with SIGTERM
 *  when one dies. */
char g_tmpdir[4096] = {0};

extern "C" void removeTilesAndExit(int sig) {
  // Only async-signal-safe calls: rm -rf in a child process.
  if (g_tmpdir[0]) {
    const pid_t pid = fork();
    if (pid == 0) {
      execl("/bin/rm", "rm", "-rf", g_tmpdir, static_cast<char*>(nullptr));
      _exit(127);
    }
    if (pid > 0) waitpid(pid, nullptr, 0);
  }
  _exit(128 + sig);
}

/** Rank 0, at the end of a run that succeeded: the time by stage (with the radii stage's when
 *  \a radii names it), the signal handlers and the temporary directory released, and the
 *  workers told that the run is done. Returns the exit code 0. */
int finishRoot(int ranks, double total_s, const char* radii) {
  print_info("Time by stage: summary ");
  print_value("%.2f", g_times.summary);
  print_info(" s, tiling ");
  print_value("%.2f", g_times.tiling);
  print_info(" s, tiles ");
  print_value("%.2f", g_times.tasks);
  print_info(" s on %d rank%s", ranks, ranks == 1 ? "" : "s");
  if (radii) {
    print_info(", %s ", radii);
    print_value("%.2f", g_times.radii);
    print_info(" s");
  }
  print_info(", output ");
  print_value("%.2f", g_times.output);
  print_info(" s; total ");
  print_value("%.2f", total_s);
  print_info(" s\n");
  std::signal(SIGTERM, SIG_DFL);
  std::signal(SIGINT, SIG_DFL);
  g_tmpdir[0] = '\0';
  RoundHeader round;
  round.cmd = 0;
  bcastQuietly(&round, sizeof(round));
  return 0;
}

#include "tiles_ellipsoids.inc"
#include "tiles_reduce.inc"
#include "tiles_scales.inc"

/** Rank 0, pss_tiles mesh after the radii: the cell size (from the options, or the median
 *  spacing over all tiles: phase 3), the meshing of every tile's cells (phase 4) and the
 *  welded mesh written (tiles_mesh.h). */
void runMeshPhases(const Settings& s, const Plan& plan, pss::io::CloudChunkReader& reader, pss::tiles::BucketOptions bucket,
                   int ranks, std::vector<TaskResult>& per_tile, std::vector<std::uint64_t>& piece_interior,
                   const pss::tiles::CloudSummary& summary, double spacing_guess, double typical, double rmin, double rmax) {
  const pss::PSSReconstructionOptions& m = s.mesh.mesh;
  const int tiles = plan.nx * plan.ny;
  double cell = 0.0;
  int spacing_band = 0;
  const char* how = "";
  if (m.mesh.cell_size > 0.0) {
    cell = m.mesh.cell_size;
    how = "-cell";
  } else if (m.grid_resolution > 0) {
    cell = (summary.hi - summary.lo).maxCoeff() / m.grid_resolution;
    how = "-grid_res";
  } else {
    // PSSReconstruction: cell_scale x the median spacing d_8 sqrt(pi / 8) (pss::medianSampleSpacing).
    double spacing = 0.0;
    if (summary.finite > 8) {
      RoundHeader round;
      round.phase = 3;
      std::vector<pss::tiles::TileRequest> first;
      const double guess = 2.0 * spacing_guess * std::sqrt(8.0 / M_PI);
      for (int t = 0; t < tiles; ++t) first.push_back({t, guess});
      pss::tiles::BucketOptions b = bucket;
      b.support_halo = false;
      b.radii_path.clear();
      runPhase(s, plan, round, reader, first, b, ranks, per_tile, piece_interior);
      // The distances of all points in one file (their order does not matter for a median).
      const std::string all = std::string(plan.dir) + "/spacing.bin";
      {
        std::unique_ptr<std::FILE, int (*)(std::FILE*)> out(std::fopen(all.c_str(), "wb"), &std::fclose);
        if (!out) throw pss::IOError("cannot write '" + all + "'");
        for (int t = 0; t < tiles; ++t) {
          const std::string path = spacingPath(plan.dir, t);
          if (!std::filesystem::exists(path)) continue;
          streamDoubles(path, [&](const double* v, std::size_t n) {
            if (std::fwrite(v, sizeof(double), n, out.get()) != n) throw pss::IOError("writing '" + all + "' failed (disk full?)");
          });
          std::remove(path.c_str());
        }
        if (std::fflush(out.get()) != 0) throw pss::IOError("writing '" + all + "' failed (disk full?)");
      }
      spacing = selectFinite(all, summary.finite / 2) * std::sqrt(3.14159265358979323846 / 8);
      std::remove(all.c_str());
    }
    cell = m.cell_scale * spacing;
    how = "median spacing";
    if (!(cell > 0.0)) {
      cell = 0.5 * m.cell_scale * typical;  // coincident samples
      how = "half the typical radius";
    } else {
      spacing_band = static_cast<int>(std::ceil(2.0 / m.cell_scale - 1e-9));
    }
  }
  const int band = std::min(8, std::max(m.mesh.band, spacing_band));
  print_info("Cells: edge ");
  print_value("%g", cell);
  print_info(" (%s), band ", how);
  print_value("%d\n", band);
  RoundHeader round;
  round.phase = 4;
  round.typical = typical, round.min_radius = rmin, round.max_radius = rmax;
  round.cell = cell;
  round.band = band;
  bucket.support_halo = true;
  bucket.radius = s.support.radius;
  bucket.margin = 0.1 * typical;  // PointSetSurface's neighbourhood margin
  {
    // First guess: the band of the cells and one typical radius of drift.
    const double iso_cells = std::ceil(std::abs(m.mesh.iso_level) / cell);
    const double halo = (band + iso_cells + 1.5) * cell + typical;
    std::vector<pss::tiles::TileRequest> first;
    for (int t = 0; t < tiles; ++t) first.push_back({t, halo});
    for (TaskResult& r : per_tile) r = TaskResult();
    runPhase(s, plan, round, reader, first, bucket, ranks, per_tile, piece_interior);
  }
  long long cells = 0, skipped = 0, failures = 0, parts = 0;
  std::vector<std::string> paths;
  for (int t = 0; t < tiles; ++t) {
    const TaskResult& r = per_tile[t];
    cells += r.counts[0], skipped += r.counts[1], failures += r.counts[2];
    if (r.counts[5]) {
      paths.push_back(meshPartPath(plan.dir, t));
      ++parts;
    }
  }
  pcl::console::TicToc tt;
  tt.tic();
  pss::tools::TilesMeshSummary sum;
  try {
    sum = pss::tools::writeTilesMesh(paths, s.output, s.ascii, s.verbose);
  } catch (const pss::InvalidInputError& e) {
    throw pss::InvalidInputError("'" + s.input + "': " + e.what());
  }
  for (const std::string& p : paths) std::remove(p.c_str());
  const double output_ms = tt.toc();
  g_times.output += output_ms / 1000.0;
  print_info("Meshed ");
  print_value("%lld", cells);
  print_info(" cells (");
  print_value("%lld", skipped);
  print_info(" skipped) in ");
  print_value("%lld", parts);
  print_info(" tiles: ");
  print_value("%zu", sum.vertices);
  print_info(" vertices, ");
  print_value("%zu", sum.triangles);
  print_info(" triangles, ");
  if (sum.boundary_edges == 0) {
    print_value("closed");
  } else {
    print_value("%zu", sum.boundary_edges);
    print_info(" boundary edges");
  }
  if (sum.over_edges > 0) {
    print_info(", ");
    print_value("%zu", sum.over_edges);
    print_info(" edges in more than two triangles");
  }
  print_info("\n");
  if (failures > 0) {
    print_value("%lld", failures);
    print_info(" vertex projections failed (counted per tile: seam vertices in each) and stay at their interpolated position\n");
  }
  pss::tools::printSaved(s.output, output_ms, "welded on rank 0");
}

/** Rank 0's part of the run; returns the exit code. Workers are told to stop on failure. */
int runRoot(const Settings& s, int ranks) {
  if (s.operation == "ellipsoids") return runEllipsoidsRoot(s, ranks);
  if (s.operation == "reduce" || s.operation == "resample") return runReduceRoot(s, ranks);
  pss::tools::checkOutputPath(s.output);
  raiseFileLimit();
  pcl::console::TicToc total;
  total.tic();
  std::unique_ptr<pss::io::CloudChunkReader> reader;
  {
    pss::tools::QuietPcl quiet(s.verbose);
    reader = std::make_unique<pss::io::CloudChunkReader>(s.input);
  }
  const pss::io::CloudFields fields = pss::io::describeFields(reader->layout());
  print_info("Reading input ");
  print_value("%s ", s.input.c_str());
  print_info("[");
  print_value("%llu", static_cast<unsigned long long>(reader->size()));
  print_info(" points, %s]\n", reader->chunked() ? "in chunks" : "read whole (binary_compressed PCD / PLY)");
  print_info("Available dimensions: ");
  print_value("%s\n", fields.list().c_str());
  if (reader->size() == 0) throw pss::InvalidInputError("input cloud '" + s.input + "' is empty");
  if (!fields.has_xyz) throw pss::InvalidInputError("'" + s.input + "' has no x y z fields (it has: " + fields.list() + ")");
  if (fields.has_radius || fields.has_ellipsoid)
    throw pss::InvalidInputError("'" + s.input + "' has its own radius or ellipsoid supports, which pss_tiles does not tile yet");
  pcl::console::TicToc summary_time;
  summary_time.tic();
  const pss::tiles::CloudSummary summary = pss::tiles::summarizeCloud(*reader, s.chunk);
  g_times.summary = summary_time.toc() / 1000.0;
  if (summary.finite == 0)
    throw pss::InvalidInputError("'" + s.input + "' has no finite point (all " + std::to_string(summary.points) +
                                 " points are NaN or Inf)");
  pss::tools::checkSpreadFromSums(summary.finite, summary.sum, summary.sum_outer, s.input);
  s.support.checkNormals(fields, s.input);
  if (s.support.k_given && !(summary.finite > static_cast<std::uint64_t>(s.support.k)))
    throw pss::InvalidInputError("'" + s.input + "' has only " + std::to_string(summary.finite) + " finite points; -k " +
                                 std::to_string(s.support.k) + " needs at least " + std::to_string(s.support.k + 1));
  if (s.operation == "mesh") pss::tools::checkTilesMeshInput(summary.all_normals, summary.finite, s.input);
  const bool selected = !(s.support.radius > 0.0) && !s.support.k_given;  // radii chosen from the data
  if (selected) pss::scaleNeighborCounts(scaleOptions(s), summary.finite, "pss_tiles");  // selectScales' checks
  if (s.bias_correction && !summary.all_normals)
    throw pss::InvalidInputError("bias correction without sample normals uses a field of the whole cloud that tiles "
                                 "cannot reproduce yet: pass -no_bias_correction (or give the input normals)");

  Plan plan;
  plan.normals = summary.all_normals ? 1 : 0;
  for (int d = 0; d < 3; ++d) plan.lo[d] = summary.lo(d), plan.hi[d] = summary.hi(d), plan.first[d] = summary.first(d);
  plan.finite = summary.finite;
  const Eigen::Vector3d ext = summary.hi - summary.lo;
  // Typical spacing on a 2.5-d cloud: sqrt(area / points).
  const double area = std::max(ext.x() * ext.y(), 1e-300);
  const double spacing = std::sqrt(area / double(summary.finite));
  double size = s.tile;
  // Default: about a million points a tile, but at least 8 tiles a rank (the queue balances
  // the load), never below 20 000 points (the halo would dominate).
  const double tile_target = std::max(2e4, std::min(double(s.tile_points), double(summary.finite) / (8.0 * ranks)));
  if (!(size > 0.0)) size = std::max(std::sqrt(area * tile_target / double(summary.finite)), 1e-9 + 1e-6 * ext.maxCoeff());
  const pss::tiles::TileGrid grid = pss::tiles::TileGrid::cover(summary.lo, summary.hi, size);
  plan.x0 = grid.x0, plan.y0 = grid.y0, plan.size = grid.size, plan.nx = grid.nx, plan.ny = grid.ny;
  plan.points = summary.points;
  // Under mpirun, every rank cuts and writes its own range of a binary PCD (seekable, read in
  // chunks); other inputs are read by rank 0 alone.
  plan.pieces = ranks > 1 && reader->chunked() && reader->seekable() && double(grid.count()) * ranks < double(1 << 24)
                    ? ranks
                    : 1;
  const std::string parent = !s.tmpdir.empty() ? s.tmpdir
                             : std::filesystem::path(s.output).has_parent_path()
                                 ? std::filesystem::path(s.output).parent_path().string()
                                 : std::string(".");
  pss::tiles::TemporaryDirectory dir(parent);
  if (s.keep) dir.keep();
  std::snprintf(plan.dir, sizeof(plan.dir), "%s", dir.path().c_str());
  if (!s.keep) {
    std::snprintf(g_tmpdir, sizeof(g_tmpdir), "%s", dir.path().c_str());
    std::signal(SIGTERM, removeTilesAndExit);
    std::signal(SIGINT, removeTilesAndExit);
  }
  plan.ok = 1;
  bcastQuietly(&plan, sizeof(plan));
  g_stage = 1;
  print_info("Tiles: ");
  print_value("%d x %d", grid.nx, grid.ny);
  print_info(" of edge ");
  print_value("%g", grid.size);
  print_info(", %d rank%s", ranks, ranks == 1 ? "" : "s");
  if (plan.pieces > 1) print_info(" (each cuts and writes its range of the input)");
  print_info(", temporary directory ");
  print_value("%s\n", dir.path().c_str());

  pss::tiles::BucketOptions bucket;
  bucket.chunk = s.chunk;
  bucket.normals = summary.normal_fields;
  std::vector<TaskResult> per_tile(static_cast<std::size_t>(grid.count()));
  std::vector<std::uint64_t> piece_interior;  // points owned, pieces x tiles
  RoundHeader round;
  double rmax = s.support.radius, rmin = s.support.radius, typical = s.support.radius;
  if (s.support.k_given || selected) {
    // Phase 1: the k-th neighbour distances; halo first guess 2 x the k-th distance of a uniform
    // disc. Phase 9 (radii chosen from the data): (max_scale + 2) x the K-th distance (tile_scales.h).
    std::vector<pss::tiles::TileRequest> first;
    const pss::ScaleSelectionOptions so = scaleOptions(s);
    const double guess = selected ? (so.max_scale / so.lipschitz + 2.0) * spacing * std::sqrt(double(so.neighbors) / M_PI)
                                  : 2.0 * spacing * std::sqrt(double(s.support.k) / M_PI);
    for (int t = 0; t < grid.count(); ++t) first.push_back({t, guess});
    round.phase = selected ? 9 : 1;
    runPhase(s, plan, round, *reader, first, bucket, ranks, per_tile, piece_interior);
    pcl::console::TicToc radii_time;
    radii_time.tic();
    mergeRadii(s, dir.path(), grid.count(), plan.pieces, summary, typical, rmin, rmax);
    g_times.radii = radii_time.toc() / 1000.0;
    bucket.radii_path = dir.path() + "/radii.bin";
    print_info("Per-point radii ");
    if (selected) {
      print_value("chosen from the data");
      print_info(" (noise against curvature)");
    } else {
      print_value("%g", s.support.support.radius_scale);
      print_info(" x distance to neighbour ");
      print_value("%d", s.support.k);
    }
    print_info(": median ");
    print_value("%g", typical);
    print_info(", range [");
    print_value("%g", rmin);
    print_info(", ");
    print_value("%g", rmax);
    print_info("]\n");
  }
  if (s.operation == "mesh") {
    runMeshPhases(s, plan, *reader, bucket, ranks, per_tile, piece_interior, summary, spacing, typical, rmin, rmax);
    return finishRoot(ranks, total.toc() / 1000.0, nullptr);
  }
  // Phase 2: the projection, support halos; first guess of the drift: one typical radius.
  round = RoundHeader();
  round.phase = 2;
  round.typical = typical, round.min_radius = rmin, round.max_radius = rmax;
  bucket.support_halo = true;
  bucket.radius = s.support.radius;
  bucket.margin = 0.1 * typical;  // PointSetSurface's neighbourhood margin
  {
    std::vector<pss::tiles::TileRequest> first;
    const double halo = typical;
    for (int t = 0; t < grid.count(); ++t) first.push_back({t, halo});
    runPhase(s, plan, round, *reader, first, bucket, ranks, per_tile, piece_interior);
  }
  // Merge in input order.
  long long by_status[kStatusCount] = {0}, iterations = 0, fallback = 0;
  for (const TaskResult& r : per_tile) {
    for (int k = 0; k < kStatusCount; ++k) by_status[k] += r.counts[k];
    iterations += r.iterations;
    fallback += r.fallback;
  }
  const long long nonfinite = static_cast<long long>(summary.points - summary.finite);
  by_status[static_cast<int>(pss::PointStatus::InvalidInput)] += nonfinite;
  const long long queries = static_cast<long long>(summary.points);
  const long long ok = by_status[0];
  print_info("Projected ");
  print_value("%lld", queries);
  print_info(" points in %g ms (", total.toc());
  print_value("%.3g", queries > 0 ? double(iterations) / double(queries) : 0.0);
  print_info(" iterations per point): ");
  print_value("%lld", ok);
  print_info(" ok, ");
  print_value("%lld", queries - ok);
  print_info(" failed (NaN)\n");
  if (fallback > 0) {
    print_value("%lld", fallback);
    print_info(" of the ok points were finished by the simple operator (the chosen one did not converge there)\n");
  }
  if (ok == 0) {
    std::string breakdown;
    for (int k = 1; k < kStatusCount; ++k)
      if (by_status[k] > 0)
        breakdown += (breakdown.empty() ? "" : ", ") + std::to_string(by_status[k]) + " " +
                     toString(static_cast<pss::PointStatus>(k));
    const bool domain = by_status[static_cast<int>(pss::PointStatus::OutOfDomain)] == queries;
    throw pss::InvalidInputError("'" + s.input + "': all " + std::to_string(queries) + " points failed to project (" +
                                 breakdown + ")" + (domain ? "; the support is too small (raise -radius or -k)" : ""));
  }
  writeOutput(s, plan, fields, piece_interior, static_cast<std::uint64_t>(ok));
  return finishRoot(ranks, total.toc() / 1000.0, s.support.k_given || selected ? "radii" : nullptr);
}

/** Ranks > 0: follow rank 0's rounds until it says done or failed. */
int runWorker(const Settings& s, const Plan& plan) {
  std::unique_ptr<pss::io::CloudChunkReader> reader;
  if (plan.pieces > 1) {
    // Opened now, while rank 0 prepares the first cut (an error is reported at that cut).
    try {
      pss::tools::QuietPcl quiet(s.verbose);
      reader = std::make_unique<pss::io::CloudChunkReader>(s.input);
    } catch (const std::exception&) {
    }
  }
  while (true) {
    RoundHeader round;
    bcastQuietly(&round, sizeof(round));
    if (round.cmd == 0) return 0;
    if (round.cmd < 0) return 1;
    if (round.cmd == 2) {
      // This rank's piece of a cut.
      BucketHeader h;
      bcastQuietly(&h, sizeof(h));
      std::vector<pss::tiles::TileRequest> requests(static_cast<std::size_t>(h.requests));
      bcastQuietly(requests.data(), static_cast<int>(requests.size() * sizeof(pss::tiles::TileRequest)));
      StepReport rep;
      std::vector<unsigned long long> counts(2 * requests.size(), 0);
      try {
        if (!reader) {
          pss::tools::QuietPcl quiet(s.verbose);
          reader = std::make_unique<pss::io::CloudChunkReader>(s.input);
        }
        rep = bucketPiece(plan, *reader, requests, optionsOf(h, plan), g_rank, counts);
      } catch (const std::exception& e) {
        rep.code = 2;
        std::snprintf(rep.message, sizeof(rep.message), "%s", e.what());
      }
      counts.resize(2 * requests.size(), 0);
      gatherQuietly(&rep, sizeof(rep), nullptr);
      gatherQuietly(counts.data(), static_cast<int>(counts.size() * sizeof(unsigned long long)), nullptr);
      continue;
    }
    if (round.cmd == 3) {
      // This rank's piece of the output.
      OutputTarget target;
      bcastQuietly(&target, sizeof(target));
      std::vector<std::uint64_t> piece_interior(static_cast<std::size_t>(round.tasks));
      bcastQuietly(piece_interior.data(), static_cast<int>(piece_interior.size() * sizeof(std::uint64_t)));
      const StepReport rep = writeSlice(s, plan, piece_interior, g_rank, target);
      gatherQuietly(&rep, sizeof(rep), nullptr);
      continue;
    }
    std::vector<Task> tasks(static_cast<std::size_t>(round.tasks));
    bcastQuietly(tasks.data(), static_cast<int>(tasks.size() * sizeof(Task)));
    workRound(s, plan, round, tasks);
  }
}

}  // namespace

/** Whether a launcher started this process as an MPI rank (OpenMPI's mpirun, PMI / PMIx as
 *  srun and MPICH's hydra set these); otherwise it runs alone and does not initialise MPI. */
bool launchedByMpi() {
  for (const char* v : {"OMPI_COMM_WORLD_SIZE", "PMIX_RANK", "PMI_RANK", "PMI_SIZE"})
    if (std::getenv(v)) return true;
  return false;
}

int main(int argc, char** argv) {
  // Keep the heap between tiles: every tile allocates and frees its surface (a few hundred MB),
  // and glibc would return it to the system and fault it in again on the next tile (mmap above
  // 32 MB, trimming on free): that cost a quarter of a worker's time per tile. The peak stays
  // what one tile needs.
  mallopt(M_MMAP_THRESHOLD, 1 << 30);
  mallopt(M_TRIM_THRESHOLD, 1 << 30);
  int provided = MPI_THREAD_SERIALIZED;
  g_mpi = launchedByMpi();
  if (g_mpi) MPI_Init_thread(&argc, &argv, MPI_THREAD_SERIALIZED, &provided);
  int rank = 0, ranks = 1;
  if (g_mpi) {
    MPI_Comm_rank(MPI_COMM_WORLD, &rank);
    MPI_Comm_size(MPI_COMM_WORLD, &ranks);
  }
  g_rank = rank;
  if (rank != 0) pcl::console::setVerbosityLevel(pcl::console::L_ERROR);
  int code = 0;
  if (provided < MPI_THREAD_SERIALIZED && ranks > 1) {
    if (rank == 0) print_error("[%s] error: the MPI library does not provide MPI_THREAD_SERIALIZED\n", kTool);
    code = 1;
  } else if (rank == 0) {
    code = pss::tools::toolMain(kTool, argc, argv, parseCommandLine,
                                [&](const Settings& s) { return runRoot(s, ranks); }, printHelp);
    if (code != 0 || g_stage == 0) {
      // Tell the other ranks, where they wait: for the plan, or for the next round.
      if (g_stage == 0) {
        Plan failed;
        failed.code = code;
        bcastQuietly(&failed, sizeof(failed));
      } else {
        RoundHeader stop;
        stop.cmd = -1;
        bcastQuietly(&stop, sizeof(stop));
      }
    }
  } else {
    Settings s;
    bool parsed = false;
    try {
      bool help = false;
      s = parseCommandLine(argc, argv, help);
      parsed = !help;
    } catch (const std::exception&) {
      // rank 0 prints the usage error
    }
    Plan plan;
    bcastQuietly(&plan, sizeof(plan));
    if (!plan.ok) {
      code = plan.code;
    } else if (!parsed) {
      code = 1;
    } else {
      // When rank 0 itself dies, mpirun ends the others with SIGTERM: they remove the tiles.
      if (!s.keep) {
        std::snprintf(g_tmpdir, sizeof(g_tmpdir), "%s", plan.dir);
        std::signal(SIGTERM, removeTilesAndExit);
        std::signal(SIGINT, removeTilesAndExit);
      }
      code = runWorker(s, plan);
      std::signal(SIGTERM, SIG_DFL);
      std::signal(SIGINT, SIG_DFL);
      g_tmpdir[0] = '\0';
    }
  }
  if (g_mpi) MPI_Finalize();
  return code;
}
