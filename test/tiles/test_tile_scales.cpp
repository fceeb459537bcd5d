// Unit tests of the radii chosen from the data on tiles (tile_scales.h): the interior radii of
// every tile equal pss::selectScales on the whole cloud bit for bit (its median for the
// duplicated points from all tiles' radii), on a noisy terrain and on a lattice full of ties,
// and a tile cut with too small a halo says so (and would really be wrong).
#include <pss/io/cloud_io.h>
#include <pss/io/cloud_reader.h>
#include <pss/surface/scale_selection.h>
#include <pss/tiles/tile_scales.h>
#include <pss/tiles/tiling.h>

#include "support/scratch_dir.h"

#include <gtest/gtest.h>

#include <pcl/point_types.h>

#include <algorithm>
#include <cmath>
#include <iostream>
#include <limits>
#include <vector>

namespace {

using pss::tiles::TilePoint;

class TileScalesTest : public pss::test::ScratchDirTest {
protected:
  const char* prefix() const override { return "pss_tile_scales_test"; }
};

/** A noisy terrain on a jittered 60 x 60 grid of spacing 0.2 off the origin, a NaN point
 *  first and 30 copies of one point (their radii are zero before the median step). */
pcl::PointCloud<pcl::PointXYZ> terrain() {
  pcl::PointCloud<pcl::PointXYZ> c;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  c.push_back(pcl::PointXYZ(nan, nan, nan));
  for (int i = 0; i < 60; ++i)
    for (int j = 0; j < 60; ++j) {
      const double x = 0.2 * (i + 0.35 * std::sin(7.1 * j + 3.3 * i)), y = 0.2 * (j + 0.35 * std::cos(5.3 * i + 1.7 * j));
      const double z = 0.5 * std::sin(0.8 * x) * std::cos(0.6 * y) + 0.01 * std::sin(91.0 * i + 37.0 * j);
      c.push_back(pcl::PointXYZ(float(500.0 + x), float(300.0 + y), float(20.0 + z)));
    }
  for (int d = 0; d < 30; ++d) c.push_back(c[1000]);
  c.is_dense = false;
  return c;
}

/** A plane lattice of spacing 0.25: every neighbour list is cut inside a tie. */
pcl::PointCloud<pcl::PointXYZ> lattice() {
  pcl::PointCloud<pcl::PointXYZ> c;
  for (int i = 0; i < 48; ++i)
    for (int j = 0; j < 48; ++j) c.push_back(pcl::PointXYZ(float(0.25 * i), float(0.25 * j), 0.0f));
  return c;
}

/** selectScales on the finite points, relative to the first (as pss::setupSupports). */
pss::ScaleSelection whole(const pcl::PointCloud<pcl::PointXYZ>& c, std::vector<long>& sample_of) {
  std::vector<Eigen::Vector3d> p;
  sample_of.assign(c.size(), -1);
  for (std::size_t i = 0; i < c.size(); ++i)
    if (std::isfinite(c[i].x)) {
      sample_of[i] = static_cast<long>(p.size());
      p.push_back(Eigen::Vector3d(c[i].x, c[i].y, c[i].z));
    }
  const Eigen::Vector3d o = p.front();
  for (auto& q : p) q -= o;
  return pss::selectScales(p, pss::ScaleSelectionOptions(), 1);
}

struct TiledRadii {
  std::vector<double> radius;  // per input point (NaN: none)
  int tiles = 0, widened = 0;
  double largest_halo = 0.0;
};

TiledRadii tiled(const std::string& file, const std::string& dir, double size, double halo) {
  pss::io::CloudChunkReader reader(file);
  const pss::tiles::CloudSummary summary = pss::tiles::summarizeCloud(reader, 1 << 20);
  const pss::tiles::TileGrid grid = pss::tiles::TileGrid::cover(summary.lo, summary.hi, size);
  TiledRadii out;
  out.tiles = grid.count();
  out.radius.assign(summary.points, std::numeric_limits<double>::quiet_NaN());
  std::vector<pss::tiles::TileRequest> req;
  for (int t = 0; t < grid.count(); ++t) req.push_back({t, halo});
  for (int pass = 0; pass < 8 && !req.empty(); ++pass) {
    pss::tiles::bucketPoints(reader, grid, req, dir, pss::tiles::BucketOptions());
    std::vector<pss::tiles::TileRequest> again;
    for (const auto& q : req) {
      const pss::tiles::TileScales r = pss::tiles::scalesOfTile(pss::tiles::readTile(dir, q.tile), grid, q.tile, q.halo,
                                                                pss::ScaleSelectionOptions(), summary, 1);
      if (r.needed_halo > q.halo) {
        EXPECT_TRUE(r.radii.empty());
        again.push_back({q.tile, r.needed_halo * 1.05});
        ++out.widened;
        continue;
      }
      out.largest_halo = std::max(out.largest_halo, q.halo);
      EXPECT_EQ(r.radii.size(), r.index.size());
      for (std::size_t a = 0; a < r.radii.size(); ++a) out.radius[r.index[a]] = r.radii[a];
    }
    req = again;
  }
  EXPECT_TRUE(req.empty()) << "halos did not settle";
  return out;
}

void expectWholeCloud(const pcl::PointCloud<pcl::PointXYZ>& c, const TiledRadii& t, const pss::ScaleSelection& w,
                      const std::vector<long>& sample_of, std::size_t& zeros) {
  std::vector<double> positive;
  zeros = 0;
  for (std::size_t i = 0; i < c.size(); ++i) {
    if (sample_of[i] < 0) {
      EXPECT_TRUE(std::isnan(t.radius[i]));
      continue;
    }
    const double r = t.radius[i], expect = w.radii[static_cast<std::size_t>(sample_of[i])];
    if (r > 0.0 && std::isfinite(r)) {
      EXPECT_EQ(r, expect) << "point " << i;  // bit for bit
      positive.push_back(r);
    } else {
      ASSERT_FALSE(std::isnan(r)) << "point " << i << " has no radius";
      EXPECT_EQ(w.median, expect) << "point " << i;
      ++zeros;
    }
  }
  // The median of all tiles' positive radii is the whole cloud's.
  ASSERT_FALSE(positive.empty());
  std::nth_element(positive.begin(), positive.begin() + positive.size() / 2, positive.end());
  EXPECT_EQ(positive[positive.size() / 2], w.median);
}

TEST_F(TileScalesTest, InteriorRadiiEqualTheWholeCloudsOnATerrain) {
  const pcl::PointCloud<pcl::PointXYZ> c = terrain();
  pss::io::saveCloud(path("t.pcd"), c, true);
  std::vector<long> sample_of;
  const pss::ScaleSelection w = whole(c, sample_of);
  for (double size : {1.5, 100.0}) {
    const TiledRadii t = tiled(path("t.pcd"), dir_.string(), size, 0.2);
    std::size_t zeros = 0;
    expectWholeCloud(c, t, w, sample_of, zeros);
    EXPECT_EQ(zeros, 31u) << "the 31 coincident points";
    if (t.tiles > 1) EXPECT_GT(t.widened, 0) << "size " << size;
    std::cout << "size " << size << ": " << t.tiles << " tiles, " << t.widened << " cut again, largest halo "
              << t.largest_halo << " (median radius " << w.median << ")\n";
  }
}

TEST_F(TileScalesTest, InteriorRadiiEqualTheWholeCloudsOnALatticeOfTies) {
  const pcl::PointCloud<pcl::PointXYZ> c = lattice();
  pss::io::saveCloud(path("l.pcd"), c, true);
  std::vector<long> sample_of;
  const pss::ScaleSelection w = whole(c, sample_of);
  for (double size : {2.0, 100.0}) {
    const TiledRadii t = tiled(path("l.pcd"), dir_.string(), size, 0.1);
    std::size_t zeros = 0;
    expectWholeCloud(c, t, w, sample_of, zeros);
    EXPECT_EQ(zeros, 0u);
    if (t.tiles > 1) EXPECT_GT(t.widened, 0);
  }
}

TEST_F(TileScalesTest, TooSmallAHaloIsFlaggedAndReallyWrong) {
  // A tile with a 0.5 halo (about half a d_64) says it needs more; its points alone would give
  // other radii than the whole cloud (what an unchecked tile would return).
  const pcl::PointCloud<pcl::PointXYZ> c = terrain();
  pss::io::saveCloud(path("t.pcd"), c, true);
  std::vector<long> sample_of;
  const pss::ScaleSelection w = whole(c, sample_of);
  pss::io::CloudChunkReader reader(path("t.pcd"));
  const pss::tiles::CloudSummary summary = pss::tiles::summarizeCloud(reader, 1 << 20);
  const pss::tiles::TileGrid grid = pss::tiles::TileGrid::cover(summary.lo, summary.hi, 3.0);
  const int tile = grid.nx + 1;  // an inner one
  const double halo = 0.5;
  pss::tiles::bucketPoints(reader, grid, {{tile, halo}}, dir_.string(), pss::tiles::BucketOptions());
  const std::vector<TilePoint> pts = pss::tiles::readTile(dir_.string(), tile);
  const pss::tiles::TileScales r = pss::tiles::scalesOfTile(pts, grid, tile, halo, pss::ScaleSelectionOptions(), summary, 1);
  EXPECT_GT(r.needed_halo, halo);
  EXPECT_TRUE(r.radii.empty());
  std::vector<Eigen::Vector3d> p;
  for (const TilePoint& q : pts) p.push_back(Eigen::Vector3d(q.x, q.y, q.z) - summary.first);
  const pss::ScaleSelection alone = pss::selectScales(p, pss::ScaleSelectionOptions(), 1);
  std::size_t differ = 0, interior = 0;
  for (std::size_t i = 0; i < pts.size(); ++i)
    if (pts[i].interior) {
      ++interior;
      differ += alone.radii[i] != w.radii[static_cast<std::size_t>(sample_of[pts[i].index])];
    }
  EXPECT_GT(differ, 0u);
  std::cout << differ << " of " << interior << " interior radii differ with halo " << halo << "; needed halo "
            << r.needed_halo << "\n";
}

}  // namespace
