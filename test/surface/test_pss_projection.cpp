// Tests of pss/surface/pss_projection.h, the PCL adapter: thread-count invariance, failed points,
// query points, organized clouds, per-point radii, own supports of pss point types, a real scan
// and input validation.
#define PCL_NO_PRECOMPILE  // custom point types are read by pcl::io below
#include <pss/common/exceptions.h>
#include <pss/common/neighborhood.h>
#include <pss/common/point_types.h>
#include <pss/common/ellipsoid.h>
#include <pss/surface/pss_projection.h>

#include "support/samplers.h"

#include <pcl/io/pcd_io.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <functional>
#include <limits>
#include <string>

namespace {

using pss::PointStatus;
using pss::PSSProjection;
using pss::PSSProjectionOptions;
using pss::test::Rng;

using CloudXYZ = pcl::PointCloud<pcl::PointXYZ>;
using CloudN = pcl::PointCloud<pcl::PointNormal>;

CloudXYZ::Ptr xyzPtr(const CloudXYZ& c) { return CloudXYZ::Ptr(new CloudXYZ(c)); }

bool finitePoint(const pcl::PointNormal& p) {
  return std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z) && std::isfinite(p.normal_x) &&
         std::isfinite(p.normal_y) && std::isfinite(p.normal_z);
}

bool allNaN(const pcl::PointNormal& p) {
  return std::isnan(p.x) && std::isnan(p.y) && std::isnan(p.z) && std::isnan(p.normal_x) && std::isnan(p.normal_y) &&
         std::isnan(p.normal_z) && std::isnan(p.curvature);
}

// Byte-wise equality of the meaningful fields (padding excluded), so NaN == NaN.
bool sameBits(const pcl::PointNormal& a, const pcl::PointNormal& b) {
  const float fa[] = {a.x, a.y, a.z, a.normal_x, a.normal_y, a.normal_z, a.curvature};
  const float fb[] = {b.x, b.y, b.z, b.normal_x, b.normal_y, b.normal_z, b.curvature};
  return std::memcmp(fa, fb, sizeof(fa)) == 0;
}

bool sameBits(const pcl::PrincipalCurvatures& a, const pcl::PrincipalCurvatures& b) {
  const float fa[] = {a.principal_curvature_x, a.principal_curvature_y, a.principal_curvature_z, a.pc1, a.pc2};
  const float fb[] = {b.principal_curvature_x, b.principal_curvature_y, b.principal_curvature_z, b.pc1, b.pc2};
  return std::memcmp(fa, fb, sizeof(fa)) == 0;
}

// ---------------------------------------------------------------------------------------------
// Determinism

// architecture.md: output order and values identical for any thread count. A noisy sphere with
// a few far-away (failing) query points, global radius and per-point radii.
TEST(PSSProjection, IdenticalForOneAndTwoThreads) {
  const CloudXYZ cloud = pss::test::positionsOnly(pss::test::sphere(20000, 1.0, 0.003, 31));
  auto input = xyzPtr(cloud);
  CloudXYZ::Ptr query(new CloudXYZ);
  Rng rng(32);
  for (int i = 0; i < 3000; ++i) {
    const Eigen::Vector3d u = Eigen::Vector3d(rng.normal(), rng.normal(), rng.normal()).normalized();
    const double r = i % 50 == 0 ? 3.0 : 1.0 + rng.uniform(-0.05, 0.05);  // every 50th fails
    query->push_back(pcl::PointXYZ(float(r * u.x()), float(r * u.y()), float(r * u.z())));
  }
  for (int mode = 0; mode < 3; ++mode) {
    CloudN out[2];
    std::vector<PointStatus> status[2];
    std::vector<int> its[2];
    pcl::PointCloud<pcl::PrincipalCurvatures> pcs[2];
    for (int t = 0; t < 2; ++t) {
      PSSProjection<pcl::PointXYZ> proj;
      proj.setInputCloud(input);
      if (mode == 0) proj.setSearchRadius(0.12);
      if (mode >= 1) proj.setKSearch(16);
      if (mode == 2) proj.setQueryPoints(query);
      PSSProjectionOptions o;
      o.threads = t + 1;
      proj.setOptions(o);
      proj.process(out[t]);
      status[t] = proj.getStatus();
      its[t] = proj.getIterations();
      pcs[t] = proj.getPrincipalCurvatures();
    }
    ASSERT_EQ(out[0].size(), out[1].size());
    ASSERT_EQ(out[0].size(), mode == 2 ? query->size() : cloud.size());
    std::size_t differ = 0;
    for (std::size_t i = 0; i < out[0].size(); ++i)
      differ += (!sameBits(out[0][i], out[1][i]) || !sameBits(pcs[0][i], pcs[1][i])) ? 1 : 0;
    EXPECT_EQ(differ, 0u) << "mode " << mode;
    EXPECT_EQ(status[0], status[1]);
    EXPECT_EQ(its[0], its[1]);
    EXPECT_EQ(out[0].is_dense, out[1].is_dense);
    if (mode == 2) EXPECT_FALSE(out[0].is_dense);  // the far points failed
  }
}

// ---------------------------------------------------------------------------------------------
// Output layout and failures

// Query points mode: one output per query point, in query order, keeping the query's width and
// height; failures (outside the domain, NaN query) are NaN with is_dense = false and a status.
TEST(PSSProjection, QueryPointsAndFailedPoints) {
  const double R = 1.0, h = 0.2;
  auto input = xyzPtr(pss::test::positionsOnly(pss::test::fibonacciSphere(20000, R)));
  CloudXYZ::Ptr query(new CloudXYZ);
  query->width = 10;
  query->height = 5;
  query->resize(50);
  Rng rng(33);
  std::vector<Eigen::Vector3d> dirs(50);
  for (std::size_t i = 0; i < 50; ++i) {
    dirs[i] = Eigen::Vector3d(rng.normal(), rng.normal(), rng.normal()).normalized();
    const double r = R + rng.uniform(-0.3, 0.3) * h;
    (*query)[i] = pcl::PointXYZ(float(r * dirs[i].x()), float(r * dirs[i].y()), float(r * dirs[i].z()));
  }
  (*query)[7] = pcl::PointXYZ(5, 5, 5);  // outside the domain
  (*query)[8].x = std::numeric_limits<float>::quiet_NaN();
  (*query)[9] = pcl::PointXYZ(0, 0, 0);  // the centre: no sample within h
  // The adapter's default corrects the smoothing bias: points land on the sphere itself, up to
  // the next order of the bias, delta (h/R)^2 = 0.04 delta, and sampling: tolerance 0.1 delta.
  // Without it they land on the PSS at r* = R - delta (math.md section 2, poly4).
  const double delta = h * h / (12 * R);
  for (const bool corrected : {true, false}) {
    SCOPED_TRACE(corrected ? "bias-corrected" : "plain surface");

    PSSProjection<pcl::PointXYZ> proj;
    proj.setInputCloud(input);
    proj.setSearchRadius(h);
    proj.setQueryPoints(query);
    PSSProjectionOptions o;
    EXPECT_TRUE(o.bias_correction);
    o.bias_correction = corrected;
    proj.setOptions(o);
    CloudN out;
    proj.process(out);
    ASSERT_EQ(out.size(), 50u);
    EXPECT_EQ(out.width, 10u);
    EXPECT_EQ(out.height, 5u);
    EXPECT_FALSE(out.is_dense);
    EXPECT_EQ(proj.getFailedCount(), 3u);
    ASSERT_EQ(proj.getStatus().size(), 50u);
    EXPECT_EQ(proj.getStatus()[7], PointStatus::OutOfDomain);
    EXPECT_EQ(proj.getStatus()[8], PointStatus::InvalidInput);
    EXPECT_EQ(proj.getStatus()[9], PointStatus::OutOfDomain);
    EXPECT_EQ(proj.getSkippedInputCount(), 0u);
    const double rstar = R - delta;
    for (std::size_t i = 0; i < 50; ++i) {
      if (i >= 7 && i <= 9) {
        EXPECT_TRUE(allNaN(out[i])) << i;
        EXPECT_TRUE(std::isnan(proj.getPrincipalCurvatures()[i].pc1));
        continue;
      }
      ASSERT_EQ(proj.getStatus()[i], PointStatus::Ok) << i;
      ASSERT_TRUE(finitePoint(out[i])) << i;
      const Eigen::Vector3d q(out[i].x, out[i].y, out[i].z);
      // In query order: along its own direction (foot point < 1e-3 rad, math.md section 3), at r*
      // (tolerance of test_projection's sphere test: 0.1 delta + sampling, plus float output 1e-7).
      EXPECT_GT(q.normalized().dot(dirs[i]), std::cos(1e-3)) << i;
      if (corrected)
        EXPECT_NEAR(q.norm(), R, 0.1 * delta) << i;
      else
        EXPECT_NEAR(q.norm(), rstar, 6e-4) << i;
      // Unoriented positions-only input: the normal is radial up to sign.
      EXPECT_GT(std::abs(Eigen::Vector3d(out[i].normal_x, out[i].normal_y, out[i].normal_z).dot(dirs[i])), 0.999);
      // curvature = mean curvature, |H| = 1/r* up to the sign of the unoriented normal (3 %).
      EXPECT_NEAR(std::abs(out[i].curvature), 1 / rstar, 0.03 / rstar) << i;
      EXPECT_GE(proj.getPrincipalCurvatures()[i].pc1, proj.getPrincipalCurvatures()[i].pc2);
      EXPECT_GE(proj.getIterations()[i], 1);
    }
    EXPECT_EQ(proj.getSurface()->size(), input->size());
    EXPECT_EQ(proj.getSurface()->biasCorrected(), corrected);
  }
}

// Organized input (a depth-image-like grid with holes): the output keeps width x height, NaN input
// points are skipped as samples (and counted) and come out NaN.
TEST(PSSProjection, OrganizedInputKeepsLayout) {
  const int w = 60, hgt = 40;
  const double s = 0.02;
  CloudXYZ::Ptr input(new CloudXYZ);
  input->width = w;
  input->height = hgt;
  input->is_dense = false;
  input->resize(std::size_t(w) * hgt);
  std::size_t holes = 0;
  for (int r = 0; r < hgt; ++r)
    for (int c = 0; c < w; ++c) {
      pcl::PointXYZ& p = (*input)(c, r);
      p = pcl::PointXYZ(float(c * s), float(r * s), 0.5f);
      if ((r * 7 + c * 3) % 23 == 0) {
        p.x = p.y = p.z = std::numeric_limits<float>::quiet_NaN();
        ++holes;
      }
    }
  PSSProjection<pcl::PointXYZ> proj;
  proj.setInputCloud(input);
  proj.setSearchRadius(4 * s);
  CloudN out;
  proj.process(out);
  EXPECT_EQ(out.width, std::uint32_t(w));
  EXPECT_EQ(out.height, std::uint32_t(hgt));
  EXPECT_TRUE(out.isOrganized());
  EXPECT_EQ(proj.getSkippedInputCount(), holes);
  EXPECT_FALSE(out.is_dense);
  std::size_t ok = 0;
  for (int r = 0; r < hgt; ++r)
    for (int c = 0; c < w; ++c) {
      const pcl::PointNormal& o = out(c, r);
      const pcl::PointXYZ& p = (*input)(c, r);
      if (!std::isfinite(p.x)) {
        EXPECT_TRUE(allNaN(o));
        EXPECT_EQ(proj.getStatus()[std::size_t(r) * w + c], PointStatus::InvalidInput);
        continue;
      }
      // Points projected in place (the plane is reproduced exactly; float output), except where
      // the off-center limit cuts the open border.
      if (!finitePoint(o)) continue;
      ++ok;
      EXPECT_NEAR(o.x, p.x, 1e-6);
      EXPECT_NEAR(o.y, p.y, 1e-6);
      EXPECT_NEAR(o.z, 0.5f, 1e-6);
      EXPECT_NEAR(std::abs(o.normal_z), 1.0f, 1e-6);
    }
  EXPECT_GT(ok, std::size_t(0.8 * (w * hgt - holes)));
}

// With indices, only the indexed points are projected (all points stay samples), unorganized.
TEST(PSSProjection, IndicesSelectQueryPoints) {
  auto input = xyzPtr(pss::test::positionsOnly(pss::test::planeGrid(0, 1, 0, 1, 0.02)));
  pcl::IndicesPtr idx(new pcl::Indices{100, 5, 1300});
  PSSProjection<pcl::PointXYZ> proj;
  proj.setInputCloud(input);
  proj.setIndices(idx);
  proj.setSearchRadius(0.08);
  CloudN out;
  proj.process(out);
  ASSERT_EQ(out.size(), 3u);
  EXPECT_EQ(out.height, 1u);
  for (std::size_t k = 0; k < 3; ++k) {
    EXPECT_NEAR(out[k].x, (*input)[(*idx)[k]].x, 1e-6);
    EXPECT_NEAR(out[k].y, (*input)[(*idx)[k]].y, 1e-6);
  }
  EXPECT_EQ(proj.getSurface()->size(), input->size());
}

// ---------------------------------------------------------------------------------------------
// Supports

// setKSearch(k): per-point radii h_i = radius_scale x distance to the k-th neighbour (eq. 8.5).
TEST(PSSProjection, KSearchGivesPerPointRadii) {
  // A plane grid whose spacing doubles across x = 0.5: radii must follow the density.
  CloudXYZ::Ptr input(new CloudXYZ);
  for (double y = 0; y <= 1.0 + 1e-9; y += 0.02)
    for (double x = 0; x <= 1.0 + 1e-9; x += (x < 0.5 ? 0.02 : 0.04)) input->push_back(pcl::PointXYZ(float(x), float(y), 0));
  input->width = input->size();
  input->height = 1;
  const int k = 12;
  PSSProjection<pcl::PointXYZ> proj;
  proj.setInputCloud(input);
  proj.setSearchRadius(0.1);
  proj.setKSearch(k);  // clears the radius
  EXPECT_EQ(proj.getSearchRadius(), 0.0);
  EXPECT_EQ(proj.getKSearch(), k);
  CloudN out;
  proj.process(out);
  auto surface = proj.getSurface();
  ASSERT_TRUE(surface);
  EXPECT_EQ(surface->supportMode(), pss::SupportMode::PerPoint);
  std::vector<double> radii = pss::kthNeighborDistances(*input, k);
  for (double& r : radii) r *= PSSProjectionOptions().support.radius_scale;
  std::nth_element(radii.begin(), radii.begin() + radii.size() / 2, radii.end());
  EXPECT_NEAR(surface->typicalRadius(), radii[radii.size() / 2], 1e-9);
  // The plane is reproduced with per-point radii too.
  std::size_t ok = 0;
  for (std::size_t i = 0; i < out.size(); ++i) {
    if (!finitePoint(out[i])) continue;
    ++ok;
    EXPECT_NEAR(out[i].z, 0.0f, 1e-6);
    EXPECT_NEAR(out[i].x, (*input)[i].x, 1e-6);
  }
  EXPECT_GT(ok, out.size() * 8 / 10);
  // setSearchRadius clears k again.
  proj.setSearchRadius(0.1);
  EXPECT_EQ(proj.getKSearch(), 0);
  proj.process(out);
  EXPECT_EQ(proj.getSurface()->supportMode(), pss::SupportMode::Global);
}

// pss::PointRadius and pss::PointEllipsoid carry their own supports.
TEST(PSSProjection, OwnSupportsOfPssPointTypes) {
  const auto grid = pss::test::planeGrid(0, 1, 0, 1, 0.025);
  pcl::PointCloud<pss::PointRadius>::Ptr radius(new pcl::PointCloud<pss::PointRadius>);
  pcl::PointCloud<pss::PointEllipsoid>::Ptr ell(new pcl::PointCloud<pss::PointEllipsoid>);
  for (const auto& p : grid) {
    pss::PointRadius r;
    r.x = p.x, r.y = p.y, r.z = p.z;
    r.normal_x = 0, r.normal_y = 0, r.normal_z = 1;
    r.radius = 0.1f;
    radius->push_back(r);
    pss::Ellipsoid e;
    e.center = Eigen::Vector3d(p.x, p.y, p.z);
    e.a1 = 0.15;  // along x
    e.a2 = 0.08;
    e.a3 = 0.05;
    ell->push_back(pss::toPointEllipsoid(e));
  }
  (*radius)[10].radius = -1.0f;  // invalid support: skipped and counted
  PSSProjection<pss::PointRadius> pr;
  pr.setInputCloud(radius);
  CloudN out;
  pr.process(out);
  EXPECT_EQ(pr.getSurface()->supportMode(), pss::SupportMode::PerPoint);
  EXPECT_NEAR(pr.getSurface()->typicalRadius(), 0.1, 1e-7);
  EXPECT_EQ(pr.getSkippedInputCount(), 1u);
  EXPECT_TRUE(finitePoint(out[500]));
  EXPECT_NEAR(out[500].z, 0.0f, 1e-6);

  PSSProjection<pss::PointEllipsoid> pe;
  pe.setInputCloud(ell);
  pe.process(out);
  EXPECT_EQ(pe.getSurface()->supportMode(), pss::SupportMode::Ellipsoid);
  EXPECT_NEAR(pe.getSurface()->typicalRadius(), 0.15, 1e-7);
  EXPECT_TRUE(finitePoint(out[500]));
  EXPECT_NEAR(out[500].z, 0.0f, 1e-6);
  // A radius set explicitly overrides the points' own supports.
  pe.setSearchRadius(0.07);
  pe.process(out);
  EXPECT_EQ(pe.getSurface()->supportMode(), pss::SupportMode::Global);
}

// ---------------------------------------------------------------------------------------------
// A real scan

// data/bun0.pcd (PCL test data, BSD-3; see data/README.md): 397 points of the Stanford bunny with
// (PCL-estimated, not consistently oriented) normals, open at the bottom. Per-point radii from
// k = 16 neighbours at the lower end of the spec's range, h_i = d_16 (math.md section 1: support
// s * d_16 / 2 with filter scale s in [2, 4]): this scan is so sparse (spacing 0.006 on a 0.15
// model) that larger supports exceed the local feature size at the ears, which the spec excludes
// (section 1 upper bound). "Interior" = points whose off-center value ||c'|| (eq. 8.9) at the
// sample itself is below tau_0 = 0.235 (poly4), the value on the last row of an open boundary
// (math.md section 6). All of those must project, without NaN, for the default normals
// (eq. 8.8 from the input normals) and for the covariance normals.
TEST(PSSProjection, RealScanInteriorHasNoNaN) {
  CloudN::Ptr bunny(new CloudN);
  ASSERT_EQ(pcl::io::loadPCDFile(std::string(PSS_DATA_DIR) + "/bun0.pcd", *bunny), 0);
  ASSERT_EQ(bunny->size(), 397u);
  for (pss::NormalMethod method : {pss::NormalMethod::Auto, pss::NormalMethod::Covariance}) {
    for (double scale : {1.0, PSSProjectionOptions().support.radius_scale}) {
      PSSProjection<pcl::PointNormal> proj;
      proj.setInputCloud(bunny);
      proj.setKSearch(16);
      PSSProjectionOptions o;
      o.support.radius_scale = scale;
      o.surface.normal_method = method;
      proj.setOptions(o);
      CloudN out;
      proj.process(out);
      ASSERT_EQ(out.size(), bunny->size());
      auto surface = proj.getSurface();
      const double tau0 = pss::WeightKernel(surface->options().kernel).boundaryOffCenter();
      std::size_t interior = 0, failed = 0;
      std::string failures;
      double max_move = 0;
      for (std::size_t i = 0; i < bunny->size(); ++i) {
        const auto& p = (*bunny)[i];
        const Eigen::Vector3d x(p.x, p.y, p.z);
        const pss::SurfaceEvaluation e = surface->evaluate(x);
        const bool ok = finitePoint(out[i]) && std::isfinite(out[i].curvature);
        if (!(e.defined() && e.off_center < tau0)) continue;
        ++interior;
        if (!ok) {
          ++failed;
          failures += " " + std::to_string(i) + " (" + pss::toString(proj.getStatus()[i]) + ")";
          continue;
        }
        max_move = std::max(max_move, (Eigen::Vector3d(out[i].x, out[i].y, out[i].z) - x).norm() / e.scale);
      }
      std::printf("[ measured ] bun0, normal method %s, h_i = %.1f d_16: %zu of %zu points interior, %zu of them failed%s; "
                  "largest move %.3f h\n",
                  pss::toString(surface->normalMethod()), scale, interior, bunny->size(), failed, failures.c_str(),
                  max_move);
      if (scale != 1.0) continue;  // the adapter's default scale is measured, not required (see above)
      EXPECT_EQ(failed, 0u) << "interior points that failed:" << failures;
      EXPECT_GT(interior, bunny->size() / 2);  // most of the scan is interior
      // A sample of a smooth scan is close to its surface: it moves by a fraction of its support.
      EXPECT_LT(max_move, 0.5);
    }
  }
}

// ---------------------------------------------------------------------------------------------
// Bad input

void expectInvalid(const std::function<void()>& f, const std::string& needle) {
  try {
    f();
    FAIL() << "expected pss::InvalidInputError mentioning '" << needle << "'";
  } catch (const pss::InvalidInputError& e) {
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << "message: " << e.what();
  }
}

void runWith(const CloudXYZ& cloud, const std::function<void(PSSProjection<pcl::PointXYZ>&)>& configure) {
  PSSProjection<pcl::PointXYZ> proj;
  proj.setInputCloud(xyzPtr(cloud));
  configure(proj);
  CloudN out;
  proj.process(out);
}

TEST(PSSProjection, BadInputThrowsNamingTheProblem) {
  const CloudXYZ grid = pss::test::positionsOnly(pss::test::planeGrid(0, 1, 0, 1, 0.05));
  auto radius = [](double r) { return [r](PSSProjection<pcl::PointXYZ>& p) { p.setSearchRadius(r); }; };
  auto knn = [](int k) { return [k](PSSProjection<pcl::PointXYZ>& p) { p.setKSearch(k); }; };

  expectInvalid([&] { runWith(CloudXYZ(), radius(0.1)); }, "no finite point");
  {
    CloudXYZ nan(grid);
    for (auto& p : nan) p.x = std::numeric_limits<float>::quiet_NaN();
    expectInvalid([&] { runWith(nan, radius(0.1)); }, "no finite point");
  }
  {
    CloudXYZ same(grid);
    for (auto& p : same) p = pcl::PointXYZ(1, 2, 3);
    expectInvalid([&] { runWith(same, radius(0.1)); }, "identical");
    expectInvalid([&] { runWith(same, knn(8)); }, "coincide");
  }
  {
    CloudXYZ line;
    for (int i = 0; i < 100; ++i) line.push_back(pcl::PointXYZ(0.01f * i, 0.02f * i, 0.0f));
    expectInvalid([&] { runWith(line, radius(0.1)); }, "collinear");
  }
  expectInvalid([&] { runWith(grid, radius(0.0)); }, "search radius = 0");
  expectInvalid([&] { runWith(grid, radius(-0.5)); }, "search radius = -0.5");
  expectInvalid([&] { runWith(grid, radius(std::nan(""))); }, "search radius");
  {
    PSSProjectionOptions o;
    o.support.select_scale = false;  // else no radius and no k choose the radii from the data
    expectInvalid([&] { runWith(grid, [&](PSSProjection<pcl::PointXYZ>& p) { p.setOptions(o); }); },
                  "set a positive radius or k >= 3");
  }
  expectInvalid([&] { runWith(grid, knn(2)); }, "k = 2 must be at least 3");
  expectInvalid([&] { runWith(grid, knn(-1)); }, "k = -1");
  {
    CloudXYZ few;
    for (int i = 0; i < 5; ++i) few.push_back(pcl::PointXYZ(float(i % 3), float(i / 3), 0));
    expectInvalid([&] { runWith(few, knn(8)); }, "k = 8 needs more than k finite points");
  }
  {
    PSSProjectionOptions o;
    o.support.radius_scale = 0.0;
    expectInvalid([&] { runWith(grid, [&](PSSProjection<pcl::PointXYZ>& p) {
                     p.setKSearch(8);
                     p.setOptions(o);
                   }); },
                  "radius_scale");
  }
  {
    PSSProjectionOptions o;
    o.projection.tolerance = -1.0;
    expectInvalid([&] { runWith(grid, [&](PSSProjection<pcl::PointXYZ>& p) {
                     p.setSearchRadius(0.15);
                     p.setOptions(o);
                   }); },
                  "tolerance");
  }
}

// NaN / Inf input points are skipped as samples and counted; their outputs are NaN, the rest
// projects normally.
TEST(PSSProjection, NonFiniteInputPointsSkippedAndCounted) {
  CloudXYZ cloud = pss::test::positionsOnly(pss::test::planeGrid(0, 1, 0, 1, 0.025));
  const float inf = std::numeric_limits<float>::infinity(), nan = std::numeric_limits<float>::quiet_NaN();
  const std::size_t bad[] = {3, 77, 400, 1000, 1500};
  cloud[bad[0]].x = nan;
  cloud[bad[1]].y = inf;
  cloud[bad[2]].z = -inf;
  cloud[bad[3]].x = nan, cloud[bad[3]].y = nan, cloud[bad[3]].z = nan;
  cloud[bad[4]].z = inf;
  PSSProjection<pcl::PointXYZ> proj;
  proj.setInputCloud(xyzPtr(cloud));
  proj.setSearchRadius(0.1);
  CloudN out;
  proj.process(out);
  EXPECT_EQ(proj.getSkippedInputCount(), 5u);
  EXPECT_EQ(proj.getSurface()->size(), cloud.size() - 5);
  for (std::size_t i : bad) {
    EXPECT_TRUE(allNaN(out[i])) << i;
    EXPECT_EQ(proj.getStatus()[i], PointStatus::InvalidInput) << i;
  }
  EXPECT_FALSE(out.is_dense);
  EXPECT_TRUE(finitePoint(out[820]));  // an interior point
  EXPECT_NEAR(out[820].z, 0.0f, 1e-6);
}

}  // namespace
