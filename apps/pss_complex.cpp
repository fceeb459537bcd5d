// pss_complex: point-sampled cell complexes (seed ch. 9) from meshes with sharp edges,
// projection of point clouds onto them, their meshes and ray-cast pictures, in the style of
// the other pss tools.
#include <pss/cellcomplex/cell_complex.h>
#include <pss/cellcomplex/complex_mesh.h>
#include <pss/cellcomplex/complex_ray.h>
#include <pss/cellcomplex/label_complex.h>
#include <pss/cellcomplex/mesh_complex.h>
#include <pss/cellcomplex/trim.h>
#include <pss/common/detail/util.h>
#include <pss/common/exceptions.h>
#include <pss/io/cell_complex_io.h>
#include <pss/io/cloud_io.h>
#include <pss/io/image_io.h>
#include <pss/io/mesh_io.h>
#include <pss/io/triangle_mesh_io.h>

#include "camera_options.h"
#include "complex_tools.h"
#include "tool_support.h"

#include <pcl/common/io.h>
#include <pcl/conversions.h>
#include <pcl/console/print.h>
#include <pcl/console/time.h>
#include <pcl/point_types.h>

#include <omp.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <set>
#include <sstream>
#include <limits>
#include <string>
#include <vector>

using namespace pcl::console;
using pss::tools::QuietPcl;
using pss::tools::countDim;
using pss::tools::printByDimension;
using pss::tools::UsageError;

namespace {

const char* const kTool = "pss_complex";


struct Settings {
  std::string command;          // build | project | mesh | render | trim
  std::string input, query, output;  // trim: the curve is the query
  pss::TrimOptions trim;             // trim: -keep -spacing -trim_h_factor -hint
  int patch = -1;                    // trim: -patch (-1: the patch the curve's first point lands on)
  pss::MeshComplexOptions mesh;  // -angle -corner_angle -h_factor
  pss::LabelComplexOptions labels;    // build from a labelled cloud: -corner_angle -h_factor -meet
  std::string label_field = "label";  // -label_field
  pss::tools::CameraSettings cam;  // render: -width -height -view -up -from -look_at -azimuth -elevation -fov
  bool cell_colours = false;       // render: -cells
  int threads = 0;
  bool ascii = false;
  bool verbose = false;
};

void printHelp() {
  const pss::MeshComplexOptions d;
  const pss::LabelComplexOptions dl;
  print_info("Syntax is: %s build mesh.{off,ply} complex.ply [options]\n", kTool);
  print_info("           %s build labelled.{pcd,ply} complex.ply [options]\n", kTool);
  print_info("           %s project complex.ply query.{pcd,ply} output.{pcd,ply} [options]\n", kTool);
  print_info("           %s mesh complex.ply output.{ply,vtk,obj} [options]\n", kTool);
  print_info("           %s render complex.ply output.png [options]\n", kTool);
  print_info("           %s trim complex.ply curve.{pcd,ply} output.ply [options]\n", kTool);
  print_info(
      "  build: turns a triangle mesh with sharp edges into a point-sampled cell complex (seed\n"
      "  ch. 9, Fig. 9.9): edges whose dihedral angle exceeds -angle, open boundary edges and\n"
      "  non-manifold edges are sharp; vertices with sharp valence other than 2, or a turning\n"
      "  angle above -corner_angle, are points (0-cells); the sharp chains between them are\n"
      "  curves (1-cells), loops without corners closed curves; the faces flood-filled across\n"
      "  the other edges are patches (2-cells). Each cell's support radius is -h_factor times\n"
      "  its mean edge length (at least that of the cells it bounds). Prints the cell counts\n"
      "  n0 / n1 / n2 and writes the cell-complex PLY (psc_version 1), atomically.\n"
      "  build from a labelled cloud (a .pcd, or a .ply whose vertices have a -label_field\n"
      "  property; PCL's PointXYZL calls it label): one patch per label; curves where two\n"
      "  labels' points come within -meet spacings, fitted at the intersection of the two label\n"
      "  surfaces (MLS planes of each label's own points, normals from the file or estimated per\n"
      "  label); points where three or more labels meet, or where a curve turns by more than\n"
      "  -corner_angle. Support radii are -h_factor times each cell's sample spacing. Points\n"
      "  with non-finite coordinates are skipped; every label needs 10 points.\n"
      "  project: projects every point of the query cloud onto the complex (the inductive\n"
      "  projection, eq. 9.1) and writes one point per query point, in query order: x y z,\n"
      "  normal_x normal_y normal_z (a patch's unit normal; a curve's unit tangent; zero on a\n"
      "  point), curvature (0), and cell (the id of the cell it landed on, -1 if it failed).\n"
      "  Points that fail are NaN (kept, so the order survives; is_dense is then false).\n"
      "  mesh: a triangle mesh in which the curves stay mesh polylines shared by the patches\n"
      "  they bound: per patch, a Delaunay triangulation (in the patch's principal plane) of its\n"
      "  samples projected onto it and of its curves' samples, keeping the triangles whose\n"
      "  centroid projects onto the patch; a patch must be a height field over that plane.\n"
      "  render: ray-casts the complex into an 8-bit RGB PNG, as pss_render does a cloud: the\n"
      "  frontmost hit over all cells (sphere tracing on the projection, plane iteration on the\n"
      "  patches), shaded by the patch normal (two-sided Lambert under a headlight, plus ambient),\n"
      "  background elsewhere; the camera orbits the bounding sphere of the samples, or sits at\n"
      "  -from. The image is identical for every thread count; it is written atomically.\n"
      "  trim: trims a patch by a closed curve drawn on it (seed Fig. 9.10): the curve's points,\n"
      "  in order (the last joins the first; they need not lie on the surface), are resampled\n"
      "  at -spacing and projected onto the patch, and become a closed curve cell carrying the\n"
      "  patch's normal as a constraint; the patch's samples are split by it. -keep inside keeps\n"
      "  the part enclosed by the curve (the side away from the patch's other boundaries, or on\n"
      "  a closed surface the smaller side, or the side of -hint), outside cuts a hole, both\n"
      "  keeps both as two patches joined along the curve. Cells that only bounded the patch are\n"
      "  removed with -keep inside. Writes the new complex atomically.\n");
  print_info("  where options are:\n");
  pss::tools::printOption("    -angle A         = build: dihedral angle in degrees above which an edge is sharp, in (0, 180)",
                          std::to_string(int(d.sharp_angle_deg)));
  pss::tools::printOption("    -corner_angle C  = build: turning angle in degrees above which a sharp polyline's vertex is a point, in (0, 180]",
                          std::to_string(int(d.corner_angle_deg)));
  char hf[32];
  std::snprintf(hf, sizeof(hf), "%g", d.h_factor);
  pss::tools::printOption(
      "    -h_factor F      = build: support radius of a cell in its mean edge lengths (labelled cloud: spacings)", hf);
  std::snprintf(hf, sizeof(hf), "%g", dl.meet_distance);
  pss::tools::printOption(
      "    -meet M          = build from labels: two labels meet where their points are closer than M spacings", hf);
  pss::tools::printOption(
      "    -smooth P        = build from labels: passes of a majority vote over the nearest neighbours' labels "
      "(cleans segmentation noise; erodes strips under ~2 spacings wide)",
      std::to_string(dl.smoothing_passes));
  pss::tools::printOption("    -label_field L   = build from labels: the field holding the label of each point",
                          "label");
  print_info("    -cells           = render: colour each patch by its cell id (default: one colour)\n");
  print_info("    -patch N         = trim: the patch to trim (default: the patch the curve's first point projects onto)\n");
  pss::tools::printOption("    -keep K          = trim: inside, outside or both", "inside");
  print_info("    -spacing S       = trim: spacing of the curve's samples (default: the patch's median sample spacing)\n");
  std::snprintf(hf, sizeof(hf), "%g", pss::TrimOptions().h_factor);
  pss::tools::printOption("    -trim_h_factor F = trim: the curve's support radius in spacings (at least the patch's)", hf);
  print_info("    -hint x,y,z      = trim: the inside is the side of the patch sample nearest to this point\n");
  print_info("  render camera:\n");
  pss::tools::CameraSettings::printHelp();
  pss::tools::printThreadsHelp();
  print_info("    -ascii           = write ascii instead of binary\n");
  pss::tools::printHelpTail();
}

double parseAngle(const std::string& option, const std::string& text, bool allow_180) {
  const double v = pss::tools::parseDouble(option, text);
  if (!(v > 0.0 && (allow_180 ? v <= 180.0 : v < 180.0)))
    throw UsageError("option " + option + ": " + text + " must be in (0, 180" + (allow_180 ? "]" : ")"));
  return v;
}

Settings parseCommandLine(int argc, char** argv, bool& help) {
  Settings s;
  pss::tools::OptionParser parser(kTool);
  parser.flag("-ascii", [&] { s.ascii = true; });
  parser.flag("-v", [&] { s.verbose = true; });
  parser.value("-angle", [&](const std::string& a, const std::string& v) { s.mesh.sharp_angle_deg = parseAngle(a, v, false); });
  parser.value("-corner_angle", [&](const std::string& a, const std::string& v) {
    s.mesh.corner_angle_deg = s.labels.corner_angle_deg = parseAngle(a, v, true);
  });
  parser.value("-h_factor", [&](const std::string& a, const std::string& v) {
    s.mesh.h_factor = s.labels.h_factor = pss::tools::parsePositive(a, v);
  });
  parser.value("-meet", [&](const std::string& a, const std::string& v) {
    s.labels.meet_distance = pss::tools::parsePositive(a, v);
  });
  parser.value("-label_field", [&](const std::string&, const std::string& v) { s.label_field = v; });
  parser.value("-smooth", [&](const std::string& a, const std::string& v) {
    s.labels.smoothing_passes = pss::tools::parseIntAtLeast(a, v, 0);
  });
  parser.value("-threads", [&](const std::string& a, const std::string& v) { s.threads = pss::tools::parseIntAtLeast(a, v, 1); });
  parser.flag("-cells", [&] { s.cell_colours = true; });
  parser.value("-patch", [&](const std::string& a, const std::string& v) { s.patch = pss::tools::parseIntAtLeast(a, v, 0); });
  parser.value("-keep", [&](const std::string& a, const std::string& v) {
    if (v == "inside") s.trim.keep = pss::TrimKeep::Inside;
    else if (v == "outside") s.trim.keep = pss::TrimKeep::Outside;
    else if (v == "both") s.trim.keep = pss::TrimKeep::Both;
    else throw UsageError("option " + a + ": '" + v + "' is not inside, outside or both");
  });
  parser.value("-spacing", [&](const std::string& a, const std::string& v) { s.trim.spacing = pss::tools::parsePositive(a, v); });
  parser.value("-trim_h_factor", [&](const std::string& a, const std::string& v) { s.trim.h_factor = pss::tools::parsePositive(a, v); });
  parser.value("-hint", [&](const std::string& a, const std::string& v) {
    const std::vector<double> x = pss::tools::parseNumbers(a, v, 3, 3);
    s.trim.inside_hint = Eigen::Vector3d(x[0], x[1], x[2]);
  });
  s.cam.addTo(parser);
  const std::vector<std::string> files = parser.parse(argc, argv, help);
  if (help) return s;
  if (files.empty()) throw UsageError("expected a command: build, project, mesh, render or trim");
  s.command = files[0];
  if (s.command == "build") {
    if (files.size() != 3) throw UsageError("build expects an input mesh and an output complex (got " + std::to_string(files.size() - 1) + " files)");
    s.input = files[1];
    s.output = files[2];
    const std::string ei = pss::detail::lowerExtension(s.input), eo = pss::detail::lowerExtension(s.output);
    if (ei != ".off" && ei != ".ply" && ei != ".pcd")
      throw UsageError("'" + s.input + "': the input must be a mesh (.off, .ply) or a labelled cloud (.pcd, .ply)");
    if (eo != ".ply") throw UsageError("'" + s.output + "': the complex is written as .ply");
  } else if (s.command == "project") {
    if (files.size() != 4)
      throw UsageError("project expects a complex, a query cloud and an output cloud (got " + std::to_string(files.size() - 1) + " files)");
    s.input = files[1];
    s.query = files[2];
    s.output = files[3];
    if (pss::detail::lowerExtension(s.input) != ".ply") throw UsageError("'" + s.input + "': the complex must be a .ply");
    pss::tools::requireCloudPaths({&s.query, &s.output});
  } else if (s.command == "mesh") {
    if (files.size() != 3) throw UsageError("mesh expects a complex and an output mesh (got " + std::to_string(files.size() - 1) + " files)");
    s.input = files[1];
    s.output = files[2];
    if (pss::detail::lowerExtension(s.input) != ".ply") throw UsageError("'" + s.input + "': the complex must be a .ply");
    try {
      pss::io::meshFormatFromPath(s.output);
    } catch (const pcl::PCLException&) {
      throw UsageError("'" + s.output + "': unknown extension (expected .ply, .vtk or .obj)");
    }
  } else if (s.command == "render") {
    if (files.size() != 3) throw UsageError("render expects a complex and an output image (got " + std::to_string(files.size() - 1) + " files)");
    s.input = files[1];
    s.output = files[2];
    if (pss::detail::lowerExtension(s.input) != ".ply") throw UsageError("'" + s.input + "': the complex must be a .ply");
    if (pss::detail::lowerExtension(s.output) != ".png") throw UsageError("'" + s.output + "': the output must be a .png file");
  } else if (s.command == "trim") {
    if (files.size() != 4)
      throw UsageError("trim expects a complex, a curve cloud and an output complex (got " + std::to_string(files.size() - 1) + " files)");
    s.input = files[1];
    s.query = files[2];
    s.output = files[3];
    if (pss::detail::lowerExtension(s.input) != ".ply") throw UsageError("'" + s.input + "': the complex must be a .ply");
    if (pss::detail::lowerExtension(s.output) != ".ply") throw UsageError("'" + s.output + "': the complex is written as .ply");
    pss::tools::requireCloudPaths({&s.query});
  } else {
    throw UsageError("unknown command '" + s.command + "' (expected build, project, mesh, render or trim)");
  }
  if (s.input == s.output || s.query == s.output) throw UsageError("the output must not be an input file");
  return s;
}


/** Prints ": n0 = P points, n1 = C curves, n2 = Q patches" and writes the complex atomically. */
void printCountsAndSave(const Settings& s, const pss::CellComplex& cc, int n0, int n1, int n2) {
  print_info(": n0 = ");
  print_value("%d", n0);
  print_info(" points, n1 = ");
  print_value("%d", n1);
  print_info(" curves, n2 = ");
  print_value("%d", n2);
  print_info(" patches\n");
  pss::io::SaveCellComplexOptions so;
  so.binary = !s.ascii;
  TicToc tt;
  tt.tic();
  pss::io::saveCellComplex(s.output, cc, so);
  pss::tools::printSaved(s.output, tt.toc(), std::to_string(cc.size()) + " cells");
}


/** Whether the vertex element of the PLY file \a path has a scalar property \a name (from
 *  its header alone; false when it cannot be read, the mesh reader then names the problem). */
bool plyVertexHas(const std::string& path, const std::string& name) {
  std::ifstream in(path, std::ios::binary);
  std::string line;
  bool in_vertex = false;
  for (int n = 0; n < 10000 && std::getline(in, line); ++n) {
    std::istringstream words(line);
    std::string key, a, b;
    words >> key >> a >> b;
    if (key == "end_header") break;
    if (key == "element") in_vertex = a == "vertex";
    if (key == "property" && in_vertex && a != "list" && b == name) return true;
  }
  return false;
}

int runBuildFromLabels(const Settings& s) {
  pcl::PCLPointCloud2 blob;
  const pss::io::CloudFields f = pss::tools::loadInput(s.input, s.verbose, blob);
  if (!f.has(s.label_field))
    throw pss::InvalidInputError("'" + s.input + "' has no '" + s.label_field + "' field (it has: " + f.list() +
                                 "); build takes a mesh (.off, .ply) or a cloud with a label per point");
  const std::vector<double> x = pss::io::fieldValues(blob, "x"), y = pss::io::fieldValues(blob, "y"),
                            z = pss::io::fieldValues(blob, "z"), l = pss::io::fieldValues(blob, s.label_field);
  std::vector<double> nx, ny, nz;
  if (f.has_normals) {
    nx = pss::io::fieldValues(blob, "normal_x");
    ny = pss::io::fieldValues(blob, "normal_y");
    nz = pss::io::fieldValues(blob, "normal_z");
  }
  std::vector<std::size_t> keep;
  bool normals_ok = f.has_normals;
  for (std::size_t i = 0; i < x.size(); ++i) {
    if (!(std::isfinite(x[i]) && std::isfinite(y[i]) && std::isfinite(z[i]))) continue;
    if (!(std::isfinite(l[i]) && l[i] == std::floor(l[i]) && std::abs(l[i]) < 2147483647.0))
      throw pss::InvalidInputError("'" + s.input + "': point " + std::to_string(i) + " has the label " +
                                   pss::detail::formatNumber(l[i]) + " (expected an integer)");
    if (normals_ok) {
      const double n2 = nx[i] * nx[i] + ny[i] * ny[i] + nz[i] * nz[i];
      normals_ok = std::isfinite(n2) && n2 > 0.0;
    }
    keep.push_back(i);
  }
  pss::tools::printSkipped(x.size() - keep.size());
  Eigen::Matrix3Xd points(3, Eigen::Index(keep.size())), normals(3, normals_ok ? Eigen::Index(keep.size()) : 0);
  std::vector<int> labels(keep.size());
  std::set<int> distinct;
  for (std::size_t k = 0; k < keep.size(); ++k) {
    const std::size_t i = keep[k];
    points.col(Eigen::Index(k)) = Eigen::Vector3d(x[i], y[i], z[i]);
    if (normals_ok) normals.col(Eigen::Index(k)) = Eigen::Vector3d(nx[i], ny[i], nz[i]);
    labels[k] = int(l[i]);
    distinct.insert(labels[k]);
  }
  print_info("Labels: ");
  print_value("%zu", distinct.size());
  print_info(" distinct in field ");
  print_value("%s", s.label_field.c_str());
  print_info(", normals ");
  print_value("%s\n", normals_ok      ? "from the file"
                      : f.has_normals ? "estimated (the file's are not all finite and non-zero)"
                                      : "estimated");
  pss::LabelComplexOptions o = s.labels;
  o.threads = s.threads;
  pss::LabelComplexInfo info;
  pss::CellComplex cc;
  const double ms = pss::tools::runTimed(
      kTool, [] { return std::string("building the complex from labels "); }, s.input,
      [&] {
        try {
          cc = pss::complexFromLabels(points, labels, normals, o, &info);
        } catch (const pss::InvalidInputError& e) {
          throw pss::InvalidInputError("'" + s.input + "': " + pss::tools::messageOf(e));
        }
      });
  print_info("Built the complex in ");
  print_value("%g", ms);
  print_info(" ms (");
  print_value("%d", info.seeds - info.seeds_dropped);
  print_info(" of ");
  print_value("%d", info.seeds);
  print_info(" curve seeds on an intersection");
  if (o.smoothing_passes > 0) {
    print_info(", ");
    print_value("%d", info.relabelled);
    print_info(" labels changed by the smoothing");
  }
  print_info(")");
  printCountsAndSave(s, cc, info.points, info.curves, info.patches);
  return 0;
}

int runBuild(const Settings& s) {
  pss::tools::checkOutputPath(s.output);
  const std::string ext = pss::detail::lowerExtension(s.input);
  if (ext == ".pcd" || (ext == ".ply" && plyVertexHas(s.input, s.label_field))) return runBuildFromLabels(s);
  TicToc tt;
  tt.tic();
  const pss::io::TriangleMesh mesh = pss::io::loadTriangleMesh(s.input);
  print_info("Loaded mesh ");
  print_value("%s ", s.input.c_str());
  print_info("[");
  print_value("%g", tt.toc());
  print_info(" ms : ");
  print_value("%ld", long(mesh.vertices.cols()));
  print_info(" vertices, ");
  print_value("%ld", long(mesh.triangles.cols()));
  print_info(" triangles]\n");
  pss::MeshComplexInfo info;
  pss::CellComplex cc;
  const double ms = pss::tools::runTimed(kTool, [] { return std::string("building the complex "); }, s.input,
                                         [&] { cc = pss::complexFromMesh(mesh.vertices, mesh.triangles, s.mesh, &info); });
  print_info("Built the complex in ");
  print_value("%g", ms);
  print_info(" ms (sharp angle ");
  print_value("%g", s.mesh.sharp_angle_deg);
  print_info(" deg, ");
  print_value("%zu", info.sharp_edges.size());
  print_info(" sharp edges)");
  printCountsAndSave(s, cc, info.points, info.curves, info.patches);
  return 0;
}

/** x y z normal_x normal_y normal_z curvature (float) and cell (int32), packed. */
pcl::PCLPointCloud2 outputBlob(const std::vector<pss::CellProjection>& r, std::uint32_t width, std::uint32_t height) {
  pcl::PCLPointCloud2 out;
  const char* names[] = {"x", "y", "z", "normal_x", "normal_y", "normal_z", "curvature", "cell"};
  for (int k = 0; k < 8; ++k) {
    pcl::PCLPointField f;
    f.name = names[k];
    f.offset = std::uint32_t(4 * k);
    f.datatype = k == 7 ? pcl::PCLPointField::INT32 : pcl::PCLPointField::FLOAT32;
    f.count = 1;
    out.fields.push_back(f);
  }
  out.point_step = 32;
  out.width = width;
  out.height = height;
  out.row_step = out.point_step * width;
  out.data.resize(r.size() * 32);
  bool dense = true;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (std::size_t i = 0; i < r.size(); ++i) {
    float v[7];
    std::int32_t cell = -1;
    const pss::CellProjection& p = r[i];
    if (p.status == pss::PointStatus::Ok) {
      Eigen::Vector3d n = Eigen::Vector3d::Zero();
      if (p.dim == 2) n = p.normal;
      else if (p.dim == 1) n = p.tangent;
      for (int k = 0; k < 3; ++k) {
        v[k] = float(p.point(k));
        v[3 + k] = float(n(k));
      }
      v[6] = 0.0f;
      cell = p.cell;
    } else {
      for (float& x : v) x = nan;
      dense = false;
    }
    std::memcpy(&out.data[i * 32], v, sizeof(v));
    std::memcpy(&out.data[i * 32 + 28], &cell, 4);
  }
  out.is_dense = dense;
  return out;
}



int runProject(const Settings& s) {
  pss::tools::checkOutputPath(s.output);
  pss::CellComplex cc = pss::tools::loadComplexFile(s.input, s.threads);
  TicToc tt;

  pcl::PCLPointCloud2 qblob;
  Eigen::Vector4f origin;
  Eigen::Quaternionf orientation;
  pss::tools::loadInput(s.query, s.verbose, qblob, "query", &origin, &orientation);
  pcl::PointCloud<pcl::PointXYZ> query;
  pss::io::fromCloud2(qblob, query, s.query);
  Eigen::Matrix3Xd q(3, Eigen::Index(query.size()));
  for (std::size_t i = 0; i < query.size(); ++i) q.col(Eigen::Index(i)) = query[i].getVector3fMap().cast<double>();

  std::vector<pss::CellProjection> r;
  const int threads = s.threads > 0 ? s.threads : omp_get_max_threads();
  const double ms = pss::tools::runTimed(kTool, [threads] { return "projecting " + pss::tools::withThreads(threads); },
                                         s.input, [&] { r = cc.projectPoints(q); });
  std::size_t by_dim[3] = {0, 0, 0}, failed = 0;
  for (const pss::CellProjection& p : r)
    if (p.status == pss::PointStatus::Ok && p.dim >= 0 && p.dim <= 2) ++by_dim[p.dim];
    else ++failed;
  print_info("Projected ");
  print_value("%zu", r.size());
  print_info(" points in ");
  print_value("%g", ms);
  print_info(" ms: ");
  printByDimension(by_dim);
  print_info(", ");
  print_value("%zu", failed);
  print_info(" failed (NaN)\n");
  if (failed == r.size())
    throw pss::InvalidInputError("'" + s.query + "': all " + std::to_string(r.size()) +
                                 " points failed to project (outside the supports of '" + s.input + "'?)");

  const pcl::PCLPointCloud2 out = outputBlob(r, qblob.width, qblob.height);
  pss::io::SaveOptions so;
  so.binary = !s.ascii;
  so.origin = origin;
  so.orientation = orientation;
  tt.tic();
  {
    QuietPcl quiet(s.verbose);
    pss::io::saveCloud(s.output, out, so);
  }
  pss::tools::printSaved(s.output, tt.toc(), std::to_string(r.size()) + " points: " + pcl::getFieldsList(out));
  return 0;
}




int runMesh(const Settings& s) { return pss::tools::meshComplexFile(kTool, s.input, s.output, s.ascii, s.verbose); }

int runRender(const Settings& s) {
  return pss::tools::renderComplexFile(kTool, s.input, s.output, s.cam, s.cell_colours, s.threads);
}

int runTrim(const Settings& s) {
  pss::tools::checkOutputPath(s.output);
  const pss::CellComplex cc = pss::tools::loadComplexFile(s.input, s.threads);
  pcl::PCLPointCloud2 blob;
  pss::tools::loadInput(s.query, s.verbose, blob, "curve");
  pcl::PointCloud<pcl::PointXYZ> cloud;
  pss::io::fromCloud2(blob, cloud, s.query);
  Eigen::Matrix3Xd curve(3, Eigen::Index(cloud.size()));
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    curve.col(Eigen::Index(i)) = cloud[i].getVector3fMap().cast<double>();
    if (!curve.col(Eigen::Index(i)).allFinite())
      throw pss::InvalidInputError("'" + s.query + "': the curve's point " + std::to_string(i) + " is not finite");
  }
  int patch = s.patch;
  if (patch < 0) {
    if (curve.cols() == 0) throw pss::InvalidInputError("'" + s.query + "': the curve has no points");
    const pss::CellProjection p = cc.project(curve.col(0));
    if (p.status != pss::PointStatus::Ok || p.dim != 2)
      throw pss::InvalidInputError("'" + s.query + "': the curve's first point does not project onto a patch of '" + s.input +
                                   "' (" + (p.status == pss::PointStatus::Ok ? "it lands on a " + std::string(p.dim == 1 ? "curve" : "point")
                                                                              : std::string(pss::toString(p.status))) +
                                   "); name the patch with -patch");
    patch = p.cell;
  } else if (patch >= cc.size()) {
    throw UsageError("option -patch: " + std::to_string(patch) + " is not a cell of '" + s.input + "' (it has " +
                     std::to_string(cc.size()) + ")");
  }
  pss::TrimInfo info;
  pss::CellComplex out;
  const double ms = pss::tools::runTimed(kTool, [] { return std::string("trimming the patch "); }, s.input,
                                         [&] { out = pss::trimPatch(cc, patch, curve, s.trim, &info); });
  print_info("Trimmed patch ");
  print_value("%d", patch);
  print_info(" in ");
  print_value("%g", ms);
  print_info(" ms: curve ");
  print_value("%d", info.curve);
  print_info(" of ");
  print_value("%d", info.curve_samples);
  print_info(" samples (spacing ");
  print_value("%g", info.spacing);
  print_info("); ");
  print_value("%d", info.inside_samples);
  print_info(" patch samples inside, ");
  print_value("%d", info.outside_samples);
  print_info(" outside, ");
  print_value("%d", info.dropped_samples);
  print_info(" on the curve (dropped)");
  printCountsAndSave(s, out, countDim(out, 0), countDim(out, 1), countDim(out, 2));
  return 0;
}

int runTool(const Settings& s) {
  if (s.command == "trim") return runTrim(s);
  if (s.command == "build") return runBuild(s);
  if (s.command == "mesh") return runMesh(s);
  if (s.command == "render") return runRender(s);
  return runProject(s);
}

}  // namespace

int main(int argc, char** argv) {
  return pss::tools::toolMain(kTool, argc, argv, parseCommandLine, runTool, printHelp);
}
