// Tests of pss/surface/marching_cubes.h (math.md section 11), on the math layer directly
// (meshPointSetSurface on a built PointSetSurface): vertex distances to the analytic surface
// within the bound the cell size gives, a closed, edge-manifold, outward-oriented sphere with
// Euler characteristic 2, the open boundary of a plane patch, iso-level offsets, projected
// vertices, thread-count independence and the input checks.
#include <pss/common/exceptions.h>
#include <pss/surface/marching_cubes.h>
#include <pss/surface/point_set_surface.h>

#include "support/mesh_checks.h"
#include "support/samplers.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <limits>
#include <string>
#include <utility>
#include <vector>

namespace {

using pss::IndexedMesh;
using pss::MarchingCubesOptions;
using pss::MarchingCubesStats;
using pss::PointSetSurface;
using pss::SurfaceOptions;
using pss::SurfaceSamples;
using pss::test::fromIndexedMesh;
using pss::test::globalSamples;
using pss::test::inwardFaces;
using pss::test::Topology;
using pss::test::topology;

// Unit sphere, h = 0.1, 20 000 Fibonacci samples (spacing 0.025 = h / 4), oriented normals:
// the zero set is the sphere of radius r* = R - h^2 / (12 R) (poly4 bias, math.md section 2).
constexpr double kR = 1.0, kH = 0.1;
const double kRStar = kR - kH * kH / (12 * kR);

struct Fixture {
  SurfaceSamples samples;
  PointSetSurface surface;
  Fixture(SurfaceSamples s, const SurfaceOptions& o) : samples(std::move(s)), surface(samples, o) {}
};

SurfaceOptions oriented() {
  SurfaceOptions o;
  o.normal_method = pss::NormalMethod::OrientedAverage;  // signed f (math.md section 2, variant b2)
  return o;
}

const Fixture& sphere() {
  static const Fixture f(globalSamples(pss::test::fibonacciSphere(20000, kR), kH), oriented());
  return f;
}

// Plane z = 0 over [0, 1]^2, spacing s = 0.02, h = 3 s: f(x) = -z exactly inside (section 2).
constexpr double kS = 0.02, kHPlane = 3 * kS;

const Fixture& plane() {
  static const Fixture f(globalSamples(pss::test::planeGrid(0, 1, 0, 1, kS), kHPlane), oriented());
  return f;
}

IndexedMesh mesh(const Fixture& f, const MarchingCubesOptions& o, MarchingCubesStats* stats = nullptr) {
  return pss::meshPointSetSurface(f.surface, f.samples.positions, o, stats);
}

// Largest | |v| - r | over the vertices.
double worstRadiusError(const IndexedMesh& m, double r) {
  double worst = 0;
  for (const auto& v : m.vertices) worst = std::max(worst, std::abs(v.norm() - r));
  return worst;
}

// How far the valid surface (in the domain, within the off-center limit) reaches from \a from
// along the unit direction \a dir: bisection between a valid and an invalid point.
double validExtentBeyond(const PointSetSurface& s, const Eigen::Vector3d& from, const Eigen::Vector3d& dir) {
  double in = 0, out = 2 * s.typicalRadius();
  EXPECT_TRUE(s.isValid(from + in * dir));
  EXPECT_FALSE(s.isValid(from + out * dir));
  for (int i = 0; i < 60; ++i) {
    const double mid = 0.5 * (in + out);
    (s.isValid(from + mid * dir) ? in : out) = mid;
  }
  return in;
}

// ---------------------------------------------------------------------------------------------
// Sphere: accuracy, closedness, orientation

TEST(MarchingCubes, SphereVerticesWithinTheCellBound) {
  // A vertex interpolates g = -f linearly along a grid edge of length c. g is the distance to
  // the sphere of radius r* up to O(h^2) terms, whose second derivative along a line is at most
  // 1 / r*: the interpolated root lies at most c^2 / (8 r*) from the true one, off along the edge.
  for (double cell : {kH / 2, kH / 4}) {
    MarchingCubesOptions o;
    o.cell_size = cell;
    MarchingCubesStats st;
    const IndexedMesh m = mesh(sphere(), o, &st);
    ASSERT_GT(m.vertices.size(), 100u);
    const double worst = worstRadiusError(m, kRStar);
    const double bound = cell * cell / (8 * kRStar) + 1e-4;  // plus the sampling term (test_projection)
    std::printf(
        "[ measured ] sphere cell %.4f: %zu vertices, max | |v| - r* | = %.2e (bound %.2e), %zu cells, %zu "
        "corners, %zu invalid\n",
        cell, m.vertices.size(), worst, bound, st.cells, st.corners, st.invalid_corners);
    EXPECT_LT(worst, bound);
    EXPECT_GT(st.cells, 0u);
    EXPECT_GT(st.corners, st.cells / 2);
    EXPECT_LT(st.skipped_cells, st.cells);
    // Corners lie at most 2 sqrt(3) cells from an anchor (band 1): inside the domain when that
    // is below h, so no cell of the band is skipped.
    if (2 * std::sqrt(3.0) * cell < kH) {
      EXPECT_EQ(st.invalid_corners, 0u);
      EXPECT_EQ(st.skipped_cells, 0u);
    }
    EXPECT_EQ(st.projection_failures, 0u);
  }
}

TEST(MarchingCubes, SphereIsClosedEdgeManifoldAndOutward) {
  MarchingCubesOptions o;
  o.cell_size = kH / 2;
  const IndexedMesh im = mesh(sphere(), o);
  ASSERT_EQ(im.normals.size(), im.vertices.size());
  const pss::test::Mesh m = fromIndexedMesh(im);
  const Topology t = topology(m);
  t.print("sphere");
  EXPECT_TRUE(t.closedManifold());
  EXPECT_EQ(t.boundary_edges, 0u);
  EXPECT_EQ(t.nonmanifold_edges, 0u);
  EXPECT_EQ(t.misoriented_edges, 0u);
  EXPECT_EQ(t.euler(), 2);
  EXPECT_EQ(2 * t.E, 3 * t.F);  // every edge in exactly two triangles
  EXPECT_EQ(inwardFaces(m, [](const Eigen::Vector3d& c) { return c; }), 0u);
  for (std::size_t i = 0; i < im.vertices.size(); ++i) {
    EXPECT_NEAR(im.normals[i].norm(), 1.0, 1e-9);
    EXPECT_GT(im.normals[i].dot(im.vertices[i].normalized()), 0.999);  // exact normal of a sphere: radial
  }
}

TEST(MarchingCubes, ProjectedVerticesLieOnTheZeroSet) {
  MarchingCubesOptions o;
  o.cell_size = kH / 2;
  o.project_vertices = true;
  MarchingCubesStats st;
  const IndexedMesh m = mesh(sphere(), o, &st);
  const double worst = worstRadiusError(m, kRStar);
  std::printf("[ measured ] sphere projected: max | |v| - r* | = %.2e\n", worst);
  EXPECT_LT(worst, 1e-3 * kR);  // math.md section 11
  EXPECT_EQ(st.projection_failures, 0u);
  double worst_f = 0;
  for (const auto& v : m.vertices) worst_f = std::max(worst_f, std::abs(sphere().surface.value(v)));
  EXPECT_LT(worst_f, 1e-3 * kH);                               // on f = 0 within the projection tolerance order
  EXPECT_TRUE(topology(fromIndexedMesh(m)).closedManifold());  // projection moves vertices, not the topology
}

TEST(MarchingCubes, SameMeshForOneAndTwoThreads) {
  MarchingCubesOptions o;
  o.cell_size = kH / 2;
  o.threads = 1;
  const IndexedMesh a = mesh(sphere(), o);
  o.threads = 2;
  const IndexedMesh b = mesh(sphere(), o);
  ASSERT_EQ(a.vertices.size(), b.vertices.size());
  ASSERT_EQ(a.triangles.size(), b.triangles.size());
  for (std::size_t i = 0; i < a.vertices.size(); ++i) {
    EXPECT_EQ(a.vertices[i], b.vertices[i]);
    EXPECT_EQ(a.normals[i], b.normals[i]);
  }
  for (std::size_t i = 0; i < a.triangles.size(); ++i) EXPECT_EQ(a.triangles[i], b.triangles[i]);
}

// ---------------------------------------------------------------------------------------------
// Plane patch: exact and open

TEST(MarchingCubes, PlanePatchIsExactAndOpen) {
  MarchingCubesOptions o;
  o.cell_size = kHPlane / 2;
  MarchingCubesStats st;
  const pss::test::Mesh m = fromIndexedMesh(mesh(plane(), o, &st));
  const Topology t = topology(m);
  t.print("plane patch");
  EXPECT_GT(t.F, 100u);
  EXPECT_GT(t.boundary_edges, 4 * std::size_t(1.0 / o.cell_size) - 8);  // around the four sides
  EXPECT_EQ(t.nonmanifold_edges, 0u);
  EXPECT_EQ(t.misoriented_edges, 0u);
  EXPECT_EQ(t.degenerate_faces, 0u);
  EXPECT_EQ(t.euler(), 1);          // a disc
  EXPECT_GT(st.skipped_cells, 0u);  // the open edge: cells with a corner off the domain or off center
  EXPECT_GT(st.invalid_corners, 0u);
  double lo = 1e9, hi = -1e9, zmax = 0;
  for (const auto& v : m.v) {
    lo = std::min({lo, v.x(), v.y()});
    hi = std::max({hi, v.x(), v.y()});
    zmax = std::max(zmax, std::abs(v.z()));
  }
  EXPECT_LT(zmax, 1e-9);  // g = z exactly on a plane, so its linear interpolation is exact
  // The valid surface ends where the off-center limit ||c'(x)|| < 1 - eps (eq. 8.10) fails,
  // b h beyond the last row (math.md section 6: b ~ 0.8 for poly4 and eps = 0.15), found here
  // by bisection across the middle of a side. Cells with an invalid corner are skipped, so the
  // mesh stops within one cell inside that line and never crosses it.
  const double b = validExtentBeyond(plane().surface, Eigen::Vector3d(0, 0.5, 0), Eigen::Vector3d(-1, 0, 0));
  std::printf("[ measured ] plane patch: valid surface ends %.4f beyond the last row; mesh spans [%.4f, %.4f]\n", b, lo,
              hi);
  EXPECT_GT(b, 0.5 * kHPlane);
  EXPECT_LT(b, kHPlane);
  EXPECT_GE(lo, -b - 1e-12);
  EXPECT_LE(hi, 1 + b + 1e-12);
  EXPECT_LT(lo, -b + o.cell_size);
  EXPECT_GT(hi, 1 + b - o.cell_size);
  EXPECT_EQ(inwardFaces(m, [](const Eigen::Vector3d&) { return Eigen::Vector3d(0, 0, 1); }), 0u);
  for (const auto& n : m.n) EXPECT_GT(n.z(), 1 - 1e-9);
}

// ---------------------------------------------------------------------------------------------
// iso_level: the mesh of g = iso lies iso off the zero set, along the normals

TEST(MarchingCubes, IsoLevelOffsetsThePlaneExactly) {
  for (double iso : {-0.25 * kHPlane, 0.2 * kHPlane}) {
    MarchingCubesOptions o;
    o.cell_size = kHPlane / 4;
    o.iso_level = iso;
    const IndexedMesh m = mesh(plane(), o);
    ASSERT_GT(m.triangles.size(), 100u);
    // Inside the patch (away from the boundary, where the off-center limit trims the offset sheet).
    double worst = 0;
    for (const auto& v : m.vertices)
      if (v.x() > 0.1 && v.x() < 0.9 && v.y() > 0.1 && v.y() < 0.9) worst = std::max(worst, std::abs(v.z() - iso));
    std::printf("[ measured ] plane iso %.3f: max |z - iso| = %.2e\n", iso, worst);
    EXPECT_LT(worst, 1e-9);
  }
}

TEST(MarchingCubes, IsoLevelOffsetsTheSphere) {
  // |iso| + sqrt(3) cell < h keeps the crossed cells inside the domain.
  for (double iso : {-0.025, 0.02}) {
    MarchingCubesOptions o;
    o.cell_size = kH / 4;
    o.iso_level = iso;
    const IndexedMesh m = mesh(sphere(), o);
    const double worst = worstRadiusError(m, kRStar + iso);
    const double bound = o.cell_size * o.cell_size / (8 * (kRStar + iso)) + 0.1 * std::abs(iso);
    std::printf("[ measured ] sphere iso %.3f: max | |v| - (r* + iso) | = %.2e (bound %.2e)\n", iso, worst, bound);
    EXPECT_LT(worst, bound);
    EXPECT_TRUE(topology(fromIndexedMesh(m)).closedManifold());
  }
}

// ---------------------------------------------------------------------------------------------
// Misuse throws, naming the function and the bad value

TEST(MarchingCubes, InvalidInput) {
  auto expectThrow = [](const std::function<void()>& f, const char* what) {
    try {
      f();
      ADD_FAILURE() << what << " accepted";
    } catch (const pss::InvalidInputError& e) {
      const std::string msg = e.what();
      EXPECT_NE(msg.find("meshPointSetSurface"), std::string::npos) << msg;
      EXPECT_NE(msg.find(what), std::string::npos) << msg;
    }
  };
  const auto& f = plane();
  auto withOptions = [&](const std::function<void(MarchingCubesOptions&)>& set) {
    return [&f, set]() {
      MarchingCubesOptions o;
      o.cell_size = kHPlane / 2;
      set(o);
      mesh(f, o);
    };
  };
  expectThrow(withOptions([](MarchingCubesOptions& o) { o.cell_size = 0; }), "cell_size");
  expectThrow(withOptions([](MarchingCubesOptions& o) { o.cell_size = std::numeric_limits<double>::quiet_NaN(); }),
              "cell_size");
  expectThrow(withOptions([](MarchingCubesOptions& o) { o.band = -1; }), "band");
  expectThrow(withOptions([](MarchingCubesOptions& o) { o.band = 9; }), "band");
  expectThrow(withOptions([](MarchingCubesOptions& o) { o.iso_level = std::numeric_limits<double>::infinity(); }),
              "iso_level");
  expectThrow(withOptions([](MarchingCubesOptions& o) {
                o.project_vertices = true;
                o.iso_level = 0.01;
              }),
              "project_vertices");
  expectThrow(withOptions([](MarchingCubesOptions& o) { o.max_cells = 10; }), "max_cells");
  expectThrow(withOptions([](MarchingCubesOptions& o) { o.cell_size = 1e-7; }), "cell_size");  // > 2^20 per axis
  expectThrow(
      [&f]() {
        MarchingCubesOptions o;
        o.cell_size = kHPlane / 2;
        pss::meshPointSetSurface(f.surface, {Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN())}, o);
      },
      "anchor");
  // Unsigned f (covariance normals, no input normals) cannot be meshed.
  const SurfaceSamples plain = globalSamples(pss::test::planeGrid(0, 1, 0, 1, kS), kHPlane, false);
  const PointSetSurface unsigned_surface(plain);
  expectThrow(
      [&]() {
        MarchingCubesOptions o;
        o.cell_size = kHPlane / 2;
        pss::meshPointSetSurface(unsigned_surface, plain.positions, o);
      },
      "covariance");
}

}  // namespace
