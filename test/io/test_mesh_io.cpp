// Unit tests of pss::io::saveMesh (modules/io/include/pss/io/mesh_io.h): the three formats round
// trip or parse, the extension picks the format, misuse and unwritable targets throw, no
// temporary file is left behind and a failed write leaves the old file alone.
#include <pss/common/exceptions.h>
#include <pss/io/mesh_io.h>

#include <pcl/conversions.h>
#include <pcl/io/obj_io.h>
#include <pcl/io/ply_io.h>
#include <pcl/point_types.h>

#include "support/scratch_dir.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace fs = std::filesystem;

namespace {

class MeshIo : public pss::test::ScratchDirTest {
protected:
  const char* prefix() const override { return "pss_mesh_io_test"; }
};

// A tetrahedron with outward normals at the vertices.
pcl::PolygonMesh tetrahedron() {
  pcl::PointCloud<pcl::PointNormal> c;
  const float v[4][3] = {{1, 1, 1}, {1, -1, -1}, {-1, 1, -1}, {-1, -1, 1}};
  for (const auto& p : v) {
    pcl::PointNormal q;
    q.x = p[0], q.y = p[1], q.z = p[2];
    const float s = 1.0f / std::sqrt(3.0f);
    q.normal_x = s * p[0], q.normal_y = s * p[1], q.normal_z = s * p[2];
    c.push_back(q);
  }
  pcl::PolygonMesh m;
  pcl::toPCLPointCloud2(c, m.cloud);
  const int f[4][3] = {{0, 1, 2}, {0, 3, 1}, {0, 2, 3}, {1, 3, 2}};
  for (const auto& t : f) {
    pcl::Vertices vs;
    vs.vertices = {t[0], t[1], t[2]};
    m.polygons.push_back(vs);
  }
  return m;
}

std::string slurp(const std::string& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

TEST_F(MeshIo, PlyRoundTripBinaryAndAscii) {
  const pcl::PolygonMesh m = tetrahedron();
  for (bool binary : {true, false}) {
    pss::io::SaveMeshOptions o;
    o.binary = binary;
    pss::io::saveMesh(path("t.ply"), m, o);
    pcl::PolygonMesh back;
    ASSERT_GE(pcl::io::loadPLYFile(path("t.ply"), back), 0);
    EXPECT_EQ(back.cloud.width * back.cloud.height, 4u);
    ASSERT_EQ(back.polygons.size(), 4u);
    EXPECT_EQ(back.polygons[1].vertices, m.polygons[1].vertices);
    pcl::PointCloud<pcl::PointNormal> pts;
    pcl::fromPCLPointCloud2(back.cloud, pts);
    EXPECT_FLOAT_EQ(pts[2].y, 1.0f);
    EXPECT_NEAR(pts[2].normal_z, -1.0f / std::sqrt(3.0f), 1e-6);
    EXPECT_EQ(slurp(path("t.ply")).find(binary ? "binary_little_endian" : "ascii") != std::string::npos, true);
  }
  EXPECT_EQ(temporaries(), 0);
}

TEST_F(MeshIo, LoadMeshAndFaceCount) {
  pss::io::saveMesh(path("t.ply"), tetrahedron());
  EXPECT_EQ(pss::io::plyFaceCount(path("t.ply")), 4u);
  pcl::PolygonMesh back;
  pss::io::loadMesh(path("t.ply"), back);
  EXPECT_EQ(back.cloud.width * back.cloud.height, 4u);
  ASSERT_EQ(back.polygons.size(), 4u);
  EXPECT_EQ(back.polygons[3].vertices, tetrahedron().polygons[3].vertices);
  // A cloud has no faces; another extension counts none.
  std::ofstream(path("c.ply")) << "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
                                  "property float z\nend_header\n0 0 0\n";
  EXPECT_EQ(pss::io::plyFaceCount(path("c.ply")), 0u);
  EXPECT_EQ(pss::io::plyFaceCount(path("t.obj")), 0u);
  EXPECT_THROW(pss::io::loadMesh(path("c.ply"), back), pss::IOError);
  // A face naming a vertex that does not exist.
  std::ofstream(path("bad.ply")) << "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                                    "property float z\nelement face 1\nproperty list uchar int vertex_indices\n"
                                    "end_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n";
  try {
    pss::io::loadMesh(path("bad.ply"), back);
    ADD_FAILURE() << "no exception";
  } catch (const pss::IOError& e) {
    EXPECT_NE(std::string(e.what()).find("names vertex 7"), std::string::npos) << e.what();
  }
  EXPECT_THROW(pss::io::plyFaceCount(path("missing.ply")), pss::IOError);
}

TEST_F(MeshIo, VtkAndObj) {
  const pcl::PolygonMesh m = tetrahedron();
  pss::io::saveMesh(path("t.vtk"), m);
  const std::string vtk = slurp(path("t.vtk"));
  EXPECT_NE(vtk.find("POINTS 4"), std::string::npos);
  EXPECT_NE(vtk.find("POLYGONS 4 16"), std::string::npos);
  pss::io::saveMesh(path("T.OBJ"), m);  // extension case-insensitive
  pcl::PolygonMesh back;
  ASSERT_GE(pcl::io::loadOBJFile(path("T.OBJ"), back), 0);
  EXPECT_EQ(back.polygons.size(), 4u);
  EXPECT_EQ(back.cloud.width * back.cloud.height, 4u);
  EXPECT_EQ(temporaries(), 0);
}

TEST_F(MeshIo, FormatFromPath) {
  EXPECT_EQ(pss::io::meshFormatFromPath("a.ply"), pss::io::MeshFormat::Ply);
  EXPECT_EQ(pss::io::meshFormatFromPath("dir.x/a.Vtk"), pss::io::MeshFormat::Vtk);
  EXPECT_EQ(pss::io::meshFormatFromPath("a.obj"), pss::io::MeshFormat::Obj);
  EXPECT_THROW(pss::io::meshFormatFromPath("a.pcd"), pss::InvalidInputError);
  EXPECT_THROW(pss::io::meshFormatFromPath("a"), pss::InvalidInputError);
}

TEST_F(MeshIo, MisuseAndFailures) {
  const pcl::PolygonMesh m = tetrahedron();
  EXPECT_THROW(pss::io::saveMesh(path("t.stl"), m), pss::InvalidInputError);
  EXPECT_THROW(pss::io::saveMesh(path("t.ply"), pcl::PolygonMesh()), pss::InvalidInputError);
  pcl::PolygonMesh no_faces = m;
  no_faces.polygons.clear();
  EXPECT_THROW(pss::io::saveMesh(path("t.ply"), no_faces), pss::InvalidInputError);
  pcl::PolygonMesh bad = m;
  bad.polygons[2].vertices[1] = 7;
  EXPECT_THROW(pss::io::saveMesh(path("t.ply"), bad), pss::InvalidInputError);
  EXPECT_THROW(pss::io::saveMesh(path("missing/t.ply"), m), pss::IOError);
  fs::create_directory(path("d.ply"));
  EXPECT_THROW(pss::io::saveMesh(path("d.ply"), m), pss::IOError);
  EXPECT_FALSE(fs::exists(path("t.ply")));  // nothing written by the failed calls
  EXPECT_EQ(temporaries(), 0);
  // A failed write does not touch an existing file.
  pss::io::saveMesh(path("keep.ply"), m);
  const std::string before = slurp(path("keep.ply"));
  EXPECT_THROW(pss::io::saveMesh(path("keep.ply"), bad), pss::InvalidInputError);
  EXPECT_EQ(slurp(path("keep.ply")), before);
}

}  // namespace
