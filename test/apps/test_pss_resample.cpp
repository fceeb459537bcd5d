// End-to-end tests of the pss_resample command-line tool: a good input gives a pss::PointRadius
// cloud on the surface that pss_project reads, the output does not depend on the thread count,
// and every bad input or option gives one error line, a non-zero exit code and no output file.
#include <pss/common/point_types.h>
#include <pss/io/cloud_io.h>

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

std::string cloudHeader(std::size_t points) {
  return "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH " + std::to_string(points) +
         "\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS " + std::to_string(points) + "\nDATA ascii\n";
}

// A cylinder patch of radius 0.5 (k_max = 2, lfs 0.5), 60 x 60 samples, and one NaN point.
double bumpHeight(double x) { return std::sqrt(0.25 - (x - 0.3) * (x - 0.3)) - 0.5; }

class PssResample : public ::testing::Test {
protected:
  static void SetUpTestSuite() {
    dir_ = pss::test::makeScratchDir("pss_resample_test");
    const auto put = [](const std::string& name, const std::string& text) { std::ofstream(dir_ / name) << text; };
    std::ostringstream patch;
    patch << cloudHeader(3601) << "nan nan nan\n";
    for (int i = 0; i < 60; ++i)
      for (int j = 0; j < 60; ++j) patch << 0.01 * i << ' ' << 0.01 * j << ' ' << bumpHeight(0.01 * i) << '\n';
    put("patch.pcd", patch.str());
    std::string nan = cloudHeader(20);
    for (int i = 0; i < 20; ++i) nan += "nan nan nan\n";
    put("nan.pcd", nan);
  }
  static void TearDownTestSuite() { fs::remove_all(dir_); }
  void SetUp() override { out_ = pss::test::freshTestDir(dir_); }
  Result run(const char* exe, const std::string& args) const { return pss::test::runTool(exe, dir_, out_, kData, args, ""); }
  Result run(const std::string& args) const { return run(PSS_RESAMPLE_EXE, args); }
  std::vector<std::string> outputs() const { return pss::test::fileNames(out_); }
  static fs::path dir_;
  fs::path out_;
};

fs::path PssResample::dir_;

using pss::test::BadCase;

const BadCase kBadCases[] = {
    {"MissingFile", "nothere.pcd OUT/o.pcd", "'nothere.pcd' does not exist", 1},
    {"NanOnly", "nan.pcd OUT/o.pcd", "'nan.pcd' has no finite point", 1},
    {"RhoZero", "patch.pcd OUT/o.pcd -rho 0", "option -rho: 0 must be positive", 2},
    {"RhoNegative", "patch.pcd OUT/o.pcd -rho -0.3", "option -rho: -0.3 must be positive", 2},
    {"InitialZero", "patch.pcd OUT/o.pcd -initial 0", "option -initial: 0 must be at least 1", 2},
    {"LipschitzAboveOne", "patch.pcd OUT/o.pcd -lipschitz 2", "option -lipschitz: 2 must be in (0, 1]", 2},
    {"SupportScaleBelowOne", "patch.pcd OUT/o.pcd -support_scale 0.5", "option -support_scale: 0.5 must be >= 1", 2},
    {"LfsRange", "patch.pcd OUT/o.pcd -lfs_min 0.2 -lfs_max 0.1", "options -lfs_min and -lfs_max: 0.2 is above 0.1", 2},
    {"UnknownOption", "patch.pcd OUT/o.pcd -frobnicate 3", "unknown option '-frobnicate'", 2},
    {"MissingValue", "patch.pcd OUT/o.pcd -rho", "option -rho needs a value", 2},
    {"MissingOutput", "patch.pcd", "need an input and an output file", 2},
    {"UnknownExtension", "patch.pcd OUT/o.xyz", "o.xyz': unknown extension", 2},
};

class PssResampleBadInput : public PssResample, public ::testing::WithParamInterface<BadCase> {};

TEST_P(PssResampleBadInput, FailsWithOneLineAndNoOutput) {
  const BadCase& c = GetParam();
  pss::test::expectOneLineError(run(c.args), c, "pss_resample", outputs());
}

INSTANTIATE_TEST_SUITE_P(Table, PssResampleBadInput, ::testing::ValuesIn(kBadCases),
                         [](const ::testing::TestParamInfo<BadCase>& info) { return std::string(info.param.name); });

TEST_F(PssResample, HelpListsTheOptionsWithTheirDefaults) {
  const Result r = run("-h");
  EXPECT_EQ(r.code, 0);
  for (const char* o : {"-rho R", "(default: 0.3)", "-initial N", "(default: 10000)", "-dt T", "(default: 0.2)",
                        "-lipschitz L", "(default: 0.5)", "-lfs_min V", "-lfs_max V", "-iterations N", "-tolerance T",
                        "-support_scale S", "-seed S", "-k K", "-radius R", "-threads N"})
    EXPECT_NE(r.out.find(o), std::string::npos) << o;
}

TEST_F(PssResample, ResamplesOntoTheSurfaceAndProjects) {
  const Result r = run("patch.pcd OUT/s.pcd -rho 0.3 -initial 50");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("Skipped 1 input points"), std::string::npos) << r.out;
  pcl::PointCloud<pss::PointRadius> s;
  pss::io::loadCloud((out_ / "s.pcd").string(), s);
  // A patch of 0.59 x 0.59 (about 0.63 of arc) at spacing 0.3 x 0.5: some 50 samples, radii 1.5 d.
  EXPECT_GT(s.size(), 20u);
  EXPECT_LT(s.size(), 150u);
  for (const auto& p : s) {
    EXPECT_NEAR(p.z, bumpHeight(p.x), 2e-3);
    EXPECT_NEAR(p.radius, 1.5f * 0.3f * 0.5f, 0.04f);
    if (p.x > 0.08 && p.x < 0.51 && p.y > 0.08 && p.y < 0.51)  // the open edges tilt the normal
      EXPECT_NEAR(std::abs(p.normal_z), std::sqrt(1.0 - std::pow((p.x - 0.3) / 0.5, 2)), 0.02);
  }
  const Result q = run(PSS_PROJECT_EXE, "OUT/s.pcd OUT/q.pcd -query patch.pcd -drop_failed");
  ASSERT_EQ(q.code, 0) << q.err;
  pcl::PointCloud<pcl::PointNormal> proj;
  pss::io::loadCloud((out_ / "q.pcd").string(), proj);
  EXPECT_GT(proj.size(), 2500u);  // the interior of the patch
  // The surface of samples d = 0.15 apart with supports h = 1.5 d = 0.225 on a cylinder of k = 2:
  // the smoothing bias r* = k m2 / 2 with m2 = h^2 / 12 (poly4, per direction) is 0.0042 inside;
  // within h / 2 of the open edges the supports are one-sided and the bias grows.
  for (const auto& x : proj) {
    const bool inside = x.x > 0.15 && x.x < 0.44 && x.y > 0.15 && x.y < 0.44;
    EXPECT_NEAR(x.z, bumpHeight(x.x), inside ? 0.01 : 0.03) << x.x << " " << x.y;
  }
}

TEST_F(PssResample, OutputDoesNotDependOnTheThreadCount) {
  ASSERT_EQ(run("patch.pcd OUT/a.pcd -rho 0.3 -initial 50 -threads 1").code, 0);
  ASSERT_EQ(run("patch.pcd OUT/b.pcd -rho 0.3 -initial 50 -threads 2").code, 0);
  const std::string a = pss::test::readFile(out_ / "a.pcd"), b = pss::test::readFile(out_ / "b.pcd");
  ASSERT_FALSE(a.empty());
  EXPECT_EQ(a, b);
}

}  // namespace
