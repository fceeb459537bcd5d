// End-to-end tests of the pss_render command-line tool: a bundled scan renders to a complete
// PNG whose bytes do not depend on the thread count (also with shadows and occlusion); the
// sensor view of an organized scan keeps its grid; the up axis keeps a model upright; colour
// by a field draws its bar; every bad input or option gives exit code != 0, exactly one line
// on stderr naming the problem, and no output file.
#include "tool_test_support.h"

#include <pss/io/cloud_io.h>
#include <pss/io/image_io.h>

#include <pcl/point_types.h>

#include <gtest/gtest.h>

#include <sys/wait.h>

#include <cmath>
#include <cstdlib>
#include <cstring>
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

std::uint32_t bigEndian(const std::string& s, std::size_t at) {
  const auto* p = reinterpret_cast<const unsigned char*>(s.data() + at);
  return (std::uint32_t(p[0]) << 24) | (std::uint32_t(p[1]) << 16) | (std::uint32_t(p[2]) << 8) | p[3];
}

class PssRender : public ::testing::Test {
protected:
  static void SetUpTestSuite() {
    dir_ = pss::test::makeScratchDir("pss_render_test");
    std::ofstream(dir_ / "empty.pcd") << "";
    std::ofstream(dir_ / "line.pcd") << "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\n"
                                        "WIDTH 30\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 30\nDATA ascii\n"
                                     << [] {
                                          std::string s;
                                          for (int i = 0; i < 30; ++i) s += std::to_string(0.01 * i) + " 0 0\n";
                                          return s;
                                        }();
  }
  static void TearDownTestSuite() { fs::remove_all(dir_); }
  void SetUp() override { out_ = pss::test::freshTestDir(dir_); }

  Result run(const std::string& args, const std::string& env = "") const {
    return pss::test::runTool(PSS_RENDER_EXE, dir_, out_, kData, args, env);
  }

  std::vector<std::string> outputs() const { return pss::test::fileNames(out_); }

  static fs::path dir_;
  fs::path out_;
};

fs::path PssRender::dir_;

TEST_F(PssRender, BundledScanRendersIdenticallyForAnyThreadCount) {
  const Result one = run("DATA/bun0.pcd OUT/one.png -width 160 -height 120", "OMP_NUM_THREADS=1");
  ASSERT_EQ(one.code, 0) << one.err;
  const Result two = run("DATA/bun0.pcd OUT/two.png -width 160 -height 120", "OMP_NUM_THREADS=2");
  ASSERT_EQ(two.code, 0) << two.err;
  const Result opt = run("DATA/bun0.pcd OUT/opt.png -width 160 -height 120 -threads 2");
  ASSERT_EQ(opt.code, 0) << opt.err;
  const std::string a = readFile(out_ / "one.png"), b = readFile(out_ / "two.png"), c = readFile(out_ / "opt.png");
  ASSERT_GT(a.size(), 33u);
  EXPECT_EQ(a.compare(0, 8, "\x89PNG\r\n\x1a\n"), 0);
  EXPECT_EQ(bigEndian(a, 16), 160u);
  EXPECT_EQ(bigEndian(a, 20), 120u);
  EXPECT_TRUE(a == b) << "image differs between 1 and 2 threads";
  EXPECT_TRUE(a == c);
  EXPECT_NE(one.out.find("hits"), std::string::npos) << one.out;
  EXPECT_EQ(one.out.find(" 0 hits"), std::string::npos) << one.out;  // the scan is in view
  EXPECT_EQ(outputs().size(), 3u);  // no temporary files left
}

TEST_F(PssRender, HelpPrintsDefaults) {
  const Result r = run("-h");
  EXPECT_EQ(r.code, 0);
  const std::string all = r.out + r.err;
  for (const char* s : {"-width", "-azimuth", "-elevation", "512", "30", "-k", "-radius_scale", "radii chosen from the data"})
    EXPECT_NE(all.find(s), std::string::npos) << s;
}

TEST_F(PssRender, BadInputsGiveOneLineAndNoOutput) {
  struct Case {
    std::string args;
    int code;
    std::string needle;
  };
  const std::vector<Case> cases = {
      {"missing.pcd OUT/a.png", 1, "missing.pcd"},
      {"empty.pcd OUT/a.png", 1, "empty.pcd"},
      {"line.pcd OUT/a.png", 1, "collinear"},
      {"DATA/bun0.pcd OUT/a.pcd", 2, ".png"},
      {"DATA/bun0.pcd OUT/nodir/a.png", 1, "nodir"},
      {"DATA/bun0.pcd OUT/a.png -width 0", 2, "-width"},
      {"DATA/bun0.pcd OUT/a.png -azimuth x", 2, "-azimuth"},
      {"DATA/bun0.pcd OUT/a.png -operator magic", 2, "-operator"},
      {"DATA/bun0.pcd OUT/a.png -bogus", 2, "-bogus"},
      {"DATA/bun0.pcd OUT/a.png -up w", 2, "-up"},
      {"DATA/bun0.pcd OUT/a.png -view top", 2, "-view"},
      {"DATA/bun0.pcd OUT/a.png -light 0,0,0", 2, "zero direction"},
      {"DATA/bun0.pcd OUT/a.png -light 1,2", 2, "-light"},
      {"DATA/bun0.pcd OUT/a.png -from 1,2", 2, "-from"},
      {"DATA/bun0.pcd OUT/a.png -ao 0", 2, "-ao"},
      {"DATA/bun0.pcd OUT/a.png -color_range 2,1", 2, "L < H"},
      {"DATA/bun0.pcd OUT/a.png -color nosuch", 1, "no field 'nosuch'"},
      {"DATA/bun0.pcd", 2, "expected an input and an output"},
      {"DATA/bun0.pcd OUT/a.png -radius 1e-6", 1, ""},  // supports too small: nothing to see
  };
  for (const Case& c : cases) {
    const Result r = run(c.args);
    if (c.needle.empty()) {
      // A valid command whose image is background only still succeeds, with a warning.
      EXPECT_EQ(r.code, 0) << c.args << ": " << r.err;
      fs::remove(out_ / "a.png");
      continue;
    }
    EXPECT_EQ(r.code, c.code) << c.args << ": " << r.err;
    const auto lines = r.errLines();
    ASSERT_EQ(lines.size(), 1u) << c.args << ": " << r.err;
    EXPECT_NE(lines[0].find("[pss_render] error:"), std::string::npos) << lines[0];
    EXPECT_NE(lines[0].find(c.needle), std::string::npos) << c.args << ": " << lines[0];
    EXPECT_TRUE(outputs().empty()) << c.args;
  }
}

bool isBackground(const std::uint8_t* p) { return p[0] == 32 && p[1] == 32 && p[2] == 40; }

// The sensor view (the default for a file whose VIEWPOINT is not the identity) of an organized
// scan: the image has the scan's grid size and its hits are where the grid has points, in
// order (the grid mirrored left to right agrees far less: the scan's left quarter is empty).
// The surface reaches about a support radius past the edges of the scan and bridges small
// holes, so the agreement is not 1.
TEST_F(PssRender, SensorViewOfAnOrganizedScanKeepsItsGrid) {
  pcl::PCLPointCloud2 blob;
  Eigen::Vector4f origin;
  Eigen::Quaternionf orientation;
  pss::io::loadCloud(kData + "/table_scene_mug_stereo_textured.pcd", blob, &origin, &orientation);
  pcl::PointCloud<pcl::PointXYZ> full;
  pss::io::fromCloud2(blob, full, "table scene");
  ASSERT_EQ(full.height, 480u);
  ASSERT_LT(orientation.w(), 0.5f);  // not the identity
  // Every fourth row and column: 160 x 120, the pose kept.
  pcl::PointCloud<pcl::PointXYZ> grid;
  grid.width = 160, grid.height = 120;
  for (int r = 0; r < 120; ++r)
    for (int c = 0; c < 160; ++c) grid.push_back(full.at(4 * c, 4 * r));
  grid.width = 160, grid.height = 120, grid.is_dense = false;
  grid.sensor_origin_ = origin, grid.sensor_orientation_ = orientation;
  pss::io::saveCloud((out_ / "grid.pcd").string(), grid, true);
  const Result r = run("OUT/grid.pcd OUT/s.png -k 16");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("sensor pose, intrinsics fitted"), std::string::npos) << r.out;
  const pss::io::RgbImage image = pss::io::loadRgbPng((out_ / "s.png").string());
  ASSERT_EQ(image.width, 160);
  ASSERT_EQ(image.height, 120);
  std::size_t agree = 0, flipped = 0, finite = 0;
  for (int y = 0; y < 120; ++y)
    for (int x = 0; x < 160; ++x) {
      const bool point = std::isfinite(grid.at(x, y).x);
      finite += point;
      agree += point == !isBackground(image.pixel(x, y));
      flipped += point == !isBackground(image.pixel(159 - x, y));
    }
  const double a = double(agree) / (160 * 120), f = double(flipped) / (160 * 120);
  std::printf("[ measured ] sensor view: hits agree with the grid's points at %.4f of the pixels (mirrored: %.4f); "
              "%zu finite points\n",
              a, f, finite);
  EXPECT_GT(a, 0.88);
  EXPECT_LT(f, a - 0.15);
}

// A cylinder along y renders taller than wide under the default up (y), and lying under z.
TEST_F(PssRender, UpAxisKeepsAModelUpright) {
  pcl::PointCloud<pcl::PointXYZ> cyl;
  for (int i = 0; i < 60; ++i)
    for (int j = 0; j < 100; ++j) {
      const double a = 2 * M_PI * i / 60.0;
      cyl.push_back(pcl::PointXYZ(0.3f * std::cos(a), -1.0f + 0.02f * j, 0.3f * std::sin(a)));
    }
  pss::io::saveCloud((out_ / "cyl.pcd").string(), cyl, true);
  struct Box {
    int x0 = 1 << 30, x1 = -1, y0 = 1 << 30, y1 = -1;
  };
  auto box = [&](const std::string& args) {
    const Result r = run("OUT/cyl.pcd OUT/c.png -width 120 -height 120 -k 12 " + args);
    EXPECT_EQ(r.code, 0) << r.err;
    const pss::io::RgbImage image = pss::io::loadRgbPng((out_ / "c.png").string());
    Box b;
    for (int y = 0; y < image.height; ++y)
      for (int x = 0; x < image.width; ++x)
        if (!isBackground(image.pixel(x, y))) b.x0 = std::min(b.x0, x), b.x1 = std::max(b.x1, x), b.y0 = std::min(b.y0, y), b.y1 = std::max(b.y1, y);
    return b;
  };
  const Box up = box(""), lying = box("-up z");
  std::printf("[ measured ] cylinder along y: %d x %d px under up y, %d x %d under up z\n", up.x1 - up.x0, up.y1 - up.y0,
              lying.x1 - lying.x0, lying.y1 - lying.y0);
  EXPECT_GT(up.y1 - up.y0, 2 * (up.x1 - up.x0));
  EXPECT_GT(lying.x1 - lying.x0, lying.y1 - lying.y0);
}

// A scan away from its sensor (identity VIEWPOINT: the sensor at the origin) is seen from the
// sensor's side by default, in the sensor frame's convention (x right, y down, as pcl_viewer
// shows it): a square at z = 2 with its (x > 0, y < 0) quadrant cut away shows the gap at the
// upper right. A model around the origin keeps the plain orbit.
TEST_F(PssRender, ScanIsSeenFromItsSensorSide) {
  pcl::PointCloud<pcl::PointXYZ> scan;
  for (int i = 0; i < 60; ++i)
    for (int j = 0; j < 60; ++j) {
      const float x = -0.5f + i / 59.0f, y = -0.5f + j / 59.0f;
      if (x > 0.05f && y < -0.05f) continue;
      scan.push_back(pcl::PointXYZ(x, y, 2.0f + 0.05f * x * x));
    }
  pss::io::saveCloud((out_ / "scan.pcd").string(), scan, true);
  const Result r = run("OUT/scan.pcd OUT/s.png -width 120 -height 120 -k 12");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("orbit from the sensor's side, up -y"), std::string::npos) << r.out;
  const pss::io::RgbImage image = pss::io::loadRgbPng((out_ / "s.png").string());
  int x0 = 1 << 30, x1 = -1, y0 = 1 << 30, y1 = -1;
  for (int y = 0; y < image.height; ++y)
    for (int x = 0; x < image.width; ++x)
      if (!isBackground(image.pixel(x, y))) x0 = std::min(x0, x), x1 = std::max(x1, x), y0 = std::min(y0, y), y1 = std::max(y1, y);
  ASSERT_GT(x1 - x0, 20);
  const int cx = (x0 + x1) / 2, cy = (y0 + y1) / 2;
  int quadrant[2][2] = {{0, 0}, {0, 0}};  // [bottom][right]
  for (int y = y0; y <= y1; ++y)
    for (int x = x0; x <= x1; ++x)
      if (!isBackground(image.pixel(x, y))) ++quadrant[y > cy][x > cx];
  std::printf("[ measured ] hits per quadrant: top left %d, top right %d, bottom left %d, bottom right %d\n",
              quadrant[0][0], quadrant[0][1], quadrant[1][0], quadrant[1][1]);
  EXPECT_LT(quadrant[0][1], quadrant[0][0] / 2);  // the surface reaches a support radius into the gap
  EXPECT_GT(quadrant[1][1], quadrant[0][0] / 2);
  EXPECT_GT(quadrant[1][0], quadrant[0][0] / 2);
  // A model whose box holds the sensor origin: the orbit.
  pcl::PointCloud<pcl::PointXYZ> model;
  for (const auto& p : scan) model.push_back(pcl::PointXYZ(p.x, p.y, p.z - 2.0f));
  pss::io::saveCloud((out_ / "model.pcd").string(), model, true);
  const Result m = run("OUT/model.pcd OUT/m.png -width 64 -height 64 -k 12");
  ASSERT_EQ(m.code, 0) << m.err;
  EXPECT_NE(m.out.find("camera orbit, up +y"), std::string::npos) << m.out;
}

// Colour by a field of the input: the bar at the right edge runs from blue (low, bottom) to
// red (high, top); curvature works too. Shadows and occlusion stay thread-independent.
TEST_F(PssRender, ColourBarShadowsAndOcclusion) {
  const Result r = run("DATA/bun0.pcd OUT/f.png -width 200 -height 160 -color z");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("Colour by z: range"), std::string::npos) << r.out;
  const pss::io::RgbImage image = pss::io::loadRgbPng((out_ / "f.png").string());
  const int x = image.width - 4 - 3;  // the middle of the bar (scale 1 below 400 rows)
  const std::uint8_t* top = image.pixel(x, 14);
  const std::uint8_t* bottom = image.pixel(x, image.height - 15);
  EXPECT_GT(top[0], top[2] + 100) << int(top[0]) << " " << int(top[2]);
  EXPECT_GT(bottom[2], bottom[0] + 100) << int(bottom[0]) << " " << int(bottom[2]);
  EXPECT_EQ(run("DATA/bun0.pcd OUT/k.png -width 64 -height 48 -color mean_curvature").code, 0);

  const std::string args = "DATA/bun0.pcd OUT/%s -width 96 -height 72 -shadows -light 1,1,1 -light -1,0.5,1,0.5 -ao 6";
  auto with = [&](const char* name) {
    char b[256];
    std::snprintf(b, sizeof b, args.c_str(), name);
    return std::string(b);
  };
  ASSERT_EQ(run(with("one.png"), "OMP_NUM_THREADS=1").code, 0);
  const Result two = run(with("two.png"), "OMP_NUM_THREADS=2");
  ASSERT_EQ(two.code, 0) << two.err;
  EXPECT_NE(two.out.find("2 lights, shadows, ambient occlusion 6 rays"), std::string::npos) << two.out;
  EXPECT_TRUE(readFile(out_ / "one.png") == readFile(out_ / "two.png"));
  ASSERT_EQ(run("DATA/bun0.pcd OUT/plain.png -width 96 -height 72 -light 1,1,1 -light -1,0.5,1,0.5").code, 0);
  EXPECT_FALSE(readFile(out_ / "plain.png") == readFile(out_ / "one.png"));  // the shadows and occlusion show
}

}  // namespace
