// The tools' handling of cell-complex files (pss_complex, and pss_render / pss_mesh when given
// one): loading, meshing, ray-cast pictures.
#include "complex_tools.h"

#include <pss/cellcomplex/complex_mesh.h>
#include <pss/cellcomplex/complex_ray.h>
#include <pss/common/detail/util.h>
#include <pss/common/exceptions.h>
#include <pss/io/cell_complex_io.h>
#include <pss/io/image_io.h>
#include <pss/io/mesh_io.h>

#include "tool_support.h"

#include <pcl/conversions.h>
#include <pcl/console/print.h>
#include <pcl/console/time.h>
#include <pcl/point_types.h>

#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <string>
#include <vector>

using namespace pcl::console;

namespace pss {
namespace tools {
namespace {

// The shading of pss_render: two-sided Lambert under a headlight plus ambient.
constexpr double kAmbient = 0.15;
const unsigned char kBackground[3] = {32, 32, 40};
const double kBaseColour[3] = {0.85, 0.82, 0.75};

/** A distinct colour per cell id (hues spaced by the golden angle, muted). */
void cellColour(int id, double rgb[3]) {
  const double h = std::fmod(0.618033988749895 * double(id) + 0.1, 1.0) * 6.0;
  const int k = int(h);
  const double f = h - k, lo = 0.35, hi = 0.9;
  const double up = lo + (hi - lo) * f, down = hi - (hi - lo) * f;
  const double table[6][3] = {{hi, up, lo}, {down, hi, lo}, {lo, hi, up}, {lo, down, hi}, {up, lo, hi}, {hi, lo, down}};
  for (int c = 0; c < 3; ++c) rgb[c] = table[k % 6][c];
}

}  // namespace

bool isCellComplexFile(const std::string& path) {
  if (pss::detail::lowerExtension(path) != ".ply") return false;
  std::ifstream in(path, std::ios::binary);
  std::string line;
  for (int k = 0; k < 64 && std::getline(in, line); ++k) {
    if (line.rfind("comment psc_version", 0) == 0) return true;
    if (line.rfind("end_header", 0) == 0) break;
  }
  return false;
}

/** Prints "P on patches, C on curves, Q on points" for counts by cell dimension (0, 1, 2). */
void printByDimension(const std::size_t count[3]) {
  print_value("%zu", count[2]);
  print_info(" on patches, ");
  print_value("%zu", count[1]);
  print_info(" on curves, ");
  print_value("%zu", count[0]);
  print_info(" on points");
}

int countDim(const pss::CellComplex& cc, int dim) {
  int n = 0;
  for (const pss::Cell& c : cc.cells()) n += c.dim == dim;
  return n;
}

pss::CellComplex loadComplexFile(const std::string& input, int threads) {
  TicToc tt;
  tt.tic();
  pss::CellComplex cc;
  try {
    cc = pss::io::loadCellComplex(input);
  } catch (const pss::InvalidInputError& e) {  // the complex read does not validate
    throw pss::InvalidInputError("'" + input + "': " + pss::tools::messageOf(e));
  }
  print_info("Loaded complex ");
  print_value("%s ", input.c_str());
  print_info("[");
  print_value("%g", tt.toc());
  print_info(" ms : n0 = ");
  print_value("%d", countDim(cc, 0));
  print_info(", n1 = ");
  print_value("%d", countDim(cc, 1));
  print_info(", n2 = ");
  print_value("%d", countDim(cc, 2));
  print_info("]\n");
  pss::CellComplexOptions o = cc.options();
  o.threads = threads;
  cc.setOptions(o);
  cc.build();
  return cc;
}

int meshComplexFile(const char* tool, const std::string& input, const std::string& output, bool ascii, bool verbose) {
  checkOutputPath(output);
  const pss::CellComplex cc = loadComplexFile(input, 0);
  pss::ComplexMesh m;
  const double ms = pss::tools::runTimed(tool, [] { return std::string("meshing the complex "); }, input,
                                         [&] { m = pss::meshCellComplex(cc); });
  print_info("Meshed the complex in ");
  print_value("%g", ms);
  print_info(" ms: ");
  print_value("%ld", long(m.vertices.cols()));
  print_info(" vertices, ");
  print_value("%ld", long(m.triangles.cols()));
  print_info(" triangles\n");
  if (m.triangles.cols() == 0) throw pss::InvalidInputError("'" + input + "': no patch could be meshed");
  pcl::PointCloud<pcl::PointXYZ> cloud;
  for (Eigen::Index i = 0; i < m.vertices.cols(); ++i)
    cloud.push_back(pcl::PointXYZ(float(m.vertices(0, i)), float(m.vertices(1, i)), float(m.vertices(2, i))));
  pcl::PolygonMesh mesh;
  pcl::toPCLPointCloud2(cloud, mesh.cloud);
  for (Eigen::Index t = 0; t < m.triangles.cols(); ++t) {
    pcl::Vertices v;
    for (int k = 0; k < 3; ++k) v.vertices.push_back(std::uint32_t(m.triangles(k, t)));
    mesh.polygons.push_back(v);
  }
  pss::io::SaveMeshOptions so;
  so.binary = !ascii;
  TicToc tt;
  tt.tic();
  {
    QuietPcl quiet(verbose);
    pss::io::saveMesh(output, mesh, so);
  }
  pss::tools::printSaved(output, tt.toc(), std::to_string(m.triangles.cols()) + " triangles");
  return 0;
}

int renderComplexFile(const char* tool, const std::string& input, const std::string& output, const CameraSettings& cam,
                      bool cell_colours, int threads) {
  checkOutputPath(output);
  const pss::CellComplex cc = loadComplexFile(input, threads);
  std::vector<Eigen::Vector3d> positions;
  for (const pss::Cell& c : cc.cells())
    for (const pss::CellSample& p : c.samples) positions.push_back(p.position);
  std::string described;
  const pss::PinholeCamera camera =
      cam.camera({}, 0, 0, positions, Eigen::Vector4f::Zero(), Eigen::Quaternionf::Identity(), described);
  pss::ComplexRayOptions ro;
  ro.threads = threads;
  const pss::ComplexRayCaster caster(cc, ro);
  const int width = camera.width, height = camera.height;
  const int used_threads = threads > 0 ? threads : omp_get_max_threads();
  print_info("Rendering ");
  print_value("%d x %d", width, height);
  print_info(", camera ");
  print_value("%s", described.c_str());
  print_info(", threads ");
  print_value("%d\n", used_threads);

  // Rows in chunks, so that a long rendering reports progress; every pixel comes from its own
  // ray alone, so the chunking changes nothing in the image.
  const std::size_t pixels = std::size_t(width) * std::size_t(height);
  std::vector<pss::ComplexRayHit> hits(pixels);
  const int chunk = std::max(1, 4096 / width);
  const auto start = std::chrono::steady_clock::now();
  auto last_report = start;
  TicToc tt;
  tt.tic();
  for (int y0 = 0; y0 < height; y0 += chunk) {
    const int y1 = std::min(height, y0 + chunk);
    const Eigen::Index n = Eigen::Index(y1 - y0) * width;
    Eigen::Matrix3Xd origins(3, n), directions(3, n);
    for (int y = y0; y < y1; ++y)
      for (int x = 0; x < width; ++x) {
        const pss::Ray r = camera.ray(x, y);
        const Eigen::Index k = Eigen::Index(y - y0) * width + x;
        origins.col(k) = r.origin;
        directions.col(k) = r.direction;
      }
    const std::vector<pss::ComplexRayHit> part = caster.intersectRays(origins, directions);
    std::copy(part.begin(), part.end(), hits.begin() + std::ptrdiff_t(y0) * width);
    const auto now = std::chrono::steady_clock::now();
    if (now - last_report > std::chrono::seconds(5) && y1 < height) {
      std::fprintf(stderr, "[%s] rendered %d of %d rows (%.0f%%) %s ... %.0f s\n", tool, y1, height,
                   100.0 * y1 / height, pss::tools::withThreads(used_threads).c_str(),
                   std::chrono::duration<double>(now - start).count());
      last_report = now;
    }
  }
  const double ms = tt.toc();

  pss::io::RgbImage image(width, height);
  std::size_t n_hits = 0, on_dim[3] = {0, 0, 0}, unconverged = 0;
  std::vector<int> steps;
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x) {
      const pss::ComplexRayHit& h = hits[std::size_t(y) * width + x];
      unsigned char* rgb = image.pixel(x, y);
      if (h.status == pss::PointStatus::NoConvergence) ++unconverged;
      if (!h.hit()) {
        std::copy(kBackground, kBackground + 3, rgb);
        continue;
      }
      ++n_hits;
      if (h.dim >= 0 && h.dim <= 2) ++on_dim[h.dim];
      steps.push_back(h.steps);
      double base[3] = {kBaseColour[0], kBaseColour[1], kBaseColour[2]};
      if (cell_colours && h.patch >= 0) cellColour(h.patch, base);
      const Eigen::Vector3d d = camera.ray(x, y).direction.normalized();
      const double lambert = h.normal.allFinite() ? std::abs(h.normal.dot(d)) : 0.0;
      const double v = kAmbient + (1.0 - kAmbient) * lambert;
      for (int c = 0; c < 3; ++c)
        rgb[c] = static_cast<unsigned char>(std::lround(std::clamp(255.0 * base[c] * v, 0.0, 255.0)));
    }
  std::sort(steps.begin(), steps.end());
  print_info("Rendered ");
  print_value("%zu", pixels);
  print_info(" pixels in ");
  print_value("%g", ms);
  print_info(" ms (");
  print_value("%.4g", ms > 0 ? double(pixels) / (ms * 1e-3) : 0.0);
  print_info(" pixels/s): ");
  print_value("%zu", n_hits);
  print_info(" hits (");
  printByDimension(on_dim);
  print_info(")");
  if (!steps.empty()) {
    print_info(", median ");
    print_value("%d", steps[steps.size() / 2]);
    print_info(" projections per hit");
  }
  if (unconverged > 0) {
    print_info(", ");
    print_value("%zu", unconverged);
    print_info(" rays gave up (background)");
  }
  print_info("\n");
  if (n_hits == 0) PCL_WARN("[%s] no ray hit the complex; the image is background only\n", tool);
  tt.tic();
  pss::io::saveRgbPng(output, image);
  pss::tools::printSaved(output, tt.toc(), std::to_string(width) + " x " + std::to_string(height) + " RGB");
  return 0;
}

}  // namespace tools
}  // namespace pss
