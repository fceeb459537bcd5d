// Tests of the read-only view and the workspace of pss/surface/point_set_surface.h:
// PointSetSurface::samples() / origin() show the input in local coordinates and in the
// support index's order, and the PointSetSurface::Neighborhood overloads give evaluate(),
// project() and curvature() bit for bit with a fresh workspace and the same supports when a
// workspace is reused within neighborhoodMargin().
#include <pss/common/ellipsoid.h>
#include <pss/common/exceptions.h>
#include <pss/common/symmetric_eigen.h>
#include <pss/surface/point_set_surface.h>

#include "support/samplers.h"

#include <gtest/gtest.h>

#include <Eigen/LU>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

namespace {

using pss::NormalMethod;
using pss::PointSetSurface;
using pss::PointStatus;
using pss::SupportMode;
using pss::SurfaceEvaluation;
using pss::SurfaceOptions;
using pss::SurfaceSamples;
using pss::test::Rng;

// Same bits (NaN equals NaN of the same payload): the workspace must not change a result.
bool sameBits(double a, double b) { return std::memcmp(&a, &b, sizeof(double)) == 0; }
bool sameBits(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return sameBits(a.x(), b.x()) && sameBits(a.y(), b.y()) && sameBits(a.z(), b.z());
}

void expectSameEvaluation(const SurfaceEvaluation& a, const SurfaceEvaluation& b) {
  EXPECT_EQ(a.status, b.status);
  EXPECT_EQ(a.neighbors, b.neighbors);
  EXPECT_TRUE(sameBits(a.weight_sum, b.weight_sum));
  EXPECT_TRUE(sameBits(a.scale, b.scale));
  EXPECT_TRUE(sameBits(a.centroid, b.centroid));
  EXPECT_TRUE(sameBits(a.normal, b.normal));
  EXPECT_TRUE(sameBits(a.value, b.value));
  EXPECT_TRUE(sameBits(a.off_center, b.off_center));
  EXPECT_TRUE(sameBits(a.gradient, b.gradient));
  EXPECT_TRUE(sameBits(a.normal_divergence, b.normal_divergence));
  EXPECT_TRUE(sameBits(a.tangential_moment, b.tangential_moment));
}

// A sphere of radius 1 around a far-away centre (the local frame matters there), with the
// three support modes; per-point radii and ellipsoids seeded.
SurfaceSamples sphereSamples(SupportMode mode, bool normals) {
  const Eigen::Vector3d centre(1000.0, -250.0, 40.0);
  const auto cloud = pss::test::fibonacciSphere(2000, 1.0);
  const double h = 0.25;
  SurfaceSamples s;
  s.mode = mode;
  Rng rng(7);
  for (const auto& p : cloud) {
    s.positions.push_back(centre + Eigen::Vector3d(p.x, p.y, p.z));
    const Eigen::Vector3d n(p.normal_x, p.normal_y, p.normal_z);
    if (normals) s.normals.push_back(1.5 * n);  // not unit: the view holds them normalised
    if (mode == SupportMode::PerPoint) s.radii.push_back(h * rng.uniform(0.85, 1.25));
    if (mode == SupportMode::Ellipsoid) {
      pss::Ellipsoid e;
      e.normal = n.normalized();
      pss::orthonormalFrame(e.normal, e.t1, e.t2);
      e.a1 = 1.4 * h, e.a2 = 0.9 * h, e.a3 = 0.6 * h;
      s.inverse_transforms.push_back(e.inverseTransform());
    }
  }
  s.radius = h;
  return s;
}

std::vector<Eigen::Vector3d> queries(const SurfaceSamples& s, int n, std::uint64_t seed) {
  Rng rng(seed);
  std::vector<Eigen::Vector3d> out;
  for (int k = 0; k < n; ++k) {
    const Eigen::Vector3d& p = s.positions[std::size_t(rng.uniform() * s.positions.size())];
    out.push_back(p + 0.05 * Eigen::Vector3d(rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1)));
  }
  return out;
}

struct Case {
  std::string name;
  SupportMode mode;
  bool normals;
};

const Case kCases[] = {{"global", SupportMode::Global, true},
                       {"global_no_normals", SupportMode::Global, false},
                       {"per_point", SupportMode::PerPoint, true},
                       {"ellipsoid", SupportMode::Ellipsoid, true},
                       {"ellipsoid_no_normals", SupportMode::Ellipsoid, false}};

TEST(PointSetSurfaceView, SamplesMatchTheInputInLocalCoordinates) {
  for (const Case& c : kCases) {
    SCOPED_TRACE(c.name);
    const SurfaceSamples s = sphereSamples(c.mode, c.normals);
    const PointSetSurface surface(s);
    const PointSetSurface::SampleArrays v = surface.samples();
    ASSERT_EQ(v.size, s.size());
    EXPECT_EQ(v.mode, c.mode);
    EXPECT_EQ(v.hasNormals(), c.normals);
    // The origin is the centre of the bounding box.
    Eigen::Vector3d lo = s.positions[0], hi = s.positions[0];
    for (const auto& p : s.positions) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
    EXPECT_TRUE(sameBits(surface.origin(), Eigen::Vector3d(0.5 * (lo + hi))));
    EXPECT_EQ((v.inv_radius2 != nullptr), c.mode == SupportMode::PerPoint);
    EXPECT_EQ((v.inv_radius != nullptr), c.mode == SupportMode::PerPoint);
    EXPECT_EQ((v.inverse_transform != nullptr), c.mode == SupportMode::Ellipsoid);
    EXPECT_EQ((v.inverse_transform_norm != nullptr), c.mode == SupportMode::Ellipsoid);
    ASSERT_NE(v.radius, nullptr);
    const std::vector<std::int32_t>& order = surface.index().order();
    ASSERT_EQ(order.size(), v.size);
    std::vector<int> seen(v.size, 0);
    for (std::size_t k = 0; k < v.size; ++k) {
      const std::size_t i = static_cast<std::size_t>(order[k]);
      ASSERT_LT(i, v.size);
      ++seen[i];
      const Eigen::Vector3d local = s.positions[i] - surface.origin();
      ASSERT_TRUE(sameBits(v.position(k), local)) << k;
      ASSERT_TRUE(sameBits(surface.toLocal(s.positions[i]), local)) << k;
      EXPECT_NEAR((surface.toWorld(v.position(k)) - s.positions[i]).norm(), 0.0, 1e-12);
      if (c.normals) {
        const Eigen::Vector3d& n = s.normals[i];
        const double len = n.norm();
        ASSERT_TRUE(sameBits(v.normal(k), Eigen::Vector3d(n.x() / len, n.y() / len, n.z() / len))) << k;
      }
      switch (c.mode) {
        case SupportMode::Global:
          ASSERT_EQ(v.radius[k], s.radius);
          break;
        case SupportMode::PerPoint:
          ASSERT_EQ(v.radius[k], s.radii[i]);
          ASSERT_EQ(v.inv_radius[k], 1.0 / s.radii[i]);
          ASSERT_EQ(v.inv_radius2[k], 1.0 / (s.radii[i] * s.radii[i]));
          break;
        case SupportMode::Ellipsoid: {
          ASSERT_TRUE(v.inverseTransform(k) == s.inverse_transforms[i]) << k;
          const Eigen::Matrix3d H = s.inverse_transforms[i].inverse();
          ASSERT_EQ(v.radius[k], H.colwise().norm().maxCoeff());
          ASSERT_EQ(v.inverse_transform_norm[k], 1.0 / H.colwise().norm().minCoeff());
          break;
        }
      }
    }
    for (std::size_t i = 0; i < v.size; ++i) ASSERT_EQ(seen[i], 1) << "order is not a permutation at " << i;
    // The view is a view: the same pointers on every call, for the lifetime of the surface.
    EXPECT_EQ(surface.samples().px, v.px);
  }
}

TEST(PointSetSurfaceView, FreshWorkspaceEqualsTheQueriesBitForBit) {
  for (const Case& c : kCases) {
    SCOPED_TRACE(c.name);
    const SurfaceSamples s = sphereSamples(c.mode, c.normals);
    SurfaceOptions o;
    if (c.normals) o.normal_method = NormalMethod::OrientedAverage;
    const PointSetSurface surface(s, o);
    PointSetSurface::Neighborhood nb;
    EXPECT_FALSE(nb.gathered());
    for (const Eigen::Vector3d& x : queries(s, 40, 11)) {
      for (const bool grad : {false, true}) {
        nb.clear();
        expectSameEvaluation(surface.evaluate(x, grad, nb), surface.evaluate(x, grad));
        EXPECT_TRUE(nb.gathered());
        EXPECT_TRUE(sameBits(nb.center(), surface.toLocal(x)));
        nb.clear();
        SurfaceEvaluation local = surface.evaluateLocal(surface.toLocal(x), grad, nb);
        local.centroid = surface.toWorld(local.centroid);
        expectSameEvaluation(local, surface.evaluate(x, grad));
      }
      pss::ProjectionOptions po;
      po.compute_curvature = true;
      nb.clear();
      const pss::ProjectionResult a = surface.project(x, po, nb), b = surface.project(x, po);
      EXPECT_TRUE(a.status == b.status && a.iterations == b.iterations);
      EXPECT_TRUE(sameBits(a.point, b.point) && sameBits(a.normal, b.normal));
      EXPECT_TRUE(sameBits(a.k1, b.k1) && sameBits(a.k2, b.k2));
      nb.clear();
      const pss::SurfaceCurvature ka = surface.curvature(x, nb), kb = surface.curvature(x);
      EXPECT_EQ(ka.status, kb.status);
      EXPECT_TRUE(sameBits(ka.k1, kb.k1) && sameBits(ka.k2, kb.k2));
      EXPECT_TRUE(sameBits(ka.direction1, kb.direction1) && sameBits(ka.normal, kb.normal));
    }
  }
}

TEST(PointSetSurfaceView, ReuseWithinTheMarginFindsTheSameSupports) {
  for (const Case& c : kCases) {
    SCOPED_TRACE(c.name);
    const SurfaceSamples s = sphereSamples(c.mode, c.normals);
    const PointSetSurface surface(s);
    const double margin = surface.neighborhoodMargin();
    ASSERT_GT(margin, 0.0);
    const PointSetSurface::SampleArrays v = surface.samples();
    Rng rng(5);
    PointSetSurface::Neighborhood nb;
    for (const Eigen::Vector3d& x0 : queries(s, 20, 3)) {
      const Eigen::Vector3d c0 = surface.toLocal(x0);
      nb.gather(surface, c0);
      ASSERT_TRUE(nb.covers(surface, c0));
      for (int q = 0; q < 10; ++q) {
        // A query up to 0.95 margins away: covered, so the neighbourhood is reused.
        Eigen::Vector3d dir(rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1));
        dir.normalize();
        const Eigen::Vector3d xl = c0 + 0.95 * margin * rng.uniform() * dir;
        ASSERT_TRUE(nb.covers(surface, xl));
        const SurfaceEvaluation reused = surface.evaluateLocal(xl, true, nb);
        ASSERT_TRUE(sameBits(nb.center(), c0)) << "a covered query must not gather again";
        // Every sample whose support contains xl is among the gathered candidates.
        const PointSetSurface::Neighborhood::Arrays g = nb.arrays();
        int inside = 0;
        for (std::size_t k = 0; k < v.size; ++k) {
          const Eigen::Vector3d d = v.position(k) - xl;
          const bool in = c.mode == SupportMode::Ellipsoid ? (v.inverseTransform(k) * d).squaredNorm() < 1.0
                                                           : d.squaredNorm() < v.radius[k] * v.radius[k];
          if (!in) continue;
          ++inside;
          bool found = false;
          for (int j = 0; j < g.size && !found; ++j)
            found = g.px[j] == v.px[k] && g.py[j] == v.py[k] && g.pz[j] == v.pz[k];
          ASSERT_TRUE(found) << "sample " << k << " is missing from the reused neighbourhood";
        }
        PointSetSurface::Neighborhood fresh;
        const SurfaceEvaluation exact = surface.evaluateLocal(xl, true, fresh);
        EXPECT_EQ(reused.neighbors, inside);
        EXPECT_EQ(reused.neighbors, exact.neighbors);
        EXPECT_EQ(reused.status, exact.status);
        // The sums only differ in how the SIMD lanes split the longer candidate list.
        const double h = exact.scale;
        EXPECT_NEAR(reused.weight_sum, exact.weight_sum, 1e-12 * exact.weight_sum);
        EXPECT_NEAR(reused.value, exact.value, 1e-12 * h);
        EXPECT_NEAR((reused.centroid - exact.centroid).norm(), 0.0, 1e-12 * h);
        EXPECT_NEAR((reused.normal - exact.normal).norm(), 0.0, 1e-10);
        EXPECT_NEAR((reused.gradient - exact.gradient).norm(), 0.0, 1e-9);
      }
      // Beyond the margin the workspace gathers anew at the query.
      const Eigen::Vector3d far = c0 + Eigen::Vector3d(1.5 * margin, 0.0, 0.0);
      EXPECT_FALSE(nb.covers(surface, far));
      surface.evaluateLocal(far, false, nb);
      EXPECT_TRUE(sameBits(nb.center(), far));
    }
  }
}

TEST(PointSetSurfaceView, WorkspaceOfAnotherSurfaceGathersAgain) {
  const SurfaceSamples s = sphereSamples(SupportMode::Global, true);
  SurfaceSamples s2 = s;
  s2.radius = 0.3;
  const PointSetSurface a(s), b(s2);
  EXPECT_NE(a.instanceId(), b.instanceId());
  PointSetSurface::Neighborhood nb;
  for (const Eigen::Vector3d& x : queries(s, 10, 21)) {
    a.evaluate(x, false, nb);
    EXPECT_TRUE(nb.covers(a, a.toLocal(x)));
    EXPECT_FALSE(nb.covers(b, b.toLocal(x)));
    expectSameEvaluation(b.evaluate(x, true, nb), b.evaluate(x, true));
    EXPECT_TRUE(nb.covers(b, b.toLocal(x)));
  }
}

TEST(PointSetSurfaceView, WorkspaceQueriesRejectBadInput) {
  const PointSetSurface surface(sphereSamples(SupportMode::Global, true));
  PointSetSurface::Neighborhood nb;
  const Eigen::Vector3d nan = Eigen::Vector3d::Constant(std::nan(""));
  EXPECT_EQ(surface.evaluate(nan, false, nb).status, PointStatus::InvalidInput);
  EXPECT_EQ(surface.evaluateLocal(nan, true, nb).status, PointStatus::InvalidInput);
  EXPECT_EQ(surface.project(nan, pss::ProjectionOptions(), nb).status, PointStatus::InvalidInput);
  pss::ProjectionOptions bad;
  bad.tolerance = 0.0;
  EXPECT_THROW(surface.projectLocal(Eigen::Vector3d::Zero(), bad, nb), pss::InvalidInputError);
  EXPECT_THROW(surface.project(Eigen::Vector3d::Zero(), bad, nb), pss::InvalidInputError);
}

}  // namespace
