// End-to-end tests of the pss_reduce command-line tool: a good input gives a pss::PointEllipsoid
// cloud that pss_project reads, -labels writes the input with the proxy of every point, the
// output does not depend on the thread count, and every bad input or option gives one error
// line, a non-zero exit code and no output file.
#include <pss/common/point_types.h>
#include <pss/io/cloud_io.h>

#include <pcl/conversions.h>
#include <pcl/point_types.h>

#include "tool_test_support.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace fs = std::filesystem;

namespace {

const std::string kData = PSS_DATA_DIR;
using Result = pss::test::ToolResult;

std::string header(std::size_t points) {
  return "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH " + std::to_string(points) +
         "\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS " + std::to_string(points) + "\nDATA ascii\n";
}

class PssReduce : public ::testing::Test {
protected:
  static void SetUpTestSuite() {
    dir_ = pss::test::makeScratchDir("pss_reduce_test");
    const auto put = [](const std::string& name, const std::string& text) { std::ofstream(dir_ / name) << text; };
    std::ostringstream bump;  // 40 x 40 grid, spacing 0.01, a gentle bump, one NaN point
    bump << header(1601) << "nan nan nan\n";
    for (int i = 0; i < 40; ++i)
      for (int j = 0; j < 40; ++j)
        bump << 0.01 * i << ' ' << 0.01 * j << ' ' << 0.3 * std::pow(0.01 * (i - 20), 2) << '\n';
    put("bump.pcd", bump.str());
    put("small.pcd", header(5) + "0 0 0\n1 0 0\n0 1 0\n1 1 0\n0.5 0.5 0\n");
    put("garbage.pcd", "this is not a point cloud\n");
    std::string nan = header(20);
    for (int i = 0; i < 20; ++i) nan += "nan nan nan\n";
    put("nan.pcd", nan);
  }
  static void TearDownTestSuite() { fs::remove_all(dir_); }
  void SetUp() override { out_ = pss::test::freshTestDir(dir_); }
  Result run(const char* exe, const std::string& args, const std::string& env = "") const {
    return pss::test::runTool(exe, dir_, out_, kData, args, env);
  }
  Result run(const std::string& args, const std::string& env = "") const { return run(PSS_REDUCE_EXE, args, env); }
  std::vector<std::string> outputs() const { return pss::test::fileNames(out_); }
  static fs::path dir_;
  fs::path out_;
};

fs::path PssReduce::dir_;

using pss::test::BadCase;

const BadCase kBadCases[] = {
    {"MissingFile", "nothere.pcd OUT/o.pcd", "'nothere.pcd' does not exist", 1},
    {"GarbagePcd", "garbage.pcd OUT/o.pcd", "'garbage.pcd' is not a valid PCD file", 1},
    {"NanOnly", "nan.pcd OUT/o.pcd", "'nan.pcd' has no finite point", 1},
    {"TooFewPoints", "small.pcd OUT/o.pcd -target 2", "5 finite points; k = 10 needs more than k", 1},
    {"TargetZero", "bump.pcd OUT/o.pcd -target 0", "option -target: 0 must be at least 1", 2},
    {"TargetAboveCount", "bump.pcd OUT/o.pcd -target 5000", "option -target: 5000 is above the 1600 finite points", 1},
    {"RatioZero", "bump.pcd OUT/o.pcd -ratio 0", "option -ratio: 0 must be in (0, 1]", 2},
    {"ErrorNegative", "bump.pcd OUT/o.pcd -error -0.1", "option -error: -0.1 must be positive", 2},
    {"TargetAndRatio", "bump.pcd OUT/o.pcd -target 5 -ratio 0.1", "-target and -ratio exclude each other", 2},
    {"OverlapBelowOne", "bump.pcd OUT/o.pcd -overlap 0.5", "option -overlap: 0.5 must be >= 1", 2},
    {"KTooSmall", "bump.pcd OUT/o.pcd -k 2", "option -k: 2 must be at least 3", 2},
    {"BadSeeding", "bump.pcd OUT/o.pcd -seeding best", "option -seeding: unknown value 'best'", 2},
    {"BadRankWeight", "bump.pcd OUT/o.pcd -rank_weight volume", "option -rank_weight: unknown value 'volume'", 2},
    {"UnknownOption", "bump.pcd OUT/o.pcd -frobnicate 3", "unknown option '-frobnicate'", 2},
    {"MissingValue", "bump.pcd OUT/o.pcd -target", "option -target needs a value", 2},
    {"MissingOutput", "bump.pcd", "expected an input and an output file", 2},
    {"UnknownExtension", "bump.pcd OUT/o.txt", "unknown extension", 2},
    {"LabelsDirectoryMissing", "bump.pcd OUT/o.pcd -labels OUT/nodir/l.pcd", "does not exist", 1},
};


class PssReduceBadInput : public PssReduce, public ::testing::WithParamInterface<BadCase> {};

TEST_P(PssReduceBadInput, FailsWithOneLineAndNoOutput) {
  const BadCase& c = GetParam();
  const Result r = run(c.args);
  pss::test::expectOneLineError(r, c, "pss_reduce", outputs());
}

INSTANTIATE_TEST_SUITE_P(Table, PssReduceBadInput, ::testing::ValuesIn(kBadCases),
                         [](const ::testing::TestParamInfo<BadCase>& info) { return std::string(info.param.name); });

TEST_F(PssReduce, HelpListsTheOptionsWithTheirDefaults) {
  const Result r = run("-h");
  EXPECT_EQ(r.code, 0);
  for (const char* o : {"-target N", "-ratio R", "(default: 0.01)", "-error E", "-k K", "(default: 10)", "-lambda L",
                        "(default: 0.05)", "-overlap S", "(default: 1.2)", "-coverage C", "(default: 1)", "-labels FILE",
                        "-rank_weight W", "(default: points)",
                        "-threads N", "-seeding S", "(default: farthest)"})
    EXPECT_NE(r.out.find(o), std::string::npos) << o;
}

TEST_F(PssReduce, ReducesLabelsAndProjects) {
  const Result r = run("bump.pcd OUT/p.pcd -target 12 -labels OUT/l.pcd");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("Skipped 1 input points"), std::string::npos) << r.out;
  pcl::PointCloud<pss::PointEllipsoid> p;
  pss::io::loadCloud((out_ / "p.pcd").string(), p);
  ASSERT_EQ(p.size(), 12u);
  for (const auto& e : p) ASSERT_TRUE(std::isfinite(e.a1) && e.a1 >= e.a2 && e.a3 > 0) << e.a1;
  pcl::PCLPointCloud2 blob;
  pss::io::loadCloud((out_ / "l.pcd").string(), blob);
  const auto f = pss::io::describeFields(blob);
  EXPECT_EQ(f.list(), "x y z label");
  pcl::PointCloud<pcl::PointXYZL> l;
  pcl::fromPCLPointCloud2(blob, l);
  ASSERT_EQ(l.size(), 1601u);
  EXPECT_EQ(l[0].label, 0xFFFFFFFFu);  // the NaN point
  std::vector<int> used(12, 0);
  for (std::size_t i = 1; i < l.size(); ++i) {
    ASSERT_LT(l[i].label, 12u);
    used[l[i].label] = 1;
  }
  for (int u : used) EXPECT_EQ(u, 1);
  // pss_project reads the proxies as they are (their own supports).
  const Result q2 = run(PSS_PROJECT_EXE, "OUT/p.pcd OUT/q.pcd");
  ASSERT_EQ(q2.code, 0) << q2.err;
  pcl::PointCloud<pcl::PointNormal> proj;
  pss::io::loadCloud((out_ / "q.pcd").string(), proj);
  ASSERT_EQ(proj.size(), 12u);
  std::size_t ok = 0;
  for (const auto& x : proj)
    if (std::isfinite(x.x)) {
      ++ok;
      EXPECT_NEAR(x.z, 0.3 * std::pow(x.x - 0.2, 2), 0.01);  // on the bump
    }
  EXPECT_GE(ok, 8u);
}

TEST_F(PssReduce, OutputDoesNotDependOnTheThreadCount) {
  ASSERT_EQ(run("bump.pcd OUT/a.pcd -ratio 0.02 -threads 1").code, 0);
  ASSERT_EQ(run("bump.pcd OUT/b.pcd -ratio 0.02 -threads 2").code, 0);
  const std::string a = pss::test::readFile(out_ / "a.pcd"), b = pss::test::readFile(out_ / "b.pcd");
  ASSERT_FALSE(a.empty());
  EXPECT_EQ(a, b);
}

TEST_F(PssReduce, ErrorTargetOnARealScan) {
  const Result r = run("DATA/milk.pcd OUT/m.ply -error 0.004");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("stopped at the target error"), std::string::npos) << r.out;
  pcl::PointCloud<pss::PointEllipsoid> p;
  pss::io::loadCloud((out_ / "m.ply").string(), p);
  EXPECT_GT(p.size(), 10u);
  for (const auto& e : p) ASSERT_TRUE(std::isfinite(e.x) && std::isfinite(e.a3));
}

}  // namespace
