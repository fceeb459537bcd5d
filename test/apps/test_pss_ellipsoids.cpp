// End-to-end tests of the pss_ellipsoids command-line tool: a good input gives a complete
// pss::PointEllipsoid cloud that pss_project reads; every bad input or option gives exit
// code != 0, exactly one line on stderr naming the problem, and no output file.
#include <pss/common/point_types.h>
#include <pss/io/cloud_io.h>

#include <pcl/point_types.h>

#include "tool_test_support.h"

#include <gtest/gtest.h>

#include <sys/wait.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace fs = std::filesystem;

namespace {

const std::string kData = PSS_DATA_DIR;

using Result = pss::test::ToolResult;
using pss::test::readFile;

std::string header(std::size_t points) {
  return "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH " + std::to_string(points) +
         "\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS " + std::to_string(points) + "\nDATA ascii\n";
}

class PssEllipsoids : public ::testing::Test {
protected:
  static void SetUpTestSuite() {
    dir_ = pss::test::makeScratchDir("pss_ellipsoids_test");
    const auto put = [](const std::string& name, const std::string& text) { std::ofstream(dir_ / name) << text; };
    std::ostringstream plane;  // 30 x 30 grid, spacing 0.01, a gentle bump
    plane << header(900);
    for (int i = 0; i < 30; ++i)
      for (int j = 0; j < 30; ++j) plane << 0.01 * i << ' ' << 0.01 * j << ' ' << 0.2 * std::pow(0.01 * (i - 15), 2) << '\n';
    put("good.pcd", plane.str());
    std::string holes = plane.str();
    holes.replace(holes.find("DATA ascii\n") + 11, 0, "nan nan nan\n");
    holes.replace(holes.find("POINTS 900"), 10, "POINTS 901");
    holes.replace(holes.find("WIDTH 900"), 9, "WIDTH 901");
    put("holes.pcd", holes);
    put("garbage.pcd", "this is not a point cloud\n");
    put("empty.pcd", header(0));
    std::string line = header(50), nan = header(50);
    for (int i = 0; i < 50; ++i) {
      line += std::to_string(0.01 * i) + " 0 0\n";
      nan += "nan nan nan\n";
    }
    put("line.pcd", line);
    put("nan.pcd", nan);
    put("small.pcd", header(5) + "0 0 0\n1 0 0\n0 1 0\n1 1 0\n0.5 0.5 0\n");
    // More bad inputs (issue 5): truncated and malformed PCD/PLY, wrong counts, missing
    // fields, Inf, one point, identical points.
    pcl::PointCloud<pcl::PointXYZ> xyz;
    pss::io::loadCloud((dir_ / "good.pcd").string(), xyz);
    pss::io::saveCloud((dir_ / "trunc_bin.pcd").string(), xyz);
    fs::resize_file(dir_ / "trunc_bin.pcd", fs::file_size(dir_ / "trunc_bin.pcd") / 2);
    pss::io::saveCloud((dir_ / "trunc_bin.ply").string(), xyz);
    fs::resize_file(dir_ / "trunc_bin.ply", fs::file_size(dir_ / "trunc_bin.ply") - 100);
    const std::string text = plane.str();
    put("trunc_ascii.pcd", text.substr(0, text.size() / 2));
    std::string count = text;
    count.replace(count.find("POINTS 900"), 10, "POINTS 800");
    put("count.pcd", count);
    put("nonnum.pcd", header(3) + "0 0 0\n1 abc 0\n0 1 0\n");
    put("noxyz.pcd", "# .PCD v0.7\nVERSION 0.7\nFIELDS a b c\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 3\nHEIGHT 1\n"
                     "VIEWPOINT 0 0 0 1 0 0 0\nPOINTS 3\nDATA ascii\n0 0 0\n1 0 0\n0 1 0\n");
    put("noz.ply", "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nend_header\n0 0\n1 0\n0 1\n");
    put("garbage.ply", "this is not a point cloud\n");
    put("one.pcd", header(1) + "1 2 3\n");
    std::string same = header(50), inf = header(4) + "inf 0 0\n0 -inf 0\n0 0 inf\n-inf -inf -inf\n";
    for (int i = 0; i < 50; ++i) same += "1 2 3\n";
    put("same.pcd", same);
    put("inf.pcd", inf);
  }
  static void TearDownTestSuite() { fs::remove_all(dir_); }

  void SetUp() override { out_ = pss::test::freshTestDir(dir_); }

  Result run(const char* exe, const std::string& args) const { return pss::test::runTool(exe, dir_, out_, kData, args); }
  Result run(const std::string& args) const { return run(PSS_ELLIPSOIDS_EXE, args); }

  std::vector<std::string> outputs() const { return pss::test::fileNames(out_); }

  static fs::path dir_;
  fs::path out_;
};

fs::path PssEllipsoids::dir_;

using pss::test::BadCase;

const BadCase kBadCases[] = {
    {"NoArguments", "", "", 2},
    {"MissingFile", "nothere.pcd OUT/o.pcd", "'nothere.pcd' does not exist", 1},
    {"GarbagePcd", "garbage.pcd OUT/o.pcd", "'garbage.pcd' is not a valid PCD file", 1},
    {"EmptyCloud", "empty.pcd OUT/o.pcd", "'empty.pcd' is empty", 1},
    {"NanOnly", "nan.pcd OUT/o.pcd", "'nan.pcd' has no finite point", 1},
    {"Collinear", "line.pcd OUT/o.pcd", "'line.pcd': every neighbourhood is collinear", 1},
    {"KLargerThanCloud", "small.pcd OUT/o.pcd", "option -k: 16 needs more than 16 finite points, 'small.pcd' has 5", 1},
    {"KTooSmall", "good.pcd OUT/o.pcd -k 2", "option -k: 2 must be at least 3", 2},
    {"KNotAnInteger", "good.pcd OUT/o.pcd -k 3.5", "option -k: '3.5' is not an integer", 2},
    {"EtaNegative", "good.pcd OUT/o.pcd -eta -1", "option -eta: -1 must be >= 0", 2},
    {"SagittaNotANumber", "good.pcd OUT/o.pcd -sagitta abc", "option -sagitta: 'abc' is not a number", 2},
    {"SphereRatioNegative", "good.pcd OUT/o.pcd -sphere_ratio -0.5", "option -sphere_ratio: -0.5 must be >= 0", 2},
    {"ScaleZero", "good.pcd OUT/o.pcd -scale 0", "option -scale: 0 must be positive", 2},
    {"CoverageAboveOne", "good.pcd OUT/o.pcd -coverage 1.5", "option -coverage: 1.5 must be at most 1", 2},
    {"ThreadsZero", "good.pcd OUT/o.pcd -threads 0", "option -threads: 0 must be at least 1", 2},
    {"UnknownOption", "good.pcd OUT/o.pcd -kk 3", "unknown option '-kk'", 2},
    {"MissingValue", "good.pcd OUT/o.pcd -k", "option -k needs a value", 2},
    {"MissingOutput", "good.pcd", "expected an input and an output file", 2},
    {"UnknownExtension", "good.pcd OUT/o.txt", "unknown extension", 2},
    {"OutputDirectoryMissing", "good.pcd OUT/nodir/o.pcd", "does not exist", 1},
    {"TruncatedBinaryPcd", "trunc_bin.pcd OUT/o.pcd", "'trunc_bin.pcd' is truncated", 1},
    {"TruncatedAsciiPcd", "trunc_ascii.pcd OUT/o.pcd", "'trunc_ascii.pcd' is truncated", 1},
    {"TruncatedBinaryPly", "trunc_bin.ply OUT/o.pcd", "'trunc_bin.ply' is truncated", 1},
    {"GarbagePly", "garbage.ply OUT/o.pcd", "does not start with 'ply'", 1},
    {"WrongPointCount", "count.pcd OUT/o.pcd", "does not match POINTS (800)", 1},
    {"NonNumericValue", "nonnum.pcd OUT/o.pcd", "non-numeric value 'abc'", 1},
    {"NoXyzFields", "noxyz.pcd OUT/o.pcd", "'noxyz.pcd'", 1},
    {"PlyWithoutZ", "noz.ply OUT/o.pcd", "'noz.ply'", 1},
    {"InfOnly", "inf.pcd OUT/o.pcd", "'inf.pcd' has no finite point", 1},
    {"OnePoint", "one.pcd OUT/o.pcd", "'one.pcd'", 1},
    {"AllIdentical", "same.pcd OUT/o.pcd", "'same.pcd'", 1},
    {"KOverflow", "good.pcd OUT/o.pcd -k 99999999999", "option -k: '99999999999' is not an integer", 2},
    {"ThreadsNotANumber", "good.pcd OUT/o.pcd -threads many", "'many' is not an integer", 2},
    {"TwoSectors", "good.pcd OUT/o.pcd -sectors 2", "option -sectors: 2 must be 0 or at least 3", 2},
    {"NoNeighbourPerSector", "good.pcd OUT/o.pcd -sectors 8 -sector_count 0", "option -sector_count: 0 must be at least 1", 2},
};


class PssEllipsoidsBadInput : public PssEllipsoids, public ::testing::WithParamInterface<BadCase> {};

TEST_P(PssEllipsoidsBadInput, FailsWithOneLineAndNoOutput) {
  const BadCase& c = GetParam();
  const Result r = run(c.args);
  if (std::string(c.name) == "NoArguments") {
    EXPECT_EQ(r.code, c.code) << "stderr: " << r.err;
    EXPECT_TRUE(outputs().empty());
    EXPECT_NE(r.out.find("-coverage"), std::string::npos);  // prints the help
    return;
  }
  pss::test::expectOneLineError(r, c, "pss_ellipsoids", outputs());
}

INSTANTIATE_TEST_SUITE_P(Table, PssEllipsoidsBadInput, ::testing::ValuesIn(kBadCases),
                         [](const ::testing::TestParamInfo<BadCase>& info) { return std::string(info.param.name); });

TEST_F(PssEllipsoids, HelpListsEveryOptionWithItsDefault) {
  const Result r = run("-h");
  EXPECT_EQ(r.code, 0);
  for (const char* o : {"-k K", "(default: 16)", "-eta E", "(default: 0.5)", "-sagitta C", "(default: 2)",
                        "-sphere_ratio Q", "(default: 0.9)", "-scale S", "(default: 1)", "-coverage F",
                        "(default: 0.8)", "-sectors S", "(default: 8)", "-sector_count C", "(default: 2)",
                        "-no_symmetrize", "-no_orient", "-threads N", "-ascii"})
    EXPECT_NE(r.out.find(o), std::string::npos) << o;
}

TEST_F(PssEllipsoids, GoodInputThenProject) {
  const Result r = run("holes.pcd OUT/e.pcd");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("Skipped 1 input points"), std::string::npos) << r.out;
  pcl::PointCloud<pss::PointEllipsoid> e;
  pss::io::loadCloud((out_ / "e.pcd").string(), e);
  ASSERT_EQ(e.size(), 900u);
  for (const auto& p : e) {
    ASSERT_TRUE(std::isfinite(p.a1) && p.a1 >= p.a2 && p.a3 > 0);
    EXPECT_GT(p.normal_z, 0.9f);  // oriented by propagation (top sample points up)
  }
  // pss_project takes the ellipsoids as supports.
  const Result p = run(PSS_PROJECT_EXE, "OUT/e.pcd OUT/p.pcd");
  ASSERT_EQ(p.code, 0) << p.err;
  EXPECT_NE(p.out.find("pss::PointEllipsoid"), std::string::npos) << p.out;
}

TEST_F(PssEllipsoids, FailureLeavesAnExistingOutputAndTheInputUntouched) {
  for (const char* args : {"garbage.pcd OUT/o.pcd", "line.pcd OUT/o.pcd", "good.pcd OUT/o.pcd -k 2"}) {
    std::ofstream(out_ / "o.pcd") << "previous";
    EXPECT_NE(run(args).code, 0) << args;
    EXPECT_EQ(readFile(out_ / "o.pcd"), "previous") << args;
    EXPECT_EQ(outputs().size(), 1u) << args;
  }
  // The output names the input, and the run fails: the input keeps its bytes.
  fs::copy_file(dir_ / "line.pcd", out_ / "in.pcd");
  const std::string before = readFile(out_ / "in.pcd");
  EXPECT_NE(run("OUT/in.pcd OUT/in.pcd").code, 0);
  EXPECT_EQ(readFile(out_ / "in.pcd"), before);
  EXPECT_EQ(outputs().size(), 2u);  // o.pcd and in.pcd, no temporaries
}

TEST_F(PssEllipsoids, ThreadCountDoesNotChangeOneByte) {
  for (const char* mode : {" -sectors 0", ""}) {
    ASSERT_EQ(run(std::string("DATA/bun0.pcd OUT/t1.pcd -threads 1") + mode).code, 0);
    ASSERT_EQ(run(std::string("DATA/bun0.pcd OUT/t2.pcd -threads 2") + mode).code, 0);
    const std::string a = readFile(out_ / "t1.pcd"), b = readFile(out_ / "t2.pcd");
    EXPECT_GT(a.size(), 397u * 60u);
    EXPECT_TRUE(a == b) << mode;
  }
}

// The sector neighbourhood on a real scan (bun0, 397 points of the Stanford bunny in PCL's
// test data): every estimate finite, and the tool says which neighbourhood it used.
TEST_F(PssEllipsoids, SectorNeighbourhoodOnARealScan) {
  const Result r = run("DATA/bun0.pcd OUT/s.pcd -sectors 8");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("sectors 8 x 2"), std::string::npos) << r.out;
  pcl::PointCloud<pss::PointEllipsoid> e;
  pss::io::loadCloud((out_ / "s.pcd").string(), e);
  ASSERT_EQ(e.size(), 397u);
  for (const auto& p : e) ASSERT_TRUE(std::isfinite(p.a1) && p.a1 >= p.a2 && p.a3 > 0);
}

}  // namespace
