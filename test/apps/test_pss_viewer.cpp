// End-to-end tests of the pss_viewer command-line tool, offscreen (-screenshot): a bundled scan
// gives a non-empty PNG that is byte-identical for the same camera; each layer asked for shows
// (the curvature colours, the ray-cast surface, the ellipsoid supports of a synthetic sphere);
// bad input gives one error line, a non-zero exit code and no screenshot; without a display a
// clear one-line message. The tool runs under `xvfb-run -a` when DISPLAY is not set.
#include "tool_test_support.h"

#include <pss/io/image_io.h>

#include <gtest/gtest.h>

#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>
#include <string>
#include <vector>

namespace fs = std::filesystem;

namespace {

const std::string kData = PSS_DATA_DIR;
const unsigned char kBackground[3] = {32, 32, 40};

using Result = pss::test::ToolResult;
using pss::test::readFile;

bool hasDisplay() {
  const char* d = std::getenv("DISPLAY");
  return d && *d;
}

bool hasXvfbRun() { return std::system("command -v xvfb-run > /dev/null 2>&1") == 0; }

/** Pixels of \a path for which \a pred(r, g, b) holds. */
std::size_t countPixels(const fs::path& path, const std::function<bool(int, int, int)>& pred) {
  const pss::io::RgbImage im = pss::io::loadRgbPng(path.string());
  std::size_t n = 0;
  for (int y = 0; y < im.height; ++y)
    for (int x = 0; x < im.width; ++x) {
      const unsigned char* p = im.pixel(x, y);
      n += pred(p[0], p[1], p[2]);
    }
  return n;
}

bool notBackground(int r, int g, int b) {
  return std::abs(r - kBackground[0]) + std::abs(g - kBackground[1]) + std::abs(b - kBackground[2]) > 24;
}

/** A saturated colour (the curvature map), unlike the grey-white points and the dark background. */
bool saturated(int r, int g, int b) { return std::max({r, g, b}) - std::min({r, g, b}) > 100; }

class PssViewer : public ::testing::Test {
protected:
  static void SetUpTestSuite() {
    dir_ = pss::test::makeScratchDir("pss_viewer_test");
    // A unit sphere of 400 samples (Fibonacci spiral) with ellipsoidal supports: tangential
    // half-axes 0.35 and 0.25, 0.1 along the outward normal.
    std::ofstream f(dir_ / "sphere_ellipsoids.pcd");
    const int n = 400;
    f << "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z normal_x normal_y normal_z t1_x t1_y t1_z t2_x t2_y t2_z a1 a2 a3\n"
         "SIZE 4 4 4 4 4 4 4 4 4 4 4 4 4 4 4\nTYPE F F F F F F F F F F F F F F F\nCOUNT 1 1 1 1 1 1 1 1 1 1 1 1 1 1 1\n"
      << "WIDTH " << n << "\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS " << n << "\nDATA ascii\n";
    for (int i = 0; i < n; ++i) {
      const double z = 1.0 - (2.0 * i + 1.0) / n, r = std::sqrt(1.0 - z * z), phi = i * M_PI * (3.0 - std::sqrt(5.0));
      const double x = r * std::cos(phi), y = r * std::sin(phi);
      // t1 along the parallel, t2 = n x t1 (right-handed [t1 t2 n]).
      double t1[3] = {-std::sin(phi), std::cos(phi), 0.0};
      const double t2[3] = {y * t1[2] - z * t1[1], z * t1[0] - x * t1[2], x * t1[1] - y * t1[0]};
      f << x << ' ' << y << ' ' << z << ' ' << x << ' ' << y << ' ' << z << ' ' << t1[0] << ' ' << t1[1] << ' ' << t1[2]
        << ' ' << t2[0] << ' ' << t2[1] << ' ' << t2[2] << " 0.35 0.25 0.1\n";
    }
  }
  static void TearDownTestSuite() { fs::remove_all(dir_); }
  void SetUp() override {
    if (!hasDisplay() && !hasXvfbRun()) GTEST_SKIP() << "no DISPLAY and no xvfb-run (install the Debian package xvfb)";
    out_ = pss::test::freshTestDir(dir_);
  }

  /** Runs the viewer (under xvfb-run -a without a display) with \a args. */
  Result run(const std::string& args, bool display = true) const {  // NOLINT: counts runs_
    std::string env = "OMP_NUM_THREADS=2";
    if (!display)
      env = "env -u DISPLAY OMP_NUM_THREADS=2";
    else if (!hasDisplay())  // -a from a server number of this process: parallel runs of xvfb-run
      env += " xvfb-run -a -n " + std::to_string(200 + (::getpid() % 400) * 16 + (runs_++ % 16));  // all start at :99 otherwise

    return pss::test::runTool(PSS_VIEWER_EXE, dir_, out_, kData, args, env);
  }

  std::vector<std::string> outputs() const { return pss::test::fileNames(out_); }

  static fs::path dir_;
  static int runs_;
  fs::path out_;
};

fs::path PssViewer::dir_;
int PssViewer::runs_ = 0;

TEST_F(PssViewer, ScreenshotOfBundledScanIsNonEmptyAndDeterministic) {
  const std::string view = " -width 200 -height 150 -azimuth 20 -elevation 10";
  const Result a = run("DATA/bun0.pcd -screenshot OUT/a.png -layers points,normals" + view);
  ASSERT_EQ(a.code, 0) << a.err;
  const Result b = run("DATA/bun0.pcd -screenshot OUT/b.png -layers points,normals" + view);
  ASSERT_EQ(b.code, 0) << b.err;
  const std::string pa = readFile(out_ / "a.png"), pb = readFile(out_ / "b.png");
  ASSERT_GT(pa.size(), 33u);
  EXPECT_EQ(pa.compare(0, 8, "\x89PNG\r\n\x1a\n"), 0);
  EXPECT_TRUE(pa == pb) << "two runs with the same camera gave different PNGs";
  const pss::io::RgbImage im = pss::io::loadRgbPng((out_ / "a.png").string());
  EXPECT_EQ(im.width, 200);
  EXPECT_EQ(im.height, 150);
  EXPECT_GT(countPixels(out_ / "a.png", notBackground), 500u);
}

TEST_F(PssViewer, CurvatureLayerShowsItsColours) {
  const std::string view = " -width 200 -height 150";
  const Result off = run("DATA/bun0.pcd -screenshot OUT/off.png -layers points" + view);
  ASSERT_EQ(off.code, 0) << off.err;
  const Result on = run("DATA/bun0.pcd -screenshot OUT/on.png -layers points,curvature" + view);
  ASSERT_EQ(on.code, 0) << on.err;
  EXPECT_NE(on.out.find("Mean curvature of"), std::string::npos) << on.out;
  const std::size_t without = countPixels(out_ / "off.png", saturated), with = countPixels(out_ / "on.png", saturated);
  EXPECT_LT(without, 10u);
  EXPECT_GT(with, 300u);
}

TEST_F(PssViewer, RayCastSurfaceAndQuadsFillTheSilhouette) {
  // The sphere's surface alone, seen from +z: a filled disc, not just the sample dots.
  const std::string args = "sphere_ellipsoids.pcd -width 120 -height 90 -from 0,0,5 -look_at 0,0,0";
  const Result pts = run(args + " -screenshot OUT/points.png -layers points -point_size 1");
  ASSERT_EQ(pts.code, 0) << pts.err;
  const Result surf = run(args + " -screenshot OUT/surface.png -layers surface");
  ASSERT_EQ(surf.code, 0) << surf.err;
  EXPECT_NE(surf.out.find("Ray-cast 120 x 90 pixels"), std::string::npos) << surf.out;
  const std::size_t p = countPixels(out_ / "points.png", notBackground), s = countPixels(out_ / "surface.png", notBackground);
  // The unit sphere at distance 5 under a 30 degree field of view: radius ~ 0.2 * 90 / 0.536 / 2 px.
  EXPECT_GT(s, 1500u);
  EXPECT_GT(s, 2 * p);
  // The quads layer: the valid quads of pss::AdaptiveDisplaySampler drawn by VTK (backface
  // culling on) cover the same disc, from far fewer rays.
  const Result quads = run(args + " -screenshot OUT/quads.png -layers quads");
  ASSERT_EQ(quads.code, 0) << quads.err;
  EXPECT_NE(quads.out.find("Adaptive sampling of"), std::string::npos) << quads.out;
  const std::size_t q = countPixels(out_ / "quads.png", notBackground);
  EXPECT_NEAR(double(q), double(s), 0.1 * double(s));
}

TEST_F(PssViewer, EllipsoidSupportsAreDrawn) {
  const std::string args = "sphere_ellipsoids.pcd -width 120 -height 90";
  const Result pts = run(args + " -screenshot OUT/points.png -layers points -point_size 1");
  ASSERT_EQ(pts.code, 0) << pts.err;
  const Result sup = run(args + " -screenshot OUT/supports.png -layers supports");
  ASSERT_EQ(sup.code, 0) << sup.err;
  EXPECT_NE(sup.out.find("pss::PointEllipsoid"), std::string::npos) << sup.out;
  EXPECT_GT(countPixels(out_ / "supports.png", notBackground), 2 * countPixels(out_ / "points.png", notBackground));
}

TEST_F(PssViewer, PclViewerCameraParameters) {
  // clip/focal/position/view up/fovy (radians)/window size, as pcl_viewer's 'c' key prints them.
  const Result r = run("sphere_ellipsoids.pcd -screenshot OUT/cam.png -layers points -camera 0.1,20/0,0,0/0,0,5/0,1,0/0.5236/100,80/0,0");
  ASSERT_EQ(r.code, 0) << r.err;
  const pss::io::RgbImage im = pss::io::loadRgbPng((out_ / "cam.png").string());
  EXPECT_EQ(im.width, 100);
  EXPECT_EQ(im.height, 80);
  EXPECT_GT(countPixels(out_ / "cam.png", notBackground), 500u);
}

TEST_F(PssViewer, KeysToggleLayersLikeTheLayersOption) {
  // v turns the curvature on; k twice leaves the points as they were; t then y: the surface.
  const std::string view = "DATA/bun0.pcd -width 160 -height 120";
  ASSERT_EQ(run(view + " -screenshot OUT/layers.png -layers points,curvature,surface").code, 0);
  const Result keys = run(view + " -screenshot OUT/keys.png -layers points -keys v,k,k,t,y");
  ASSERT_EQ(keys.code, 0) << keys.err;
  EXPECT_NE(keys.out.find("curvature on"), std::string::npos) << keys.out;
  EXPECT_TRUE(readFile(out_ / "layers.png") == readFile(out_ / "keys.png")) << "the keys gave another picture";
}

TEST_F(PssViewer, HelpListsLayersAndKeys) {
  const Result r = run("-h");
  EXPECT_EQ(r.code, 0);
  for (const char* s : {"-screenshot", "-layers", "curvature", "surface", "quads", "-up", "-from", "-look_at", "(default: "})
    EXPECT_NE(r.out.find(s), std::string::npos) << s;
}

class PssViewerBad : public PssViewer, public ::testing::WithParamInterface<pss::test::BadCase> {};

TEST_P(PssViewerBad, OneLineErrorAndNoScreenshot) {
  const pss::test::BadCase& c = GetParam();
  const Result r = run(c.args);
  pss::test::expectOneLineError(r, c, "pss_viewer", outputs());
}

INSTANTIATE_TEST_SUITE_P(
    Cases, PssViewerBad,
    ::testing::Values(
        pss::test::BadCase{"missing_file", "OUT/../nope.pcd -screenshot OUT/s.png", "nope.pcd", 1},
        pss::test::BadCase{"unknown_layer", "DATA/bun0.pcd -screenshot OUT/s.png -layers points,shiny", "unknown layer 'shiny'", 2},
        pss::test::BadCase{"not_png", "DATA/bun0.pcd -screenshot OUT/s.jpg", "must be a .png file", 2},
        pss::test::BadCase{"bad_extension", "DATA/README.md -screenshot OUT/s.png", "unknown extension", 2},
        pss::test::BadCase{"missing_mesh", "DATA/bun0.pcd -screenshot OUT/s.png -layers mesh -mesh OUT/../none.ply", "none.ply", 1},
        pss::test::BadCase{"no_directory", "DATA/bun0.pcd -screenshot OUT/sub/s.png", "does not exist", 1},
        pss::test::BadCase{"bad_camera", "DATA/bun0.pcd -screenshot OUT/s.png -camera OUT/../none.cam", "-camera", 1},
        pss::test::BadCase{"bad_key", "DATA/bun0.pcd -screenshot OUT/s.png -keys v,q", "'q' is not a layer key", 2},
        pss::test::BadCase{"bad_up", "DATA/bun0.pcd -screenshot OUT/s.png -up w", "-up", 2}),
    [](const ::testing::TestParamInfo<pss::test::BadCase>& i) { return std::string(i.param.name); });

TEST_F(PssViewer, NoDisplayIsOneClearLine) {
  const Result r = run("DATA/bun0.pcd -screenshot OUT/s.png", false);
  pss::test::expectOneLineError(r, {"no_display", "", "no display", 1}, "pss_viewer", outputs());
  // A display that cannot be opened: the same, not VTK's abort.
  const Result bad = pss::test::runTool(PSS_VIEWER_EXE, dir_, out_, kData, "DATA/bun0.pcd -screenshot OUT/s.png",
                                        "DISPLAY=:12345");
  pss::test::expectOneLineError(bad, {"bad_display", "", "no display", 1}, "pss_viewer", outputs());
}

}  // namespace
