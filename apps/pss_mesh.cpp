// pss_mesh: a welded triangle mesh of the point set surface of a cloud (Adamson & Alexa) by sparse
// marching cubes, in the style of PCL's command-line tools (pcl_marching_cubes_reconstruction).
#include <pss/common/exceptions.h>
#include <pss/common/point_types.h>
#include <pss/common/weight_kernels.h>
#include <pss/io/cloud_io.h>
#include <pss/io/mesh_io.h>
#include <pss/surface/orient_normals.h>
#include <pss/surface/pss_reconstruction.h>

#include "support_options.h"
#include "complex_tools.h"
#include "tool_support.h"

#include <pcl/console/print.h>
#include <pcl/console/time.h>
#include <pcl/point_types.h>

#include <omp.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <string>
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

struct Settings {
  std::string input, output;
  pss::tools::SurfaceSettings support;  // -radius -k -radius_scale -normals -kernel -eps -no_off_center -threads
  pss::PSSReconstructionOptions mesh;   // -grid_res -cell -iso -project -band -orient -normal_k -orient_k
  bool ascii = false;
  bool verbose = false;
};

void printHelp() {
  const pss::PSSReconstructionOptions d;
  pss::tools::SurfaceHelp help;
  help.signed_normals = true;
  help.normals_note = "; covariance has no sign and is refused";
  help.eps_text = "off-center limit ||c'|| < 1 - E, 0 <= E < 1";
  print_info("Syntax is: %s input.{pcd,ply} output.{ply,vtk,obj} [options]\n", kTool);
  print_info("  (a cell-complex PLY of pss_complex is meshed as pss_complex mesh does, its sharp edges kept)\n");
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
  print_value("%g", d.cell_scale);
  print_info(" x median sample spacing (math.md section 11; ellipsoids: x half the smallest half-axis)\n");
  pss::tools::printSupportHelp(help);
  print_info("    -iso V           = mesh the level set -f = V; negative moves inwards (default: ");
  print_value("%g", d.mesh.iso_level);
  print_info(")\n");
  print_info("    -project 0/1     = with -no_bias_correction: project the vertices onto f = 0 (default: ");
  print_value("%d", d.mesh.project_vertices ? 1 : 0);
  print_info("; needs -iso 0)\n");
  print_info("    -no_bias_correction = mesh the plain surface f = 0; by default (at -iso 0) every vertex is\n"
             "                       projected onto the bias-corrected surface, as pss_project's points\n");
  print_info("    -band B          = examine cells within B cells of a sample's cell, 0..8 (default: ");
  print_value("%d", d.mesh.band);
  print_info(")\n");
  pss::tools::printNormalsHelp(help);
  print_info("    -orient          = orient the file's own normals first (Hoppe MST, -orient_k neighbours)\n");
  print_info("    -normal_k K      = neighbours of the PCA normals of an input without normals (default: ");
  print_value("%d", d.normal_k);
  print_info(")\n");
  print_info("    -orient_k K      = neighbours of the orientation graph (default: ");
  print_value("%d", d.orientation.k);
  print_info(")\n");
  pss::tools::printKernelHelp(help);
  pss::tools::printThreadsHelp();
  print_info("    -ascii           = ascii PLY (VTK and OBJ are always ascii)\n");
  pss::tools::printHelpTail();
}

Settings parseCommandLine(int argc, char** argv, bool& help) {
  Settings s;
  bool grid_given = false, cell_given = false;
  pss::PSSReconstructionOptions& m = s.mesh;
  pss::tools::OptionParser parser(kTool);
  s.support.addTo(parser, true);
  parser.flag("-orient", [&] { m.orient_normals = true; });
  parser.flag("-ascii", [&] { s.ascii = true; });
  parser.flag("-v", [&] { s.verbose = true; });
  parser.value("-grid_res", [&](const std::string& a, const std::string& v) {
    m.grid_resolution = pss::tools::parseIntAtLeast(a, v, 1);
    grid_given = true;
  });
  parser.value("-cell", [&](const std::string& a, const std::string& v) {
    m.mesh.cell_size = pss::tools::parsePositive(a, v);
    cell_given = true;
  });
  parser.value("-iso", [&](const std::string& a, const std::string& v) { m.mesh.iso_level = parseDouble(a, v); });
  parser.value("-project", [&](const std::string& a, const std::string& v) {
    const int p = parseInt(a, v);
    if (p != 0 && p != 1) throw UsageError("option -project: " + v + " must be 0 or 1");
    m.mesh.project_vertices = p == 1;
  });
  parser.flag("-no_bias_correction", [&] { m.bias_correction = false; });
  parser.value("-band", [&](const std::string& a, const std::string& v) {
    m.mesh.band = parseInt(a, v);
    if (m.mesh.band < 0 || m.mesh.band > 8) throw UsageError("option -band: " + v + " must be in [0, 8]");
  });
  parser.value("-normal_k", [&](const std::string& a, const std::string& v) {
    m.normal_k = pss::tools::parseIntAtLeast(a, v, 3);
  });
  parser.value("-orient_k", [&](const std::string& a, const std::string& v) {
    m.orientation.k = pss::tools::parseIntAtLeast(a, v, 1);
  });
  const std::vector<std::string> files = parser.parse(argc, argv, help);
  if (help) return s;
  parser.requireInputAndOutput(files);
  s.support.check();
  if (grid_given && cell_given) throw UsageError("options -grid_res and -cell exclude each other");
  if (m.mesh.project_vertices && m.mesh.iso_level != 0.0)
    throw UsageError("option -project 1 needs -iso 0 (the projection goes to f = 0)");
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
  const pss::tools::SurfaceSettings& sup = s.support;
  const std::size_t finite = pss::tools::countFinite(*cloud, s.input);
  const bool own_support = sup.ownSupport<PointT>();
  const int need = std::max(own_support || sup.radius > 0.0 ? 4
                            : sup.selectsScale<PointT>() ? pss::kScaleSelectionMinPoints
                                                         : sup.k + 1,
                            fields.has_normals ? 4 : s.mesh.normal_k + 1);
  if (static_cast<int>(finite) < need)
    throw pss::InvalidInputError("'" + s.input + "' has only " + std::to_string(finite) + " finite point" +
                                 (finite == 1 ? "" : "s") + "; meshing it needs at least " + std::to_string(need) +
                                 " (pass a smaller -k, -normal_k or a -radius)");

  pss::PSSReconstruction<PointT> rec;
  rec.setInputCloud(cloud);
  sup.configure<PointT>(rec);
  pss::PSSReconstructionOptions o = s.mesh;
  o.surface = sup.surface;
  o.support = sup.setup<PointT>().options;
  o.threads = sup.threads;
  rec.setOptions(o);

  const int threads = sup.threadCount();
  sup.printInputSupport(type_name, own_support, fields.has_ellipsoid);
  print_info(", normals ");
  print_value("%s", toString(sup.surface.normal_method));
  print_info(", iso ");
  print_value("%g", o.mesh.iso_level);
  const bool corrected = o.bias_correction && o.mesh.iso_level == 0.0;
  print_info(", project ");
  print_value("%d", o.mesh.project_vertices || corrected ? 1 : 0);
  print_info(", bias correction ");
  print_value("%s", corrected ? "on" : "off");
  print_info(", threads ");
  print_value("%d\n", threads);

  pcl::PolygonMesh mesh;
  TicToc tt;
  tt.tic();
  {
    pss::tools::Heartbeat heartbeat(kTool, [finite, threads] {
      return "meshing the surface of " + std::to_string(finite) + " points " + pss::tools::withThreads(threads);
    });
    try {
      rec.reconstruct(mesh);
    } catch (const pcl::PCLException& e) {
      throw pss::InvalidInputError("'" + s.input + "': " + messageOf(e));
    }
  }
  const double ms = tt.toc();
  if (sup.selectsScale<PointT>() && rec.getSurface()) {
    const auto samples = rec.getSurface()->samples();
    pss::tools::SurfaceSettings::printChosenRadii(samples.radius, samples.size);
  }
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
               kTool, s.input.c_str(), o.normal_k, rec.getOrientation().components, rec.getOrientation().flipped);
  else if (o.orient_normals)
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
  // A point-sampled cell complex (pss_complex build): its mesh with the sharp edges kept.
  if (pss::tools::isCellComplexFile(s.input)) return pss::tools::meshComplexFile(kTool, s.input, s.output, s.ascii, s.verbose);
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
