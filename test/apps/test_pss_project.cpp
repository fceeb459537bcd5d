// End-to-end tests of the pss_project command-line tool: good inputs produce a complete cloud
// with normals and curvature; every bad input or option gives exit code != 0, exactly one
// line on stderr naming the problem, and no output file.
#include <pss/common/point_types.h>
#include <pss/io/cloud_io.h>

#include <pcl/io/pcd_io.h>
#include <pcl/point_types.h>

#include "tool_test_support.h"

#include <gtest/gtest.h>

#include <sys/wait.h>

#include <algorithm>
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

// Deterministic pseudo-random numbers in [-1, 1] (no std::rand state).
double hashNoise(int i, int j) {
  const double s = std::sin(12.9898 * i + 78.233 * j) * 43758.5453;
  return 2.0 * (s - std::floor(s)) - 1.0;
}

std::string pcdHeader(const std::string& fields, std::size_t points) {
  std::size_t n = 1;
  for (char c : fields) n += c == ' ';
  std::string size, type, count;
  for (std::size_t k = 0; k < n; ++k) {
    size += k ? " 4" : "4";
    type += k ? " F" : "F";
    count += k ? " 1" : "1";
  }
  return "# .PCD v0.7\nVERSION 0.7\nFIELDS " + fields + "\nSIZE " + size + "\nTYPE " + type + "\nCOUNT " + count +
         "\nWIDTH " + std::to_string(points) + "\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS " + std::to_string(points) +
         "\nDATA ascii\n";
}

/** One directory of fixtures per test process; each test runs the tool inside it. */
class PssProject : public ::testing::Test {
protected:
  static void SetUpTestSuite() {
    dir_ = pss::test::makeScratchDir("pss_project_test");
    const auto put = [](const std::string& name, const std::string& text) { std::ofstream(dir_ / name) << text; };

    // A noisy plane, 40 x 40 samples, spacing 0.01, noise 0.5 mm: the good input.
    std::ostringstream plane;
    plane << pcdHeader("x y z", 1600);
    for (int i = 0; i < 40; ++i)
      for (int j = 0; j < 40; ++j)
        plane << 0.01 * i + 0.002 * hashNoise(i, j) << ' ' << 0.01 * j + 0.002 * hashNoise(j, i) << ' '
              << 0.0005 * hashNoise(i + 100, j) << '\n';
    put("good.pcd", plane.str());

    // The same plane with own supports: radius field, and ellipsoid fields.
    pcl::PointCloud<pcl::PointXYZ> xyz;
    pss::io::loadCloud((dir_ / "good.pcd").string(), xyz);
    pcl::PointCloud<pss::PointRadius> radius;
    pcl::PointCloud<pss::PointEllipsoid> ellipsoid;
    for (const auto& p : xyz) {
      pss::PointRadius r;
      r.x = p.x, r.y = p.y, r.z = p.z;
      r.normal_x = r.normal_y = r.normal_z = std::numeric_limits<float>::quiet_NaN();
      r.radius = 0.035f;
      radius.push_back(r);
      pss::PointEllipsoid e;
      e.x = p.x, e.y = p.y, e.z = p.z;
      e.normal_x = 0, e.normal_y = 0, e.normal_z = 1;
      e.t1_x = 1, e.t1_y = 0, e.t1_z = 0;
      e.t2_x = 0, e.t2_y = 1, e.t2_z = 0;
      e.a1 = 0.04f, e.a2 = 0.035f, e.a3 = 0.02f;
      ellipsoid.push_back(e);
    }
    pss::io::saveCloud((dir_ / "radius.pcd").string(), radius);
    pss::io::saveCloud((dir_ / "ellipsoid.ply").string(), ellipsoid);

    // Bad files.
    put("garbage.pcd", "this is not a point cloud\n");
    put("garbage.ply", "this is not a point cloud\n");
    put("zero.pcd", "");
    fs::create_directory(dir_ / "adir.pcd");
    put("cloud.xyz", "1 2 3\n");
    pss::io::saveCloud((dir_ / "trunc_bin.pcd").string(), xyz);
    fs::resize_file(dir_ / "trunc_bin.pcd", fs::file_size(dir_ / "trunc_bin.pcd") / 2);
    {
      pcl::PCDWriter w;
      pcl::PCLPointCloud2 blob;
      pss::io::toPackedCloud2(xyz, blob);
      w.writeBinaryCompressed((dir_ / "trunc_lzf.pcd").string(), blob);
      fs::resize_file(dir_ / "trunc_lzf.pcd", fs::file_size(dir_ / "trunc_lzf.pcd") / 2);
    }
    const std::string text = plane.str();
    put("trunc_ascii.pcd", text.substr(0, text.size() / 2));
    std::string count = text;
    count.replace(count.find("POINTS 1600"), 11, "POINTS 1500");
    put("count.pcd", count);
    put("nonnum.pcd", pcdHeader("x y z", 3) + "0 0 0\n1 abc 0\n0 1 0\n");
    put("shortline.pcd", pcdHeader("x y z", 3) + "0 0 0\n1 0\n0 1 0\n");
    put("noxyz.pcd", pcdHeader("a b c", 3) + "0 0 0\n1 0 0\n0 1 0\n");
    put("empty.pcd", pcdHeader("x y z", 0));
    put("one.pcd", pcdHeader("x y z", 1) + "1 2 3\n");
    std::string same = pcdHeader("x y z", 50), line = same, nan = same;
    for (int i = 0; i < 50; ++i) {
      same += "1 2 3\n";
      line += std::to_string(0.01 * i) + " " + std::to_string(0.02 * i) + " 0\n";
      nan += "nan nan nan\n";
    }
    std::string inf = pcdHeader("x y z", 4) + "inf 0 0\n0 -inf 0\n0 0 inf\n-inf -inf -inf\n";
    put("inf.pcd", inf);
    // The good plane with a few NaN and Inf points: they are skipped as samples and fail as queries.
    std::string holes;
    {
      // Replace four data lines (keeps 1600 points).
      std::istringstream in(text);
      std::ostringstream o;
      std::string l;
      int data_line = -1;
      while (std::getline(in, l)) {
        if (data_line >= 0) {
          if (data_line == 3) l = "nan nan nan";
          if (data_line == 500) l = "inf 0 0";
          if (data_line == 901) l = "0 -inf 0";
          if (data_line == 1599) l = "nan 1 2";
          ++data_line;
        } else if (l == "DATA ascii") {
          data_line = 0;
        }
        o << l << '\n';
      }
      holes = o.str();
    }
    put("holes.pcd", holes);
    // More data lines than POINTS says.
    std::string extra = text;
    extra.replace(extra.find("WIDTH 1600"), 10, "WIDTH 1500");
    extra.replace(extra.find("POINTS 1600"), 11, "POINTS 1500");
    put("extra.pcd", extra);
    put("badtype.pcd", "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F Q\nCOUNT 1 1 1\nWIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA ascii\n0 0 0\n");
    put("noz.ply", "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nend_header\n0 0\n1 0\n0 1\n");
    put("nonnum.ply",
        "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nend_header\n0 0 0\n1 x 0\n0 1 0\n");
    pss::io::saveCloud((dir_ / "good.ply").string(), xyz);
    put("same.pcd", same);
    put("line.pcd", line);
    put("nan.pcd", nan);
    put("noend.ply", "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n");
    put("trunc_ascii.ply",
        "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nend_header\n0 0 0\n");
    pss::io::saveCloud((dir_ / "trunc_bin.ply").string(), xyz);
    fs::resize_file(dir_ / "trunc_bin.ply", fs::file_size(dir_ / "trunc_bin.ply") - 100);
  }
  static void TearDownTestSuite() { fs::remove_all(dir_); }

  void SetUp() override { out_ = pss::test::freshTestDir(dir_); }

  /** Runs the tool in the fixture directory; "OUT" in args names the per-test output directory. */
  Result run(const std::string& args) const { return pss::test::runTool(PSS_PROJECT_EXE, dir_, out_, kData, args); }

  /** Every file the tool left in the output directory. */
  std::vector<std::string> outputs() const { return pss::test::fileNames(out_); }

  pcl::PointCloud<pcl::PointNormal> readOutput(const std::string& name, pcl::PCLPointCloud2* blob = nullptr) const {
    pcl::PCLPointCloud2 b;
    pss::io::loadCloud((out_ / name).string(), b);
    pcl::PointCloud<pcl::PointNormal> c;
    pss::io::fromCloud2(b, c, name);
    if (blob) *blob = b;
    return c;
  }

  static fs::path dir_;
  fs::path out_;
};

fs::path PssProject::dir_;

// ---------------------------------------------------------------------------------------
// Bad inputs: one table, one ctest test per row.

using pss::test::BadCase;

const BadCase kBadCases[] = {
    {"MissingFile", "nonexistent.pcd OUT/o.pcd", "'nonexistent.pcd' does not exist", 1},
    {"InputIsDirectory", "adir.pcd OUT/o.pcd", "is a directory", 1},
    {"UnknownInputExtension", "cloud.xyz OUT/o.pcd", "'cloud.xyz': unknown extension", 2},
    {"UnknownOutputExtension", "good.pcd OUT/o.txt", "unknown extension", 2},
    {"GarbagePcd", "garbage.pcd OUT/o.pcd", "'garbage.pcd' is not a valid PCD file", 1},
    {"GarbagePly", "garbage.ply OUT/o.pcd", "does not start with 'ply'", 1},
    {"EmptyFile", "zero.pcd OUT/o.pcd", "the file is empty", 1},
    {"TruncatedBinaryPcd", "trunc_bin.pcd OUT/o.pcd", "'trunc_bin.pcd' is truncated", 1},
    {"TruncatedCompressedPcd", "trunc_lzf.pcd OUT/o.pcd", "'trunc_lzf.pcd' is truncated", 1},
    {"TruncatedAsciiPcd", "trunc_ascii.pcd OUT/o.pcd", "'trunc_ascii.pcd' is truncated", 1},
    {"WrongPointCount", "count.pcd OUT/o.pcd", "does not match POINTS (1500)", 1},
    {"NonNumericValue", "nonnum.pcd OUT/o.pcd", "non-numeric value 'abc'", 1},
    {"ShortLine", "shortline.pcd OUT/o.pcd", "point 2 has 2 values, expected 3", 1},
    {"PlyWithoutEndHeader", "noend.ply OUT/o.pcd", "no end_header", 1},
    {"TruncatedAsciiPly", "trunc_ascii.ply OUT/o.pcd", "'trunc_ascii.ply' is truncated", 1},
    {"TruncatedBinaryPly", "trunc_bin.ply OUT/o.pcd", "'trunc_bin.ply' is truncated", 1},
    {"NoXyzFields", "noxyz.pcd OUT/o.pcd", "'noxyz.pcd' has no x y z fields", 1},
    {"EmptyCloud", "empty.pcd OUT/o.pcd", "'empty.pcd' is empty", 1},
    {"OnePoint", "one.pcd OUT/o.pcd", "'one.pcd' has only 1 finite point", 1},
    {"OnePointGlobalRadius", "one.pcd OUT/o.pcd -radius 1", "'one.pcd'", 1},
    {"AllIdentical", "same.pcd OUT/o.pcd", "'same.pcd': all 50 finite points are identical", 1},
    {"AllIdenticalGlobalRadius", "same.pcd OUT/o.pcd -radius 1", "identical", 1},
    {"Collinear", "line.pcd OUT/o.pcd", "'line.pcd': the 50 finite points are collinear", 1},
    {"CollinearGlobalRadius", "line.pcd OUT/o.pcd -radius 0.1", "collinear", 1},
    {"NanOnly", "nan.pcd OUT/o.pcd", "'nan.pcd' has no finite point", 1},
    {"RadiusNegative", "good.pcd OUT/o.pcd -radius -1", "option -radius: -1 must be positive", 2},
    {"RadiusZero", "good.pcd OUT/o.pcd -radius 0", "option -radius: 0 must be positive", 2},
    {"RadiusNotANumber", "good.pcd OUT/o.pcd -radius abc", "option -radius: 'abc' is not a number", 2},
    {"RadiusTrailingGarbage", "good.pcd OUT/o.pcd -radius 0.1x", "'0.1x' is not a number", 2},
    {"RadiusInfinite", "good.pcd OUT/o.pcd -radius inf", "'inf' is not a number", 2},
    {"KTooSmall", "good.pcd OUT/o.pcd -k 2", "option -k: 2 must be at least 3", 2},
    {"KNotAnInteger", "good.pcd OUT/o.pcd -k 3.5", "option -k: '3.5' is not an integer", 2},
    {"KLargerThanCloud", "good.pcd OUT/o.pcd -k 5000", "needs at least 5001", 1},
    {"RadiusScaleNegative", "good.pcd OUT/o.pcd -radius_scale -2", "option -radius_scale: -2 must be positive", 2},
    {"ThreadsZero", "good.pcd OUT/o.pcd -threads 0", "option -threads: 0 must be at least 1", 2},
    {"ThreadsNotANumber", "good.pcd OUT/o.pcd -threads many", "'many' is not an integer", 2},
    {"EpsOutOfRange", "good.pcd OUT/o.pcd -eps 1", "option -eps: 1 must be in [0, 1)", 2},
    {"MaxIterationsZero", "good.pcd OUT/o.pcd -max_iterations 0", "must be at least 1", 2},
    {"ToleranceNegative", "good.pcd OUT/o.pcd -tolerance -1", "must be positive", 2},
    {"UnknownOperator", "good.pcd OUT/o.pcd -operator foo", "option -operator: unknown value 'foo'", 2},
    {"UnknownKernel", "good.pcd OUT/o.pcd -kernel box", "option -kernel: unknown value 'box'", 2},
    {"UnknownNormals", "good.pcd OUT/o.pcd -normals magic", "option -normals: unknown value 'magic'", 2},
    {"UnknownOption", "good.pcd OUT/o.pcd -radus 1", "unknown option '-radus'", 2},
    {"MissingOptionValue", "good.pcd OUT/o.pcd -radius", "option -radius needs a value", 2},
    {"RadiusAndK", "good.pcd OUT/o.pcd -radius 0.1 -k 8", "-radius and -k exclude each other", 2},
    {"MissingOutputArgument", "good.pcd", "expected an input and an output file", 2},
    {"NormalsRequired", "good.pcd OUT/o.pcd -normals oriented", "needs input normals but 'good.pcd'", 1},
    {"OutputDirectoryMissing", "good.pcd OUT/nodir/o.pcd", "does not exist", 1},
    {"QueryMissing", "good.pcd OUT/o.pcd -query nothere.pcd", "'nothere.pcd' does not exist", 1},
    {"QueryEmpty", "good.pcd OUT/o.pcd -query empty.pcd", "query cloud 'empty.pcd' is empty", 1},
    {"InfOnly", "inf.pcd OUT/o.pcd", "'inf.pcd' has no finite point (all 4 points are NaN or Inf)", 1},
    {"MoreDataThanPoints", "extra.pcd OUT/o.pcd", "'extra.pcd' is malformed: the header declares 1500 points but", 1},
    {"BadPcdType", "badtype.pcd OUT/o.pcd", "TYPE has the invalid entry 'Q'", 1},
    {"PlyWithoutZ", "noz.ply OUT/o.pcd", "'noz.ply' has no x y z fields", 1},
    {"PlyNonNumericValue", "nonnum.ply OUT/o.pcd", "'nonnum.ply' is malformed: vertex 2 has the non-numeric value 'x'", 1},
    {"PlyNormalsRequired", "good.ply OUT/o.ply -normals normals", "needs input normals but 'good.ply'", 1},
    {"QueryTruncated", "good.pcd OUT/o.pcd -query trunc_bin.pcd", "'trunc_bin.pcd' is truncated", 1},
    {"QueryNoXyz", "good.pcd OUT/o.pcd -query noxyz.pcd", "'noxyz.pcd'", 1},
    {"EpsNegative", "good.pcd OUT/o.pcd -eps -0.1", "option -eps: -0.1 must be in [0, 1)", 2},
    {"EpsNotANumber", "good.pcd OUT/o.pcd -eps abc", "option -eps: 'abc' is not a number", 2},
    {"MinNeighborsZero", "good.pcd OUT/o.pcd -min_neighbors 0", "option -min_neighbors: 0 must be at least 1", 2},
    {"RadiusNaN", "good.pcd OUT/o.pcd -radius nan", "option -radius: 'nan' is not a number", 2},
    {"RadiusOverflow", "good.pcd OUT/o.pcd -radius 1e999", "option -radius: '1e999' is not a number", 2},
    {"RadiusScaleNotANumber", "good.pcd OUT/o.pcd -radius_scale x2", "option -radius_scale: 'x2' is not a number", 2},
    {"KOverflow", "good.pcd OUT/o.pcd -k 99999999999", "option -k: '99999999999' is not an integer", 2},
    {"ThreadsNegative", "good.pcd OUT/o.pcd -threads -3", "option -threads: -3 must be at least 1", 2},
    {"MaxIterationsNotANumber", "good.pcd OUT/o.pcd -max_iterations ten", "option -max_iterations: 'ten' is not an integer", 2},
    {"ToleranceNotANumber", "good.pcd OUT/o.pcd -tolerance small", "option -tolerance: 'small' is not a number", 2},
    {"SupportTooSmall", "good.pcd OUT/o.pcd -radius 1e-9", "all 1600 points failed to project (1600 out of domain); the support is too small", 1},
};

// Lets gtest print a case by its name rather than as bytes.

class PssProjectBadInput : public PssProject, public ::testing::WithParamInterface<BadCase> {};

TEST_P(PssProjectBadInput, FailsWithOneLineAndNoOutput) {
  const BadCase& c = GetParam();
  const Result r = run(c.args);
  pss::test::expectOneLineError(r, c, "pss_project", outputs());
}

INSTANTIATE_TEST_SUITE_P(Table, PssProjectBadInput, ::testing::ValuesIn(kBadCases),
                         [](const ::testing::TestParamInfo<BadCase>& info) { return std::string(info.param.name); });

// ---------------------------------------------------------------------------------------
// Good inputs.

TEST_F(PssProject, PlaneGivesNormalsAndCurvatureWithoutNaNInTheInterior) {
  const Result r = run("good.pcd OUT/plane.pcd");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("Input as pcl::PointXYZ"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("Projected 1600 points"), std::string::npos) << r.out;
  pcl::PCLPointCloud2 blob;
  const auto c = readOutput("plane.pcd", &blob);
  EXPECT_EQ(pcl::getFieldsList(blob),
            "x y z normal_x normal_y normal_z curvature principal_curvature_x principal_curvature_y "
            "principal_curvature_z pc1 pc2");
  ASSERT_EQ(c.size(), 1600u);
  int interior = 0;
  for (int i = 4; i < 36; ++i)
    for (int j = 4; j < 36; ++j) {
      const pcl::PointNormal& p = c[40 * i + j];
      ++interior;
      ASSERT_TRUE(std::isfinite(p.x) && std::isfinite(p.normal_z) && std::isfinite(p.curvature)) << "point " << 40 * i + j;
      EXPECT_LT(std::abs(p.z), 0.0005f);
      EXPECT_GT(std::abs(p.normal_z), 0.99f);
      EXPECT_LT(std::abs(p.curvature), 5.0f);  // plane: noise-level curvature only (1/m, spacing 1 cm)
    }
  EXPECT_EQ(interior, 32 * 32);
  EXPECT_EQ(outputs(), std::vector<std::string>{"plane.pcd"});  // no temporaries left
}

TEST_F(PssProject, SpherePlyToPlyWithNormalsInput) {
  const Result r = run("DATA/sphere_1k.ply OUT/sphere.ply -operator orthogonal");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("Input as pcl::PointNormal"), std::string::npos) << r.out;
  const auto c = readOutput("sphere.ply");
  ASSERT_EQ(c.size(), 1050u);
  std::vector<float> curvature;
  for (const auto& p : c) {
    ASSERT_TRUE(std::isfinite(p.x));
    const float rad = std::sqrt(p.x * p.x + p.y * p.y + p.z * p.z);
    EXPECT_NEAR(rad, 1.0f, 0.03f);  // the samples lie at radius 0.983 to 1.008
    EXPECT_NEAR(std::abs(p.normal_x * p.x + p.normal_y * p.y + p.normal_z * p.z) / rad, 1.0f, 0.02f);
    curvature.push_back(std::abs(p.curvature));
    EXPECT_TRUE(curvature.back() > 0.3f && curvature.back() < 2.0f) << curvature.back();  // noisy samples
  }
  std::nth_element(curvature.begin(), curvature.begin() + curvature.size() / 2, curvature.end());
  EXPECT_NEAR(curvature[curvature.size() / 2], 1.0f, 0.1f);  // unit sphere: mean curvature 1
}

TEST_F(PssProject, BunnyWithNormalsMostlySucceeds) {
  const Result r = run("DATA/bun0.pcd OUT/bun.pcd");
  ASSERT_EQ(r.code, 0) << r.err;
  const auto c = readOutput("bun.pcd");
  ASSERT_EQ(c.size(), 397u);
  int finite = 0;
  for (const auto& p : c) finite += std::isfinite(p.x) ? 1 : 0;
  EXPECT_GE(finite, 390);
}

TEST_F(PssProject, ThreadCountDoesNotChangeOneByte) {
  for (const char* support : {"", "-radius 0.01"}) {
    ASSERT_EQ(run(std::string("DATA/milk.pcd OUT/t1.pcd -threads 1 ") + support).code, 0);
    ASSERT_EQ(run(std::string("DATA/milk.pcd OUT/t2.pcd -threads 2 ") + support).code, 0);
    const std::string a = readFile(out_ / "t1.pcd"), b = readFile(out_ / "t2.pcd");
    EXPECT_GT(a.size(), 13704u * 48u);
    EXPECT_TRUE(a == b) << "outputs differ with support '" << support << "'";
  }
}

TEST_F(PssProject, OwnSupportsPickThePointType) {
  Result r = run("radius.pcd OUT/r.pcd");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("Input as pss::PointRadius"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("the file's own radii"), std::string::npos) << r.out;
  r = run("ellipsoid.ply OUT/e.pcd");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("Input as pss::PointEllipsoid"), std::string::npos) << r.out;
  const auto c = readOutput("e.pcd");
  EXPECT_TRUE(std::isfinite(c[40 * 20 + 20].z));
  EXPECT_LT(std::abs(c[40 * 20 + 20].z), 0.0005f);
  r = run("radius.pcd OUT/rk.pcd -k 8");  // -k overrides the file's radii
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("per-point radii"), std::string::npos) << r.out;
}

TEST_F(PssProject, QueryPointsAreProjectedInOrder) {
  // Query: the plane lifted by 3 mm; each result lands back on the plane.
  pcl::PointCloud<pcl::PointXYZ> q;
  for (int i = 10; i < 30; ++i) q.push_back(pcl::PointXYZ(0.01f * i, 0.2f, 0.003f));
  pss::io::saveCloud((dir_ / "query.pcd").string(), q);
  const Result r = run("good.pcd OUT/q.pcd -query query.pcd");
  ASSERT_EQ(r.code, 0) << r.err;
  const auto c = readOutput("q.pcd");
  ASSERT_EQ(c.size(), q.size());
  for (std::size_t i = 0; i < c.size(); ++i) {
    EXPECT_NEAR(c[i].x, q[i].x, 0.002f);
    EXPECT_LT(std::abs(c[i].z), 0.0005f);
  }
}

TEST_F(PssProject, OutputMayNameTheInput) {
  fs::copy_file(kData + "/bun0.pcd", out_ / "in.pcd");
  const Result r = run("OUT/in.pcd OUT/in.pcd");
  ASSERT_EQ(r.code, 0) << r.err;
  pcl::PCLPointCloud2 blob;
  readOutput("in.pcd", &blob);
  EXPECT_TRUE(pss::io::describeFields(blob).has("pc1"));
  EXPECT_EQ(outputs(), std::vector<std::string>{"in.pcd"});
}

TEST_F(PssProject, FailureLeavesAnExistingOutputUntouched) {
  std::ofstream(out_ / "o.pcd") << "previous";
  EXPECT_NE(run("nan.pcd OUT/o.pcd").code, 0);
  EXPECT_EQ(readFile(out_ / "o.pcd"), "previous");
  EXPECT_EQ(outputs().size(), 1u);
}

TEST_F(PssProject, FailedRunLeavesTheInputUntouchedWhenTheOutputNamesIt) {
  // Fails after reading (all points identical), and on a bad option before reading.
  for (const char* args : {"OUT/in.pcd OUT/in.pcd", "OUT/in.pcd OUT/in.pcd -k 2"}) {
    fs::copy_file(dir_ / "same.pcd", out_ / "in.pcd", fs::copy_options::overwrite_existing);
    const std::string before = readFile(out_ / "in.pcd");
    EXPECT_NE(run(args).code, 0) << args;
    EXPECT_EQ(readFile(out_ / "in.pcd"), before) << args;
    EXPECT_EQ(outputs(), std::vector<std::string>{"in.pcd"}) << args;  // no temporaries
  }
}

TEST_F(PssProject, OutputOverTheInputEqualsOutputElsewhere) {
  // The input is read completely before anything is written: replacing it in place gives the
  // bytes that writing elsewhere gives.
  fs::copy_file(dir_ / "good.pcd", out_ / "in.pcd");
  ASSERT_EQ(run("OUT/in.pcd OUT/elsewhere.pcd").code, 0);
  ASSERT_EQ(run("OUT/in.pcd OUT/in.pcd").code, 0);
  EXPECT_TRUE(readFile(out_ / "in.pcd") == readFile(out_ / "elsewhere.pcd"));
}

TEST_F(PssProject, FailureLeavesAnExistingOutputUntouchedForEveryKindOfFailure) {
  for (const char* args : {"garbage.pcd OUT/o.pcd", "trunc_bin.ply OUT/o.pcd", "line.pcd OUT/o.pcd",
                           "good.pcd OUT/o.pcd -radius 1e-9", "good.pcd OUT/o.pcd -threads 0",
                           "good.pcd OUT/o.pcd -normals normals"}) {
    std::ofstream(out_ / "o.pcd") << "previous";
    EXPECT_NE(run(args).code, 0) << args;
    EXPECT_EQ(readFile(out_ / "o.pcd"), "previous") << args;
    EXPECT_EQ(outputs().size(), 1u) << args;
  }
}

TEST_F(PssProject, NanAndInfPointsAreSkippedAndFailAsQueries) {
  const Result r = run("holes.pcd OUT/h.pcd");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("Skipped 4 input points with non-finite coordinates"), std::string::npos) << r.out;
  const auto c = readOutput("h.pcd");
  ASSERT_EQ(c.size(), 1600u);
  for (int i : {3, 500, 901, 1599}) EXPECT_TRUE(std::isnan(c[i].x)) << i;
  EXPECT_TRUE(std::isfinite(c[40 * 20 + 20].z));
  EXPECT_FALSE(c.is_dense);
}

TEST_F(PssProject, ThreadCountDoesNotChangeOneByteForEveryInputType) {
  for (const char* in : {"radius.pcd", "ellipsoid.ply", "DATA/bun0.pcd", "DATA/sphere_1k.ply"}) {
    ASSERT_EQ(run(std::string(in) + " OUT/t1.ply -threads 1").code, 0) << in;
    ASSERT_EQ(run(std::string(in) + " OUT/t2.ply -threads 2").code, 0) << in;
    ASSERT_EQ(run(std::string(in) + " OUT/t3.ply -threads 3").code, 0) << in;
    const std::string a = readFile(out_ / "t1.ply");
    EXPECT_TRUE(a == readFile(out_ / "t2.ply")) << in;
    EXPECT_TRUE(a == readFile(out_ / "t3.ply")) << in;
  }
}

TEST_F(PssProject, NoCurvatureDropFailedAndAscii) {
  Result r = run("DATA/bun0.pcd OUT/n.pcd -no_curvature -drop_failed -ascii");
  ASSERT_EQ(r.code, 0) << r.err;
  pcl::PCLPointCloud2 blob;
  pss::io::loadCloud((out_ / "n.pcd").string(), blob);
  EXPECT_EQ(pcl::getFieldsList(blob), "x y z normal_x normal_y normal_z");
  EXPECT_NE(readFile(out_ / "n.pcd").find("DATA ascii"), std::string::npos);
  pcl::PointCloud<pcl::PointXYZ> c;
  pss::io::fromCloud2(blob, c, "n.pcd");
  EXPECT_TRUE(c.is_dense);
  for (const auto& p : c) EXPECT_TRUE(std::isfinite(p.x));
}

TEST_F(PssProject, OptionsEachWork) {
  for (const char* opts : {"-operator simple", "-operator orthogonal", "-kernel wendland", "-kernel gaussian",
                           "-normals covariance", "-eps 0.3", "-no_off_center", "-k 10 -radius_scale 2",
                           "-radius 0.03", "-max_iterations 5 -tolerance 1e-3"}) {
    const Result r = run(std::string("good.pcd OUT/o.pcd ") + opts);
    EXPECT_EQ(r.code, 0) << opts << ": " << r.err;
    EXPECT_TRUE(fs::exists(out_ / "o.pcd")) << opts;
    fs::remove(out_ / "o.pcd");
  }
}

TEST_F(PssProject, HelpListsEveryOptionWithItsDefault) {
  const Result r = run("-h");
  EXPECT_EQ(r.code, 0);
  for (const char* o : {"-radius ", "-k ", "-radius_scale", "-query", "-operator", "-normals", "-kernel", "-eps", "-min_neighbors N",
                        "-no_off_center", "-no_curvature", "-max_iterations", "-tolerance", "-threads", "-drop_failed",
                        "-ascii", "-v ", "(default: 1.5)", "(default: almost)", "(default: poly4)", "(default: 0.15)",
                        "radii chosen from the data", "1.5 x the", "the 10th and 2 x that to the 64th", "OMP_NUM_THREADS"})
    EXPECT_NE(r.out.find(o), std::string::npos) << "help lacks '" << o << "'";
  EXPECT_EQ(run("").code, 2);  // no arguments: help, failure status
}

}  // namespace
