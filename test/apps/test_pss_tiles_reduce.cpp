// End-to-end tests of pss_tiles reduce and resample (issue 16): per-tile pss_reduce and
// pss_resample with ownership by interior. Not exact by design, so the tests check
//  - determinism: the same bytes on 1, 2 and 3 ranks (mpirun --oversubscribe
//    --allow-run-as-root) for a tile size;
//  - one tile holding the whole cloud gives pss_reduce's / pss_resample's bytes (the global
//    parameters are the whole cloud's);
//  - closeness to the untiled tool on the bundled LIDAR tile and a synthetic terrain: Delta
//    (the seed's measure, as bench_floaters: every input point projected onto the point set
//    surface of the output, by pss_project -query with the output's own supports), over all
//    points and over the points within one halo of a seam, and the output count; printed as
//    [ measured ] lines, asserted within 1.25 x Delta and 5 % of the count of the untiled run;
//  - refused and bad input: one line, non-zero exit, no output.
#include "support/sanitized.h"
#include "tiles_test_support.h"

#include <pss/common/point_types.h>
#include <pss/io/cloud_io.h>

#include <gtest/gtest.h>

#include <pcl/point_types.h>

#include <cmath>
#include <cstdio>
#include <random>

namespace {

using pss::test::readFile;
using pss::test::runTool;
using pss::test::ToolResult;

const std::string kTiles = PSS_TILES_EXE;
const std::string kReduce = PSS_REDUCE_EXE;
const std::string kResample = PSS_RESAMPLE_EXE;
const std::string kProject = PSS_PROJECT_EXE;
const std::string kMpirun = PSS_MPIRUN_EXE;

/** Delta of a surface over the input points: mean |x - P(x)| over all finite input points
 *  that project, and over those within `band` of a seam line of the tile grid. */
struct Delta {
  double all = 0.0, seams = 0.0;
  std::size_t points = 0, seam_points = 0, failed = 0;
};

class PssTilesReduceTest : public ::testing::Test {
protected:
  static std::filesystem::path dir_;
  static void SetUpTestSuite() {
    dir_ = pss::test::makeScratchDir("pss_tiles_reduce_tool");
    pcl::PointCloud<pcl::PointXYZ> lidar;
    pss::io::loadCloud(std::string(PSS_DATA_DIR) + "/samp11-utm.pcd", lidar);
    pss::io::saveCloud((dir_ / "samp11.pcd").string(), lidar, true);  // binary: read in chunks
    pcl::PointCloud<pcl::PointXYZ> third;
    for (std::size_t i = 0; i < lidar.size(); i += 3) third.push_back(lidar[i]);
    pss::io::saveCloud((dir_ / "samp11_third.pcd").string(), third, true);
    // A terrain with a building, 90 x 60, with normals and NaN points.
    const pcl::PointCloud<pcl::PointNormal> t = pss::test::syntheticTerrain(90, 60, 5, {3, 777, 2000}, 30, 50, 20, 40);
    pss::io::saveCloud((dir_ / "terrain.pcd").string(), t, true);
    // Own supports: refused.
    pcl::PointCloud<pss::PointRadius> r;
    for (int i = 0; i < 100; ++i) {
      pss::PointRadius p;
      p.x = float(i % 10), p.y = float(i / 10), p.z = 0.f, p.normal_x = p.normal_y = 0.f, p.normal_z = 1.f, p.radius = 2.f;
      r.push_back(p);
    }
    pss::io::saveCloud((dir_ / "radius.pcd").string(), r, true);
  }
  static void TearDownTestSuite() { std::filesystem::remove_all(dir_); }

  /** \a exe on "input output options"; the output's path (empty on failure). */
  std::filesystem::path untiled(const std::string& exe, const std::string& input, const std::string& options) {
    const std::filesystem::path out = dir_ / ("untiled_" + std::to_string(count_++) + ".pcd");
    const ToolResult r = runTool(exe, dir_, dir_, PSS_DATA_DIR, "'" + input + "' '" + out.string() + "' " + options + " -threads 1");
    EXPECT_EQ(r.code, 0) << r.err;
    return r.code == 0 ? out : std::filesystem::path();
  }
  /** pss_tiles \a op on \a ranks ranks (1: without mpirun), one thread per rank; returns the
   *  output's bytes and keeps a copy at \a keep (when given). */
  std::string tiled(const std::string& op, const std::string& input, const std::string& options, int ranks,
                    ToolResult* result = nullptr, const std::filesystem::path& keep = {}, const std::string& env = "") {
    const std::filesystem::path out = pss::test::freshTestDir(dir_) / "tiled.pcd";
    const std::string args = op + " '" + input + "' '" + out.string() + "' " + options + " -threads 1";
    ToolResult r = pss::test::runTiles(kTiles, kMpirun, dir_, out.parent_path(), args, ranks, env);
    if (result) *result = r;
    const std::string bytes = readFile(out);
    if (!keep.empty() && !bytes.empty()) std::filesystem::copy_file(out, keep, std::filesystem::copy_options::overwrite_existing);
    std::filesystem::remove_all(out.parent_path());
    if (!result) EXPECT_EQ(r.code, 0) << r.err;
    return bytes;
  }
  /** The halo a run printed ("..., halo H"). */
  static double haloOf(const std::string& out) {
    const std::size_t p = out.rfind("halo ");
    return p == std::string::npos ? 0.0 : std::atof(out.c_str() + p + 5);
  }
  /** Delta of the point set surface of \a surface over the points of \a input; seams: the
   *  lines of the tile grid of edge \a tile from the finite points' smallest x and y. */
  Delta delta(const std::filesystem::path& surface, const std::string& input, double tile, double band) {
    const std::filesystem::path proj = dir_ / "projected.pcd";
    const ToolResult r = runTool(kProject, dir_, dir_, PSS_DATA_DIR,
                                 "'" + surface.string() + "' '" + proj.string() + "' -query '" + input + "' -no_curvature");
    EXPECT_EQ(r.code, 0) << r.err;
    pcl::PointCloud<pcl::PointXYZ> in, on;
    pss::io::loadCloud(input, in);
    pss::io::loadCloud(proj.string(), on);
    std::filesystem::remove(proj);
    Delta d;
    if (in.size() != on.size()) {
      ADD_FAILURE() << "projection of " << in.size() << " points has " << on.size();
      return d;
    }
    double x0 = 1e300, y0 = 1e300, x1 = -1e300, y1 = -1e300;
    for (const auto& p : in)
      if (std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z))
        x0 = std::min<double>(x0, p.x), y0 = std::min<double>(y0, p.y), x1 = std::max<double>(x1, p.x), y1 = std::max<double>(y1, p.y);
    auto nearSeam = [&](double v, double lo, double hi) {
      const double k = std::round((v - lo) / tile);
      const double line = lo + k * tile;
      return line > lo && line < hi && std::abs(v - line) <= band;
    };
    for (std::size_t i = 0; i < in.size(); ++i) {
      const auto& p = in[i];
      if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z)) continue;
      const auto& q = on[i];
      if (!std::isfinite(q.x) || !std::isfinite(q.y) || !std::isfinite(q.z)) {
        ++d.failed;
        continue;
      }
      const double e = (p.getVector3fMap() - q.getVector3fMap()).cast<double>().norm();
      d.all += e;
      ++d.points;
      if (nearSeam(p.x, x0, x1) || nearSeam(p.y, y0, y1)) d.seams += e, ++d.seam_points;
    }
    if (d.points) d.all /= double(d.points);
    if (d.seam_points) d.seams /= double(d.seam_points);
    return d;
  }
  /** Untiled against tiled (\a tile, 1 rank): prints the [ measured ] line and asserts the
   *  tolerances (Delta within 1.25 x over all points and near the seams, count within 5 %,
   *  projections that fail at most 1.25 x as many plus 1 % of the points). */
  void compare(const std::string& name, const std::string& op, const std::string& exe, const std::string& input,
               const std::string& options, double tile) {
    const std::filesystem::path ref = untiled(exe, input, options);
    ASSERT_FALSE(ref.empty());
    const std::filesystem::path mine = dir_ / ("tiled_" + std::to_string(count_++) + ".pcd");
    ToolResult r;
    ASSERT_FALSE(tiled(op, input, options + " -tile " + std::to_string(tile), 1, &r, mine).empty()) << r.err;
    const double halo = haloOf(r.out);
    ASSERT_GT(halo, 0.0) << r.out;
    pcl::PointCloud<pcl::PointXYZ> a, b, in;
    pss::io::loadCloud(ref.string(), a);
    pss::io::loadCloud(mine.string(), b);
    pss::io::loadCloud(input, in);
    const Delta du = delta(ref, input, tile, halo), dt = delta(mine, input, tile, halo);
    std::printf("[ measured ] %s %s tile=%g halo=%.4g: count untiled=%zu tiled=%zu (%+.2f %%); delta_avg untiled=%.4g "
                "tiled=%.4g (x%.3f); near seams (%zu points within one halo) untiled=%.4g tiled=%.4g (x%.3f); failed "
                "untiled=%zu tiled=%zu\n",
                op.c_str(), name.c_str(), tile, halo, a.size(), b.size(), 100.0 * (double(b.size()) / double(a.size()) - 1.0),
                du.all, dt.all, dt.all / du.all, dt.seam_points, du.seams, dt.seams, dt.seams / du.seams, du.failed, dt.failed);
    EXPECT_LE(std::abs(double(b.size()) - double(a.size())), 0.05 * double(a.size())) << name;
    EXPECT_LE(dt.all, 1.25 * du.all) << name;
    EXPECT_GT(dt.seam_points, in.size() / 20) << name << ": the seams' band holds too few points to measure";
    EXPECT_LE(dt.seams, 1.25 * du.seams) << name;
    EXPECT_LE(double(dt.failed), 1.25 * double(du.failed) + 0.01 * double(in.size())) << name;
  }
  int count_ = 0;
};

std::filesystem::path PssTilesReduceTest::dir_;

TEST_F(PssTilesReduceTest, ReduceIsTheSameOnAnyRankCountAndOneTileIsPssReduce) {
  const std::string lidar = (dir_ / "samp11.pcd").string(), terrain = (dir_ / "terrain.pcd").string();
  const std::string one = tiled("reduce", lidar, "-tile 60", 1);
  ASSERT_GT(one.size(), 300u * 60u);
  EXPECT_TRUE(tiled("reduce", lidar, "-tile 60", 2) == one) << "2 ranks";
  if (!pss::test::kSanitized) EXPECT_TRUE(tiled("reduce", lidar, "-tile 60", 3) == one) << "3 ranks";
  const std::string t1 = tiled("reduce", terrain, "-ratio 0.02 -tile 25", 1);
  ASSERT_FALSE(t1.empty());
  EXPECT_TRUE(tiled("reduce", terrain, "-ratio 0.02 -tile 25", 3) == t1) << "3 ranks, with normals and NaN points";
  // One tile: the whole cloud, the same global target: pss_reduce's bytes (no NaN points).
  EXPECT_TRUE(tiled("reduce", lidar, "-tile 1000", 1) == readFile(untiled(kReduce, lidar, "")));
  EXPECT_TRUE(tiled("reduce", lidar, "-target 200 -k 12 -tile 1000", 1) == readFile(untiled(kReduce, lidar, "-target 200 -k 12")));
}

TEST_F(PssTilesReduceTest, ResampleIsTheSameOnAnyRankCountAndOneTileIsPssResample) {
  const std::string terrain = (dir_ / "terrain.pcd").string();
  const std::string opt = "-rho 0.6 -initial 1000";
  const std::string one = tiled("resample", terrain, opt + " -tile 30", 1);
  ASSERT_GT(one.size(), 100u * 28u);
  EXPECT_TRUE(tiled("resample", terrain, opt + " -tile 30", 2) == one) << "2 ranks";
  if (!pss::test::kSanitized) EXPECT_TRUE(tiled("resample", terrain, opt + " -tile 30", 3) == one) << "3 ranks";
  // One tile with the same lfs_min (pss_resample's median spacing is a seeded subset's, the
  // tiles' that of every point): pss_resample's bytes.
  const std::string third = (dir_ / "samp11_third.pcd").string();
  if (!pss::test::kSanitized)
    EXPECT_TRUE(tiled("resample", third, "-rho 0.8 -initial 500 -lfs_min 3 -tile 1000", 1) ==
                readFile(untiled(kResample, third, "-rho 0.8 -initial 500 -lfs_min 3")));
}

TEST_F(PssTilesReduceTest, ReduceIsCloseToPssReduce) {
  compare("samp11 (LIDAR, 38010 points)", "reduce", kReduce, (dir_ / "samp11.pcd").string(), "", 60.0);
  compare("terrain (5400 points, normals)", "reduce", kReduce, (dir_ / "terrain.pcd").string(), "-ratio 0.03", 25.0);
}

TEST_F(PssTilesReduceTest, ResampleIsCloseToPssResample) {
  if (pss::test::kSanitized) GTEST_SKIP() << "the floaters take too long under the sanitizers";
  compare("samp11 every 3rd point (LIDAR, 12670 points)", "resample", kResample, (dir_ / "samp11_third.pcd").string(),
          "-rho 0.8 -initial 1000 -lfs_max 8", 80.0);
  compare("terrain (5400 points, normals)", "resample", kResample, (dir_ / "terrain.pcd").string(),
          "-rho 0.8 -initial 500 -lfs_max 5", 30.0);
}

TEST_F(PssTilesReduceTest, RefusedAndBadInputFailWithOneLineAndNoOutput) {
  const std::string lidar = (dir_ / "samp11.pcd").string();
  struct Bad {
    std::string op, input, options, expect;
    int code;
  };
  for (const Bad& b : {Bad{"reduce", lidar, "-target 40000", "option -target: 40000 is above the 38010 finite points", 1},
                       Bad{"reduce", lidar, "-labels l.pcd", "option -labels", 2},
                       Bad{"reduce", lidar, "-target 10 -ratio 0.1", "exclude each other", 2},
                       Bad{"reduce", lidar, "-ratio 2", "must be in (0, 1]", 2},
                       Bad{"resample", lidar, "-lfs_min 2 -lfs_max 1", "is above", 2},
                       Bad{"resample", lidar, "-rho 0", "-rho", 2},
                       Bad{"reduce", lidar, "-halo -1", "-halo", 2},
                       Bad{"resample", (dir_ / "radius.pcd").string(), "", "has its own radius or ellipsoid supports", 1},
                       Bad{"reduce", (dir_ / "missing.pcd").string(), "", "does not exist", 1}}) {
    ToolResult r;
    const std::string got = tiled(b.op, b.input, b.options, 1, &r);
    EXPECT_EQ(r.code, b.code) << b.op << " " << b.options << ": " << r.err;
    EXPECT_TRUE(got.empty()) << "no output file";
    EXPECT_NE(r.err.find("[pss_tiles] error: "), std::string::npos) << r.err;
    EXPECT_NE(r.err.find(b.expect), std::string::npos) << r.err;
    EXPECT_EQ(r.errLines().size(), 1u) << r.err;
  }
  // A failing tile fails the run, on one rank and under mpirun.
  for (int ranks : {1, 2}) {
    ToolResult r;
    EXPECT_TRUE(tiled("reduce", (dir_ / "terrain.pcd").string(), "-tile 20", ranks, &r, {}, "PSS_TILES_FAIL_TILE=2").empty());
    EXPECT_NE(r.code, 0);
    EXPECT_NE(r.err.find("[pss_tiles] error: tile 2: injected failure"), std::string::npos) << r.err;
  }
}

TEST_F(PssTilesReduceTest, HelpNamesTheOperations) {
  const ToolResult r = runTool(kTiles, dir_, dir_, PSS_DATA_DIR, "-h");
  EXPECT_EQ(r.code, 0);
  const std::string all = r.out + r.err;
  EXPECT_NE(all.find("pss_tiles reduce input.{pcd,ply}"), std::string::npos) << all;
  EXPECT_NE(all.find("pss_tiles resample input.{pcd,ply}"), std::string::npos) << all;
  EXPECT_NE(all.find("-halo"), std::string::npos);
}

}  // namespace
