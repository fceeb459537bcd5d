// Tests of the cell-complex PLY file (math.md section 10): round trips (ascii, binary, float and
// double), the header checks, and errors that name the file and the problem.
#include <pss/cellcomplex/cell_complex.h>
#include <pss/common/exceptions.h>
#include <pss/io/cell_complex_io.h>
#include "support/expect_invalid.h"
#include "support/scratch_dir.h"

#include <gtest/gtest.h>

#include <fstream>
#include <string>

namespace {

using V3 = Eigen::Vector3d;

/** A square patch with corner points, edges, a closed curve, normals and a tangent constraint. */
pss::CellComplex sample() {
  pss::CellComplex cc;
  const V3 p[4] = {V3(0, 0, 0), V3(1, 0, 0), V3(1, 1, 0), V3(0, 1, 0)};
  for (const V3& c : p) cc.addPoint(c, 0.3);
  pss::Cell a = cc.cell(0);
  a.samples[0].tangent = V3(1, 0, 0);
  pss::CellComplex out;
  out.addCell(a);
  for (int k = 1; k < 4; ++k) out.addCell(cc.cell(k));
  std::vector<int> edges;
  for (int k = 0; k < 4; ++k) {
    pss::Cell e;
    e.dim = 1;
    e.h = 0.3 + 0.01 * k;
    for (double t : {0.25, 0.5, 0.75}) e.samples.emplace_back(V3(p[k] + (p[(k + 1) % 4] - p[k]) * t), V3(0, 0, 1));
    e.boundary = {k, (k + 1) % 4};
    edges.push_back(out.addCell(e));
  }
  pss::Cell loop;
  loop.dim = 1;
  loop.h = 0.5;
  loop.closed = true;
  for (int i = 0; i < 8; ++i) loop.samples.emplace_back(V3(2 + std::cos(i * 0.785398), std::sin(i * 0.785398), 0.1));
  out.addCell(loop);
  pss::Cell f;
  f.dim = 2;
  f.h = 0.4;
  for (int i = 1; i <= 3; ++i)
    for (int j = 1; j <= 3; ++j) f.samples.emplace_back(V3(0.25 * i, 0.25 * j, 0.0), V3(0, 0, 1));
  f.boundary = edges;
  out.addCell(f);
  return out;
}

void expectSame(const pss::CellComplex& a, const pss::CellComplex& b, double tol) {
  ASSERT_EQ(a.size(), b.size());
  for (int id = 0; id < a.size(); ++id) {
    const pss::Cell &x = a.cell(id), &y = b.cell(id);
    EXPECT_EQ(x.dim, y.dim) << id;
    EXPECT_EQ(x.closed, y.closed) << id;
    EXPECT_EQ(x.boundary, y.boundary) << id;
    EXPECT_NEAR(x.h, y.h, tol * x.h) << id;
    ASSERT_EQ(x.samples.size(), y.samples.size()) << id;
    for (std::size_t s = 0; s < x.samples.size(); ++s) {
      EXPECT_LE((x.samples[s].position - y.samples[s].position).norm(), tol * 4) << id;
      EXPECT_LE((x.samples[s].normal - y.samples[s].normal).norm(), tol * 2) << id;
      EXPECT_LE((x.samples[s].tangent - y.samples[s].tangent).norm(), tol * 2) << id;
    }
  }
}

class CellComplexIo : public pss::test::ScratchDirTest {
protected:
  const char* prefix() const override { return "pss_test_psc"; }
  void writeText(const std::string& name, const std::string& text) {
    std::ofstream f(path(name), std::ios::binary);
    f << text;
  }
};

TEST_F(CellComplexIo, RoundTripsAsciiAndBinary) {
  // Float storage: coordinates in [0, 3] are kept to 2^-24 relative (6e-8 x 3 < 2e-7 per
  // coordinate); double storage is exact.
  const pss::CellComplex cc = sample();
  for (bool binary : {false, true})
    for (bool dbl : {false, true}) {
      pss::io::SaveCellComplexOptions o;
      o.binary = binary;
      o.double_precision = dbl;
      const std::string file = path(std::string("c") + (binary ? "b" : "a") + (dbl ? "d" : "f") + ".ply");
      pss::io::saveCellComplex(file, cc, o);
      const pss::CellComplex back = pss::io::loadCellComplex(file);
      expectSame(cc, back, dbl ? 0.0 : 2e-7);
    }
  EXPECT_EQ(temporaries(), 0);
}

TEST_F(CellComplexIo, LoadedComplexProjects) {
  const pss::CellComplex cc = sample();
  pss::io::saveCellComplex(path("c.ply"), cc);
  pss::CellComplex back = pss::io::loadCellComplex(path("c.ply"));
  back.build();
  const pss::CellProjection r = back.project(V3(0.5, 0.5, 0.05));
  ASSERT_EQ(r.status, pss::PointStatus::Ok);
  EXPECT_LT(std::abs(r.point.z()), 1e-9);
}

TEST_F(CellComplexIo, HeaderAndDataErrorsNameTheProblem) {
  const auto expectIo = [&](const std::string& name, const std::string& needle) {
    try {
      pss::io::loadCellComplex(path(name));
      ADD_FAILURE() << "no exception for " << name;
    } catch (const pss::IOError& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(name), std::string::npos) << e.what();
    }
  };
  const std::string head =
      "ply\nformat ascii 1.0\ncomment psc_version 1\nelement vertex 2\nproperty float x\nproperty float y\n"
      "property float z\nproperty int cell\nelement cell 2\nproperty uchar dim\nproperty uchar closed\n"
      "property float h\nproperty list uchar int boundary\nend_header\n";
  writeText("ok.ply", head + "0 0 0 0\n1 0 0 1\n0 0 0.5 0\n0 0 0.5 0\n");
  EXPECT_EQ(pss::io::loadCellComplex(path("ok.ply")).size(), 2);
  expectIo("missing.ply", "cannot be opened");
  writeText("noply.ply", "hello\n");
  expectIo("noply.ply", "not a PLY file");
  std::string nover = head;
  nover.replace(nover.find("comment psc_version 1\n"), 22, "");
  writeText("nover.ply", nover + "0 0 0 0\n1 0 0 1\n0 0 0.5 0\n0 0 0.5 0\n");
  expectIo("nover.ply", "psc_version 1");
  writeText("trunc.ply", head + "0 0 0 0\n1 0 0 1\n0 0 0.5 0\n0 0");
  expectIo("trunc.ply", "truncated");
  writeText("badcell.ply", head + "0 0 0 0\n1 0 0 5\n0 0 0.5 0\n0 0 0.5 0\n");
  expectIo("badcell.ply", "vertex 1 names cell 5");
  std::string nocell = head;
  nocell.replace(nocell.find("property int cell\n"), 18, "");
  writeText("nocell.ply", nocell + "0 0 0\n1 0 0\n0 0 0.5 0\n0 0 0.5 0\n");
  expectIo("nocell.ply", "no property 'cell'");
  // A complex that does not validate: the message names the cell.
  writeText("dangling.ply", head + "0 0 0 0\n1 0 0 1\n0 0 0.5 0\n1 0 0.5 1 9\n");
  pss::test::expectInvalid([&] { pss::io::loadCellComplex(path("dangling.ply")); }, "cell 1 has a dangling boundary reference 9");
}

}  // namespace
