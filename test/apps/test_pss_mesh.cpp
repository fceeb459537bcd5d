// End-to-end tests of the pss_mesh command-line tool: good inputs give a complete mesh in the
// format of the extension; every bad input or option gives exit code != 0, exactly one line on
// stderr naming the problem, and no output file; the thread count does not change one byte.
#include <pcl/PolygonMesh.h>
#include <pcl/io/obj_io.h>
#include <pcl/io/ply_io.h>

#include "tool_test_support.h"

#include <gtest/gtest.h>

#include <sys/wait.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

namespace fs = std::filesystem;

namespace {

const std::string kData = PSS_DATA_DIR;

using Result = pss::test::ToolResult;
using pss::test::readFile;

std::string pcdHeader(std::size_t points) {
  return "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH " + std::to_string(points) +
         "\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS " + std::to_string(points) + "\nDATA ascii\n";
}

class PssMesh : public ::testing::Test {
protected:
  static void SetUpTestSuite() {
    dir_ = pss::test::makeScratchDir("pss_mesh_test");
    const auto put = [](const std::string& name, const std::string& text) { std::ofstream(dir_ / name) << text; };
    // A gently curved patch without normals, 40 x 40 samples, spacing 0.01.
    std::ostringstream patch;
    patch << pcdHeader(1600);
    for (int i = 0; i < 40; ++i)
      for (int j = 0; j < 40; ++j) {
        const double x = 0.01 * i, y = 0.01 * j;
        patch << x << ' ' << y << ' ' << 0.2 * (x - 0.2) * (x - 0.2) << '\n';
      }
    put("patch.pcd", patch.str());
    put("garbage.pcd", "this is not a point cloud\n");
    put("empty.pcd", pcdHeader(0));
    std::string nan = pcdHeader(20);
    for (int i = 0; i < 20; ++i) nan += "nan nan nan\n";
    put("nan.pcd", nan);
    put("few.pcd", pcdHeader(3) + "0 0 0\n1 0 0\n0 1 0\n");
  }
  static void TearDownTestSuite() { fs::remove_all(dir_); }

  void SetUp() override { out_ = pss::test::freshTestDir(dir_); }

  Result run(const std::string& args) const { return pss::test::runTool(PSS_MESH_EXE, dir_, out_, kData, args); }

  std::vector<std::string> outputs() const { return pss::test::fileNames(out_); }

  static fs::path dir_;
  fs::path out_;
};

fs::path PssMesh::dir_;

std::pair<std::size_t, std::size_t> boundaryAndOver(const pcl::PolygonMesh& m) {
  std::map<std::pair<int, int>, int> edges;
  for (const auto& p : m.polygons)
    for (std::size_t c = 0; c < p.vertices.size(); ++c) {
      int a = p.vertices[c], b = p.vertices[(c + 1) % p.vertices.size()];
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

TEST_F(PssMesh, ScanWithoutNormalsGivesAnOpenPly) {
  const Result r = run("DATA/milk.pcd OUT/milk.ply");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("estimated PCA normals"), std::string::npos) << r.err;
  pcl::PolygonMesh m;
  ASSERT_GE(pcl::io::loadPLYFile((out_ / "milk.ply").string(), m), 0);
  EXPECT_GT(m.polygons.size(), 1000u);
  const auto [boundary, over] = boundaryAndOver(m);
  EXPECT_GT(boundary, 0u);
  EXPECT_EQ(over, 0u);
  EXPECT_NE(pcl::getFieldsList(m.cloud).find("normal_x"), std::string::npos);
  EXPECT_EQ(outputs().size(), 1u);
}

TEST_F(PssMesh, ClosedSphereToObjWithProjection) {
  const Result r = run("DATA/sphere_1k.ply OUT/s.obj -project 1 -grid_res 24");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("closed"), std::string::npos) << r.out;
  pcl::PolygonMesh m;
  ASSERT_GE(pcl::io::loadOBJFile((out_ / "s.obj").string(), m), 0);
  const auto [boundary, over] = boundaryAndOver(m);
  EXPECT_EQ(boundary, 0u);
  EXPECT_EQ(over, 0u);
  const long V = long(m.cloud.width) * m.cloud.height, F = long(m.polygons.size());
  EXPECT_EQ(V - 3 * F / 2 + F, 2);  // closed triangle mesh: E = 3F/2
}

TEST_F(PssMesh, VtkAndCellOption) {
  const Result r = run("patch.pcd OUT/p.vtk -cell 0.01 -radius 0.03");
  ASSERT_EQ(r.code, 0) << r.err;
  const std::string vtk = readFile(out_ / "p.vtk");
  EXPECT_NE(vtk.find("POLYGONS"), std::string::npos);
  EXPECT_NE(r.out.find("boundary edges"), std::string::npos) << r.out;
}

TEST_F(PssMesh, ThreadCountDoesNotChangeOneByte) {
  ASSERT_EQ(run("DATA/milk.pcd OUT/a.ply -threads 1").code, 0);
  ASSERT_EQ(run("DATA/milk.pcd OUT/b.ply -threads 2").code, 0);
  const std::string a = readFile(out_ / "a.ply"), b = readFile(out_ / "b.ply");
  EXPECT_FALSE(a.empty());
  EXPECT_TRUE(a == b);
}

TEST_F(PssMesh, HelpListsOptionsWithDefaults) {
  const Result r = run("-h");
  EXPECT_EQ(r.code, 0);
  for (const char* o : {"-grid_res", "-cell", "-radius", "-k", "-iso", "-project", "-band", "-normals", "-orient",
                        "-normal_k", "-threads", "-ascii", "default: 16", "default: 1.5", "default: 0.15"})
    EXPECT_NE(r.out.find(o), std::string::npos) << o;
  EXPECT_EQ(run("").code, 2);
}

using pss::test::BadCase;

const BadCase kBadCases[] = {
    {"UnknownOption", "patch.pcd OUT/o.ply -gird 3", "unknown option '-gird'", 2},
    {"GridAndCell", "patch.pcd OUT/o.ply -grid_res 10 -cell 0.1", "-grid_res and -cell exclude each other", 2},
    {"RadiusAndK", "patch.pcd OUT/o.ply -radius 0.1 -k 8", "-radius and -k exclude each other", 2},
    {"OutputExtension", "patch.pcd OUT/o.pcd", "expected .ply, .vtk or .obj", 2},
    {"InputExtension", "patch.xyz OUT/o.ply", "expected .pcd or .ply", 2},
    {"ProjectWithIso", "patch.pcd OUT/o.ply -project 1 -iso 0.1", "-project 1 needs -iso 0", 2},
    {"ProjectValue", "patch.pcd OUT/o.ply -project 2", "must be 0 or 1", 2},
    {"Covariance", "patch.pcd OUT/o.ply -normals covariance", "no consistent sign", 2},
    {"GridZero", "patch.pcd OUT/o.ply -grid_res 0", "must be at least 1", 2},
    {"CellNotANumber", "patch.pcd OUT/o.ply -cell abc", "'abc' is not a number", 2},
    {"BandTooLarge", "patch.pcd OUT/o.ply -band 9", "must be in [0, 8]", 2},
    {"MissingOutput", "patch.pcd", "expected an input and an output file", 2},
    {"MissingInput", "nothere.pcd OUT/o.ply", "'nothere.pcd' does not exist", 1},
    {"Garbage", "garbage.pcd OUT/o.ply", "garbage.pcd", 1},
    {"Empty", "empty.pcd OUT/o.ply", "input cloud 'empty.pcd' is empty", 1},
    {"AllNaN", "nan.pcd OUT/o.ply", "has no finite point", 1},
    {"TooFew", "few.pcd OUT/o.ply", "has only 3 finite points", 1},
    {"OutputDirectoryMissing", "patch.pcd OUT/nodir/o.ply", "does not exist", 1},
    {"SupportTooSmall", "patch.pcd OUT/o.ply -radius 0.001 -cell 0.01", "no surface found", 1},
};


class PssMeshBadInput : public PssMesh, public ::testing::WithParamInterface<BadCase> {};

TEST_P(PssMeshBadInput, FailsWithOneLineAndNoOutput) {
  const BadCase& c = GetParam();
  const Result r = run(c.args);
  pss::test::expectOneLineError(r, c, "pss_mesh", outputs());
}

INSTANTIATE_TEST_SUITE_P(Table, PssMeshBadInput, ::testing::ValuesIn(kBadCases),
                         [](const ::testing::TestParamInfo<BadCase>& info) { return std::string(info.param.name); });

}  // namespace
