// pss_tiles mesh: options, part files and the merge (tiles_mesh.h).
#include "tiles_mesh.h"

#include <pss/common/exceptions.h>
#include <pss/io/mesh_io.h>

#include <pcl/PCLPointField.h>
#include <pcl/console/print.h>

#include <cstdio>
#include <cstring>
#include <map>
#include <memory>
#include <utility>

using namespace pcl::console;

namespace pss {
namespace tools {

void addTilesMeshOptions(OptionParser& parser, TilesMeshOptions& o) {
  PSSReconstructionOptions& m = o.mesh;
  parser.flag("-orient", [&] { o.orient = o.mesh_option = true; });
  parser.value("-grid_res", [&](const std::string& a, const std::string& v) {
    m.grid_resolution = parseIntAtLeast(a, v, 1);
    o.grid_given = o.mesh_option = true;
  });
  parser.value("-cell", [&](const std::string& a, const std::string& v) {
    m.mesh.cell_size = parsePositive(a, v);
    o.cell_given = o.mesh_option = true;
  });
  parser.value("-iso", [&](const std::string& a, const std::string& v) {
    m.mesh.iso_level = parseDouble(a, v);
    o.mesh_option = true;
  });
  parser.value("-project", [&](const std::string& a, const std::string& v) {
    const int p = parseInt(a, v);
    if (p != 0 && p != 1) throw UsageError("option -project: " + v + " must be 0 or 1");
    m.mesh.project_vertices = p == 1;
    o.mesh_option = true;
  });
  parser.value("-band", [&](const std::string& a, const std::string& v) {
    m.mesh.band = parseInt(a, v);
    if (m.mesh.band < 0 || m.mesh.band > 8) throw UsageError("option -band: " + v + " must be in [0, 8]");
    o.mesh_option = true;
  });
  parser.value("-normal_k", [&](const std::string& a, const std::string& v) {
    m.normal_k = parseIntAtLeast(a, v, 3);
    o.mesh_option = true;
  });
  parser.value("-orient_k", [&](const std::string& a, const std::string& v) {
    m.orientation.k = parseIntAtLeast(a, v, 1);
    o.mesh_option = true;
  });
}

void checkTilesMeshOptions(const TilesMeshOptions& o) {
  if (o.grid_given && o.cell_given) throw UsageError("options -grid_res and -cell exclude each other");
  if (o.mesh.mesh.project_vertices && o.mesh.mesh.iso_level != 0.0)
    throw UsageError("option -project 1 needs -iso 0 (the projection goes to f = 0)");
  if (o.orient)
    throw UsageError("option -orient orients the normals over the whole cloud, which tiles cannot do: "
                     "orient them first (pss_mesh -orient on the whole cloud, or input normals that are oriented)");
}

void checkTilesMeshInput(bool all_normals, std::uint64_t finite, const std::string& input) {
  if (!all_normals)
    throw InvalidInputError("'" + input + "' has no usable normal on every point: pss_mesh would estimate PCA normals "
                            "and orient them over the whole cloud, which tiles cannot reproduce; give the input "
                            "oriented normals (normal_x normal_y normal_z)");
  if (finite < 4)
    throw InvalidInputError("'" + input + "' has only " + std::to_string(finite) + " finite point" +
                            (finite == 1 ? "" : "s") + "; meshing it needs at least 4");
}

void printTilesMeshHelp() {
  const PSSReconstructionOptions d;
  print_info("  and for mesh, pss_mesh's:\n");
  print_info("    -grid_res N      = cell = longest side of the bounding box / N\n");
  print_info("    -cell S          = cell edge length S\n");
  print_info("                       neither: cell = ");
  print_value("%g", d.cell_scale);
  print_info(" x median sample spacing (found over all tiles)\n");
  print_info("    -iso V           = mesh the level set -f = V (default: ");
  print_value("%g", d.mesh.iso_level);
  print_info(")\n");
  print_info("    -project 0/1     = with -no_bias_correction: project the vertices onto f = 0 (default: ");
  print_value("%d", d.mesh.project_vertices ? 1 : 0);
  print_info(")\n");
  print_info("    -band B          = examine cells within B cells of a sample's cell, 0..8 (default: ");
  print_value("%d", d.mesh.band);
  print_info(")\n");
  print_info("    -normal_k K, -orient_k K = accepted for pss_mesh's command lines; unused (input normals are required)\n");
}

namespace {

struct PartHeader {
  char magic[8] = {'P', 'S', 'S', 'M', 'P', 'R', 'T', '1'};
  std::uint64_t vertices = 0, triangles = 0;
};

void writeAll(std::FILE* f, const void* data, std::size_t bytes, const std::string& path) {
  if (bytes > 0 && std::fwrite(data, 1, bytes, f) != bytes) throw IOError("writing '" + path + "' failed (disk full?)");
}
void readAll(std::FILE* f, void* data, std::size_t bytes, const std::string& path) {
  if (bytes > 0 && std::fread(data, 1, bytes, f) != bytes) throw IOError("'" + path + "' is truncated");
}

}  // namespace

void writeMeshPart(const std::string& path, const pss::tiles::TileMesh& t) {
  const pss::tiles::TileMeshPart p = pss::tiles::partOf(t);
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> f(std::fopen(path.c_str(), "wb"), &std::fclose);
  if (!f) throw IOError("cannot write '" + path + "'");
  PartHeader h;
  h.vertices = p.key.size();
  h.triangles = p.triangle_cell.size();
  writeAll(f.get(), &h, sizeof h, path);
  writeAll(f.get(), p.key.data(), p.key.size() * sizeof(std::uint64_t), path);
  writeAll(f.get(), p.sub.data(), p.sub.size() * sizeof(std::uint32_t), path);
  writeAll(f.get(), p.xyz.data(), p.xyz.size() * sizeof(float), path);
  writeAll(f.get(), p.triangles.data(), p.triangles.size() * sizeof(std::int32_t), path);
  writeAll(f.get(), p.triangle_cell.data(), p.triangle_cell.size() * sizeof(std::uint64_t), path);
  if (std::fflush(f.get()) != 0) throw IOError("writing '" + path + "' failed (disk full?)");
}

pss::tiles::TileMeshPart readMeshPart(const std::string& path) {
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> f(std::fopen(path.c_str(), "rb"), &std::fclose);
  if (!f) throw IOError("cannot read '" + path + "'");
  PartHeader h, expected;
  readAll(f.get(), &h, sizeof h, path);
  if (std::memcmp(h.magic, expected.magic, sizeof h.magic) != 0 || h.vertices > (1ull << 31) || h.triangles > (1ull << 31))
    throw IOError("'" + path + "' is not a mesh part");
  pss::tiles::TileMeshPart p;
  p.key.resize(h.vertices);
  p.sub.resize(h.vertices);
  p.xyz.resize(6 * h.vertices);
  p.triangles.resize(3 * h.triangles);
  p.triangle_cell.resize(h.triangles);
  readAll(f.get(), p.key.data(), p.key.size() * sizeof(std::uint64_t), path);
  readAll(f.get(), p.sub.data(), p.sub.size() * sizeof(std::uint32_t), path);
  readAll(f.get(), p.xyz.data(), p.xyz.size() * sizeof(float), path);
  readAll(f.get(), p.triangles.data(), p.triangles.size() * sizeof(std::int32_t), path);
  readAll(f.get(), p.triangle_cell.data(), p.triangle_cell.size() * sizeof(std::uint64_t), path);
  return p;
}

TilesMeshSummary writeTilesMesh(const std::vector<std::string>& paths, const std::string& output, bool ascii,
                                bool verbose) {
  std::vector<pss::tiles::TileMeshPart> parts;
  parts.reserve(paths.size());
  for (const std::string& p : paths) parts.push_back(readMeshPart(p));
  std::vector<float> xyz;
  std::vector<std::int32_t> tri;
  pss::tiles::mergeTileMeshes(parts, xyz, tri);
  parts.clear();
  parts.shrink_to_fit();
  TilesMeshSummary sum;
  sum.vertices = xyz.size() / 6;
  sum.triangles = tri.size() / 3;
  // The mesh as PSSReconstruction::performReconstruction lays it out.
  pcl::PolygonMesh mesh;
  pcl::PCLPointCloud2& cloud = mesh.cloud;
  const char* names[] = {"x", "y", "z", "normal_x", "normal_y", "normal_z"};
  for (int f = 0; f < 6; ++f) {
    pcl::PCLPointField field;
    field.name = names[f];
    field.offset = static_cast<std::uint32_t>(4 * f);
    field.datatype = pcl::PCLPointField::FLOAT32;
    field.count = 1;
    cloud.fields.push_back(field);
  }
  cloud.point_step = 24;
  cloud.width = static_cast<std::uint32_t>(sum.vertices);
  cloud.height = 1;
  cloud.row_step = cloud.point_step * cloud.width;
  cloud.is_bigendian = false;
  cloud.data.resize(xyz.size() * sizeof(float));
  if (!xyz.empty()) std::memcpy(cloud.data.data(), xyz.data(), xyz.size() * sizeof(float));
  bool dense = true;
  for (std::size_t v = 0; v < sum.vertices; ++v) dense = dense && std::isfinite(xyz[6 * v + 3]);
  cloud.is_dense = dense;
  xyz.clear();
  xyz.shrink_to_fit();
  mesh.polygons.resize(sum.triangles);
  std::map<std::pair<std::int32_t, std::int32_t>, int> edges;
  for (std::size_t t = 0; t < sum.triangles; ++t) {
    auto& v = mesh.polygons[t].vertices;
    v.resize(3);
    for (int c = 0; c < 3; ++c) v[c] = static_cast<pcl::index_t>(tri[3 * t + c]);
    for (int c = 0; c < 3; ++c) {
      std::int32_t a = tri[3 * t + c], b = tri[3 * t + (c + 1) % 3];
      if (a > b) std::swap(a, b);
      ++edges[{a, b}];
    }
  }
  for (const auto& e : edges) sum.boundary_edges += e.second == 1, sum.over_edges += e.second > 2;
  if (mesh.polygons.empty()) throw InvalidInputError("no surface found; raise -radius or -k, or check the normals");
  pss::io::SaveMeshOptions so;
  so.binary = !ascii;
  {
    QuietPcl quiet(verbose);
    pss::io::saveMesh(output, mesh, so);
  }
  return sum;
}

}  // namespace tools
}  // namespace pss
