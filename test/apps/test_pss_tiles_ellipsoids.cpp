// End-to-end tests of pss_tiles ellipsoids: its output is byte for byte pss_ellipsoids' for
// tile sizes from tiny to larger than the cloud and for 1, 2 and 3 ranks (mpirun
// --oversubscribe --allow-run-as-root), on the bundled LIDAR tile (no normals: -no_orient) and
// a synthetic terrain with normals and NaN points (oriented by them); the refused cases (MST
// propagation, unusable normals, too large k, collinear input) and a failing tile fail the run
// with one line and no output.
#include "support/sanitized.h"
#include "tiles_test_support.h"

#include <pss/io/cloud_io.h>

#include <gtest/gtest.h>

#include <pcl/point_types.h>

#include <cmath>
#include <map>
#include <random>

namespace {

using pss::test::readFile;
using pss::test::runTool;
using pss::test::ToolResult;

const std::string kTiles = PSS_TILES_EXE;
const std::string kEllipsoids = PSS_ELLIPSOIDS_EXE;
const std::string kMpirun = PSS_MPIRUN_EXE;

class PssTilesEllipsoidsTest : public ::testing::Test {
protected:
  static std::filesystem::path dir_;
  static void SetUpTestSuite() {
    dir_ = pss::test::makeScratchDir("pss_tiles_ellipsoids_tool");
    pcl::PCLPointCloud2 blob;
    pss::io::loadCloud(std::string(PSS_DATA_DIR) + "/samp11-utm.pcd", blob);
    pss::io::saveCloud((dir_ / "samp11.pcd").string(), blob);  // binary: read in chunks
    // A terrain with a building, organized 60 x 40, with normals and NaN points.
    pcl::PointCloud<pcl::PointNormal> t = pss::test::syntheticTerrain(60, 40, 3, {3, 777, 2000});
    pss::io::saveCloud((dir_ / "terrain.pcd").string(), t, true);
    pss::io::saveCloud((dir_ / "terrain_ascii.pcd").string(), t, false);
    // One zero normal: the estimation then orients by nothing (or MST propagation).
    t[100].normal_x = t[100].normal_y = t[100].normal_z = 0.f;
    pss::io::saveCloud((dir_ / "zero_normal.pcd").string(), t, true);
    // Collinear points: every neighbourhood is degenerate.
    pcl::PointCloud<pcl::PointXYZ> line;
    for (int i = 0; i < 200; ++i) line.push_back(pcl::PointXYZ(0.5f * i, 0.25f * i, 1.0f));
    pss::io::saveCloud((dir_ / "line.pcd").string(), line, true);
  }
  static void TearDownTestSuite() { std::filesystem::remove_all(dir_); }

  /** pss_ellipsoids' output for \a options on \a input (cached). */
  std::string reference(const std::string& input, const std::string& options, const std::string& ext = "pcd") {
    const std::string key = input + "|" + options + "|" + ext;
    auto it = cache_.find(key);
    if (it != cache_.end()) return it->second;
    const std::filesystem::path out = dir_ / ("ref_" + std::to_string(cache_.size()) + "." + ext);
    const ToolResult r = runTool(kEllipsoids, dir_, dir_, PSS_DATA_DIR, "'" + input + "' '" + out.string() + "' " + options);
    EXPECT_EQ(r.code, 0) << r.err;
    return cache_[key] = readFile(out);
  }
  /** pss_tiles ellipsoids on \a ranks ranks (1: without mpirun), one thread per rank (the
   *  output does not depend on it; several threads on many small tiles only add waiting on
   *  this shared machine); returns the output's bytes. */
  std::string tiled(const std::string& input, const std::string& options, int ranks, ToolResult* result = nullptr,
                    const std::string& ext = "pcd", const std::string& env = "") {
    const std::filesystem::path out = pss::test::freshTestDir(dir_) / ("tiled." + ext);
    const std::string args = "ellipsoids '" + input + "' '" + out.string() + "' " + options + " -threads 1";
    ToolResult r = pss::test::runTiles(kTiles, kMpirun, dir_, out.parent_path(), args, ranks, env);
    if (result) *result = r;
    const std::string bytes = readFile(out);
    std::filesystem::remove_all(out.parent_path());
    if (!result) EXPECT_EQ(r.code, 0) << r.err;
    return bytes;
  }
  std::map<std::string, std::string> cache_;
};

std::filesystem::path PssTilesEllipsoidsTest::dir_;

TEST_F(PssTilesEllipsoidsTest, LidarEqualsPssEllipsoidsForAnyTileSizeAndRankCount) {
  const std::string in = (dir_ / "samp11.pcd").string();
  const std::string opt = "-no_orient";  // no normals in the file
  const std::string ref = reference(in, opt);
  ASSERT_GT(ref.size(), 38010u * 60u);
  struct Case {
    double tile;
    int ranks;
  };
  std::vector<Case> cases = {Case{12, 1}, Case{1000, 1}, Case{30, 2}, Case{20, 3}};
  if (pss::test::kSanitized) cases = {Case{30, 1}, Case{40, 3}};
  for (const Case c : cases) {
    const std::string got = tiled(in, opt + " -tile " + std::to_string(c.tile), c.ranks);
    EXPECT_TRUE(got == ref) << "tile " << c.tile << ", " << c.ranks << " ranks: " << got.size() << " vs " << ref.size()
                            << " bytes";
  }
  // Other options: the plain kNN covariance, no symmetrisation, another k.
  const std::string opt2 = "-no_orient -sectors 0 -no_symmetrize -k 10 -coverage 0.5";
  if (!pss::test::kSanitized) EXPECT_TRUE(tiled(in, opt2 + " -tile 40", 1) == reference(in, opt2));
}

TEST_F(PssTilesEllipsoidsTest, SyntheticWithNormalsAndNaNEqualsPssEllipsoids) {
  // Oriented by the input normals (every finite point has one): the defaults.
  for (const std::string name : {"terrain.pcd", "terrain_ascii.pcd"}) {
    if (pss::test::kSanitized && name != "terrain.pcd") continue;  // the corners (sanitized.h)
    const std::string in = (dir_ / name).string();
    const std::string ref = reference(in, "");
    if (name == "terrain.pcd") {
      EXPECT_TRUE(tiled(in, "-tile 2", 1) == ref) << name << ": tiles smaller than a neighbourhood";
      EXPECT_TRUE(tiled(in, "-tile 500", 1) == ref) << "one tile";
    }
    EXPECT_TRUE(tiled(in, "-tile 9 -chunk 500", name == "terrain.pcd" ? 3 : 1) == ref) << name;
  }
  const std::string in = (dir_ / "terrain.pcd").string();
  for (const std::string opt : {"-k 8 -sectors 6 -sector_count 1 -eta 0.3", "-no_symmetrize -scale 1.5 -ascii"})
    if (!pss::test::kSanitized) EXPECT_TRUE(tiled(in, opt + " -tile 6", 2) == reference(in, opt)) << opt;
  // PLY output (assembled in memory, PCL's writer).
  EXPECT_TRUE(tiled(in, "-tile 11", 1, nullptr, "ply") == reference(in, "", "ply"));
  // A zero normal: pss_ellipsoids orients by nothing with -no_orient; so does pss_tiles.
  const std::string zero = (dir_ / "zero_normal.pcd").string();
  EXPECT_TRUE(tiled(zero, "-no_orient -tile 7", 1) == reference(zero, "-no_orient"));
}

TEST_F(PssTilesEllipsoidsTest, RefusedAndBadInputFailWithOneLineAndNoOutput) {
  const std::string lidar = (dir_ / "samp11.pcd").string();
  struct Bad {
    std::string input, options, expect;
    int code;
  };
  for (const Bad& b : {Bad{lidar, "", "has no normals: orienting the normals by MST propagation", 1},
                       Bad{(dir_ / "zero_normal.pcd").string(), "-tile 10", "1 points have no usable normal", 1},
                       Bad{lidar, "-no_orient -k 40000", "needs more than 40000 finite points", 1},
                       Bad{(dir_ / "line.pcd").string(), "-no_orient", "every neighbourhood is collinear", 1},
                       Bad{lidar, "-no_orient -k 2", "-k", 2},
                       Bad{lidar, "-no_orient -coverage 2", "must be at most 1", 2},
                       Bad{(dir_ / "missing.pcd").string(), "-no_orient", "does not exist", 1}}) {
    for (int ranks : {1, 2}) {
      if (ranks == 2 && b.code == 2) continue;  // mpirun is slow to start
      if (ranks == 2 && b.expect.find("MST") == std::string::npos && b.expect.find("usable") == std::string::npos) continue;
      ToolResult r;
      const std::string got = tiled(b.input, b.options, ranks, &r);
      EXPECT_EQ(r.code, b.code) << b.options << " on " << ranks << " ranks: " << r.err;
      EXPECT_TRUE(got.empty()) << "no output file";
      EXPECT_NE(r.err.find("[pss_tiles] error: "), std::string::npos) << r.err;
      EXPECT_NE(r.err.find(b.expect), std::string::npos) << r.err;
      if (ranks == 1) EXPECT_EQ(r.errLines().size(), 1u) << r.err;
    }
  }
  // pss_ellipsoids refuses the collinear input too (it is not a tiling limit).
  const ToolResult e = runTool(kEllipsoids, dir_, dir_, PSS_DATA_DIR, "'" + (dir_ / "line.pcd").string() + "' OUT/l.pcd -no_orient");
  EXPECT_NE(e.code, 0);
  // A failing tile fails the run, on one rank and under mpirun.
  for (int ranks : {1, 2}) {
    ToolResult r;
    EXPECT_TRUE(tiled((dir_ / "terrain.pcd").string(), "-tile 10", ranks, &r, "pcd", "PSS_TILES_FAIL_TILE=5").empty());
    EXPECT_NE(r.code, 0);
    EXPECT_NE(r.err.find("[pss_tiles] error: tile 5: injected failure"), std::string::npos) << r.err;
  }
}

TEST_F(PssTilesEllipsoidsTest, HelpNamesTheOperation) {
  const ToolResult r = runTool(kTiles, dir_, dir_, PSS_DATA_DIR, "-h");
  EXPECT_EQ(r.code, 0);
  const std::string all = r.out + r.err;
  EXPECT_NE(all.find("pss_tiles ellipsoids input.{pcd,ply}"), std::string::npos) << all;
  EXPECT_NE(all.find("-no_orient"), std::string::npos);
}

}  // namespace
