// End-to-end tests of the pss_distance command-line tool: the statistics of points at a known
// radius against a sphere cloud, a sphere mesh and the sphere's surface, the coloured PLY and
// the histogram PNG, a bundled scan against itself shifted, the same output for any thread
// count, and one error line, a non-zero exit code and no output file for every bad input.
#include <pss/io/cloud_io.h>
#include <pss/io/image_io.h>

#include <pcl/point_types.h>

#include "tool_test_support.h"

#include <gtest/gtest.h>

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

std::string cloudHeader(std::size_t points) {
  return "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH " + std::to_string(points) +
         "\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS " + std::to_string(points) + "\nDATA ascii\n";
}

// Fibonacci spiral on the unit sphere: point i of n.
void spiral(int i, int n, double& x, double& y, double& z) {
  const double golden = M_PI * (3.0 - std::sqrt(5.0));
  z = 1.0 - (2.0 * i + 1.0) / n;
  const double rho = std::sqrt(1.0 - z * z);
  x = rho * std::cos(golden * i);
  y = rho * std::sin(golden * i);
}

/** n points at radius r (a spiral turned against the reference's), and \a nan NaN points. */
std::string shell(int n, double r, int nan) {
  std::ostringstream s;
  s.precision(9);
  s << cloudHeader(n + nan);
  for (int i = 0; i < nan; ++i) s << "nan nan nan\n";
  for (int i = 0; i < n; ++i) {
    double x, y, z;
    spiral(i, n, x, y, z);
    s << r * y << ' ' << r * z << ' ' << r * x << '\n';
  }
  return s.str();
}

constexpr int kRings = 30, kSegments = 60;

/** A closed latitude-longitude mesh of the unit sphere, ascii PLY with faces. */
std::string sphereMesh() {
  std::ostringstream v, f;
  v.precision(9);
  int nv = 0, nf = 0;
  v << "0 0 1\n";
  ++nv;
  for (int i = 1; i < kRings; ++i)
    for (int j = 0; j < kSegments; ++j, ++nv) {
      const double th = M_PI * i / kRings, ph = 2 * M_PI * j / kSegments;
      v << std::sin(th) * std::cos(ph) << ' ' << std::sin(th) * std::sin(ph) << ' ' << std::cos(th) << '\n';
    }
  v << "0 0 -1\n";
  const int south = nv++;
  auto at = [](int i, int j) { return 1 + (i - 1) * kSegments + j % kSegments; };
  for (int j = 0; j < kSegments; ++j, ++nf) f << "3 0 " << at(1, j) << ' ' << at(1, j + 1) << '\n';
  for (int i = 1; i + 1 < kRings; ++i)
    for (int j = 0; j < kSegments; ++j, nf += 2) {
      f << "3 " << at(i, j) << ' ' << at(i + 1, j) << ' ' << at(i + 1, j + 1) << '\n';
      f << "3 " << at(i, j) << ' ' << at(i + 1, j + 1) << ' ' << at(i, j + 1) << '\n';
    }
  for (int j = 0; j < kSegments; ++j, ++nf) f << "3 " << south << ' ' << at(kRings - 1, j + 1) << ' ' << at(kRings - 1, j) << '\n';
  return "ply\nformat ascii 1.0\nelement vertex " + std::to_string(nv) +
         "\nproperty float x\nproperty float y\nproperty float z\nelement face " + std::to_string(nf) +
         "\nproperty list uchar int vertex_indices\nend_header\n" + v.str() + f.str();
}

/** The value of the statistics line "<key>   <value>" on stdout (NaN when missing). */
double stat(const std::string& out, const std::string& key) {
  std::istringstream in(out);
  std::string line;
  while (std::getline(in, line))
    if (line.rfind(key + " ", 0) == 0) return std::strtod(line.c_str() + key.size(), nullptr);
  return NAN;
}

class PssDistance : public ::testing::Test {
protected:
  static void SetUpTestSuite() {
    dir_ = pss::test::makeScratchDir("pss_distance_test");
    const auto put = [](const std::string& name, const std::string& text) { std::ofstream(dir_ / name) << text; };
    put("sphere.pcd", shell(3000, 1.0, 0));
    put("shell.pcd", shell(500, 1.1, 1));
    put("near.pcd", shell(400, 1.02, 0));
    put("far.pcd", shell(50, 5.0, 0));
    put("mesh.ply", sphereMesh());
    put("empty.pcd", cloudHeader(0));
    std::string nan = cloudHeader(5);
    for (int i = 0; i < 5; ++i) nan += "nan nan nan\n";
    put("nan.pcd", nan);
    pcl::PointCloud<pcl::PointXYZ> bunny;
    pss::io::loadCloud(kData + "/bun0.pcd", bunny);
    for (auto& p : bunny) p.x += 0.001f;
    pss::io::saveCloud((dir_ / "bun0_shifted.pcd").string(), bunny);
  }
  static void TearDownTestSuite() { fs::remove_all(dir_); }
  void SetUp() override { out_ = pss::test::freshTestDir(dir_); }
  Result run(const std::string& args, const std::string& env = "") const {
    return pss::test::runTool(PSS_DISTANCE_EXE, dir_, out_, kData, args, env);
  }
  std::vector<std::string> outputs() const { return pss::test::fileNames(out_); }
  static fs::path dir_;
  fs::path out_;
};

fs::path PssDistance::dir_;

using pss::test::BadCase;

const BadCase kBadCases[] = {
    {"MissingReference", "nothere.pcd shell.pcd -out OUT/o.ply -histogram OUT/h.png", "nothere.pcd", 1},
    {"MissingCompared", "sphere.pcd nothere.pcd -out OUT/o.ply -histogram OUT/h.png", "nothere.pcd", 1},
    {"EmptyReference", "empty.pcd shell.pcd -out OUT/o.ply -histogram OUT/h.png", "is empty", 1},
    {"EmptyCompared", "sphere.pcd empty.pcd -out OUT/o.ply -histogram OUT/h.png", "is empty", 1},
    {"NanCompared", "sphere.pcd nan.pcd -out OUT/o.ply -histogram OUT/h.png", "got a distance", 1},
    {"NanReference", "nan.pcd shell.pcd -out OUT/o.ply", "no finite point", 1},
    {"RangeReversed", "sphere.pcd shell.pcd -out OUT/o.ply -range 2,1", "option -range: LO 2 must be below HI 1", 2},
    {"RangeEqual", "sphere.pcd shell.pcd -out OUT/o.ply -range 1,1", "must be below", 2},
    {"RangeNotNumbers", "sphere.pcd shell.pcd -out OUT/o.ply -range a,b", "option -range: 'a' is not a number", 2},
    {"RangeOneNumber", "sphere.pcd shell.pcd -out OUT/o.ply -range 1", "is not LO,HI", 2},
    {"OutNotPly", "sphere.pcd shell.pcd -out OUT/o.pcd", "option -out: ", 2},
    {"HistogramNotPng", "sphere.pcd shell.pcd -histogram OUT/h.jpg", "option -histogram: ", 2},
    {"OneFile", "sphere.pcd -out OUT/o.ply", "expected a reference and a compared cloud", 2},
    {"RadiusWithoutSurface", "sphere.pcd shell.pcd -out OUT/o.ply -radius 0.2", "-to_surface", 2},
    {"BinsZero", "sphere.pcd shell.pcd -histogram OUT/h.png -bins 0", "option -bins: 0 must be at least 1", 2},
    {"UnknownOption", "sphere.pcd shell.pcd -out OUT/o.ply -frobnicate", "unknown option '-frobnicate'", 2},
    {"MissingDirectory", "sphere.pcd shell.pcd -out OUT/no/o.ply", "does not exist", 1},
    {"SurfaceOutOfReach", "sphere.pcd far.pcd -to_surface -radius 0.2 -out OUT/o.ply", "outside the surface's support", 1},
};

class PssDistanceBadInput : public PssDistance, public ::testing::WithParamInterface<BadCase> {};

TEST_P(PssDistanceBadInput, FailsWithOneLineAndNoOutput) {
  const BadCase& c = GetParam();
  pss::test::expectOneLineError(run(c.args), c, "pss_distance", outputs());
}

INSTANTIATE_TEST_SUITE_P(Table, PssDistanceBadInput, ::testing::ValuesIn(kBadCases),
                         [](const ::testing::TestParamInfo<BadCase>& info) { return std::string(info.param.name); });

TEST_F(PssDistance, HelpListsTheOptionsWithTheirDefaults) {
  const Result r = run("-h");
  EXPECT_EQ(r.code, 0);
  for (const char* o : {"-out F.ply", "-histogram F.png", "-range LO,HI", "-bins N", "(default: 40)", "-to_surface",
                        "-radius R", "-k K", "-operator OP", "(default: orthogonal)", "-threads N", "800 x 480"})
    EXPECT_NE(r.out.find(o), std::string::npos) << o;
}

TEST_F(PssDistance, RefusesToOverwriteAnInput) {
  const std::string before = pss::test::readFile(dir_ / "shell.pcd");
  const Result r = run("sphere.pcd shell.pcd -out shell.ply -histogram shell.pcd");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("option -histogram"), std::string::npos) << r.err;  // not a .png
  const Result r2 = run("sphere.pcd mesh.ply -out mesh.ply");
  EXPECT_EQ(r2.code, 2);
  EXPECT_NE(r2.err.find("refusing to overwrite the input 'mesh.ply'"), std::string::npos) << r2.err;
  EXPECT_EQ(pss::test::readFile(dir_ / "shell.pcd"), before);
  EXPECT_FALSE(fs::exists(dir_ / "shell.ply"));
}

// Nearest-point distances of points at radius 1.1 to a 3000-point spiral on the unit sphere:
// 0.1 <= d <= sqrt(0.01 + 1.1 delta^2), delta = 1.5 sqrt(4 pi / n) the covering-radius bound
// of test_distance.cpp.
TEST_F(PssDistance, CloudReferenceWritesColouredPlyAndHistogram) {
  const std::string before = pss::test::readFile(dir_ / "shell.pcd");
  const Result r = run("sphere.pcd shell.pcd -out OUT/c.ply -histogram OUT/h.png");
  ASSERT_EQ(r.code, 0) << r.err << r.out;
  const double delta = 1.5 * std::sqrt(4 * M_PI / 3000);
  const double upper = std::sqrt(0.01 + 1.1 * delta * delta);
  std::printf("[ measured ] cloud: mean %.5f max %.5f (bounds [0.1, %.5f])\n", stat(r.out, "mean"), stat(r.out, "max"),
              upper);
  EXPECT_EQ(stat(r.out, "points"), 501);
  EXPECT_EQ(stat(r.out, "no distance"), 1);
  for (const char* k : {"mean", "rms", "max", "p50", "p90", "p95", "p99"}) {
    EXPECT_GE(stat(r.out, k), 0.1 - 1e-6) << k;
    EXPECT_LE(stat(r.out, k), upper) << k;
  }
  EXPECT_LE(stat(r.out, "p50"), stat(r.out, "p90"));
  EXPECT_LE(stat(r.out, "p99"), stat(r.out, "max"));
  EXPECT_EQ(pss::test::readFile(dir_ / "shell.pcd"), before);  // input untouched

  const std::string ply = pss::test::readFile(out_ / "c.ply");
  const std::string header = ply.substr(0, ply.find("end_header"));
  for (const char* h : {"element vertex 501", "property float x", "property uchar red", "property uchar green",
                        "property uchar blue", "property float distance", "comment pss_distance colour map: cool-warm",
                        "comment pss_distance colour range: 0 "})
    EXPECT_NE(header.find(h), std::string::npos) << h << "\n" << header;
  pcl::PCLPointCloud2 blob;
  pss::io::loadCloud((out_ / "c.ply").string(), blob);
  ASSERT_EQ(blob.width * blob.height, 501u);
  const std::vector<double> d = pss::io::fieldValues(blob, "distance");
  EXPECT_TRUE(std::isnan(d[0]));
  double mx = 0;
  for (std::size_t i = 1; i < d.size(); ++i) mx = std::max(mx, d[i]);
  EXPECT_NEAR(mx, stat(r.out, "max"), 1e-5 * mx);

  const pss::io::RgbImage png = pss::io::loadRgbPng((out_ / "h.png").string());
  EXPECT_EQ(png.width, 800);
  EXPECT_EQ(png.height, 480);
}

// The mesh's vertices are on the unit sphere and it is convex, so every point of it has a radius
// in [1 - s, 1], s the largest sagitta (circumradius rho of a triangle: 1 - sqrt(1 - rho^2)),
// and a point at 1.1 is 0.1 to 0.1 + s from it. The largest triangles are the right triangles
// at the equator, legs 2 pi / 60 and pi / 30 (0.1047): rho = hypotenuse / 2 = 0.0741, s = 2.75e-3.
TEST_F(PssDistance, MeshReference) {
  const Result r = run("mesh.ply shell.pcd -out OUT/m.ply");
  ASSERT_EQ(r.code, 0) << r.err << r.out;
  EXPECT_NE(r.out.find("nearest triangle"), std::string::npos) << r.out;
  const double rho = std::hypot(2 * M_PI / kSegments, M_PI / kRings) / 2, s = 1 - std::sqrt(1 - rho * rho);
  for (const char* k : {"mean", "max", "p50", "p99"}) {
    EXPECT_GE(stat(r.out, k), 0.1 - 1e-6) << k;  // the sphere holds the mesh
    EXPECT_LE(stat(r.out, k), 0.1 + s + 1e-6) << k;
  }
  std::printf("[ measured ] mesh: mean %.6f max %.6f (in [0.1, %.5f])\n", stat(r.out, "mean"), stat(r.out, "max"), 0.1 + s);
  EXPECT_NE(pss::test::readFile(out_ / "m.ply").find("(mesh, nearest triangle)"), std::string::npos);
}

// Points at 1.02 against the surface of the sphere cloud, global radius h = 0.2. The plain
// surface (-no_bias_correction) is the sphere of radius r* = R - delta, delta = h^2 / 12
// (test_projection.cpp), so the orthogonal projection distance is 0.02 + delta within the bias
// bound there: 10 % of delta plus the sampling term sqrt(0.0198) h^2 / 2 / sqrt(N_eff), N_eff
// = 9/25 of the samples in a support disc (pi h^2 / (4 pi / n)). With the bias correction (the
// default) the surface moves back to R: the median distance is 0.02 within the same bound.
TEST_F(PssDistance, SurfaceReference) {
  const double h = 0.2, delta = h * h / 12, neff = 9.0 / 25.0 * M_PI * h * h / (4 * M_PI / 3000);
  const double tol = 0.1 * delta + std::sqrt(0.0198) * h * h / 2 / std::sqrt(neff);
  const Result plain = run("sphere.pcd near.pcd -to_surface -radius 0.2 -no_bias_correction -histogram OUT/s.png");
  ASSERT_EQ(plain.code, 0) << plain.err << plain.out;
  EXPECT_EQ(stat(plain.out, "no distance"), 0);
  std::printf("[ measured ] plain surface: mean %.6f p50 %.6f max %.6f (0.02 + delta = %.6f within %.2e)\n",
              stat(plain.out, "mean"), stat(plain.out, "p50"), stat(plain.out, "max"), 0.02 + delta, tol);
  for (const char* k : {"mean", "p50", "p99", "max"}) EXPECT_NEAR(stat(plain.out, k), 0.02 + delta, tol) << k;
  EXPECT_TRUE(fs::exists(out_ / "s.png"));
  const Result corrected = run("sphere.pcd near.pcd -to_surface -radius 0.2");
  ASSERT_EQ(corrected.code, 0) << corrected.err << corrected.out;
  std::printf("[ measured ] corrected surface: mean %.6f p50 %.6f max %.6f\n", stat(corrected.out, "mean"),
              stat(corrected.out, "p50"), stat(corrected.out, "max"));
  EXPECT_NEAR(stat(corrected.out, "p50"), 0.02, tol);
}

TEST_F(PssDistance, SameOutputForAnyThreadCount) {
  ASSERT_EQ(run("sphere.pcd near.pcd -to_surface -out OUT/a.ply -threads 1 -radius 0.2").code, 0);
  ASSERT_EQ(run("sphere.pcd near.pcd -to_surface -out OUT/b.ply -threads 2 -radius 0.2").code, 0);
  ASSERT_EQ(run("mesh.ply shell.pcd -out OUT/c.ply -threads 1").code, 0);
  ASSERT_EQ(run("mesh.ply shell.pcd -out OUT/d.ply -threads 2").code, 0);
  EXPECT_EQ(pss::test::readFile(out_ / "a.ply"), pss::test::readFile(out_ / "b.ply"));
  EXPECT_EQ(pss::test::readFile(out_ / "c.ply"), pss::test::readFile(out_ / "d.ply"));
}

// The bundled bunny against itself moved by 1 mm along x: every point's own original is 1 mm
// away, so no nearest-point distance exceeds 1 mm.
TEST_F(PssDistance, BundledScanShifted) {
  const Result r = run("DATA/bun0.pcd bun0_shifted.pcd -out OUT/b.ply -histogram OUT/b.png -range 0,0.001");
  ASSERT_EQ(r.code, 0) << r.err << r.out;
  EXPECT_EQ(stat(r.out, "points"), 397);
  EXPECT_EQ(stat(r.out, "no distance"), 0);
  EXPECT_LE(stat(r.out, "max"), 0.001 * (1 + 1e-4));
  EXPECT_GT(stat(r.out, "p50"), 0.0);
  std::printf("[ measured ] bun0 shifted 1 mm: mean %.3g p50 %.3g max %.3g\n", stat(r.out, "mean"), stat(r.out, "p50"),
              stat(r.out, "max"));
  EXPECT_NE(pss::test::readFile(out_ / "b.ply").find("comment pss_distance colour range: 0 0.001"), std::string::npos);
  const Result same = run("DATA/bun0.pcd DATA/bun0.pcd");
  ASSERT_EQ(same.code, 0) << same.err;
  EXPECT_EQ(stat(same.out, "max"), 0.0);
}

}  // namespace
