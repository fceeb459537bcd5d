// Tests of complexFromMesh (mesh_complex.h): cells found on meshes with known sharp edges, and
// projections onto the complexes built from them; the OFF reader on the fandisk.
#include <pss/cellcomplex/mesh_complex.h>
#include <pss/common/exceptions.h>
#include <pss/io/triangle_mesh_io.h>
#include <pss/surface/distance.h>

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <random>
#include <vector>

namespace {

using pss::CellComplex;
using pss::CellProjection;
using pss::PointStatus;
using V3 = Eigen::Vector3d;
const double kPi = 3.14159265358979323846;

struct Mesh {
  std::vector<V3> v;
  std::vector<Eigen::Vector3i> t;
  std::map<std::array<long, 3>, int> index;
  int vertex(const V3& p) {  // merges equal positions (to 1e-9)
    const std::array<long, 3> k{std::lround(p.x() * 1e9), std::lround(p.y() * 1e9), std::lround(p.z() * 1e9)};
    auto it = index.find(k);
    if (it != index.end()) return it->second;
    v.push_back(p);
    index[k] = int(v.size()) - 1;
    return int(v.size()) - 1;
  }
  Eigen::Matrix3Xd V() const {
    Eigen::Matrix3Xd m(3, Eigen::Index(v.size()));
    for (std::size_t i = 0; i < v.size(); ++i) m.col(Eigen::Index(i)) = v[i];
    return m;
  }
  Eigen::Matrix3Xi T() const {
    Eigen::Matrix3Xi m(3, Eigen::Index(t.size()));
    for (std::size_t i = 0; i < t.size(); ++i) m.col(Eigen::Index(i)) = t[i];
    return m;
  }
};

/** The unit cube [0, 1]^3, each face an n x n grid of quads split into two triangles,
 *  outward oriented. */
Mesh cubeMesh(int n) {
  Mesh m;
  for (int a = 0; a < 3; ++a)
    for (int s = 0; s < 2; ++s) {
      const int b = (a + 1) % 3, c = (a + 2) % 3;
      std::vector<int> ids((n + 1) * (n + 1));
      for (int i = 0; i <= n; ++i)
        for (int j = 0; j <= n; ++j) {
          V3 p;
          p(a) = s;
          p(b) = double(i) / n;
          p(c) = double(j) / n;
          ids[std::size_t(i * (n + 1) + j)] = m.vertex(p);
        }
      for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j) {
          const int p00 = ids[std::size_t(i * (n + 1) + j)], p10 = ids[std::size_t((i + 1) * (n + 1) + j)];
          const int p01 = ids[std::size_t(i * (n + 1) + j + 1)], p11 = ids[std::size_t((i + 1) * (n + 1) + j + 1)];
          // (b, c, a) is right-handed: b x c = a, so (p00, p10, p11) faces +a.
          if (s == 1) {
            m.t.emplace_back(p00, p10, p11);
            m.t.emplace_back(p00, p11, p01);
          } else {
            m.t.emplace_back(p00, p11, p10);
            m.t.emplace_back(p00, p01, p11);
          }
        }
    }
  return m;
}

/** A cylinder of radius 1, z in [0, 1], m segments around, k rows, with capped ends (a centre
 *  vertex and one inner ring at radius 1/2). */
Mesh cylinderMesh(int m_seg, int k) {
  Mesh m;
  auto ring = [&](double r, double z, int i) { return m.vertex(V3(r * std::cos(2 * kPi * i / m_seg), r * std::sin(2 * kPi * i / m_seg), z)); };
  for (int row = 0; row < k; ++row)
    for (int i = 0; i < m_seg; ++i) {
      const double z0 = double(row) / k, z1 = double(row + 1) / k;
      const int a = ring(1, z0, i), b = ring(1, z0, i + 1), c = ring(1, z1, i + 1), d = ring(1, z1, i);
      m.t.emplace_back(a, b, c);
      m.t.emplace_back(a, c, d);
    }
  for (int s = 0; s < 2; ++s) {
    const double z = s;
    const int centre = m.vertex(V3(0, 0, z));
    for (int i = 0; i < m_seg; ++i) {
      const int a = ring(0.5, z, i), b = ring(0.5, z, i + 1), c = ring(1, z, i + 1), d = ring(1, z, i);
      if (s == 1) {
        m.t.emplace_back(centre, a, b);
        m.t.emplace_back(a, d, c);
        m.t.emplace_back(a, c, b);
      } else {
        m.t.emplace_back(centre, b, a);
        m.t.emplace_back(a, c, d);
        m.t.emplace_back(a, b, c);
      }
    }
  }
  return m;
}

int countDim(const CellComplex& cc, int dim) {
  int n = 0;
  for (const auto& c : cc.cells()) n += c.dim == dim;
  return n;
}

TEST(MeshComplex, CubeHasEightTwelveSix) {
  const Mesh m = cubeMesh(6);
  pss::MeshComplexInfo info;
  CellComplex cc = pss::complexFromMesh(m.V(), m.T(), pss::MeshComplexOptions(), &info);
  EXPECT_EQ(info.points, 8);
  EXPECT_EQ(info.curves, 12);
  EXPECT_EQ(info.patches, 6);
  EXPECT_EQ(countDim(cc, 0), 8);
  EXPECT_EQ(countDim(cc, 1), 12);
  EXPECT_EQ(countDim(cc, 2), 6);
  for (const auto& c : cc.cells()) {
    if (c.dim == 1) EXPECT_EQ(c.boundary.size(), 2u);
    if (c.dim == 2) EXPECT_EQ(c.boundary.size(), 4u);
    if (c.dim == 2) EXPECT_EQ(c.samples.size(), 25u);  // (n - 1)^2 interior grid vertices
  }
  EXPECT_EQ(info.sharp_edges.size(), 12u * 6u);
}

TEST(MeshComplex, CubeProjectionsLandOnEdgesCornersAndFacePlanes) {
  // Straight edges and planar faces are reproduced exactly (collinear / coplanar samples):
  // 1e-9 as the hand-built cube of test_cellcomplex.
  const Mesh m = cubeMesh(6);
  CellComplex cc = pss::complexFromMesh(m.V(), m.T());
  cc.build();
  for (double y : {0.2, 0.5, 0.77})
    for (const V3& off : {V3(0.04, 0, 0.04), V3(0.02, 0, 0.05), V3(0.01, 0, 0.01)}) {
      const CellProjection r = cc.project(V3(V3(1, y, 1) + off));
      ASSERT_EQ(r.status, PointStatus::Ok);
      EXPECT_EQ(r.dim, 1);
      EXPECT_LT((r.point - V3(1, y, 1)).norm(), 1e-9) << y;
    }
  for (const V3& c : {V3(1, 1, 1), V3(0, 0, 0), V3(1, 0, 1)}) {
    const V3 q = c + 0.05 * (c - V3(0.5, 0.5, 0.5)).normalized();
    const CellProjection r = cc.project(q);
    ASSERT_EQ(r.status, PointStatus::Ok);
    EXPECT_EQ(r.dim, 0);
    EXPECT_LT((r.point - c).norm(), 1e-9);
  }
  for (double u : {0.3, 0.5, 0.65})
    for (double d : {-0.05, 0.04}) {
      const CellProjection r = cc.project(V3(u, 0.45, 1 + d));
      ASSERT_EQ(r.status, PointStatus::Ok);
      EXPECT_EQ(r.dim, 2);
      EXPECT_LT((r.point - V3(u, 0.45, 1)).norm(), 1e-9);
      const CellProjection s = cc.project(V3(d, u, 0.55));
      ASSERT_EQ(s.status, PointStatus::Ok);
      EXPECT_EQ(s.dim, 2);
      EXPECT_LT(std::abs(s.point.x()), 1e-9);
    }
  // Every mesh vertex is a fixed point: on the cube's surface to 1e-9.
  for (const V3& p : m.v) {
    const CellProjection r = cc.project(p);
    ASSERT_EQ(r.status, PointStatus::Ok);
    EXPECT_LT((r.point - p).norm(), 1e-9) << p.transpose();
  }
}

TEST(MeshComplex, GivenSharpEdgesAreUsed) {
  // Tagging only the rim of the top face (the other 90 deg edges are not sharp): the top face
  // and the other five faces are two patches; the rim's 4 corners turn by 90 deg > 60 deg, so
  // 4 points and 4 curves.
  const int n = 4;
  const Mesh m = cubeMesh(n);
  std::vector<std::array<int, 2>> e;
  const Eigen::Matrix3Xd V = m.V();
  for (const auto& t : m.t)
    for (int k = 0; k < 3; ++k) {
      const int a = t[k], b = t[(k + 1) % 3];
      if (a < b && V(2, a) == 1 && V(2, b) == 1 && (V(0, a) == V(0, b) ? (V(0, a) == 0 || V(0, a) == 1) : (V(1, a) == V(1, b) && (V(1, a) == 0 || V(1, a) == 1))))
        e.push_back({a, b});
    }
  ASSERT_EQ(e.size(), 4u * n);
  Eigen::Matrix2Xi E(2, Eigen::Index(e.size()));
  for (std::size_t i = 0; i < e.size(); ++i) E.col(Eigen::Index(i)) << e[i][0], e[i][1];
  pss::MeshComplexInfo info;
  CellComplex cc = pss::complexFromMesh(m.V(), m.T(), E, pss::MeshComplexOptions(), &info);
  EXPECT_EQ(info.points, 4);
  EXPECT_EQ(info.curves, 4);
  EXPECT_EQ(info.patches, 2);
  // With a turning-angle threshold above 90 deg the rim is one closed curve.
  pss::MeshComplexOptions o;
  o.corner_angle_deg = 120;
  CellComplex cc2 = pss::complexFromMesh(m.V(), m.T(), E, o, &info);
  EXPECT_EQ(info.points, 0);
  EXPECT_EQ(info.curves, 1);
  EXPECT_EQ(info.patches, 2);
  EXPECT_TRUE(cc2.cell(0).closed);
}

TEST(MeshComplex, CylinderHasTwoClosedCurvesAndThreePatches) {
  const Mesh m = cylinderMesh(32, 6);
  pss::MeshComplexInfo info;
  CellComplex cc = pss::complexFromMesh(m.V(), m.T(), pss::MeshComplexOptions(), &info);
  EXPECT_EQ(info.points, 0);
  EXPECT_EQ(info.curves, 2);
  EXPECT_EQ(info.patches, 3);
  for (const auto& c : cc.cells())
    if (c.dim == 1) {
      EXPECT_TRUE(c.closed);
      EXPECT_EQ(c.samples.size(), 32u);
    }
  cc.build();
  // Points near the side land on the side within the MLS bias of a polygon of 32 segments
  // (chord sag 1 - cos(pi / 32) = 0.0048, plus the curve bias h^2 / 22): 0.02.
  for (double z : {0.3, 0.5, 0.7})
    for (double phi : {0.1, 1.0, 2.5}) {
      const CellProjection r = cc.project(V3(1.05 * std::cos(phi), 1.05 * std::sin(phi), z));
      ASSERT_EQ(r.status, PointStatus::Ok);
      EXPECT_EQ(r.dim, 2);
      EXPECT_NEAR(std::hypot(r.point.x(), r.point.y()), 1.0, 0.02);
    }
  // Cap: planar, exact.
  const CellProjection c = cc.project(V3(0.2, 0.1, 1.03));
  ASSERT_EQ(c.status, PointStatus::Ok);
  EXPECT_EQ(c.dim, 2);
  EXPECT_NEAR(c.point.z(), 1.0, 1e-9);
}

TEST(MeshComplex, OpenBoundaryEdgesAreCurves) {
  // A flat 4 x 4 grid: no dihedral edges; its rim is an open boundary: 4 corners (turning
  // angle 90 deg), 4 curves, 1 patch; the plane is exact.
  Mesh m;
  const int n = 4;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      const int a = m.vertex(V3(i, j, 0)), b = m.vertex(V3(i + 1, j, 0)), c = m.vertex(V3(i + 1, j + 1, 0)),
                d = m.vertex(V3(i, j + 1, 0));
      m.t.emplace_back(a, b, c);
      m.t.emplace_back(a, c, d);
    }
  pss::MeshComplexInfo info;
  CellComplex cc = pss::complexFromMesh(m.V(), m.T(), pss::MeshComplexOptions(), &info);
  EXPECT_EQ(info.points, 4);
  EXPECT_EQ(info.curves, 4);
  EXPECT_EQ(info.patches, 1);
  cc.build();
  const CellProjection r = cc.project(V3(1.3, 2.2, 0.2));
  ASSERT_EQ(r.status, PointStatus::Ok);
  EXPECT_LT((r.point - V3(1.3, 2.2, 0)).norm(), 1e-9);
}

TEST(MeshComplex, BadInputNamesTheProblem) {
  const Mesh m = cubeMesh(2);
  Eigen::Matrix3Xi T = m.T();
  T(1, 3) = 1000;
  EXPECT_THROW(pss::complexFromMesh(m.V(), T), pss::InvalidInputError);
  pss::MeshComplexOptions o;
  o.sharp_angle_deg = 0;
  EXPECT_THROW(pss::complexFromMesh(m.V(), m.T(), o), pss::InvalidInputError);
  Eigen::Matrix2Xi E(2, 1);
  E << 0, 0;
  EXPECT_THROW(pss::complexFromMesh(m.V(), m.T(), E), pss::InvalidInputError);
  try {
    Eigen::Matrix3Xd V = m.V();
    V(0, 2) = std::nan("");
    pss::complexFromMesh(V, m.T());
    FAIL();
  } catch (const pss::InvalidInputError& e) {
    EXPECT_NE(std::string(e.what()).find("vertex 2"), std::string::npos) << e.what();
  }
}

TEST(OffReader, ReadsAndRefusesWithFileAndLine) {
  const std::string path = ::testing::TempDir() + "pss_off_test.off";
  {
    std::ofstream f(path);
    f << "OFF\n# a comment\n4 2 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0 # end\n4 0 1 2 3 255 0 0\n3 0 2 3\n";
  }
  const pss::io::TriangleMesh m = pss::io::loadTriangleMesh(path);
  EXPECT_EQ(m.vertices.cols(), 4);
  EXPECT_EQ(m.triangles.cols(), 3);  // the quad as a fan of two
  {
    std::ofstream f(path);
    f << "OFF 3 1 0\n0 0 0\n1 0 0\n1 1 x\n3 0 1 2\n";
  }
  try {
    pss::io::loadOff(path);
    FAIL();
  } catch (const pss::IOError& e) {
    EXPECT_NE(std::string(e.what()).find("line 4"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
  }
  {
    std::ofstream f(path);
    f << "OFF 3 1 0\n0 0 0\n1 0 0\n1 1 0\n3 0 1 3\n";
  }
  EXPECT_THROW(pss::io::loadOff(path), pss::IOError);
  {
    std::ofstream f(path);
    f << "OFF 3 2 0\n0 0 0\n1 0 0\n1 1 0\n3 0 1 2\n";
  }
  EXPECT_THROW(pss::io::loadOff(path), pss::IOError);
  EXPECT_THROW(pss::io::loadOff(path + ".missing"), pss::IOError);
  std::remove(path.c_str());
}

TEST(MeshComplex, FandiskAtThirtyDegrees) {
  const pss::io::TriangleMesh m = pss::io::loadTriangleMesh(std::string(PSS_DATA_DIR) + "/fandisk.off");
  ASSERT_EQ(m.vertices.cols(), 6475);
  ASSERT_EQ(m.triangles.cols(), 12946);
  pss::MeshComplexInfo info;
  CellComplex cc = pss::complexFromMesh(m.vertices, m.triangles, pss::MeshComplexOptions(), &info);
  std::printf("fandisk at 30 deg: %d points, %d curves, %d patches, %zu sharp edges\n", info.points, info.curves,
              info.patches, info.sharp_edges.size());
  EXPECT_NO_THROW(cc.validate());
  EXPECT_GE(info.patches, 10);
  EXPECT_LE(info.patches, 40);
  EXPECT_GE(info.curves, 15);
  EXPECT_LE(info.curves, 80);
  EXPECT_GE(info.points, 8);
  EXPECT_LE(info.points, 60);
  cc.build();
  double mean_edge = 0.0;
  for (Eigen::Index f = 0; f < m.triangles.cols(); ++f)
    for (int k = 0; k < 3; ++k)
      mean_edge += (m.vertices.col(m.triangles(k, f)) - m.vertices.col(m.triangles((k + 1) % 3, f))).norm();
  mean_edge /= 3.0 * double(m.triangles.cols());
  // Every 4th vertex projected.
  std::vector<double> err;
  int failed = 0;
  const auto t0 = std::chrono::steady_clock::now();
  Eigen::Matrix3Xd q(3, (m.vertices.cols() + 3) / 4);
  for (Eigen::Index i = 0; i < q.cols(); ++i) q.col(i) = m.vertices.col(4 * i);
  const std::vector<CellProjection> r = cc.projectPoints(q);
  const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  for (Eigen::Index i = 0; i < q.cols(); ++i) {
    if (r[std::size_t(i)].status != PointStatus::Ok) {
      ++failed;
      continue;
    }
    err.push_back((r[std::size_t(i)].point - q.col(i)).norm() / mean_edge);
  }
  if (std::getenv("PSS_DEBUG_FANDISK"))
    for (Eigen::Index i = 0; i < q.cols(); ++i) {
      const double e = (r[std::size_t(i)].point - q.col(i)).norm() / mean_edge;
      const int vc = info.vertex_cell[std::size_t(4 * i)];
      if (!(e < 0.2)) {
        const CellProjection own = cc.projectOntoCell(vc, q.col(i));
        std::printf("   own cell: status %d err %.3g landed %d sweeps %d\n", int(own.status), (own.point - q.col(i)).norm() / mean_edge, own.cell, own.sweeps);
      }
      if (!(e < 0.2))
        std::printf("v %ld status %d err %.3g vcell %d (dim %d, h %.3g) landed %d (dim %d)\n", long(4 * i), int(r[std::size_t(i)].status), e, vc,
                    cc.cell(vc).dim, cc.cell(vc).h, r[std::size_t(i)].cell, r[std::size_t(i)].dim);
    }
  std::sort(err.begin(), err.end());
  const double median = err[err.size() / 2], p99 = err[err.size() * 99 / 100], worst = err.back();
  std::printf("fandisk: mean edge %.4g, %zu vertices projected in %.0f ms, %d failed; |P(v) - v| / mean edge: median %.3g, 99%% %.3g, max %.3g\n",
              mean_edge, std::size_t(q.cols()), ms, failed, median, p99, worst);
  // PSS_DEBUG_FANDISK=1 lists the vertices off by more than 0.2 mean edges and their own
  // cell's projection. Measured at h_factor 2.5: 2 of 1619 NoConvergence (the local iteration
  // on the largest curved patch converges slowly; with max_local_iterations = max_sweeps = 300
  // none fails and the max drops to 1.8), median 0.0018, 99 % 0.36, max 2.8 mean
  // edges (a few vertices of the large curved patch land on a neighbouring patch; the 99 %
  // is the MLS bias where that patch's sampling is coarse). Bounds with some margin:
  EXPECT_LE(failed * 100, int(q.cols()));
  // None fails: 2 NoConvergence before the local iterations were extrapolated (the largest
  // patch oscillated about its fixed point, each step 0.945 of the last).
  EXPECT_EQ(failed, 0);
  EXPECT_LT(median, 0.02);
  EXPECT_LT(p99, 0.5);
  EXPECT_LT(worst, 5.0);
}

}  // namespace

#include <pss/cellcomplex/complex_mesh.h>

namespace {

TEST(ComplexMesh, CubeMeshIsClosedOnTheCubeWithItsEdges) {
  const Mesh m = cubeMesh(6);
  CellComplex cc = pss::complexFromMesh(m.V(), m.T());
  cc.build();
  const pss::ComplexMesh out = pss::meshCellComplex(cc);
  std::printf("cube complex mesh: %ld vertices, %ld triangles\n", long(out.vertices.cols()), long(out.triangles.cols()));
  ASSERT_GT(out.triangles.cols(), 0);
  // Every vertex on the cube's surface (1e-9: planar faces and straight edges are exact).
  for (Eigen::Index i = 0; i < out.vertices.cols(); ++i) {
    const V3 p = out.vertices.col(i);
    double d = 1e9;
    for (int k = 0; k < 3; ++k) d = std::min({d, std::abs(p(k)), std::abs(p(k) - 1)});
    EXPECT_LT(d, 1e-9) << p.transpose();
    EXPECT_GE(p.minCoeff(), -1e-9);
    EXPECT_LE(p.maxCoeff(), 1 + 1e-9);
  }
  // Closed: every undirected edge in exactly two triangles, so the sharp edges are mesh
  // polylines shared by the two faces.
  std::map<std::pair<int, int>, int> uses;
  for (Eigen::Index t = 0; t < out.triangles.cols(); ++t)
    for (int k = 0; k < 3; ++k) {
      const int a = out.triangles(k, t), b = out.triangles((k + 1) % 3, t);
      ++uses[{std::min(a, b), std::max(a, b)}];
    }
  int bad = 0;
  for (const auto& e : uses) bad += e.second != 2;
  EXPECT_EQ(bad, 0);
  // Area 6.
  double area = 0.0;
  for (Eigen::Index t = 0; t < out.triangles.cols(); ++t) {
    const V3 a = out.vertices.col(out.triangles(0, t)), b = out.vertices.col(out.triangles(1, t)),
             c = out.vertices.col(out.triangles(2, t));
    area += 0.5 * (b - a).cross(c - a).norm();
  }
  EXPECT_NEAR(area, 6.0, 1e-9);
}

}  // namespace

namespace {

TEST(ComplexMesh, FandiskMeshStatistics) {
  // The patches of the fandisk are meshed in their principal planes or normal to their mean
  // normals, the one whose normals turn by more than 90 degrees in its meshless parametrisation,
  // and the planar triangulations are trimmed by the boundary loops (Delaunay triangles across
  // concave stretches of a boundary overlapped the neighbours). Measured: 6449 vertices, 12893
  // triangles (the input: 12946), 3 open edges (inside one patch), no edge in more than two
  // triangles, 0.14 s (all in principal planes and untrimmed: 12660 triangles, 164 open edges,
  // 97 over-used).
  const pss::io::TriangleMesh m = pss::io::loadTriangleMesh(std::string(PSS_DATA_DIR) + "/fandisk.off");
  CellComplex cc = pss::complexFromMesh(m.vertices, m.triangles);
  cc.build();
  const auto t0 = std::chrono::steady_clock::now();
  const pss::ComplexMesh out = pss::meshCellComplex(cc);
  const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  std::map<std::pair<int, int>, int> uses;
  for (Eigen::Index t = 0; t < out.triangles.cols(); ++t)
    for (int k = 0; k < 3; ++k) {
      const int a = out.triangles(k, t), b = out.triangles((k + 1) % 3, t);
      ++uses[{std::min(a, b), std::max(a, b)}];
    }
  int open = 0, over = 0;
  for (const auto& e : uses) {
    open += e.second == 1;
    over += e.second > 2;
  }
  std::printf("fandisk complex mesh: %ld vertices, %ld triangles in %.0f ms; %d open edges, %d edges in > 2 triangles\n",
              long(out.vertices.cols()), long(out.triangles.cols()), ms, open, over);
  EXPECT_GT(out.triangles.cols(), m.triangles.cols() * 95 / 100);
  EXPECT_EQ(over, 0);
  EXPECT_LT(open, 10);
}

}  // namespace

namespace {

// 270 degrees of the unit cylinder, z in [0, 1] (segments x rows quads): its normals turn by
// 270 degrees, so it is a height field over no plane; its open boundary makes 4 corners, 4
// curves and 1 patch, one loop. Meshed in its meshless parametrisation it must stay a surface:
// every edge in at most two triangles, the open edges on the curves, the area and the normals
// the cylinder's up to the chords and the bias of the projection.
void checkWrappedPatch(int segments, int rows) {
  const double span = 1.5 * kPi;
  Mesh m;
  for (int r = 0; r < rows; ++r)
    for (int i = 0; i < segments; ++i) {
      const auto at = [&](int ii, int rr) {
        const double t = span * ii / segments;
        return m.vertex(V3(std::cos(t), std::sin(t), double(rr) / rows));
      };
      const int a = at(i, r), b = at(i + 1, r), c = at(i + 1, r + 1), d = at(i, r + 1);
      m.t.emplace_back(a, b, c);
      m.t.emplace_back(a, c, d);
    }
  pss::MeshComplexInfo info;
  CellComplex cc = pss::complexFromMesh(m.V(), m.T(), pss::MeshComplexOptions(), &info);
  ASSERT_EQ(info.points, 4);
  ASSERT_EQ(info.curves, 4);
  ASSERT_EQ(info.patches, 1);
  cc.build();
  const pss::ComplexMesh out = pss::meshCellComplex(cc);
  ASSERT_GT(out.triangles.cols(), Eigen::Index(0.9 * double(m.t.size())));
  std::map<std::pair<int, int>, int> uses;
  double area = 0.0, worst_normal = 0.0, mean_normal = 0.0, worst_radius = 0.0;
  for (Eigen::Index t = 0; t < out.triangles.cols(); ++t) {
    for (int k = 0; k < 3; ++k) {
      const int a = out.triangles(k, t), b = out.triangles((k + 1) % 3, t);
      ++uses[{std::min(a, b), std::max(a, b)}];
    }
    const V3 a = out.vertices.col(out.triangles(0, t)), b = out.vertices.col(out.triangles(1, t)),
             c = out.vertices.col(out.triangles(2, t));
    const V3 n = (b - a).cross(c - a);
    area += 0.5 * n.norm();
    const V3 g = (a + b + c) / 3.0;
    const V3 radial = V3(g.x(), g.y(), 0.0).normalized();
    const double ang = std::acos(std::min(1.0, std::abs(n.normalized().dot(radial)))) * 180.0 / kPi;
    mean_normal += 0.5 * n.norm() * ang;
    worst_normal = std::max(worst_normal, ang);
  }
  mean_normal /= area;
  for (Eigen::Index i = 0; i < out.vertices.cols(); ++i)
    worst_radius = std::max(worst_radius, std::abs(out.vertices.col(i).head<2>().norm() - 1.0));
  int over = 0, open_inside = 0;
  for (const auto& e : uses) {
    over += e.second > 2;
    // An open edge must run along the boundary: both its vertices on curves or corners.
    if (e.second == 1 && (cc.cell(out.vertex_cell[std::size_t(e.first.first)]).dim == 2 ||
                          cc.cell(out.vertex_cell[std::size_t(e.first.second)]).dim == 2)) {
      ++open_inside;
      if (std::getenv("PSS_DEBUG_OPEN")) {
        const V3 a = out.vertices.col(e.first.first), b = out.vertices.col(e.first.second);
        std::printf("  open edge at angle %.2f deg, z %.3f\n", std::atan2(0.5 * (a + b).y(), 0.5 * (a + b).x()) * 180 / kPi, 0.5 * (a + b).z());
      }
    }
  }
  std::printf(
      "wrapped patch: %ld triangles (input %zu), area %.4f (cylinder %.4f), worst radial offset %.4f, "
      "normal error mean %.2f deg, worst %.2f deg, %d over-used edges, %d open edges off the boundary\n",
      long(out.triangles.cols()), m.t.size(), area, span, worst_radius, mean_normal, worst_normal, over, open_inside);
  EXPECT_EQ(over, 0);
  EXPECT_EQ(open_inside, 0);
  // The projection's bias pulls the vertices inside by at most 0.01 (checked below). Chords
  // of 7.5 degrees: a face normal is within 3.75 degrees of the radial direction at its
  // centroid on the exact cylinder, and the bias tilts a face of a row (0.125) by at most
  // atan(0.006 / 0.125) = 2.8 degrees more where the curve's and the patch's offsets differ;
  // the area is 1 - (7.5 deg)^2 / 24 = 0.9993 of the cylinder's, 1% less for the radius.
  // Without the flips on the surface the parametrisation's shear gave triangles across two
  // segments: normals off by 4.4 degrees on average, 8.8 at worst.
  // The finer mesh has finer chords and a smaller bias: the same bounds hold.
  EXPECT_LT(mean_normal, 2.0);
  EXPECT_LT(worst_normal, 3.75 + 2.8);
  EXPECT_NEAR(area, span, 0.011 * span);
  EXPECT_LT(worst_radius, 0.01);
}

TEST(ComplexMesh, WrappedPatchMeshedInItsParametrisation) { checkWrappedPatch(36, 8); }

// The same with 21 371 vertices: the parametrisation's neighbours come from the exact kNN graph and the
// Delaunay triangulation walks to its cavities (about a second here), so a
// large steep patch is parametrised too (it fell back to the plane above 20 000 vertices when
// the search was quadratic).
TEST(ComplexMesh, LargeWrappedPatchMeshedInItsParametrisation) { checkWrappedPatch(300, 70); }

}  // namespace

namespace {

TEST(ComplexMesh, ConcaveBoundaryIsNotBridged) {
  // A flat L: [0, 1]^2 without the quadrant [0.5, 1]^2 (12 x 12 quads less 6 x 6). Its open
  // boundary makes 6 corners and 6 curves around 1 patch, concave at (0.5, 0.5). A planar
  // Delaunay triangulation covers the convex hull; the triangles across the notch near the
  // concave corner have centroids that still project onto the patch (the half-spaces of a
  // concave corner do not cut them off), so only the boundary loop trims them. The mesh must
  // be the L exactly: area 0.75, every edge in at most two triangles, open edges only on the
  // curves, every triangle's centroid in the L.
  const int n = 12;
  Mesh m;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      if (i >= n / 2 && j >= n / 2) continue;
      const auto at = [&](int a, int b) { return m.vertex(V3(double(a) / n, double(b) / n, 0.0)); };
      m.t.emplace_back(at(i, j), at(i + 1, j), at(i + 1, j + 1));
      m.t.emplace_back(at(i, j), at(i + 1, j + 1), at(i, j + 1));
    }
  pss::MeshComplexInfo info;
  CellComplex cc = pss::complexFromMesh(m.V(), m.T(), pss::MeshComplexOptions(), &info);
  ASSERT_EQ(info.points, 6);
  ASSERT_EQ(info.curves, 6);
  ASSERT_EQ(info.patches, 1);
  cc.build();
  const pss::ComplexMesh out = pss::meshCellComplex(cc);
  std::map<std::pair<int, int>, int> uses;
  double area = 0.0;
  int outside = 0;
  for (Eigen::Index t = 0; t < out.triangles.cols(); ++t) {
    for (int k = 0; k < 3; ++k) {
      const int a = out.triangles(k, t), b = out.triangles((k + 1) % 3, t);
      ++uses[{std::min(a, b), std::max(a, b)}];
    }
    const V3 a = out.vertices.col(out.triangles(0, t)), b = out.vertices.col(out.triangles(1, t)),
             c = out.vertices.col(out.triangles(2, t));
    area += 0.5 * (b - a).cross(c - a).norm();
    const V3 g = (a + b + c) / 3.0;
    outside += g.x() > 0.5 && g.y() > 0.5;
  }
  int over = 0, open_inside = 0;
  for (const auto& e : uses) {
    over += e.second > 2;
    if (e.second == 1 && (cc.cell(out.vertex_cell[std::size_t(e.first.first)]).dim == 2 ||
                          cc.cell(out.vertex_cell[std::size_t(e.first.second)]).dim == 2)) {
      ++open_inside;
      if (std::getenv("PSS_DEBUG_OPEN")) {
        const V3 a = out.vertices.col(e.first.first), b = out.vertices.col(e.first.second);
        std::printf("  open edge at angle %.2f deg, z %.3f\n", std::atan2(0.5 * (a + b).y(), 0.5 * (a + b).x()) * 180 / kPi, 0.5 * (a + b).z());
      }
    }
  }
  std::printf(
      "L patch: %ld triangles, area %.12f, %d in the notch, %d over-used edges, %d open edges off the boundary\n",
      long(out.triangles.cols()), area, outside, over, open_inside);
  EXPECT_EQ(outside, 0);
  EXPECT_EQ(over, 0);
  EXPECT_EQ(open_inside, 0);
  EXPECT_NEAR(area, 0.75, 1e-9);  // planar, straight curves: exact
}

}  // namespace

namespace {

TEST(MeshComplex, FandiskProjectionsDependOnTheQueryAlone) {
  // The projection reuses per-thread storage across queries (memoised evaluations, boundary
  // curves started at their previous fixed points within one query): a result must not
  // depend on the queries before it nor on the thread count. 600 points 0.2 edge lengths off
  // the fandisk: in a batch on 1 and on 2 threads, and one by one in reverse order, bit for bit.
  const pss::io::TriangleMesh m = pss::io::loadTriangleMesh(std::string(PSS_DATA_DIR) + "/fandisk.off");
  CellComplex cc = pss::complexFromMesh(m.vertices, m.triangles);
  std::mt19937 rng(5);
  std::normal_distribution<double> g(0.0, 1.0);
  Eigen::Matrix3Xd q(3, 600);
  for (Eigen::Index i = 0; i < q.cols(); ++i)
    q.col(i) = m.vertices.col(i * 10) + 0.2 * 0.0207 * V3(g(rng), g(rng), g(rng)).normalized();
  pss::CellComplexOptions o;
  o.threads = 1;
  cc.setOptions(o);
  cc.build();
  const std::vector<CellProjection> one = cc.projectPoints(q);
  o.threads = 2;
  cc.setOptions(o);
  cc.build();
  const std::vector<CellProjection> two = cc.projectPoints(q);
  std::vector<CellProjection> reverse(std::size_t(q.cols()));
  for (Eigen::Index i = q.cols() - 1; i >= 0; --i) reverse[std::size_t(i)] = cc.project(q.col(i));
  int ok = 0, differ = 0;
  for (std::size_t i = 0; i < one.size(); ++i) {
    ok += one[i].status == PointStatus::Ok;
    for (const CellProjection* r : {&two[i], static_cast<const CellProjection*>(&reverse[i])}) {
      const bool same =
          r->status == one[i].status && r->cell == one[i].cell && r->sweeps == one[i].sweeps &&
          (r->point.array() == one[i].point.array()).all() &&
          ((r->normal.array() == one[i].normal.array()) || (r->normal.array().isNaN() && one[i].normal.array().isNaN()))
              .all();
      differ += !same;
    }
  }
  EXPECT_EQ(ok, int(one.size()));
  EXPECT_EQ(differ, 0);
}

// The fandisk has convex and reflex corners. Next to them the half-space restriction (9.4)
// decides where a patch ends: points within a support radius of every corner, in all
// directions, must project onto the complex where the mesh is (a patch reaching beyond its
// curves is a sheet in space), and points on the mesh must stay on it (a patch cut short is a
// hole). Before the corners' sides and the reflex union (cell_complex.h), 615 of these corner
// queries landed more than half an edge off the mesh, and 12 mesh points on another cell.
TEST(MeshComplex, FandiskCornersNeitherReachOutNorLeaveHoles) {
  const pss::io::TriangleMesh m = pss::io::loadTriangleMesh(std::string(PSS_DATA_DIR) + "/fandisk.off");
  pss::MeshComplexInfo info;
  pss::CellComplex cc = pss::complexFromMesh(m.vertices, m.triangles, pss::MeshComplexOptions(), &info);
  cc.build();
  double edge = 0.0;
  for (Eigen::Index f = 0; f < m.triangles.cols(); ++f)
    for (int k = 0; k < 3; ++k) edge += (m.vertices.col(m.triangles(k, f)) - m.vertices.col(m.triangles((k + 1) % 3, f))).norm();
  edge /= 3.0 * double(m.triangles.cols());
  const double pi = 3.14159265358979323846;
  std::vector<Eigen::Vector3d> corner_queries;
  for (int p = 0; p < cc.size(); ++p) {
    if (cc.cell(p).dim != 2) continue;
    std::map<int, int> ends;
    for (int c : cc.cell(p).boundary)
      for (int v : cc.cell(c).boundary) ++ends[v];
    for (const auto& e : ends) {
      if (e.second != 2) continue;
      const Eigen::Vector3d v = cc.cell(e.first).samples.front().position;
      for (double r : {0.3, 0.6, 0.9})
        for (int a = 0; a < 16; ++a)
          for (int b = 0; b < 8; ++b) {
            const double th = 2 * pi * a / 16, ph = pi * (b + 0.5) / 8;
            corner_queries.push_back(v + r * cc.cell(p).h * Eigen::Vector3d(std::sin(ph) * std::cos(th), std::sin(ph) * std::sin(th), std::cos(ph)));
          }
    }
  }
  Eigen::Matrix3Xd q(3, Eigen::Index(corner_queries.size()));
  for (std::size_t i = 0; i < corner_queries.size(); ++i) q.col(Eigen::Index(i)) = corner_queries[i];
  const std::vector<pss::CellProjection> r = cc.projectPoints(q);
  Eigen::Matrix3Xd landed(3, q.cols());
  for (Eigen::Index i = 0; i < q.cols(); ++i)
    landed.col(i) = r[std::size_t(i)].status == pss::PointStatus::Ok ? r[std::size_t(i)].point : Eigen::Vector3d(q.col(i));
  const std::vector<double> off = pss::distance::cloudToMesh(m.vertices, m.triangles, landed);
  int ok = 0, astray = 0;
  for (Eigen::Index i = 0; i < q.cols(); ++i) {
    if (r[std::size_t(i)].status != pss::PointStatus::Ok) continue;
    ++ok;
    astray += off[std::size_t(i)] > 0.5 * edge;
  }
  // Points on the mesh (three per triangle, inside it): they must land on the complex within
  // half an edge (the surface's own bias on the fandisk's most curved patch reaches about 0.6
  // edges: the points that move that far but stay on their patch are not holes).
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(0.05, 0.95);
  Eigen::Matrix3Xd on(3, 3 * m.triangles.cols());
  std::vector<int> patch_of;
  for (Eigen::Index f = 0; f < m.triangles.cols(); ++f)
    for (int k = 0; k < 3; ++k) {
      double a = u(rng), b = u(rng);
      if (a + b > 1.0) a = 1.0 - a, b = 1.0 - b;
      on.col(3 * f + k) = (1 - a - b) * m.vertices.col(m.triangles(0, f)) + a * m.vertices.col(m.triangles(1, f)) + b * m.vertices.col(m.triangles(2, f));
      patch_of.push_back(info.face_cell[std::size_t(f)]);
    }
  const std::vector<pss::CellProjection> s = cc.projectPoints(on);
  int holes = 0, failed = 0;
  for (Eigen::Index i = 0; i < on.cols(); ++i) {
    if (s[std::size_t(i)].status != pss::PointStatus::Ok) {
      ++failed;
      continue;
    }
    holes += (s[std::size_t(i)].point - on.col(i)).norm() > 0.5 * edge && s[std::size_t(i)].cell != patch_of[std::size_t(i)];
  }
  std::printf("fandisk corners: %d of %zu queries within 0.9 h of a corner project, %d more than half an edge off the mesh; "
              "%ld points on the mesh: %d fail, %d land on another cell more than half an edge away\n",
              ok, corner_queries.size(), astray, long(on.cols()), failed, holes);
  // Measured: 0 of 24576, and 0 of 38838 with no failure (before: 615, and 12 with 1 failure).
  EXPECT_LE(astray, ok / 1000);
  EXPECT_LE(holes, int(on.cols() / 5000));
  EXPECT_LE(failed, int(on.cols() / 5000));
}

// A cube of 16 x 16 quads per face whose vertices carry noise of 0.05 edge lengths rounded off to
// a 1e-3 grid (pss_bench complex's noisy cube): its faces are not quite planes, and at some
// points next to an edge the inductive sweep cycled between two points 1e-9 h apart, above the
// sweep tolerance, and failed (2 of the bench's 1538 queries). Every query near the surface must
// project.
TEST(MeshComplex, NoisyCubeQueriesAllConverge) {
  Mesh m = cubeMesh(16);
  std::mt19937 rng(14);
  const double edge = 1.0 / 16;
  std::uniform_real_distribution<double> u(-0.05 * edge, 0.05 * edge);
  for (V3& p : m.v)
    for (int k = 0; k < 3; ++k) p(k) = std::round((p(k) + u(rng)) * 1000.0) / 1000.0;
  pss::CellComplex cc = pss::complexFromMesh(m.V(), m.T());
  cc.build();
  std::normal_distribution<double> g(0.0, 1.0);
  const int per_vertex = 6;
  Eigen::Matrix3Xd q(3, Eigen::Index(m.v.size() * per_vertex));
  for (std::size_t i = 0; i < m.v.size(); ++i)
    for (int k = 0; k < per_vertex; ++k)
      q.col(Eigen::Index(i * per_vertex + std::size_t(k))) = m.v[i] + 0.2 * edge * V3(g(rng), g(rng), g(rng)).normalized();
  const std::vector<pss::CellProjection> r = cc.projectPoints(q);
  int failed = 0, cycled = 0;
  for (std::size_t i = 0; i < r.size(); ++i) {
    const pss::CellProjection& p = r[i];
    failed += p.status != pss::PointStatus::Ok;
    if (p.status != pss::PointStatus::Ok) std::printf("  failed: %s at %.17g %.17g %.17g\n", pss::toString(p.status), q(0, Eigen::Index(i)), q(1, Eigen::Index(i)), q(2, Eigen::Index(i)));
    cycled += p.status == pss::PointStatus::NoConvergence;
  }
  std::printf("noisy cube: %ld queries, %d fail (%d no convergence)\n", long(q.cols()), failed, cycled);
  EXPECT_EQ(failed, 0);
}

}  // namespace
