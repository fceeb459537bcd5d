// Tests of pss/surface/marching_cubes.h and pss/surface/pss_reconstruction.h (math.md section 11):
// closed 2-manifold meshes with the right Euler characteristic (sphere 2, torus 0), consistent
// outward face orientation, vertex accuracy with and without projection, open boundaries of open
// samples (plane patch, a real scan), the iso level, thread-count independence, point types and
// input validation.
#define PCL_NO_PRECOMPILE  // the real scan is read with pcl::io
#include <pss/common/exceptions.h>
#include <pss/common/point_types.h>
#include <pss/surface/marching_cubes.h>
#include <pss/surface/pss_reconstruction.h>

#include "support/mesh_checks.h"
#include "support/samplers.h"

#include <pcl/io/pcd_io.h>
#include <pcl/kdtree/kdtree_flann.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <functional>
#include <map>
#include <string>
#include <utility>
#include <vector>

namespace {

using pss::PSSReconstruction;
using pss::PSSReconstructionOptions;
using CloudN = pcl::PointCloud<pcl::PointNormal>;

using pss::test::inwardFaces;
using pss::test::Mesh;
using pss::test::Topology;
using pss::test::topology;

Mesh unpack(const pcl::PolygonMesh& m) {
  Mesh out;
  EXPECT_EQ(m.cloud.point_step, 24u);
  EXPECT_EQ(m.cloud.fields.size(), 6u);
  const std::size_t nv = std::size_t(m.cloud.width) * m.cloud.height;
  for (std::size_t i = 0; i < nv; ++i) {
    float x[6];
    std::memcpy(x, &m.cloud.data[i * 24], sizeof(x));
    out.v.emplace_back(x[0], x[1], x[2]);
    out.n.emplace_back(x[3], x[4], x[5]);
  }
  for (const auto& p : m.polygons) {
    EXPECT_EQ(p.vertices.size(), 3u);
    out.f.push_back({std::uint32_t(p.vertices[0]), std::uint32_t(p.vertices[1]), std::uint32_t(p.vertices[2])});
  }
  return out;
}

CloudN::Ptr ptr(const CloudN& c) { return CloudN::Ptr(new CloudN(c)); }

std::vector<Eigen::Vector3d> positionsOf(const CloudN& c) {
  std::vector<Eigen::Vector3d> p;
  for (const auto& q : c) p.emplace_back(q.x, q.y, q.z);
  return p;
}

pcl::PolygonMesh reconstruct(const CloudN& cloud, double h, PSSReconstructionOptions o) {
  PSSReconstruction<pcl::PointNormal> rec;
  rec.setInputCloud(ptr(cloud));
  rec.setSearchRadius(h);
  rec.setOptions(o);
  pcl::PolygonMesh mesh;
  rec.reconstruct(mesh);
  return mesh;
}

// ---------------------------------------------------------------------------------------------
// Closed surfaces

TEST(PSSReconstruction, SphereIsClosedManifoldWithEulerTwo) {
  const double R = 1.0, h = 0.1;
  const CloudN cloud = pss::test::fibonacciSphere(20000, R);
  const double rstar = R - h * h / (12 * R);  // poly4 bias, math.md section 2
  for (int project = 0; project < 2; ++project) {
    PSSReconstructionOptions o;
    o.mesh.project_vertices = project == 1;
    const Mesh m = unpack(reconstruct(cloud, h, o));
    const Topology t = topology(m);
    std::printf("[ measured ] sphere project=%d: V=%zu E=%zu F=%zu chi=%ld boundary=%zu nonmanifold=%zu\n", project,
                t.V, t.E, t.F, t.euler(), t.boundary_edges, t.nonmanifold_edges);
    EXPECT_TRUE(t.closedManifold());
    EXPECT_EQ(t.euler(), 2);
    EXPECT_EQ(inwardFaces(m, [](const Eigen::Vector3d& c) { return c; }), 0u);
    double worst = 0, worst_normal = 0;
    for (std::size_t i = 0; i < m.v.size(); ++i) {
      worst = std::max(worst, std::abs(m.v[i].norm() - rstar));
      worst_normal = std::max(worst_normal, std::acos(std::min(1.0, m.n[i].dot(m.v[i].normalized()))));
    }
    // Without projection: linear interpolation of g ~ |x| - r* along an edge of length s misses
    // the root by at most the sagitta s^2 / (8 r*) per unit of the chord's tangential extent, and
    // corners up to a whole edge apart: bound s^2 / (2 r*) (s = h / 2), plus float rounding.
    const double cell = h / 2;
    const double tol = project ? 1e-3 : cell * cell / (2 * rstar) + 1e-5;
    std::printf("[ measured ] sphere project=%d: max ||v|-r*| = %.2e (tol %.2e), max normal angle %.2e rad\n", project,
                worst, tol, worst_normal);
    EXPECT_LT(worst, tol);
    EXPECT_LT(worst_normal, 0.02);
  }
}

// Near-uniform torus rings (as in test_projection.cpp), exact outward normals.
CloudN torusRings(double R, double r, double s) {
  CloudN c;
  const int nv = 2 * int(std::lround(M_PI * r / s));
  for (int i = 0; i < nv; ++i) {
    const double v = 2 * M_PI * i / nv;
    const double rho = R + r * std::cos(v);
    const int nu = std::max(3, int(std::lround(2 * M_PI * rho / s)));
    for (int j = 0; j < nu; ++j) {
      const double u = 2 * M_PI * (j + 0.5 * (i % 2)) / nu;
      const Eigen::Vector3d n(std::cos(v) * std::cos(u), std::cos(v) * std::sin(u), std::sin(v));
      const Eigen::Vector3d p(rho * std::cos(u), rho * std::sin(u), r * std::sin(v));
      pcl::PointNormal q;
      q.x = float(p.x()), q.y = float(p.y()), q.z = float(p.z());
      q.normal_x = float(n.x()), q.normal_y = float(n.y()), q.normal_z = float(n.z());
      c.push_back(q);
    }
  }
  return c;
}

TEST(PSSReconstruction, TorusIsClosedManifoldWithEulerZero) {
  const double R = 1.0, r = 0.3, s = 0.02, h = 0.08;
  const CloudN cloud = torusRings(R, r, s);
  PSSReconstructionOptions o;
  o.mesh.project_vertices = true;
  const Mesh m = unpack(reconstruct(cloud, h, o));
  const Topology t = topology(m);
  std::printf("[ measured ] torus: V=%zu E=%zu F=%zu chi=%ld\n", t.V, t.E, t.F, t.euler());
  EXPECT_TRUE(t.closedManifold());
  EXPECT_EQ(t.euler(), 0);
  auto outward = [&](const Eigen::Vector3d& x) {
    const Eigen::Vector3d axis(x.x(), x.y(), 0);
    return Eigen::Vector3d(x - R * axis.normalized());
  };
  EXPECT_EQ(inwardFaces(m, outward), 0u);
  // Bias bound: delta = H m2 / 2 with |H| <= (1/r + 1/(R - r)) / 2, m2 = h^2 / 6 (poly4).
  const double delta_max = 0.5 * (1 / r + 1 / (R - r)) * h * h / 6 / 2 * 1.1 + 1e-4;
  double worst = 0;
  for (const auto& v : m.v) worst = std::max(worst, pss::test::torusDistance(v, R, r));
  std::printf("[ measured ] torus projected: max distance %.2e (bias bound %.2e)\n", worst, delta_max);
  EXPECT_LT(worst, delta_max);
}

// ---------------------------------------------------------------------------------------------
// Open surfaces keep their boundary

TEST(PSSReconstruction, OpenPatchKeepsItsBoundary) {
  const double s = 0.02, h = 3 * s;
  const CloudN cloud = pss::test::planeGrid(0, 1, 0, 1, s);
  PSSReconstructionOptions o;
  const Mesh m = unpack(reconstruct(cloud, h, o));
  const Topology t = topology(m);
  std::printf("[ measured ] patch: V=%zu F=%zu boundary edges %zu chi=%ld\n", t.V, t.F, t.boundary_edges, t.euler());
  EXPECT_GT(t.boundary_edges, 100u);
  EXPECT_EQ(t.nonmanifold_edges, 0u);
  EXPECT_EQ(t.misoriented_edges, 0u);
  EXPECT_EQ(t.euler(), 1);  // a disc
  double lo = 1e9, hi = -1e9, zmax = 0;
  for (const auto& v : m.v) {
    lo = std::min({lo, v.x(), v.y()});
    hi = std::max({hi, v.x(), v.y()});
    zmax = std::max(zmax, std::abs(v.z()));
  }
  EXPECT_LT(zmax, 1e-6);
  // No valid surface far beyond the last row (math.md section 6): the off-center limit of the
  // default eps ends it within 0.8 h (measured 0.59 h and 0.76 h on the two sides; the band
  // of 1 of the former h / 2 cells had trimmed it to 0.5 h, the band 2 of spacing-sized cells
  // reaches the limit itself).
  EXPECT_GT(lo, -0.8 * h);
  EXPECT_LT(hi, 1 + 0.8 * h);
  EXPECT_LT(lo, 0.25 * h);  // and the mesh reaches the boundary rows
  EXPECT_GT(hi, 1 - 0.25 * h);
  EXPECT_EQ(inwardFaces(m, [](const Eigen::Vector3d&) { return Eigen::Vector3d(0, 0, 1); }), 0u);
}

TEST(PSSReconstruction, RealScanStaysOpenAndNearTheSamples) {
  pcl::PointCloud<pcl::PointXYZ>::Ptr scan(new pcl::PointCloud<pcl::PointXYZ>);
  ASSERT_EQ(pcl::io::loadPCDFile(std::string(PSS_DATA_DIR) + "/milk.pcd", *scan), 0);
  PSSReconstruction<pcl::PointXYZ> rec;  // no normals: estimated and oriented
  rec.setInputCloud(scan);
  rec.setKSearch(16);
  pcl::PolygonMesh pm;
  rec.reconstruct(pm);
  EXPECT_TRUE(rec.getNormalsEstimated());
  const Mesh m = unpack(pm);
  const Topology t = topology(m);
  const double h = rec.getSurface()->typicalRadius();
  std::printf("[ measured ] milk: %zu samples, h=%.4f cell=%.4f: V=%zu F=%zu boundary=%zu nonmanifold=%zu, %zu of "
              "%zu cells skipped\n",
              scan->size(), h, rec.getCellSize(), t.V, t.F, t.boundary_edges, t.nonmanifold_edges,
              rec.getStats().skipped_cells, rec.getStats().cells);
  EXPECT_GT(t.F, 1000u);
  EXPECT_GT(t.boundary_edges, 0u);
  EXPECT_EQ(t.nonmanifold_edges, 0u);
  EXPECT_EQ(t.misoriented_edges, 0u);
  pcl::KdTreeFLANN<pcl::PointXYZ> tree;
  tree.setInputCloud(scan);
  double worst = 0;
  std::vector<double> dist;
  std::vector<int> idx(1);
  std::vector<float> d2(1);
  for (const auto& v : m.v) {
    tree.nearestKSearch(pcl::PointXYZ(float(v.x()), float(v.y()), float(v.z())), 1, idx, d2);
    worst = std::max(worst, std::sqrt(double(d2[0])));
    dist.push_back(std::sqrt(double(d2[0])));
  }
  std::sort(dist.begin(), dist.end());
  const double p99 = dist[dist.size() * 99 / 100];
  std::printf("[ measured ] milk: vertex distance to the nearest sample: 99th percentile %.4f, max %.4f (median h %.4f)\n",
              p99, worst, h);
  EXPECT_LT(p99, 1.5 * h);
  EXPECT_LT(worst, 2 * h);  // per-point radii: sparse parts have larger supports than the median h
}

// ---------------------------------------------------------------------------------------------
// Options

TEST(PSSReconstruction, IsoLevelOffsetsTheMesh) {
  const double R = 1.0, h = 0.1;
  const CloudN cloud = pss::test::fibonacciSphere(20000, R);
  const double rstar = R - h * h / (12 * R);
  // The iso surface must stay inside the domain (within h of the samples) with the corners of
  // the cells it crosses: |iso| + sqrt(3) cell < h.
  for (double iso : {-0.025, 0.02}) {
    PSSReconstructionOptions o;
    o.mesh.iso_level = iso;
    o.mesh.cell_size = h / 4;
    const Mesh m = unpack(reconstruct(cloud, h, o));
    double mean = 0;
    for (const auto& v : m.v) mean += v.norm();
    mean /= double(m.v.size());
    std::printf("[ measured ] iso %.2f: mean radius %.5f (r* + iso = %.5f)\n", iso, mean, rstar + iso);
    EXPECT_NEAR(mean, rstar + iso, 0.1 * std::abs(iso));
    topology(m).print("iso");
    EXPECT_TRUE(topology(m).closedManifold());
  }
}

TEST(PSSReconstruction, ResolutionByGridAndByCell) {
  const CloudN cloud = pss::test::fibonacciSphere(8000, 1.0);
  PSSReconstruction<pcl::PointNormal> rec;
  rec.setInputCloud(ptr(cloud));
  rec.setSearchRadius(0.15);
  PSSReconstructionOptions o;
  o.grid_resolution = 40;
  rec.setOptions(o);
  pcl::PolygonMesh a;
  rec.reconstruct(a);
  EXPECT_NEAR(rec.getCellSize(), 2.0 / 40, 1e-3);
  o.grid_resolution = 0;
  o.mesh.cell_size = 0.07;
  rec.setOptions(o);
  pcl::PolygonMesh b;
  rec.reconstruct(b);
  EXPECT_DOUBLE_EQ(rec.getCellSize(), 0.07);
  EXPECT_GT(a.polygons.size(), b.polygons.size());
  EXPECT_EQ(topology(unpack(b)).euler(), 2);
  o.mesh.cell_size = 0;
  rec.setOptions(o);
  pcl::PolygonMesh c;
  rec.reconstruct(c);
  // By default the median sample spacing, independent of the support: the Fibonacci sphere
  // of 8000 points has spacing sqrt(4 pi / 8000) (d_8 sqrt(pi / 8) within a few percent).
  EXPECT_NEAR(rec.getCellSize(), std::sqrt(4 * 3.14159265358979 / 8000), 0.05 * std::sqrt(4 * 3.14159265358979 / 8000));
  EXPECT_DOUBLE_EQ(rec.getCellSize(), pss::medianSampleSpacing(positionsOf(cloud)));
  EXPECT_EQ(topology(unpack(c)).euler(), 2);
  rec.setSearchRadius(0.25);
  pcl::PolygonMesh d;
  rec.reconstruct(d);
  EXPECT_DOUBLE_EQ(rec.getCellSize(), pss::medianSampleSpacing(positionsOf(cloud)));  // not the radius
}

// The default mesh is the bias-corrected surface: on a sphere with a large support its
// vertices lie at R, where the plain f = 0 lies at r* = R - h^2 / (12 R) (math.md section 2).
TEST(PSSReconstruction, BiasCorrectedByDefault) {
  const double R = 1.0, h = 0.35, rstar = R - h * h / (12 * R);
  const CloudN cloud = pss::test::fibonacciSphere(12000, R);
  for (bool corrected : {true, false}) {
    PSSReconstructionOptions o;
    o.bias_correction = corrected;
    o.mesh.project_vertices = true;  // the plain surface projected too: only the correction differs
    const Mesh m = unpack(reconstruct(cloud, h, o));
    double sum = 0.0;
    for (const auto& v : m.v) sum += v.norm();
    const double mean = sum / double(m.v.size());
    std::printf("[ measured ] sphere h = %.2f, bias correction %s: mean |v| = %.5f (R %.5f, r* %.5f)\n", h,
                corrected ? "on" : "off", mean, R, rstar);
    EXPECT_NEAR(mean, corrected ? R : rstar, 0.1 * (R - rstar));
  }
}

TEST(PSSReconstruction, IdenticalForOneAndTwoThreads) {
  const CloudN cloud = pss::test::sphere(20000, 1.0, 0.003, 5);
  pcl::PolygonMesh m[2];
  for (int t = 0; t < 2; ++t) {
    PSSReconstructionOptions o;
    o.threads = t + 1;
    o.mesh.project_vertices = true;
    m[t] = reconstruct(cloud, 0.1, o);
  }
  ASSERT_EQ(m[0].cloud.data.size(), m[1].cloud.data.size());
  EXPECT_TRUE(m[0].cloud.data == m[1].cloud.data);
  ASSERT_EQ(m[0].polygons.size(), m[1].polygons.size());
  bool same = true;
  for (std::size_t i = 0; i < m[0].polygons.size(); ++i) same = same && m[0].polygons[i].vertices == m[1].polygons[i].vertices;
  EXPECT_TRUE(same);
  const Topology t = topology(unpack(m[0]));
  t.print("noisy sphere");
  EXPECT_TRUE(t.closedManifold());
  EXPECT_EQ(t.euler(), 2);
}

TEST(PSSReconstruction, PointTypes) {
  const CloudN ref = pss::test::fibonacciSphere(6000, 1.0);
  // pcl::PointXYZ: normals estimated and oriented outward.
  pcl::PointCloud<pcl::PointXYZ>::Ptr xyz(new pcl::PointCloud<pcl::PointXYZ>(pss::test::positionsOnly(ref)));
  PSSReconstruction<pcl::PointXYZ> a;
  a.setInputCloud(xyz);
  a.setSearchRadius(0.15);
  pcl::PolygonMesh ma;
  a.reconstruct(ma);
  EXPECT_TRUE(a.getNormalsEstimated());
  Mesh m = unpack(ma);
  topology(m).print("xyz sphere");
  std::printf("[ measured ] xyz sphere: cells %zu skipped %zu invalid corners %zu centres %zu\n", a.getStats().cells, a.getStats().skipped_cells, a.getStats().invalid_corners, a.getStats().centre_vertices);
  EXPECT_EQ(topology(m).euler(), 2);
  EXPECT_EQ(inwardFaces(m, [](const Eigen::Vector3d& c) { return c; }), 0u);
  // pss::PointRadius with its own radii.
  pcl::PointCloud<pss::PointRadius>::Ptr rad(new pcl::PointCloud<pss::PointRadius>);
  for (const auto& q : ref) {
    pss::PointRadius p;
    p.x = q.x, p.y = q.y, p.z = q.z;
    p.normal_x = q.normal_x, p.normal_y = q.normal_y, p.normal_z = q.normal_z;
    p.radius = 0.15f;
    rad->push_back(p);
  }
  PSSReconstruction<pss::PointRadius> b;
  b.setInputCloud(rad);
  pcl::PolygonMesh mb;
  b.reconstruct(mb);
  EXPECT_FALSE(b.getNormalsEstimated());
  EXPECT_EQ(topology(unpack(mb)).euler(), 2);
  // pss::PointEllipsoid with its own (flat) ellipsoids.
  pcl::PointCloud<pss::PointEllipsoid>::Ptr ell(new pcl::PointCloud<pss::PointEllipsoid>);
  for (const auto& q : ref) {
    pss::PointEllipsoid e;
    e.x = q.x, e.y = q.y, e.z = q.z;
    const Eigen::Vector3f n(q.normal_x, q.normal_y, q.normal_z);
    const Eigen::Vector3f t1 = n.unitOrthogonal(), t2 = n.cross(t1);
    e.normal_x = n.x(), e.normal_y = n.y(), e.normal_z = n.z();
    e.t1_x = t1.x(), e.t1_y = t1.y(), e.t1_z = t1.z();
    e.t2_x = t2.x(), e.t2_y = t2.y(), e.t2_z = t2.z();
    e.a1 = e.a2 = 0.15f, e.a3 = 0.1f;
    ell->push_back(e);
  }
  PSSReconstruction<pss::PointEllipsoid> d;
  d.setInputCloud(ell);
  pcl::PolygonMesh md;
  d.reconstruct(md);
  const Topology te = topology(unpack(md));
  te.print("ellipsoid sphere");
  EXPECT_TRUE(te.closedManifold());
  EXPECT_EQ(te.euler(), 2);
  // The PointCloud + polygons overload.
  pcl::PointCloud<pcl::PointNormal> pts;
  std::vector<pcl::Vertices> polys;
  PSSReconstruction<pcl::PointNormal> c;
  c.setInputCloud(ptr(ref));
  c.setSearchRadius(0.15);
  c.reconstruct(pts, polys);
  EXPECT_GT(pts.size(), 1000u);
  EXPECT_GT(polys.size(), 2000u);
}

TEST(PSSReconstruction, InvalidInput) {
  const CloudN cloud = pss::test::fibonacciSphere(2000, 1.0);
  PSSReconstruction<pcl::PointNormal> rec;
  rec.setInputCloud(ptr(cloud));
  pcl::PolygonMesh m;
  {
    PSSReconstructionOptions none;
    none.support.select_scale = false;  // neither radius nor k, and no radii from the data
    rec.setOptions(none);
    EXPECT_THROW(rec.reconstruct(m), pss::InvalidInputError);
  }
  rec.setSearchRadius(0.2);
  PSSReconstructionOptions o;
  o.surface.normal_method = pss::NormalMethod::Covariance;
  rec.setOptions(o);
  EXPECT_THROW(rec.reconstruct(m), pss::InvalidInputError);
  o = PSSReconstructionOptions();
  o.mesh.project_vertices = true;
  o.mesh.iso_level = 0.01;
  rec.setOptions(o);
  EXPECT_THROW(rec.reconstruct(m), pss::InvalidInputError);
  o = PSSReconstructionOptions();
  o.mesh.cell_size = 1e-9;  // 2e9 cells per axis
  rec.setOptions(o);
  EXPECT_THROW(rec.reconstruct(m), pss::InvalidInputError);
  o = PSSReconstructionOptions();
  o.mesh.band = -1;
  rec.setOptions(o);
  EXPECT_THROW(rec.reconstruct(m), pss::InvalidInputError);
  rec.setKSearch(2);
  rec.setOptions(PSSReconstructionOptions());
  EXPECT_THROW(rec.reconstruct(m), pss::InvalidInputError);
}

}  // namespace
