// End-to-end tests of pss_tiles: its output is byte for byte pss_project's for tile sizes
// from tiny to larger than the cloud and for 1, 2 and 3 ranks (mpirun --oversubscribe
// --allow-run-as-root), on the bundled LIDAR tile and a synthetic terrain; bad input and a
// failing or crashing rank fail the run with no output and no tile directory left.
#include "support/sanitized.h"
#include "tiles_test_support.h"

#include <pss/io/cloud_io.h>

#include <gtest/gtest.h>

#include <pcl/conversions.h>
#include <pcl/point_types.h>

#include <cmath>
#include <random>

namespace {

using pss::test::readFile;
using pss::test::runTool;
using pss::test::ToolResult;

const std::string kTiles = PSS_TILES_EXE;
const std::string kProject = PSS_PROJECT_EXE;
const std::string kMpirun = PSS_MPIRUN_EXE;

class PssTilesTest : public ::testing::Test {
protected:
  static std::filesystem::path dir_;
  static void SetUpTestSuite() {
    dir_ = pss::test::makeScratchDir("pss_tiles_tool");
    // The LIDAR tile as a binary PCD (read in chunks; the bundled file is binary_compressed).
    pcl::PCLPointCloud2 blob;
    pss::io::loadCloud(std::string(PSS_DATA_DIR) + "/samp11-utm.pcd", blob);
    pss::io::saveCloud((dir_ / "samp11.pcd").string(), blob);
    {
      // Its first 6000 points and a cloud too small for radii chosen from
      // the data (12 points, selectScales takes 13).
      pcl::PointCloud<pcl::PointXYZ> all, part, tiny;
      pcl::fromPCLPointCloud2(blob, all);
      for (std::size_t i = 0; i < 6000 && i < all.size(); ++i) part.push_back(all[i]);
      for (std::size_t i = 0; i < 12; ++i) tiny.push_back(all[i * 100]);
      pss::io::saveCloud((dir_ / "samp11_part.pcd").string(), part, true);
      pss::io::saveCloud((dir_ / "tiny.pcd").string(), tiny, true);
    }
    // A synthetic terrain with a building, organized 70 x 50, with normals and NaN points.
    const pcl::PointCloud<pcl::PointNormal> t = pss::test::syntheticTerrain(70, 50, 11, {3, 777, 3000});
    pss::io::saveCloud((dir_ / "terrain.pcd").string(), t, true);
    pss::io::saveCloud((dir_ / "terrain_ascii.pcd").string(), t, false);
    // The terrain with 30 copies of one point: 31 coincide (radii chosen from the data: zero
    // before the median of all positive radii).
    pcl::PointCloud<pcl::PointNormal> d = t;
    for (int c = 0; c < 30; ++c) d.push_back(t[1234]);
    pss::io::saveCloud((dir_ / "terrain_dup.pcd").string(), d, true);
  }
  static void TearDownTestSuite() { std::filesystem::remove_all(dir_); }

  /** pss_project's output for \a options on \a input (cached). */
  std::string reference(const std::string& input, const std::string& options, const std::string& ext = "pcd") {
    const std::string key = input + "|" + options + "|" + ext;
    auto it = cache_.find(key);
    if (it != cache_.end()) return it->second;
    const std::filesystem::path out = dir_ / ("ref_" + std::to_string(cache_.size()) + "." + ext);
    const ToolResult r = runTool(kProject, dir_, dir_, PSS_DATA_DIR, "'" + input + "' '" + out.string() + "' " + options);
    EXPECT_EQ(r.code, 0) << r.err;
    return cache_[key] = readFile(out);
  }
  /** pss_tiles on \a ranks ranks (1: without mpirun); returns the output's bytes. */
  std::string tiled(const std::string& input, const std::string& options, int ranks, ToolResult* result = nullptr,
                    const std::string& ext = "pcd", const std::string& env = "") {
    const std::filesystem::path out = pss::test::freshTestDir(dir_) / ("tiled." + ext);
    // Ranks bring the parallelism under mpirun: one thread each (the output does not depend on it).
    const std::string args =
        "project '" + input + "' '" + out.string() + "' " + options + (ranks > 1 ? " -threads 1" : "");
    ToolResult r = pss::test::runTiles(kTiles, kMpirun, dir_, out.parent_path(), args, ranks, env);
    if (result) *result = r;
    const std::string bytes = readFile(out);
    std::filesystem::remove_all(out.parent_path());
    if (!result) EXPECT_EQ(r.code, 0) << r.err;
    return bytes;
  }
  std::map<std::string, std::string> cache_;
};

std::filesystem::path PssTilesTest::dir_;

TEST_F(PssTilesTest, LidarGlobalRadiusEqualsPssProjectForAnyTileSizeAndRankCount) {
  const std::string in = (dir_ / "samp11.pcd").string();
  const std::string opt = "-radius 3 -no_bias_correction";
  const std::string ref = reference(in, opt);
  ASSERT_GT(ref.size(), 38010u * 48u);
  struct Case {
    double tile;
    int ranks;
  };
  std::vector<Case> cases = {Case{5, 1}, Case{25, 1}, Case{1000, 1}, Case{10, 2}, Case{7, 3}, Case{40, 3}};
  if (pss::test::kSanitized) cases = {Case{5, 1}, Case{7, 3}};  // the corners (sanitized.h)
  for (const Case c : cases) {
    const std::string got = tiled(in, opt + " -tile " + std::to_string(c.tile), c.ranks);
    EXPECT_TRUE(got == ref) << "tile " << c.tile << ", " << c.ranks << " ranks: " << got.size() << " vs " << ref.size()
                            << " bytes";
  }
  // The bundled binary_compressed file itself (read whole, then tiled).
  EXPECT_TRUE(tiled(std::string(PSS_DATA_DIR) + "/samp11-utm.pcd", opt + " -tile 30", 1) == ref);
}

TEST_F(PssTilesTest, LidarPerPointRadiiEqualPssProject) {
  const std::string in = (dir_ / "samp11.pcd").string();
  const std::string opt = "-k 16 -no_bias_correction -no_curvature -operator simple";
  const std::string ref = reference(in, opt);
  EXPECT_TRUE(tiled(in, opt + " -tile 12", 1) == ref);
  EXPECT_TRUE(tiled(in, opt + " -tile 30", 3) == ref);
  if (!pss::test::kSanitized) EXPECT_TRUE(tiled(in, opt + " -tile 500", 2) == ref);
}

TEST_F(PssTilesTest, SyntheticWithNormalsNaNAndOrganizedEqualsPssProject) {
  // Normals on every finite point: the bias correction (the default) is exact too.
  for (const std::string name : {"terrain.pcd", "terrain_ascii.pcd"}) {
    const std::string in = (dir_ / name).string();
    for (const std::string opt : {"-radius 2.5", "-k 10 -drop_failed", "-radius 3 -ascii -no_curvature"}) {
      const std::string ref = reference(in, opt);
      // Under the sanitizers (sanitized.h) the tiny tiles run with the first options only.
      if (!pss::test::kSanitized || opt == "-radius 2.5") EXPECT_TRUE(tiled(in, opt + " -tile 3", 1) == ref) << name << " " << opt;
      EXPECT_TRUE(tiled(in, opt + " -tile 17 -chunk 500", name == "terrain.pcd" ? 2 : 1) == ref) << name << " " << opt;
    }
  }
  // PLY output (assembled in memory, PCL's writer).
  const std::string in = (dir_ / "terrain.pcd").string();
  EXPECT_TRUE(tiled(in, "-radius 2.5 -tile 20", 1, nullptr, "ply") == reference(in, "-radius 2.5", "ply"));
}

TEST_F(PssTilesTest, BadInputFailsWithOneLineAndNoOutput) {
  const std::string in = (dir_ / "samp11.pcd").string();
  struct Bad {
    std::string input, options, expect;
    int code;
  };
  for (const Bad& b : {Bad{(dir_ / "tiny.pcd").string(), "-no_bias_correction", "needs at least 13 points, got 12", 1},
                       Bad{in, "-radius 3 -no_bias_correction -tile 0", "must be positive", 2},
                       Bad{(dir_ / "missing.pcd").string(), "-radius 3", "does not exist", 1},
                       Bad{in, "-radius 3", "pass -no_bias_correction", 1},
                       Bad{in, "-k 40000 -no_bias_correction", "needs at least 40001", 1},
                       Bad{in, "-radius 0.01 -no_bias_correction -tile 50", "all 38010 points failed", 1}}) {
    for (int ranks : {1, 2}) {
      if (ranks == 2 && b.code == 2) continue;  // mpirun is slow to start
      if (ranks == 2 && b.code == 1 && b.expect != "pass -no_bias_correction" && b.expect != "all 38010 points failed" &&
          b.expect != "needs at least 13 points, got 12")
        continue;
      ToolResult r;
      const std::string got = tiled(b.input, b.options, ranks, &r);
      EXPECT_EQ(r.code, b.code) << b.options << " on " << ranks << " ranks: " << r.err;
      EXPECT_TRUE(got.empty()) << "no output file";
      EXPECT_NE(r.err.find("[pss_tiles] error: "), std::string::npos) << r.err;
      EXPECT_NE(r.err.find(b.expect), std::string::npos) << r.err;
      if (ranks == 1) EXPECT_EQ(r.errLines().size(), 1u) << r.err;
    }
  }
  // An unknown operation.
  const ToolResult r = runTool(kTiles, dir_, dir_, PSS_DATA_DIR, "frobnicate '" + in + "' OUT/x.pcd -radius 3");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("unknown operation 'frobnicate'"), std::string::npos) << r.err;
}

TEST_F(PssTilesTest, LidarDefaultRadiiEqualPssProjectForAnyTileSizeAndRankCount) {
  // Radii chosen from the data (no -radius, no -k: pss_project's default), on the first 6000
  // points of the LIDAR tile (sparse: d_64 is several metres): tiles far smaller than the halos
  // the radii need (the halo check widens them), to one tile holding everything.
  const std::string in = (dir_ / "samp11_part.pcd").string();
  const std::string opt = "-no_bias_correction -no_curvature -operator simple";
  const std::string ref = reference(in, opt);
  ASSERT_GT(ref.size(), 6000u * 16u);
  struct Case {
    double tile;
    int ranks;
  };
  std::vector<Case> cases = {Case{15, 1}, Case{30, 2}, Case{20, 3}, Case{1000, 1}};
  if (pss::test::kSanitized) cases = {Case{20, 3}, Case{1000, 1}};
  for (const Case c : cases) {
    const std::string got = tiled(in, opt + " -tile " + std::to_string(c.tile), c.ranks);
    EXPECT_TRUE(got == ref) << "tile " << c.tile << ", " << c.ranks << " ranks: " << got.size() << " vs " << ref.size()
                            << " bytes";
  }
}

TEST_F(PssTilesTest, SyntheticDefaultRadiiWithNormalsEqualPssProject) {
  // Radii chosen from the data and the bias correction from the sample normals (both
  // pss_project's defaults), NaN points, organized input.
  const std::string in = (dir_ / "terrain.pcd").string();
  const std::string ref = reference(in, "");
  std::vector<std::pair<double, int>> cases = {{8, 1}, {17, 2}, {12, 3}, {1000, 1}};
  if (pss::test::kSanitized) cases = {{12, 3}, {1000, 1}};
  for (const auto& c : cases)
    EXPECT_TRUE(tiled(in, "-tile " + std::to_string(c.first), c.second) == ref) << "tile " << c.first << ", " << c.second
                                                                                 << " ranks";
}

TEST_F(PssTilesTest, DuplicatedPointsGetTheMedianRadiusOfAllTiles) {
  const std::string in = (dir_ / "terrain_dup.pcd").string();
  const std::string opt = "-no_bias_correction -no_curvature";
  const std::string ref = reference(in, opt);
  EXPECT_TRUE(tiled(in, opt + " -tile 9", 2) == ref);
  if (!pss::test::kSanitized) EXPECT_TRUE(tiled(in, opt + " -tile 1000", 1) == ref);
}

TEST_F(PssTilesTest, HelpSaysTheDefaultRadiiAreTiled) {
  const ToolResult r = runTool(kTiles, dir_, dir_, PSS_DATA_DIR, "-h");
  EXPECT_EQ(r.code, 0);
  const std::string all = r.out + r.err;
  EXPECT_NE(all.find("or neither (radii\n  chosen from the data"), std::string::npos) << all;
  EXPECT_NE(all.find("the 10th and 2 x that to the 64th"), std::string::npos) << all;  // the selection's defaults
}

TEST_F(PssTilesTest, FailingOrCrashingRankFailsTheRunWithoutOutput) {
  const std::string in = (dir_ / "samp11.pcd").string();
  const std::string opt = "-radius 3 -no_bias_correction -tile 10";
  for (int ranks : {1, 3}) {
    ToolResult r;
    EXPECT_TRUE(tiled(in, opt, ranks, &r, "pcd", "PSS_TILES_FAIL_TILE=17").empty());
    EXPECT_NE(r.code, 0);
    EXPECT_NE(r.err.find("[pss_tiles] error: tile 17: injected failure"), std::string::npos) << r.err;
  }
  // A rank that dies (abort) mid-run, a worker or rank 0 itself: mpirun ends the others; no
  // output, no tile directory (the survivors remove it).
  for (const char* env : {"PSS_TILES_ABORT_RANK=1", "PSS_TILES_ABORT_RANK=0"}) {
    ToolResult r;
    EXPECT_TRUE(tiled(in, opt, 2, &r, "pcd", env).empty()) << env;
    EXPECT_NE(r.code, 0) << env;
  }
}

}  // namespace
