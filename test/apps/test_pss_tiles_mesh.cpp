// End-to-end tests of pss_tiles mesh: its mesh file is byte for byte pss_mesh's (same vertices,
// same triangles, same order) for tile sizes from tiny to larger than the cloud and for 1, 2
// and 3 ranks (mpirun --oversubscribe --allow-run-as-root), on a synthetic torus with normals
// and the bundled sphere scan; closed models stay closed; refused cases fail with one line and
// no output.
#include "support/sanitized.h"
#include "tiles_test_support.h"

#include <pss/io/cloud_io.h>

#include <gtest/gtest.h>

#include <pcl/point_types.h>

#include <cmath>
#include <limits>
#include <map>

namespace {

using pss::test::readFile;
using pss::test::runTool;
using pss::test::ToolResult;

const std::string kTiles = PSS_TILES_EXE;
const std::string kMesh = PSS_MESH_EXE;
const std::string kMpirun = PSS_MPIRUN_EXE;

/** Whether a tool's report says its mesh has no open edge (and none in three triangles). */
bool isClosed(const std::string& out) {
  return out.find("closed") != std::string::npos && out.find("boundary edges") == std::string::npos &&
         out.find("more than two triangles") == std::string::npos;
}

class PssTilesMeshTest : public ::testing::Test {
protected:
  static std::filesystem::path dir_;
  static void SetUpTestSuite() {
    dir_ = pss::test::makeScratchDir("pss_tiles_mesh_tool");
    // A torus (R = 1, r = 0.4) on a jittered parameter grid with outward normals, off the
    // origin, with NaN points, as a binary PCD (read in chunks, cut by every rank under mpirun).
    pcl::PointCloud<pcl::PointNormal> c;
    const int nu = 72, nv = 24;
    for (int i = 0; i < nu; ++i)
      for (int j = 0; j < nv; ++j) {
        const double u = 2 * M_PI * (i + 0.3 * std::sin(7.0 * j + i)) / nu;
        const double v = 2 * M_PI * (j + 0.3 * std::cos(5.0 * i + j)) / nv;
        const Eigen::Vector3d n(std::cos(u) * std::cos(v), std::sin(u) * std::cos(v), std::sin(v));
        const Eigen::Vector3d p = Eigen::Vector3d(std::cos(u), std::sin(u), 0.0) + 0.4 * n + Eigen::Vector3d(100.0, -30.0, 5.0);
        pcl::PointNormal q;
        q.x = float(p.x()), q.y = float(p.y()), q.z = float(p.z());
        q.normal_x = float(n.x()), q.normal_y = float(n.y()), q.normal_z = float(n.z());
        q.curvature = 0.0f;
        c.push_back(q);
      }
    // NaN points, the first among them: the searches' origin is the first finite point.
    for (int k : {0, 500}) c[k].x = c[k].y = c[k].z = std::numeric_limits<float>::quiet_NaN();
    c.is_dense = false;
    pss::io::saveCloud((dir_ / "torus.pcd").string(), c, true);
  }
  static void TearDownTestSuite() { std::filesystem::remove_all(dir_); }

  /** pss_mesh's output for \a options on \a input (cached). */
  std::string reference(const std::string& input, const std::string& options, const std::string& ext = "ply",
                        bool closed = true) {
    const std::string key = input + "|" + options + "|" + ext;
    auto it = cache_.find(key);
    if (it != cache_.end()) return it->second;
    const std::filesystem::path out = dir_ / ("ref_" + std::to_string(cache_.size()) + "." + ext);
    const ToolResult r = runTool(kMesh, dir_, dir_, PSS_DATA_DIR, "'" + input + "' '" + out.string() + "' " + options);
    EXPECT_EQ(r.code, 0) << r.err;
    if (closed) EXPECT_TRUE(isClosed(r.out)) << r.out;
    return cache_[key] = readFile(out);
  }
  /** pss_tiles mesh on \a ranks ranks (1: without mpirun); returns the output's bytes. */
  std::string tiled(const std::string& input, const std::string& options, int ranks, ToolResult* result = nullptr,
                    const std::string& ext = "ply", const std::string& env = "", bool closed = true) {
    const std::filesystem::path out = pss::test::freshTestDir(dir_) / ("tiled." + ext);
    // One thread: the output does not depend on it, and OpenMP's waits cost more than these
    // small tiles' work on a loaded machine.
    const std::string args = "mesh '" + input + "' '" + out.string() + "' " + options + " -threads 1";
    ToolResult r = pss::test::runTiles(kTiles, kMpirun, dir_, out.parent_path(), args, ranks, env);
    if (result) *result = r;
    const std::string bytes = readFile(out);
    std::filesystem::remove_all(out.parent_path());
    if (!result) {
      EXPECT_EQ(r.code, 0) << r.err;
      // Welded: the tiles' seams leave no open edge on the closed models.
      if (closed) EXPECT_TRUE(isClosed(r.out)) << r.out;
    }
    return bytes;
  }
  std::map<std::string, std::string> cache_;
};

std::filesystem::path PssTilesMeshTest::dir_;

struct Case {
  double tile;
  int ranks;
};

TEST_F(PssTilesMeshTest, TorusEqualsPssMeshForAnyTileSizeAndRankCount) {
  const std::string in = (dir_ / "torus.pcd").string();
  // Per-point radii and the cell size from the data (pss_mesh's defaults: both global
  // statistics), bias-corrected projected vertices; then a global radius on the plain
  // surface with -grid_res, as VTK.
  const std::string opt = "-k 12";
  const std::string ref = reference(in, opt);
  ASSERT_GT(ref.size(), 4000u * 24u);
  std::vector<Case> cases = {Case{0.2, 1}, Case{0.7, 2}, Case{10, 3}};
  if (pss::test::kSanitized) cases = {Case{0.7, 2}};
  for (const Case c : cases) {
    const std::string got = tiled(in, opt + " -tile " + std::to_string(c.tile), c.ranks);
    EXPECT_TRUE(got == ref) << "tile " << c.tile << ", " << c.ranks << " ranks: " << got.size() << " vs " << ref.size()
                            << " bytes";
  }
  const std::string opt2 = "-radius 0.25 -no_bias_correction -project 1 -grid_res 50";
  const std::string ref2 = reference(in, opt2, "vtk", false);  // open: the plain surface has holes here
  EXPECT_TRUE(tiled(in, opt2 + " -tile 0.5", pss::test::kSanitized ? 1 : 3, nullptr, "vtk", "", false) == ref2);
}

TEST_F(PssTilesMeshTest, BundledSphereScanEqualsPssMesh) {
  // sphere_1k.ply: 1 050 points with normals, a PLY (read whole by rank 0).
  const std::string in = std::string(PSS_DATA_DIR) + "/sphere_1k.ply";
  const std::string opt = "-k 12";
  const std::string ref = reference(in, opt);
  std::vector<Case> cases = {Case{0.3, 3}, Case{5, 1}};
  if (pss::test::kSanitized) cases = {Case{0.3, 1}};
  for (const Case c : cases)
    EXPECT_TRUE(tiled(in, opt + " -tile " + std::to_string(c.tile), c.ranks) == ref) << "tile " << c.tile;
}

TEST_F(PssTilesMeshTest, RefusedCasesFailWithOneLineAndNoOutput) {
  const std::string torus = (dir_ / "torus.pcd").string();
  const std::string no_normals = std::string(PSS_DATA_DIR) + "/noisy_slice_displaced.pcd";
  struct Bad {
    std::string input, options, expect;
    int code;
  };
  for (const Bad& b : {Bad{no_normals, "-k 12", "give the input oriented normals", 1},
                       Bad{torus, "-k 12 -orient", "orient them first", 2},
                       Bad{torus, "", "pass -radius R or -k K", 2},
                       Bad{torus, "-k 12 -cell 0.1 -grid_res 20", "exclude each other", 2},
                       Bad{torus, "-k 12 -operator simple", "are pss_project's, not mesh's", 2},
                       Bad{torus, "-k 12 -normals covariance", "no consistent sign", 2},
                       Bad{torus, "-radius 0.01 -tile 0.5", "no surface found", 1}}) {
    ToolResult r;
    const std::string got = tiled(b.input, b.options, 1, &r);
    EXPECT_EQ(r.code, b.code) << b.options << ": " << r.err;
    EXPECT_TRUE(got.empty()) << "no output file";
    EXPECT_NE(r.err.find("[pss_tiles] error: "), std::string::npos) << r.err;
    EXPECT_NE(r.err.find(b.expect), std::string::npos) << r.err;
    EXPECT_EQ(r.errLines().size(), 1u) << r.err;
  }
  // An output that is no mesh, and mesh options with project.
  ToolResult r = runTool(kTiles, dir_, dir_, PSS_DATA_DIR, "mesh '" + torus + "' OUT/x.pcd -k 12");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("unknown extension (expected .ply, .vtk or .obj)"), std::string::npos) << r.err;
  r = runTool(kTiles, dir_, dir_, PSS_DATA_DIR, "project '" + torus + "' OUT/x.pcd -k 12 -cell 0.1");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("are mesh's, not project's"), std::string::npos) << r.err;
  // A failing rank fails the run: no output.
  if (!pss::test::kSanitized) {
    const std::string got = tiled(torus, "-k 12 -tile 0.7", 2, &r, "ply", "PSS_TILES_FAIL_TILE=5");
    EXPECT_TRUE(got.empty());
    EXPECT_NE(r.code, 0);
    EXPECT_NE(r.err.find("tile 5: injected failure"), std::string::npos) << r.err;
  }
}

}  // namespace
