// End-to-end tests of the pss_complex command-line tool: build a complex from a small cube OFF
// (8 / 12 / 6 cells), project a cloud onto it (points on the cube, a cell field, NaN for the
// failures), the help, and bad inputs: one error line, a non-zero exit code and no output.
#include <pss/cellcomplex/cell_complex.h>
#include <pss/cellcomplex/mesh_complex.h>
#include <pss/io/cell_complex_io.h>
#include <pss/io/cloud_io.h>
#include <pss/io/image_io.h>
#include <pss/io/triangle_mesh_io.h>
#include <pss/surface/pinhole_camera.h>

#include <pcl/conversions.h>
#include <pcl/point_types.h>

#include "tool_test_support.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

namespace fs = std::filesystem;

namespace {

const std::string kData = PSS_DATA_DIR;
using Result = pss::test::ToolResult;

/** The unit cube, each face an n x n grid of quads, as OFF text (quads as 4-gons). */
std::string cubeOff(int n) {
  std::map<std::array<int, 3>, int> index;
  std::vector<std::array<int, 3>> v;
  std::vector<std::array<int, 4>> q;
  auto vertex = [&](std::array<int, 3> p) {
    auto it = index.find(p);
    if (it != index.end()) return it->second;
    v.push_back(p);
    return index[p] = int(v.size()) - 1;
  };
  for (int a = 0; a < 3; ++a)
    for (int s = 0; s < 2; ++s) {
      const int b = (a + 1) % 3, c = (a + 2) % 3;
      auto at = [&](int i, int j) {
        std::array<int, 3> p{};
        p[std::size_t(a)] = s * n;
        p[std::size_t(b)] = i;
        p[std::size_t(c)] = j;
        return vertex(p);
      };
      for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j) {
          if (s == 1) q.push_back({at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1)});
          else q.push_back({at(i, j), at(i, j + 1), at(i + 1, j + 1), at(i + 1, j)});
        }
    }
  std::ostringstream o;
  o << "OFF\n" << v.size() << ' ' << q.size() << " 0\n";
  for (const auto& p : v) o << double(p[0]) / n << ' ' << double(p[1]) / n << ' ' << double(p[2]) / n << '\n';
  for (const auto& f : q) o << "4 " << f[0] << ' ' << f[1] << ' ' << f[2] << ' ' << f[3] << '\n';
  return o.str();
}

std::string header(std::size_t points) {
  return "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH " + std::to_string(points) +
         "\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS " + std::to_string(points) + "\nDATA ascii\n";
}

/** The unit cube's surface, an n x n grid per face at the cell centres, label = face id, as
 *  ascii PCD with the fields x y z and \a field (uint); \a tweak may change the labels. */
std::string labelledCubePcd(int n, const std::string& field = "label", int relabel_first = 0, bool nan_point = false) {
  std::ostringstream body;
  std::size_t count = 0;
  for (int a = 0; a < 3; ++a)
    for (int v = 0; v < 2; ++v)
      for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j) {
          double p[3];
          p[a] = v;
          p[(a + 1) % 3] = (i + 0.5) / n;
          p[(a + 2) % 3] = (j + 0.5) / n;
          const int label = count < std::size_t(relabel_first) ? 7 : 2 * a + v;
          body << p[0] << ' ' << p[1] << ' ' << p[2] << ' ' << label << '\n';
          ++count;
        }
  if (nan_point) {
    body << "nan nan nan 3\n";
    ++count;
  }
  return "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z " + field + "\nSIZE 4 4 4 4\nTYPE F F F U\nCOUNT 1 1 1 1\nWIDTH " +
         std::to_string(count) + "\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS " + std::to_string(count) +
         "\nDATA ascii\n" + body.str();
}

class PssComplex : public ::testing::Test {
protected:
  static void SetUpTestSuite() {
    dir_ = pss::test::makeScratchDir("pss_complex_test");
    const auto put = [](const std::string& name, const std::string& text) { std::ofstream(dir_ / name) << text; };
    put("cube.off", cubeOff(4));
    {  // the same cube as an ascii PLY mesh
      std::istringstream off(cubeOff(4));
      std::string keyword;
      std::size_t nv = 0, nf = 0, ne = 0;
      off >> keyword >> nv >> nf >> ne;
      std::ostringstream ply;
      ply << "ply\nformat ascii 1.0\nelement vertex " << nv << "\nproperty float x\nproperty float y\nproperty float z\n"
          << "element face " << nf << "\nproperty list uchar int vertex_indices\nend_header\n";
      std::string line;
      std::getline(off, line);
      while (std::getline(off, line)) ply << line << '\n';
      put("cube_mesh.ply", ply.str());
    }
    put("garbage.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n");
    put("cube_labels.pcd", labelledCubePcd(8, "label", 0, true));
    put("cube_seg.pcd", labelledCubePcd(8, "seg"));
    put("few_labels.pcd", labelledCubePcd(8, "label", 3));
    {  // the labelled cube as an ascii PLY point cloud (x y z label)
      std::istringstream pcd(labelledCubePcd(8));
      std::string line, body;
      std::size_t n = 0;
      while (std::getline(pcd, line) && line.rfind("DATA", 0) != 0) {}
      while (std::getline(pcd, line)) {
        body += line + "\n";
        ++n;
      }
      put("cube_labels.ply",
          "ply\nformat ascii 1.0\nelement vertex " + std::to_string(n) +
              "\nproperty float x\nproperty float y\nproperty float z\nproperty uint label\nend_header\n" + body);
    }
    {  // one label only
      std::string one = labelledCubePcd(4, "label", 1000);
      put("one_label.pcd", one);
    }
    put("notoff.off", "PLY\n");
    // Query: near a face middle, near an edge, near a corner, far away, NaN.
    put("query.pcd", header(5) + "0.5 0.45 1.03\n1.02 0.5 1.02\n1.03 1.03 1.03\n9 9 9\nnan nan nan\n");
    put("far.pcd", header(2) + "9 9 9\n-9 5 5\n");
    // The cube of 8 x 8 quads per face, as a complex, and closed curves drawn 0.02 above its top
    // face: a circle of radius 0.3 about the face's middle, one of 0.45 that starts on the face
    // and leaves it.
    put("cube8.off", cubeOff(8));
    {
      const pss::io::TriangleMesh m = pss::io::loadTriangleMesh((dir_ / "cube8.off").string());
      pss::io::saveCellComplex((dir_ / "cube8.ply").string(), pss::complexFromMesh(m.vertices, m.triangles));
    }
    const auto circle = [](double r, double cx) {
      std::ostringstream o;
      o << header(60);
      for (int i = 0; i < 60; ++i) {
        const double a = 2 * 3.14159265358979323846 * i / 60;
        o << cx + r * std::cos(a) << ' ' << 0.5 + r * std::sin(a) << " 1.02\n";
      }
      return o.str();
    };
    put("circle.pcd", circle(0.3, 0.5));
    put("wide.pcd", circle(0.45, 0.3));
    put("bad_complex.ply", "ply\nformat ascii 1.0\ncomment psc_version 1\nelement vertex 1\nproperty float x\n"
                           "property float y\nproperty float z\nproperty float nx\nproperty float ny\nproperty float nz\n"
                           "property int cell\nelement cell 1\nproperty uchar dim\nproperty uchar closed\n"
                           "property float h\nproperty list uchar int boundary\nend_header\n0 0 0 0 0 0 0\n1 0 -1 0\n");
  }
  static void TearDownTestSuite() { fs::remove_all(dir_); }
  void SetUp() override { out_ = pss::test::freshTestDir(dir_); }
  Result run(const std::string& args) const { return pss::test::runTool(PSS_COMPLEX_EXE, dir_, out_, kData, args); }
  std::vector<std::string> outputs() const { return pss::test::fileNames(out_); }
  static fs::path dir_;
  fs::path out_;
};

fs::path PssComplex::dir_;

using pss::test::BadCase;

const BadCase kBadCases[] = {
    {"NoCommand", "-angle 30", "expected a command", 2},
    {"UnknownCommand", "frob cube.off OUT/c.ply", "unknown command 'frob'", 2},
    {"MeshWrongExtension", "mesh bad_complex.ply OUT/m.stl", "unknown extension (expected .ply, .vtk or .obj)", 2},
    {"MeshInvalidComplex", "mesh bad_complex.ply OUT/m.ply", "bad_complex.ply", 1},
    {"MeshMissingComplex", "mesh nothere.ply OUT/m.ply", "nothere.ply", 1},
    {"MissingFile", "build nothere.off OUT/c.ply", "cannot read 'nothere.off'", 1},
    {"TruncatedOff", "build garbage.off OUT/c.ply", "'garbage.off' line 5: unexpected end of file", 1},
    {"NotOff", "build notoff.off OUT/c.ply", "not an OFF file", 1},
    {"BadAngle", "build cube.off OUT/c.ply -angle 0", "option -angle: 0 must be in (0, 180)", 2},
    {"AngleNotANumber", "build cube.off OUT/c.ply -angle abc", "option -angle: 'abc' is not a number", 2},
    {"BadHFactor", "build cube.off OUT/c.ply -h_factor -1", "option -h_factor: -1 must be positive", 2},
    {"BuildMissingOutput", "build cube.off", "build expects an input mesh and an output complex", 2},
    {"BuildWrongExtension", "build cube.off OUT/c.pcd", "the complex is written as .ply", 2},
    {"BuildInputWrongExtension", "build cube.obj OUT/c.ply",
     "must be a mesh (.off, .ply) or a labelled cloud (.pcd, .ply)", 2},
    {"LabelsMissingField", "build query.pcd OUT/c.ply", "'query.pcd' has no 'label' field (it has: x y z)", 1},
    {"LabelsOneLabel", "build one_label.pcd OUT/c.ply",
     "'one_label.pcd': complexFromLabels: the cloud has a single label (7)", 1},
    {"LabelsTooFew", "build few_labels.pcd OUT/c.ply", "label 7 has 3 points", 1},
    {"LabelsWrongField", "build cube_seg.pcd OUT/c.ply", "has no 'label' field (it has: x y z seg)", 1},
    {"LabelsBadMeet", "build cube_labels.pcd OUT/c.ply -meet 0", "option -meet: 0 must be positive", 2},
    {"OutputDirectoryMissing", "build cube.off OUT/nodir/c.ply", "does not exist", 1},
    {"ProjectMissingComplex", "project nothere.ply query.pcd OUT/o.pcd", "nothere.ply", 1},
    {"ProjectInvalidComplex", "project bad_complex.ply query.pcd OUT/o.pcd", "bad_complex.ply", 1},
    {"ProjectMissingQuery", "project bad_complex.ply", "project expects a complex, a query cloud and an output cloud",
     2},
    {"UnknownOption", "build cube.off OUT/c.ply -frobnicate", "unknown option '-frobnicate'", 2},
    {"RenderWrongExtension", "render bad_complex.ply OUT/r.jpg", "the output must be a .png file", 2},
    {"RenderInvalidComplex", "render bad_complex.ply OUT/r.png", "bad_complex.ply", 1},
    {"RenderMissingComplex", "render nothere.ply OUT/r.png", "nothere.ply", 1},
    {"RenderMissingOutput", "render bad_complex.ply", "render expects a complex and an output image", 2},
    {"RenderBadWidth", "render bad_complex.ply OUT/r.png -width 0", "-width", 2},
    {"RenderBadElevation", "render bad_complex.ply OUT/r.png -elevation 100", "-elevation", 2},
    {"TrimMissingCurve", "trim cube8.ply", "trim expects a complex, a curve cloud and an output complex", 2},
    {"TrimBadKeep", "trim cube8.ply circle.pcd OUT/t.ply -keep sideways", "option -keep: 'sideways' is not inside, outside or both", 2},
    {"TrimWrongExtension", "trim cube8.ply circle.pcd OUT/t.pcd", "the complex is written as .ply", 2},
    {"TrimPatchOutOfRange", "trim cube8.ply circle.pcd OUT/t.ply -patch 99", "option -patch: 99 is not a cell", 1},
    {"TrimNotAPatch", "trim cube8.ply circle.pcd OUT/t.ply -patch 0", "is a 0-cell, not a patch", 1},
    {"TrimCurveLeavesThePatch", "trim cube8.ply wide.pcd OUT/t.ply", "(the curve leaves it or touches its boundary", 1},
    {"TrimCurveOffTheComplex", "trim cube8.ply far.pcd OUT/t.ply", "the curve's first point does not project onto a patch", 1},
    {"TrimMissingComplex", "trim nothere.ply circle.pcd OUT/t.ply", "nothere.ply", 1},
};

class PssComplexBadInput : public PssComplex, public ::testing::WithParamInterface<BadCase> {};

TEST_P(PssComplexBadInput, FailsWithOneLineAndNoOutput) {
  const BadCase& c = GetParam();
  const Result r = run(c.args);
  pss::test::expectOneLineError(r, c, "pss_complex", outputs());
}

INSTANTIATE_TEST_SUITE_P(Table, PssComplexBadInput, ::testing::ValuesIn(kBadCases),
                         [](const ::testing::TestParamInfo<BadCase>& info) { return std::string(info.param.name); });

TEST_F(PssComplex, HelpListsTheOptionsWithTheirDefaults) {
  const Result r = run("-h");
  EXPECT_EQ(r.code, 0);
  for (const char* o : {"build mesh.{off,ply} complex.ply", "project complex.ply query.{pcd,ply}", "mesh complex.ply output.{ply,vtk,obj}",
                        "render complex.ply output.png", "trim complex.ply curve.{pcd,ply} output.ply", "-keep K",
                        "(default: inside)", "-patch N", "-hint x,y,z", "-spacing S", "-trim_h_factor F", "-azimuth A", "-width W", "-cells", "-angle A",
                        "(default: 30)", "-corner_angle C", "(default: 60)", "-h_factor F", "(default: 2.5)",
                        "-threads N", "-ascii", "Exit status"})
    EXPECT_NE(r.out.find(o), std::string::npos) << o;
}

TEST_F(PssComplex, BuildsTheCubeAndProjectsOntoIt) {
  const std::string before = pss::test::readFile(dir_ / "cube.off");
  Result r = run("build cube.off OUT/c.ply");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("n0 = 8 points, n1 = 12 curves, n2 = 6 patches"), std::string::npos) << r.out;
  EXPECT_EQ(pss::test::readFile(dir_ / "cube.off"), before);
  const pss::CellComplex cc = pss::io::loadCellComplex((out_ / "c.ply").string());
  EXPECT_EQ(cc.size(), 26);

  r = run("project OUT/c.ply query.pcd OUT/p.pcd");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("1 on patches, 1 on curves, 1 on points, 2 failed (NaN)"), std::string::npos) << r.out;
  pcl::PCLPointCloud2 blob;
  pss::io::loadCloud((out_ / "p.pcd").string(), blob);
  EXPECT_EQ(pss::io::describeFields(blob).list(), "x y z normal_x normal_y normal_z curvature cell");
  EXPECT_FALSE(blob.is_dense);
  pcl::PointCloud<pcl::PointNormal> p;
  pcl::fromPCLPointCloud2(blob, p);
  ASSERT_EQ(p.size(), 5u);
  // float output: 1e-6.
  EXPECT_NEAR(p[0].x, 0.5, 1e-6);
  EXPECT_NEAR(p[0].y, 0.45, 1e-6);
  EXPECT_NEAR(p[0].z, 1.0, 1e-6);
  EXPECT_NEAR(std::abs(p[0].normal_z), 1.0, 1e-6);
  EXPECT_NEAR(p[1].x, 1.0, 1e-6);
  EXPECT_NEAR(p[1].z, 1.0, 1e-6);
  EXPECT_NEAR(p[2].x, 1.0, 1e-6);
  EXPECT_NEAR(p[2].y, 1.0, 1e-6);
  EXPECT_NEAR(p[2].z, 1.0, 1e-6);
  EXPECT_TRUE(std::isnan(p[3].x));
  EXPECT_TRUE(std::isnan(p[4].x));
  const std::vector<double> cell = pss::io::fieldValues(blob, "cell");
  ASSERT_EQ(cell.size(), 5u);
  EXPECT_EQ(cc.cell(int(cell[0])).dim, 2);
  EXPECT_EQ(cc.cell(int(cell[1])).dim, 1);
  EXPECT_EQ(cc.cell(int(cell[2])).dim, 0);
  EXPECT_EQ(cell[3], -1.0);
}

TEST_F(PssComplex, MeshesTheCubeWithItsEdges) {
  ASSERT_EQ(run("build cube.off OUT/c.ply").code, 0);
  const Result r = run("mesh OUT/c.ply OUT/m.ply");
  ASSERT_EQ(r.code, 0) << r.err;
  const pss::io::TriangleMesh m = pss::io::loadTriangleMesh((out_ / "m.ply").string());
  // 6 faces x 4 x 4 quads x 2 triangles over the 8 + 12 x 3 + 6 x 9 grid vertices.
  EXPECT_EQ(m.triangles.cols(), 192);
  EXPECT_EQ(m.vertices.cols(), 98);
  for (Eigen::Index i = 0; i < m.vertices.cols(); ++i) {  // on the cube (float file: 1e-6)
    const Eigen::Vector3d p = m.vertices.col(i);
    double d = 1e9;
    for (int k = 0; k < 3; ++k) d = std::min({d, std::abs(p(k)), std::abs(p(k) - 1)});
    EXPECT_LT(d, 1e-6);
  }
}

TEST_F(PssComplex, RendersTheCube) {
  // The default orbit camera (azimuth 30, elevation 20, fov 30, up +y) around the bounding
  // sphere of the samples, which include the corners: centre (0.5, 0.5, 0.5), radius sqrt(3)/2.
  // The cube's faces are exact planes ending at their edges, so the picture is the box's: per
  // pixel, the first crossing of the ray with [0, 1]^3 and the shade 255 base (0.15 + 0.85
  // |n . d|) of pss_render's headlight, up to pixels at the silhouette and the edges.
  ASSERT_EQ(run("build cube.off OUT/c.ply").code, 0);
  const Result r = run("render OUT/c.ply OUT/r.png -width 64 -height 48");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("Rendering 64 x 48, camera orbit"), std::string::npos) << r.out;
  const pss::io::RgbImage image = pss::io::loadRgbPng((out_ / "r.png").string());
  ASSERT_EQ(image.width, 64);
  ASSERT_EQ(image.height, 48);
  const pss::PinholeCamera cam = pss::PinholeCamera::orbit(Eigen::Vector3d::Constant(0.5), std::sqrt(3.0) / 2.0, 30.0,
                                                           20.0, 64, 48, 30.0, Eigen::Vector3d::UnitY());
  const double base[3] = {0.85, 0.82, 0.75};
  int hits = 0, wrong = 0;
  int per_face[6] = {0, 0, 0, 0, 0, 0};
  for (int y = 0; y < 48; ++y)
    for (int x = 0; x < 64; ++x) {
      const pss::Ray ray = cam.ray(x, y);
      const Eigen::Vector3d o = ray.origin, d = ray.direction.normalized();
      double t0 = -1e300, t1 = 1e300;
      int axis = -1;
      for (int k = 0; k < 3; ++k) {
        double a = (0.0 - o(k)) / d(k), b = (1.0 - o(k)) / d(k);
        if (a > b) std::swap(a, b);
        if (a > t0) t0 = a, axis = k;
        t1 = std::min(t1, b);
      }
      const bool hit = t0 <= t1 && t0 > 0.0;
      const unsigned char* px = image.pixel(x, y);
      const bool background = px[0] == 32 && px[1] == 32 && px[2] == 40;
      if (!hit) {
        wrong += !background;
        continue;
      }
      ++hits;
      const Eigen::Vector3d p = o + t0 * d;
      ++per_face[2 * axis + (p(axis) > 0.5 ? 1 : 0)];
      const double v = 0.15 + 0.85 * std::abs(d(axis));
      bool ok = !background;
      for (int c = 0; c < 3; ++c) ok = ok && std::abs(int(px[c]) - int(std::lround(255.0 * base[c] * v))) <= 2;
      wrong += !ok;
    }
  std::printf("cube picture: %d of %d pixels on the box, %d differ from the box's picture\n", hits, 64 * 48, wrong);
  EXPECT_GT(hits, 64 * 48 / 5);
  int faces_seen = 0;
  for (int f : per_face) faces_seen += f > 20;
  EXPECT_EQ(faces_seen, 3);  // three faces face the camera
  EXPECT_LE(wrong, 64 * 48 / 50);  // the silhouette and edge pixels at most
  // Identical for any thread count.
  ASSERT_EQ(run("render OUT/c.ply OUT/one.png -width 64 -height 48 -threads 1").code, 0);
  ASSERT_EQ(run("render OUT/c.ply OUT/two.png -width 64 -height 48 -threads 2").code, 0);
  EXPECT_EQ(pss::test::readFile(out_ / "one.png"), pss::test::readFile(out_ / "two.png"));
  EXPECT_EQ(pss::test::readFile(out_ / "one.png"), pss::test::readFile(out_ / "r.png"));
  // -cells colours the three faces apart: three distinct hues.
  ASSERT_EQ(run("render OUT/c.ply OUT/cells.png -width 64 -height 48 -cells").code, 0);
  const pss::io::RgbImage cells = pss::io::loadRgbPng((out_ / "cells.png").string());
  std::map<std::array<int, 3>, int> colours;
  for (int y = 0; y < 48; ++y)
    for (int x = 0; x < 64; ++x) {
      const unsigned char* px = cells.pixel(x, y);
      // The hue of a pixel: its colour over its largest channel, to 1/8.
      const int m = std::max({int(px[0]), int(px[1]), int(px[2]), 1});
      ++colours[{8 * px[0] / m, 8 * px[1] / m, 8 * px[2] / m}];
    }
  int big = 0;
  for (const auto& c : colours) big += c.second > 40;
  EXPECT_GE(big, 4);  // the background and three faces
}

TEST_F(PssComplex, BuildsFromAPlyMesh) {
  const Result r = run("build cube_mesh.ply OUT/c.ply -ascii");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("n0 = 8 points, n1 = 12 curves, n2 = 6 patches"), std::string::npos) << r.out;
  EXPECT_EQ(pss::io::loadCellComplex((out_ / "c.ply").string()).size(), 26);
}

TEST_F(PssComplex, HelpListsTheLabelledBuild) {
  const Result r = run("-h");
  EXPECT_EQ(r.code, 0);
  for (const char* o : {"build labelled.{pcd,ply} complex.ply", "-meet M", "(default: 2)", "-smooth P", "(default: 0)",
                        "-label_field L", "(default: label)"})
    EXPECT_NE(r.out.find(o), std::string::npos) << o;
}

TEST_F(PssComplex, BuildsFromALabelledCloud) {
  // PCD with a NaN point (skipped) and the same cloud as a PLY: 8 / 12 / 6, corners exact.
  for (const char* input : {"cube_labels.pcd", "cube_labels.ply"}) {
    const Result r = run(std::string("build ") + input + " OUT/c.ply");
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_NE(r.out.find("n0 = 8 points, n1 = 12 curves, n2 = 6 patches"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("6 distinct in field label"), std::string::npos) << r.out;
    if (std::string(input) == "cube_labels.pcd")
      EXPECT_NE(r.out.find("Skipped 1 input points"), std::string::npos) << r.out;
    const pss::CellComplex cc = pss::io::loadCellComplex((out_ / "c.ply").string());
    ASSERT_EQ(cc.size(), 26);
    for (const pss::Cell& c : cc.cells())
      if (c.dim == 0)
        for (int k = 0; k < 3; ++k)  // float file: to float precision
          EXPECT_NEAR(std::min(std::abs(c.samples[0].position(k)), std::abs(c.samples[0].position(k) - 1.0)), 0.0,
                      1e-6);
  }
  // Another field name.
  const Result r = run("build cube_seg.pcd OUT/s.ply -label_field seg -h_factor 3 -smooth 1");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("n0 = 8 points, n1 = 12 curves, n2 = 6 patches"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("0 labels changed by the smoothing"), std::string::npos) << r.out;
  // The complex meshes.
  const Result m = run("mesh OUT/s.ply OUT/m.ply");
  ASSERT_EQ(m.code, 0) << m.err;
  EXPECT_TRUE(fs::exists(out_ / "m.ply"));
}

TEST_F(PssComplex, AllPointsFailingIsAnErrorWithoutOutput) {
  ASSERT_EQ(run("build cube.off OUT/c.ply").code, 0);
  const Result r = run("project OUT/c.ply far.pcd OUT/p.pcd");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("all 2 points failed"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(out_ / "p.pcd"));
}

TEST_F(PssComplex, TrimsTheCubesTopFaceByACircle) {
  const std::string before = pss::test::readFile(dir_ / "cube8.ply");
  Result r = run("trim cube8.ply circle.pcd OUT/hole.ply -keep outside");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(pss::test::readFile(dir_ / "cube8.ply"), before);
  EXPECT_NE(r.out.find("n0 = 8 points, n1 = 13 curves, n2 = 6 patches"), std::string::npos) << r.out;
  const pss::CellComplex cube = pss::io::loadCellComplex((dir_ / "cube8.ply").string());
  pss::CellComplex hole = pss::io::loadCellComplex((out_ / "hole.ply").string());
  ASSERT_EQ(hole.size(), cube.size() + 1);
  const pss::Cell& curve = hole.cell(hole.size() - 1);
  EXPECT_EQ(curve.dim, 1);
  EXPECT_TRUE(curve.closed);
  for (const pss::CellSample& s : curve.samples) {  // the circle, on the top face (float file)
    EXPECT_NEAR(s.position.z(), 1.0, 1e-6);
    EXPECT_NEAR(std::hypot(s.position.x() - 0.5, s.position.y() - 0.5), 0.3, 1e-3);
  }
  hole.build();
  // Half way from the middle to the circle: on the curve; beyond it, the face.
  const pss::CellProjection in = hole.project(Eigen::Vector3d(0.65, 0.5, 1.02));
  ASSERT_EQ(in.status, pss::PointStatus::Ok);
  EXPECT_EQ(in.cell, hole.size() - 1);
  const pss::CellProjection out = hole.project(Eigen::Vector3d(0.9, 0.5, 1.02));
  ASSERT_EQ(out.status, pss::PointStatus::Ok);
  EXPECT_EQ(hole.cell(out.cell).dim, 2);
  EXPECT_NEAR(out.point.z(), 1.0, 1e-6);

  // Inside and both, with the patch named.
  r = run("trim cube8.ply circle.pcd OUT/disc.ply -keep inside -ascii");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(pss::io::loadCellComplex((out_ / "disc.ply").string()).size(), cube.size() + 1);  // the edges bound other faces
  const pss::CellProjection on_top = cube.size() > 0 ? [&] {
    pss::CellComplex c = cube;
    c.build();
    return c.project(Eigen::Vector3d(0.5, 0.5, 1.02));
  }() : pss::CellProjection();
  ASSERT_EQ(on_top.dim, 2);
  r = run("trim cube8.ply circle.pcd OUT/both.ply -keep both -patch " + std::to_string(on_top.cell));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("n0 = 8 points, n1 = 13 curves, n2 = 7 patches"), std::string::npos) << r.out;
}

// pss_render and pss_mesh take a cell-complex file as well (issue 14): the same picture and
// mesh as pss_complex render / mesh.
TEST_F(PssComplex, RenderAndMeshToolsTakeAComplex) {
  Result r = run("render cube8.ply OUT/c.png -width 64 -height 48 -azimuth 30 -elevation 20");
  ASSERT_EQ(r.code, 0) << r.err;
  r = pss::test::runTool(PSS_RENDER_EXE, dir_, out_, kData, "cube8.ply OUT/r.png -width 64 -height 48 -azimuth 30 -elevation 20");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(pss::test::readFile(out_ / "r.png"), pss::test::readFile(out_ / "c.png"));
  r = run("mesh cube8.ply OUT/c_mesh.ply");
  ASSERT_EQ(r.code, 0) << r.err;
  r = pss::test::runTool(PSS_MESH_EXE, dir_, out_, kData, "cube8.ply OUT/m.ply");
  ASSERT_EQ(r.code, 0) << r.err;
  const pss::io::TriangleMesh a = pss::io::loadTriangleMesh((out_ / "c_mesh.ply").string());
  const pss::io::TriangleMesh b = pss::io::loadTriangleMesh((out_ / "m.ply").string());
  EXPECT_EQ(a.triangles.cols(), 8 * 8 * 2 * 6);  // the 8 x 8 quads of every face, split
  EXPECT_EQ(b.triangles, a.triangles);
  EXPECT_EQ(b.vertices, a.vertices);
}

}  // namespace
