// Unit tests of modules/tiles and io::CloudChunkReader: chunked reads equal whole reads, the
// tiler owns every point once and loads its halos, and the per-tile work (k-th neighbour
// distances, projection) equals that of the whole cloud bit for bit once its halo check passes.
#include <pss/common/exceptions.h>
#include <pss/io/cloud_io.h>
#include <pss/io/cloud_reader.h>
#include <pss/surface/pss_projection.h>
#include <pss/surface/support_setup.h>
#include <pss/tiles/tile_processing.h>
#include <pss/tiles/tiling.h>

#include "support/scratch_dir.h"

#include <gtest/gtest.h>

#include <pcl/point_types.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <set>

namespace {

using pss::tiles::TilePoint;

/** A seeded terrain with a building: z = 2 sin(x / 7) cos(y / 5) + noise on a jittered 1 m
 *  grid of 70 x 50 m, a flat roof 8 m up on [20, 35] x [15, 30], coordinates rounded to 1 cm
 *  (as scanners store them: many equal distances), a few NaN points, UTM-like offsets. */
pcl::PointCloud<pcl::PointXYZ> terrain(unsigned seed = 7, bool with_nan = true) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> jitter(-0.3, 0.3);
  std::normal_distribution<double> noise(0.0, 0.02);
  pcl::PointCloud<pcl::PointXYZ> c;
  for (int j = 0; j < 50; ++j)
    for (int i = 0; i < 70; ++i) {
      const double x = i + jitter(rng), y = j + jitter(rng);
      double z = 2.0 * std::sin(x / 7.0) * std::cos(y / 5.0) + noise(rng);
      if (x > 20 && x < 35 && y > 15 && y < 30) z = 8.0 + noise(rng);
      auto q = [](double v) { return std::round(v * 100.0) / 100.0; };
      c.push_back(pcl::PointXYZ(static_cast<float>(500000.0 + q(x)), static_cast<float>(4000.0 + q(y)),
                                static_cast<float>(100.0 + q(z))));
    }
  if (with_nan)
    for (int k : {5, 1234, 2000}) c[k].x = std::numeric_limits<float>::quiet_NaN();
  return c;
}

class TilesTest : public pss::test::ScratchDirTest {
protected:
  const char* prefix() const override { return "pss_tiles_test"; }
};

std::vector<std::uint8_t> chunkedData(const std::string& path, std::size_t chunk, pcl::PCLPointCloud2* layout = nullptr) {
  pss::io::CloudChunkReader reader(path);
  if (layout) *layout = reader.layout();
  std::vector<std::uint8_t> all;
  pcl::PCLPointCloud2 c;
  while (reader.read(chunk, c)) all.insert(all.end(), c.data.begin(), c.data.end());
  EXPECT_EQ(reader.position(), reader.size());
  return all;
}

TEST_F(TilesTest, ChunkedReadEqualsWholeRead) {
  pcl::PCLPointCloud2 whole;
  pss::io::loadCloud(std::string(PSS_DATA_DIR) + "/samp11-utm.pcd", whole);
  pss::io::SaveOptions ascii;
  ascii.binary = false;
  pss::io::saveCloud(path("bin.pcd"), whole);
  pss::io::saveCloud(path("asc.pcd"), whole, ascii);
  pcl::PointCloud<pcl::PointNormal> t;
  for (const pcl::PointXYZ& p : terrain()) {
    pcl::PointNormal q;
    q.x = p.x, q.y = p.y, q.z = p.z;
    q.normal_x = 0.1f, q.normal_y = -0.2f, q.normal_z = 1.0f, q.curvature = 0.0f;
    t.push_back(q);
  }
  pss::io::saveCloud(path("terrain.pcd"), t, true);
  pss::io::saveCloud(path("terrain_asc.pcd"), t, false);
  for (const std::string name : {"bin.pcd", "asc.pcd", "terrain.pcd", "terrain_asc.pcd"}) {
    pcl::PCLPointCloud2 blob, layout;
    pss::io::loadCloud(path(name), blob);
    for (std::size_t chunk : {std::size_t(1), std::size_t(777), std::size_t(1) << 20}) {
      if (chunk == 1 && name.find("asc") == std::string::npos) continue;  // slow and no different from 777
      const std::vector<std::uint8_t> data = chunkedData(path(name), chunk, &layout);
      ASSERT_EQ(layout.fields.size(), blob.fields.size()) << name;
      for (std::size_t f = 0; f < blob.fields.size(); ++f) {
        EXPECT_EQ(layout.fields[f].name, blob.fields[f].name);
        EXPECT_EQ(layout.fields[f].offset, blob.fields[f].offset);
        EXPECT_EQ(layout.fields[f].datatype, blob.fields[f].datatype);
      }
      EXPECT_EQ(layout.point_step, blob.point_step);
      EXPECT_TRUE(data == blob.data) << name << " in chunks of " << chunk;
    }
  }
  // binary_compressed: read whole, handed out in chunks, the same bytes.
  pss::io::CloudChunkReader compressed(std::string(PSS_DATA_DIR) + "/samp11-utm.pcd");
  EXPECT_FALSE(compressed.chunked());
  EXPECT_TRUE(chunkedData(std::string(PSS_DATA_DIR) + "/samp11-utm.pcd", 1000) == whole.data);
  EXPECT_TRUE(pss::io::CloudChunkReader(path("bin.pcd")).chunked());
}

TEST_F(TilesTest, ChunkedReaderRefusesBadFiles) {
  EXPECT_THROW({ pss::io::CloudChunkReader r(path("missing.pcd")); }, pss::IOError);
  EXPECT_THROW({ pss::io::CloudChunkReader r(path("x.xyz")); }, pss::InvalidInputError);
  pss::io::saveCloud(path("t.pcd"), terrain(), true);
  {
    std::string bytes = [&] {
      std::ifstream in(path("t.pcd"), std::ios::binary);
      return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    }();
    std::ofstream(path("short.pcd"), std::ios::binary) << bytes.substr(0, bytes.size() / 2);
  }
  EXPECT_THROW({ pss::io::CloudChunkReader r(path("short.pcd")); }, pss::IOError);
  pss::io::saveCloud(path("a.pcd"), terrain(), false);
  {
    std::ifstream in(path("a.pcd"));
    std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    const std::size_t p = text.rfind("\n", text.size() - 2);
    text.replace(p + 1, 4, "1x.5");  // a malformed value in the last line
    std::ofstream(path("bad.pcd")) << text;
  }
  EXPECT_THROW(
      {
        pss::io::CloudChunkReader r(path("bad.pcd"));
        pcl::PCLPointCloud2 c;
        while (r.read(500, c)) {
        }
      },
      pss::IOError);
}

TEST_F(TilesTest, StreamedPcdEqualsSaveCloud) {
  pcl::PCLPointCloud2 blob;
  pss::io::toPackedCloud2(terrain(), blob);
  pss::io::SaveOptions o;
  o.origin = Eigen::Vector4f(1, 2, 3, 0);
  pss::io::saveCloud(path("a.pcd"), blob, o);
  pcl::PCLPointCloud2 layout = blob;
  layout.data.clear();
  pss::io::saveBinaryPcdStreamed(path("b.pcd"), layout, o, [&](std::ostream& out) {
    out.write(reinterpret_cast<const char*>(blob.data.data()), static_cast<std::streamsize>(blob.data.size()));
  });
  auto read = [&](const std::string& n) {
    std::ifstream in(path(n), std::ios::binary);
    return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  };
  EXPECT_EQ(read("a.pcd"), read("b.pcd"));
  // A body that writes too little, or throws: no file.
  EXPECT_THROW(pss::io::saveBinaryPcdStreamed(path("c.pcd"), layout, o, [](std::ostream& out) { out << "x"; }),
               pss::IOError);
  EXPECT_THROW(pss::io::saveBinaryPcdStreamed(path("d.pcd"), layout, o,
                                              [](std::ostream&) { throw pss::IOError("stop"); }),
               pss::IOError);
  EXPECT_FALSE(std::filesystem::exists(path("c.pcd")));
  EXPECT_FALSE(std::filesystem::exists(path("d.pcd")));
  EXPECT_EQ(temporaries(), 0);
}

TEST_F(TilesTest, BucketingOwnsEveryPointOnceAndLoadsItsHalo) {
  const pcl::PointCloud<pcl::PointXYZ> cloud = terrain();
  pss::io::saveCloud(path("t.pcd"), cloud, true);
  pss::io::CloudChunkReader reader(path("t.pcd"));
  const pss::tiles::CloudSummary summary = pss::tiles::summarizeCloud(reader, 1000);
  EXPECT_EQ(summary.points, cloud.size());
  EXPECT_EQ(summary.finite, cloud.size() - 3);
  const pss::tiles::TileGrid grid = pss::tiles::TileGrid::cover(summary.lo, summary.hi, 13.0);
  EXPECT_EQ(grid.nx, 6);
  EXPECT_EQ(grid.ny, 4);
  std::vector<pss::tiles::TileRequest> req;
  for (int t = 0; t < grid.count(); ++t) req.push_back({t, 2.5 + 0.5 * (t % 3)});
  pss::tiles::BucketOptions o;
  o.chunk = 333;
  o.owner_path = path("owners.bin");
  const pss::tiles::BucketResult b = pss::tiles::bucketPoints(reader, grid, req, dir_.string(), o);
  std::vector<int> owned(cloud.size(), 0);
  std::vector<std::uint32_t> owners(cloud.size());
  {
    std::ifstream in(path("owners.bin"), std::ios::binary);
    in.read(reinterpret_cast<char*>(owners.data()), owners.size() * 4);
    ASSERT_TRUE(in);
  }
  for (int t = 0; t < grid.count(); ++t) {
    const std::vector<TilePoint> pts = pss::tiles::readTile(dir_.string(), t);
    EXPECT_EQ(pts.size(), b.loaded[t]);
    std::set<std::uint64_t> loaded;
    std::uint64_t last = 0;
    for (std::size_t k = 0; k < pts.size(); ++k) {
      const TilePoint& p = pts[k];
      if (k > 0) EXPECT_GT(p.index, last);  // input order
      last = p.index;
      loaded.insert(p.index);
      EXPECT_EQ(p.x, cloud[p.index].x);
      EXPECT_TRUE(std::isnan(p.nx));
      if (p.interior) {
        ++owned[p.index];
        EXPECT_EQ(owners[p.index], static_cast<std::uint32_t>(t));
      }
    }
    // Exactly the points within the halo of the cell (brute force), and the owned ones.
    for (std::size_t i = 0; i < cloud.size(); ++i) {
      const pcl::PointXYZ& p = cloud[i];
      if (!std::isfinite(p.x)) continue;
      const bool expect = grid.loads(t, req[t].halo, p.x, p.y) || grid.tileOf(p.x, p.y) == t;
      EXPECT_EQ(loaded.count(i) == 1, expect) << "tile " << t << " point " << i;
    }
  }
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    EXPECT_EQ(owned[i], std::isfinite(cloud[i].x) ? 1 : 0) << i;
    if (!std::isfinite(cloud[i].x)) EXPECT_EQ(owners[i], pss::tiles::kNoTile);
  }
  EXPECT_THROW(pss::tiles::TileGrid::cover(summary.lo, summary.hi, 0.0), pss::InvalidInputError);
  EXPECT_THROW(pss::tiles::TileGrid::cover(summary.lo, summary.hi, 1e-6), pss::InvalidInputError);
}

TEST_F(TilesTest, PiecesOfConsecutiveRangesMakeTheSameTiles) {
  // pss_tiles under mpirun: every rank cuts its own range of the input into piece files; the
  // pieces of a tile, read in order, are the tile of one pass, byte for byte.
  const pcl::PointCloud<pcl::PointXYZ> cloud = terrain();
  pss::io::saveCloud(path("t.pcd"), cloud, true);
  pss::io::CloudChunkReader reader(path("t.pcd"));
  ASSERT_TRUE(reader.seekable());
  const pss::tiles::CloudSummary summary = pss::tiles::summarizeCloud(reader, 1000);
  const pss::tiles::TileGrid grid = pss::tiles::TileGrid::cover(summary.lo, summary.hi, 13.0);
  std::vector<pss::tiles::TileRequest> req;
  for (int t = 0; t < grid.count(); ++t) req.push_back({t, 1.5 + 0.5 * (t % 3)});
  pss::tiles::BucketOptions whole;
  whole.chunk = 333;
  whole.owner_path = path("owners.bin");
  const pss::tiles::BucketResult all = pss::tiles::bucketPoints(reader, grid, req, dir_.string(), whole);
  // Three ranges, one of them empty, cut out of order (as ranks finish in any order).
  const std::uint64_t cuts[4] = {0, 1234, 1234, cloud.size()};
  std::vector<std::uint64_t> interior(req.size(), 0), loaded(req.size(), 0);
  for (int piece : {2, 0, 1}) {
    pss::tiles::BucketOptions o = whole;
    o.begin = cuts[piece];
    o.end = piece == 2 ? ~std::uint64_t(0) : cuts[piece + 1];
    o.piece = piece;
    o.owner_path = path("owners." + std::to_string(piece) + ".bin");
    const pss::tiles::BucketResult b = pss::tiles::bucketPoints(reader, grid, req, dir_.string(), o);
    for (std::size_t r = 0; r < req.size(); ++r) interior[r] += b.interior[r], loaded[r] += b.loaded[r];
  }
  EXPECT_EQ(interior, all.interior);
  EXPECT_EQ(loaded, all.loaded);
  auto bytes = [](const std::string& f) {
    std::ifstream in(f, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  };
  EXPECT_EQ(bytes(path("owners.0.bin")) + bytes(path("owners.1.bin")) + bytes(path("owners.2.bin")),
            bytes(path("owners.bin")));
  EXPECT_EQ(bytes(path("owners.1.bin")).size(), 0u);
  for (int t = 0; t < grid.count(); ++t) {
    const std::vector<TilePoint> one = pss::tiles::readTile(dir_.string(), t);
    const std::vector<TilePoint> pieces = pss::tiles::readTile(dir_.string(), t, 3);
    ASSERT_EQ(one.size(), pieces.size()) << "tile " << t;
    EXPECT_EQ(std::memcmp(one.data(), pieces.data(), one.size() * sizeof(TilePoint)), 0) << "tile " << t;
  }
  EXPECT_THROW(pss::tiles::readTile(dir_.string(), 0, 4), pss::IOError);  // no piece 3
}

TEST_F(TilesTest, ChunkedReaderSeeksInBinaryFilesOnly) {
  const pcl::PointCloud<pcl::PointXYZ> cloud = terrain();
  pss::io::saveCloud(path("bin.pcd"), cloud, true);
  pss::io::saveCloud(path("asc.pcd"), cloud, false);
  const std::vector<std::uint8_t> all = chunkedData(path("bin.pcd"), 1 << 20);
  pss::io::CloudChunkReader reader(path("bin.pcd"));
  const std::size_t step = reader.layout().point_step;
  pcl::PCLPointCloud2 c;
  for (std::uint64_t at : {std::uint64_t(2999), std::uint64_t(7), std::uint64_t(0)}) {
    reader.seek(at);
    EXPECT_EQ(reader.position(), at);
    ASSERT_TRUE(reader.read(100, c));
    EXPECT_EQ(std::memcmp(c.data.data(), all.data() + at * step, c.data.size()), 0) << at;
  }
  reader.seek(reader.size());
  EXPECT_FALSE(reader.read(100, c));
  EXPECT_THROW(reader.seek(reader.size() + 1), pss::InvalidInputError);
  pss::io::CloudChunkReader ascii(path("asc.pcd"));
  EXPECT_FALSE(ascii.seekable());
  EXPECT_THROW(ascii.seek(10), pss::InvalidInputError);
}

TEST_F(TilesTest, TemporaryDirectoryIsRemovedAlsoOnFailure) {
  std::string p;
  try {
    pss::tiles::TemporaryDirectory d(dir_.string());
    p = d.path();
    std::ofstream(p + "/x.bin") << "data";
    EXPECT_TRUE(std::filesystem::exists(p + "/x.bin"));
    throw std::runtime_error("fail");
  } catch (const std::runtime_error&) {
  }
  EXPECT_FALSE(p.empty());
  EXPECT_FALSE(std::filesystem::exists(p));
  EXPECT_THROW({ pss::tiles::TemporaryDirectory d(path("no/such/dir")); }, pss::IOError);
}

/** Cuts the cloud of \a file into tiles of \a size and runs \a work on each, widening a tile's
 *  halo as long as it reports needing more (as pss_tiles does); returns the passes it took. */
template <typename Work>
int forEachExactTile(const std::string& file, const std::string& dir, double size, double halo,
                     pss::tiles::BucketOptions o, Work work, pss::tiles::CloudSummary* summary_out = nullptr) {
  pss::io::CloudChunkReader reader(file);
  const pss::tiles::CloudSummary summary = pss::tiles::summarizeCloud(reader, 1 << 20);
  if (summary_out) *summary_out = summary;
  const pss::tiles::TileGrid grid = pss::tiles::TileGrid::cover(summary.lo, summary.hi, size);
  std::vector<pss::tiles::TileRequest> req;
  for (int t = 0; t < grid.count(); ++t) req.push_back({t, halo});
  int passes = 0;
  while (!req.empty() && passes < 10) {
    ++passes;
    pss::tiles::bucketPoints(reader, grid, req, dir, o);
    std::vector<pss::tiles::TileRequest> again;
    for (const auto& q : req) {
      const double need = work(pss::tiles::readTile(dir, q.tile), grid, q.tile, q.halo, summary);
      if (need > q.halo) again.push_back({q.tile, need * 1.05});
    }
    req = again;
  }
  EXPECT_TRUE(req.empty());
  return passes;
}

TEST_F(TilesTest, KthDistancesOfTilesEqualTheWholeCloud) {
  // The terrain's 1 cm coordinates give many equal and nearly equal distances: the tie order
  // of the whole cloud's search must be reproduced.
  const pcl::PointCloud<pcl::PointXYZ> cloud = terrain();
  pss::io::saveCloud(path("t.pcd"), cloud, true);
  for (int k : {8, 16}) {
    pss::SupportSetup setup;
    setup.k = k;
    pss::SampleExtraction ex;
    const pss::SurfaceSamples whole = pss::setupSupports(cloud, nullptr, setup, ex);
    std::map<std::uint64_t, double> expected;  // input index -> radius
    for (std::size_t s = 0; s < ex.kept.size(); ++s) expected[ex.kept[s]] = whole.radii[s];
    for (double size : {3.0, 11.0, 100.0}) {
      std::map<std::uint64_t, double> got;
      bool widened = false;
      forEachExactTile(path("t.pcd"), dir_.string(), size, 0.5, pss::tiles::BucketOptions(),
                       [&](const std::vector<TilePoint>& pts, const pss::tiles::TileGrid& g, int t, double halo,
                           const pss::tiles::CloudSummary& summary) {
                         const pss::tiles::TileKnn r = pss::tiles::kthDistancesOfTile(pts, g, t, halo, k, summary, 2);
                         EXPECT_EQ(r.ambiguous, 0u);
                         if (r.needed_halo > halo) {
                           widened = true;
                           return r.needed_halo;
                         }
                         for (std::size_t a = 0; a < r.index.size(); ++a) got[r.index[a]] = 1.5 * r.kth[a];
                         return 0.0;
                       });
      EXPECT_TRUE(widened || size > 70.0) << "a halo of 0.5 m cannot hold the k-th neighbours";
      ASSERT_EQ(got.size(), expected.size());
      for (const auto& [i, r] : expected) EXPECT_EQ(got[i], r) << "k " << k << " size " << size << " point " << i;
    }
  }
}

TEST_F(TilesTest, ProjectionOfTilesEqualsTheWholeCloud) {
  const pcl::PointCloud<pcl::PointXYZ>::Ptr cloud(new pcl::PointCloud<pcl::PointXYZ>(terrain()));
  pss::io::saveCloud(path("t.pcd"), *cloud, true);
  for (const bool per_point : {false, true}) {
    pss::PSSProjection<pcl::PointXYZ> proj;
    proj.setInputCloud(cloud);
    if (per_point)
      proj.setKSearch(12);
    else
      proj.setSearchRadius(2.5);
    pss::PSSProjectionOptions po;
    po.bias_correction = false;
    po.threads = 2;
    proj.setOptions(po);
    pcl::PointCloud<pcl::PointNormal> expected;
    proj.process(expected);
    const pcl::PointCloud<pcl::PrincipalCurvatures> expected_curv = proj.getPrincipalCurvatures();
    // The whole cloud's radii (in input order, for the tiler) and frame.
    const auto whole = proj.getSurface()->samples();
    std::vector<double> radii(cloud->size(), std::numeric_limits<double>::quiet_NaN());
    std::vector<double> sorted;
    {
      std::size_t s = 0;
      std::vector<double> by_input(whole.size);
      // samples() are in the index's order: map back through the index.
      const auto& order = proj.getSurface()->index().order();
      for (std::size_t k = 0; k < whole.size; ++k) by_input[order[k]] = whole.radius[k];
      for (std::size_t i = 0; i < cloud->size(); ++i)
        if (std::isfinite((*cloud)[i].x)) radii[i] = by_input[s++];
      sorted = by_input;
    }
    std::ofstream(path("radii.bin"), std::ios::binary)
        .write(reinterpret_cast<const char*>(radii.data()), static_cast<std::streamsize>(radii.size() * 8));
    pss::tiles::TileProjectionSettings ts;
    ts.surface.bias_correction = false;
    ts.surface.threads = 2;
    ts.surface.frame.enabled = true;
    ts.surface.frame.typical_radius = proj.getSurface()->typicalRadius();
    ts.surface.frame.min_radius = *std::min_element(sorted.begin(), sorted.end());
    ts.surface.frame.max_radius = *std::max_element(sorted.begin(), sorted.end());
    ts.radius = per_point ? 0.0 : 2.5;
    pss::tiles::BucketOptions o;
    o.support_halo = true;
    o.radius = ts.radius;
    o.margin = 0.1 * ts.surface.frame.typical_radius;
    if (per_point) o.radii_path = path("radii.bin");
    for (double size : {2.0, 9.0, 100.0}) {
      std::size_t checked = 0;
      double first_halo_needed = 0.0;
      const int passes = forEachExactTile(
          path("t.pcd"), dir_.string(), size, 0.01, o,
          [&](const std::vector<TilePoint>& pts, const pss::tiles::TileGrid& g, int t, double halo,
              const pss::tiles::CloudSummary& summary) {
            pss::tiles::TileProjectionSettings s = ts;
            s.surface.frame.lo = summary.lo;
            s.surface.frame.hi = summary.hi;
            const pss::tiles::TileProjection r = pss::tiles::projectTile(pts, g, t, halo, s, summary);
            first_halo_needed = std::max(first_halo_needed, r.needed_halo);
            if (r.needed_halo > halo) return r.needed_halo;
            for (std::size_t a = 0; a < r.index.size(); ++a) {
              EXPECT_EQ(std::memcmp(&r.points[a], &expected[r.index[a]], sizeof(pcl::PointNormal)), 0)
                  << "per-point " << per_point << " size " << size << " point " << r.index[a];
              EXPECT_EQ(std::memcmp(&r.curvatures[a], &expected_curv[r.index[a]], sizeof(pcl::PrincipalCurvatures)), 0);
              EXPECT_EQ(r.status[a], proj.getStatus()[r.index[a]]);
              ++checked;
            }
            return 0.0;
          });
      EXPECT_EQ(checked, cloud->size() - 3);
      // A halo of 1 cm is too small for the drift of these projections: the check must see it.
      if (size < 50.0) {
        EXPECT_GT(passes, 1);
        EXPECT_GT(first_halo_needed, 0.01);
      }
    }
  }
}

}  // namespace
