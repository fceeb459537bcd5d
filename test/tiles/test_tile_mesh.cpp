// Unit tests of tiled marching cubes (tile_mesh.h): the tiles' welded meshes of a closed shape
// equal the whole cloud's mesh (pss::PSSReconstruction, as pss_mesh makes it) vertex for
// vertex and triangle for triangle, and a tile cut with too small a halo says so.
#include <pss/common/exceptions.h>
#include <pss/io/cloud_io.h>
#include <pss/io/cloud_reader.h>
#include <pss/surface/pss_reconstruction.h>
#include <pss/surface/scale_selection.h>
#include <pss/surface/support_setup.h>
#include <pss/tiles/tile_mesh.h>
#include <pss/tiles/tiling.h>

#include "support/scratch_dir.h"

#include <gtest/gtest.h>

#include <pcl/point_types.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <cstring>
#include <map>
#include <utility>

namespace {

using pss::tiles::TilePoint;

class TileMeshTest : public pss::test::ScratchDirTest {
protected:
  const char* prefix() const override { return "pss_tile_mesh_test"; }
};

/** A torus (R = 1, r = 0.4) sampled on a jittered parameter grid with outward normals, off
 *  the origin (so that the grid's origin is not 0). */
pcl::PointCloud<pcl::PointNormal> torus() {
  pcl::PointCloud<pcl::PointNormal> c;
  const int nu = 64, nv = 22;
  for (int i = 0; i < nu; ++i)
    for (int j = 0; j < nv; ++j) {
      const double u = 2 * M_PI * (i + 0.3 * std::sin(7.0 * j + i)) / nu;
      const double v = 2 * M_PI * (j + 0.3 * std::cos(5.0 * i + j)) / nv;
      const Eigen::Vector3d n(std::cos(u) * std::cos(v), std::sin(u) * std::cos(v), std::sin(v));
      const Eigen::Vector3d p = Eigen::Vector3d(std::cos(u), std::sin(u), 0.0) + 0.4 * n + Eigen::Vector3d(10.0, -3.0, 2.0);
      pcl::PointNormal q;
      q.x = float(p.x()), q.y = float(p.y()), q.z = float(p.z());
      q.normal_x = float(n.x()), q.normal_y = float(n.y()), q.normal_z = float(n.z());
      q.curvature = 0.0f;
      c.push_back(q);
    }
  return c;
}

/** Edges in one triangle only, and in more than two. */
std::pair<std::size_t, std::size_t> openEdges(const std::vector<std::int32_t>& tri) {
  std::map<std::pair<int, int>, int> edges;
  for (std::size_t f = 0; f < tri.size(); f += 3)
    for (int c = 0; c < 3; ++c) {
      int a = tri[f + c], b = tri[f + (c + 1) % 3];
      if (a > b) std::swap(a, b);
      ++edges[{a, b}];
    }
  std::size_t one = 0, more = 0;
  for (const auto& e : edges) one += e.second == 1, more += e.second > 2;
  return {one, more};
}

TEST_F(TileMeshTest, WeldedTilesEqualTheWholeMesh) {
  const pcl::PointCloud<pcl::PointNormal>::Ptr cloud(new pcl::PointCloud<pcl::PointNormal>(torus()));
  pss::io::saveCloud(path("t.pcd"), *cloud, true);
  // Bias-corrected with projected vertices (pss_mesh's default), and the plain surface with a
  // wide band: there the band of the cells (5 cells) reaches past the supports, so a tile
  // that loaded only the samples its supports need would miss cells at its seams.
  struct Case {
    bool corrected;
    double radius, cell;
    int band;
    std::vector<double> sizes;
  };
  for (const Case& k : {Case{true, 0.35, 0.09, 1, {0.6, 10.0}}, Case{false, 0.3, 0.12, 4, {0.9}}}) {
    const bool corrected = k.corrected;
    const double radius = k.radius, cell = k.cell;
    pss::PSSReconstruction<pcl::PointNormal> rec;
    rec.setInputCloud(cloud);
    rec.setSearchRadius(radius);
    pss::PSSReconstructionOptions ro;
    ro.mesh.cell_size = cell;
    ro.mesh.band = k.band;
    ro.bias_correction = corrected;
    ro.threads = 1;
    rec.setOptions(ro);
    pcl::PointCloud<pcl::PointNormal> whole_points;
    std::vector<pcl::Vertices> whole_polygons;
    rec.reconstruct(whole_points, whole_polygons);
    ASSERT_GT(whole_polygons.size(), 1000u);

    pss::tiles::TileMeshSettings ts;
    ts.surface.bias_correction = corrected;
    ts.surface.threads = 1;
    ts.surface.frame.enabled = true;
    ts.surface.frame.typical_radius = ts.surface.frame.min_radius = ts.surface.frame.max_radius = radius;
    ts.mesh = ro.mesh;
    ts.mesh.project_vertices = corrected;
    ts.mesh.threads = 1;
    ts.radius = radius;
    ts.normals = true;
    pss::tiles::BucketOptions o;
    o.support_halo = true;
    o.radius = radius;
    o.margin = 0.1 * radius;
    o.normals = true;
    for (double size : k.sizes) {
      pss::io::CloudChunkReader reader(path("t.pcd"));
      const pss::tiles::CloudSummary summary = pss::tiles::summarizeCloud(reader, 1 << 20);
      ASSERT_TRUE(summary.all_normals);
      const pss::tiles::TileGrid grid = pss::tiles::TileGrid::cover(summary.lo, summary.hi, size);
      pss::tiles::TileMeshSettings s = ts;
      s.surface.frame.lo = summary.lo;
      s.surface.frame.hi = summary.hi;
      std::vector<pss::tiles::TileRequest> req;
      for (int t = 0; t < grid.count(); ++t) req.push_back({t, 0.02});  // too small on purpose
      std::vector<pss::tiles::TileMeshPart> parts;
      int passes = 0, widened = 0;
      while (!req.empty() && passes < 8) {
        ++passes;
        pss::tiles::bucketPoints(reader, grid, req, dir_.string(), o);
        std::vector<pss::tiles::TileRequest> again;
        for (const auto& q : req) {
          const pss::tiles::TileMesh m =
              pss::tiles::meshTile(pss::tiles::readTile(dir_.string(), q.tile), grid, q.tile, q.halo, s, summary);
          if (m.needed_halo > q.halo) {
            again.push_back({q.tile, m.needed_halo * 1.05});
            ++widened;
            continue;
          }
          parts.push_back(pss::tiles::partOf(m));
        }
        req = again;
      }
      ASSERT_TRUE(req.empty());
      // The 2 cm halo is below the band of the cells alone: every tile but one holding the
      // whole torus must have been cut again.
      if (grid.count() > 1) EXPECT_GT(widened, 0) << "size " << size;
      std::vector<float> xyz;
      std::vector<std::int32_t> tri;
      pss::tiles::mergeTileMeshes(parts, xyz, tri);
      ASSERT_EQ(xyz.size(), 6 * whole_points.size()) << "size " << size << " corrected " << corrected;
      ASSERT_EQ(tri.size(), 3 * whole_polygons.size()) << "size " << size;
      std::size_t differing = 0;
      for (std::size_t v = 0; v < whole_points.size(); ++v) {
        const pcl::PointNormal& p = whole_points[v];
        const float w[6] = {p.x, p.y, p.z, p.normal_x, p.normal_y, p.normal_z};
        differing += std::memcmp(w, &xyz[6 * v], sizeof w) != 0;
      }
      EXPECT_EQ(differing, 0u) << "size " << size << " corrected " << corrected;
      std::size_t other = 0;
      for (std::size_t f = 0; f < whole_polygons.size(); ++f)
        for (int c = 0; c < 3; ++c) other += tri[3 * f + c] != whole_polygons[f].vertices[c];
      EXPECT_EQ(other, 0u) << "size " << size;
      const auto [open, over] = openEdges(tri);
      EXPECT_EQ(open, 0u) << "the torus must stay closed";
      EXPECT_EQ(over, 0u);
    }
  }
}

TEST_F(TileMeshTest, TilesThatFailTheHaloCheckAreReallyWrong) {
  // Tiles cut with plain 1 cm halos (not support halos) lack samples that their seam corners
  // depend on: the check must flag them, and their parts, used anyway, must not give the
  // whole mesh (so the check guards real errors, and the comparison above can fail).
  const pcl::PointCloud<pcl::PointNormal>::Ptr cloud(new pcl::PointCloud<pcl::PointNormal>(torus()));
  pss::io::saveCloud(path("t.pcd"), *cloud, true);
  const double radius = 0.3, cell = 0.09;
  pss::PSSReconstruction<pcl::PointNormal> rec;
  rec.setInputCloud(cloud);
  rec.setSearchRadius(radius);
  pss::PSSReconstructionOptions ro;
  ro.mesh.cell_size = cell;
  ro.bias_correction = false;
  ro.threads = 1;
  rec.setOptions(ro);
  pcl::PointCloud<pcl::PointNormal> whole_points;
  std::vector<pcl::Vertices> whole_polygons;
  rec.reconstruct(whole_points, whole_polygons);
  pss::io::CloudChunkReader reader(path("t.pcd"));
  const pss::tiles::CloudSummary summary = pss::tiles::summarizeCloud(reader, 1 << 20);
  const pss::tiles::TileGrid grid = pss::tiles::TileGrid::cover(summary.lo, summary.hi, 0.7);
  pss::tiles::TileMeshSettings s;
  s.surface.threads = 1;
  s.surface.frame.enabled = true;
  s.surface.frame.lo = summary.lo;
  s.surface.frame.hi = summary.hi;
  s.surface.frame.typical_radius = s.surface.frame.min_radius = s.surface.frame.max_radius = radius;
  s.mesh = ro.mesh;
  s.mesh.threads = 1;
  s.radius = radius;
  s.normals = true;
  pss::tiles::BucketOptions o;
  o.normals = true;  // plain halos
  std::vector<pss::tiles::TileRequest> req;
  for (int t = 0; t < grid.count(); ++t) req.push_back({t, 0.01});
  pss::tiles::bucketPoints(reader, grid, req, dir_.string(), o);
  std::vector<pss::tiles::TileMeshPart> parts;
  int flagged = 0;
  for (const auto& q : req) {
    const pss::tiles::TileMesh m =
        pss::tiles::meshTile(pss::tiles::readTile(dir_.string(), q.tile), grid, q.tile, q.halo, s, summary);
    flagged += m.needed_halo > q.halo;
    parts.push_back(pss::tiles::partOf(m));
  }
  EXPECT_GT(flagged, 0);
  std::vector<float> xyz;
  std::vector<std::int32_t> tri;
  bool differs = false;
  try {
    pss::tiles::mergeTileMeshes(parts, xyz, tri);
    differs = xyz.size() != 6 * whole_points.size() || tri.size() != 3 * whole_polygons.size();
    for (std::size_t v = 0; !differs && v < whole_points.size(); ++v) {
      const pcl::PointNormal& p = whole_points[v];
      const float w[6] = {p.x, p.y, p.z, p.normal_x, p.normal_y, p.normal_z};
      differs = std::memcmp(w, &xyz[6 * v], sizeof w) != 0;
    }
  } catch (const pss::InvalidInputError&) {
    differs = true;  // seam vertices that disagree
  }
  EXPECT_TRUE(differs);
}

TEST_F(TileMeshTest, RadiiAndSpacingInRelativeCoordinatesEqualTheWholeCloud) {
  // PSSReconstruction's per-point radii (its search relative to the first sample) and its
  // default cell's median spacing (d_8 of pss::medianSampleSpacing), from tiles.
  pcl::PointCloud<pcl::PointNormal> c = torus();
  for (int k : {0, 77}) c[k].x = c[k].y = c[k].z = std::numeric_limits<float>::quiet_NaN();  // first finite: 1
  c.is_dense = false;
  pss::io::saveCloud(path("t.pcd"), c, true);
  pss::SupportSetup setup;
  setup.k = 12;
  setup.relative_coordinates = true;
  pss::SampleExtraction ex;
  const pss::SurfaceSamples whole = pss::setupSupports(c, nullptr, setup, ex);
  std::vector<double> radius_of(c.size(), -1.0);
  for (std::size_t s = 0; s < ex.kept.size(); ++s) radius_of[ex.kept[s]] = whole.radii[s];
  const double spacing = pss::medianSampleSpacing(whole.positions, 1);
  for (double size : {0.5, 10.0}) {
    pss::io::CloudChunkReader reader(path("t.pcd"));
    const pss::tiles::CloudSummary summary = pss::tiles::summarizeCloud(reader, 1 << 20);
    ASSERT_EQ(summary.first, whole.positions.front());
    const pss::tiles::TileGrid grid = pss::tiles::TileGrid::cover(summary.lo, summary.hi, size);
    std::vector<pss::tiles::TileRequest> req;
    for (int t = 0; t < grid.count(); ++t) req.push_back({t, 0.05});
    std::vector<double> d8;
    std::size_t radii = 0;
    int widened = 0;
    for (int pass = 0; pass < 8 && !req.empty(); ++pass) {
      pss::tiles::bucketPoints(reader, grid, req, dir_.string(), pss::tiles::BucketOptions());
      std::vector<pss::tiles::TileRequest> again;
      for (const auto& q : req) {
        const std::vector<TilePoint> pts = pss::tiles::readTile(dir_.string(), q.tile);
        const pss::tiles::TileKnn r12 =
            pss::tiles::kthDistancesOfTile(pts, grid, q.tile, q.halo, 12, summary, summary.first, false, 1);
        const pss::tiles::TileKnn r8 =
            pss::tiles::kthDistancesOfTile(pts, grid, q.tile, q.halo, 8, summary, summary.first, true, 1);
        EXPECT_EQ(r12.ambiguous + r8.ambiguous, 0u);
        const double need = std::max(r12.needed_halo, r8.needed_halo);
        if (need > q.halo) {
          again.push_back({q.tile, need * 1.05});
          ++widened;
          continue;
        }
        for (std::size_t a = 0; a < r12.index.size(); ++a) {
          EXPECT_EQ(1.5 * r12.kth[a], radius_of[r12.index[a]]) << "point " << r12.index[a];  // eq. 8.5, bit for bit
          ++radii;
        }
        d8.insert(d8.end(), r8.kth.begin(), r8.kth.end());
      }
      req = again;
    }
    ASSERT_TRUE(req.empty());
    if (grid.count() > 1) EXPECT_GT(widened, 0);
    EXPECT_EQ(radii, ex.kept.size());
    ASSERT_EQ(d8.size(), ex.kept.size());
    std::nth_element(d8.begin(), d8.begin() + d8.size() / 2, d8.end());
    EXPECT_EQ(d8[d8.size() / 2] * std::sqrt(3.14159265358979323846 / 8), spacing) << "size " << size;
  }
}

TEST_F(TileMeshTest, MergeRefusesPartsThatDisagree) {
  pss::tiles::TileMeshPart a;
  a.key = {5};
  a.sub = {1};
  a.xyz = {1, 2, 3, 0, 0, 1};
  pss::tiles::TileMeshPart b = a;
  b.xyz[2] = 3.0001f;
  std::vector<float> xyz;
  std::vector<std::int32_t> tri;
  EXPECT_NO_THROW(pss::tiles::mergeTileMeshes({a, a}, xyz, tri));
  EXPECT_EQ(xyz.size(), 6u);
  EXPECT_THROW(pss::tiles::mergeTileMeshes({a, b}, xyz, tri), pss::InvalidInputError);
  a.triangles = {0, 0, 0};
  a.triangle_cell = {9};
  EXPECT_THROW(pss::tiles::mergeTileMeshes({a, a}, xyz, tri), pss::InvalidInputError);  // cell 9 in two parts
}

}  // namespace
