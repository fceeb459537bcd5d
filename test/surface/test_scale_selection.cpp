// Tests of pss/surface/scale_selection.h (math.md section 2b): the kernel moments, the noise
// and curvature estimates against the sampler's sigma and the analytic curvature, the optimum
// h* against its closed form, the clamps and the rate limit, thread-count independence, and
// the projection error of the chosen radii against the best global radius of a sweep on noisy
// spheres and tori (the claim the selection makes), and on the bundled real scan.
#include <pss/common/exceptions.h>
#include <pss/common/neighbor_graph.h>
#include <pss/surface/pss_projection.h>
#include <pss/surface/scale_selection.h>

#include "support/samplers.h"

#include <pcl/io/pcd_io.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <string>
#include <vector>

namespace {

constexpr double kPi = 3.14159265358979323846;
using Cloud = pcl::PointCloud<pcl::PointNormal>;

std::vector<Eigen::Vector3d> positionsOf(const Cloud& c) {
  std::vector<Eigen::Vector3d> p;
  for (const auto& q : c) p.emplace_back(q.x, q.y, q.z);
  return p;
}

double median(std::vector<double> v) {
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

/** Mean distance to the truth of the cloud's own points projected with \a configure. */
template <typename PointT>
double projectionError(const typename pcl::PointCloud<PointT>::Ptr& cloud,
                       const std::function<void(pss::PSSProjection<PointT>&)>& configure,
                       const std::function<double(const Eigen::Vector3d&)>& truth) {
  pss::PSSProjection<PointT> proj;
  proj.setInputCloud(cloud);
  pss::PSSProjectionOptions o;
  o.projection.compute_curvature = false;
  proj.setOptions(o);
  configure(proj);
  pcl::PointCloud<pcl::PointNormal> out;
  proj.process(out);
  double sum = 0.0;
  std::size_t ok = 0;
  for (const auto& q : out) {
    if (!std::isfinite(q.x)) continue;
    sum += truth(Eigen::Vector3d(q.x, q.y, q.z));
    ++ok;
  }
  EXPECT_GT(ok, out.size() * 99 / 100);
  return sum / double(ok);
}

TEST(ScaleSelection, KernelMomentsOfPoly4AreAnalytic) {
  // (1 - s)^4 with s uniform: E[w] = 1/5, E[w s] = 1/30, E[w^2] = 1/9.
  const pss::KernelMoments m = pss::kernelDiscMoments(pss::Kernel::Poly4);
  EXPECT_NEAR(m.second_moment_per_axis, 1.0 / 12.0, 1e-6);
  EXPECT_NEAR(m.variance_factor, 25.0 / 9.0, 1e-5);
  // Wider profiles have a larger second moment and a smaller variance factor.
  const pss::KernelMoments w = pss::kernelDiscMoments(pss::Kernel::Wendland);
  EXPECT_GT(w.variance_factor, 1.0);
  EXPECT_GT(w.second_moment_per_axis, 0.0);
}

/** The k-nearest-neighbour distances the clamps are defined by. */
std::vector<double> kthDistance(const std::vector<Eigen::Vector3d>& p, int k) {
  const pss::NeighborGraph g = pss::kNearestNeighborGraph(p, k);
  std::vector<double> d(p.size());
  for (std::size_t i = 0; i < p.size(); ++i) d[i] = (p[*(g.end(i) - 1)] - p[i]).norm();
  return d;
}

Cloud noisyPlane(double spacing, int side, double sigma, std::uint64_t seed) {
  Cloud c = pss::test::planeGrid(0, side * spacing, 0, side * spacing, spacing);
  pss::test::Rng rng(seed);
  for (auto& q : c) {
    q.x += float(0.3 * spacing * rng.uniform(-1, 1));
    q.y += float(0.3 * spacing * rng.uniform(-1, 1));
    q.z += float(sigma * rng.normal());
  }
  return c;
}

// sigma from the quadric residual and kappa from the quadric with its noise part removed:
// on a noisy sphere, a noisy plane (kappa 0) and a clean cylinder (kappa = 1 / (R sqrt 2)).
TEST(ScaleSelection, NoiseAndCurvatureEstimates) {
  const double R = 1.0, s = std::sqrt(4 * kPi / 12000), sigma = 0.2 * s;
  const Cloud sph = pss::test::sphere(12000, R, sigma, 7);
  const pss::ScaleSelection a = pss::selectScales(positionsOf(sph), pss::ScaleSelectionOptions());
  EXPECT_NEAR(median(a.noise) / sigma, 1.0, 0.1);
  EXPECT_NEAR(median(a.curvature) * R, 1.0, 0.1);

  const double sp = 0.01;
  const Cloud plane = noisyPlane(sp, 80, 0.2 * sp, 3);
  const pss::ScaleSelection b = pss::selectScales(positionsOf(plane), pss::ScaleSelectionOptions());
  EXPECT_NEAR(median(b.noise) / (0.2 * sp), 1.0, 0.1);
  // A noisy plane is flat: what is left of kappa is a fraction of what the noise alone would fake.
  EXPECT_LT(median(b.curvature), 0.25 / (80 * sp));

  const double Rc = 0.5;
  const Cloud cyl = pss::test::cylinder(15000, Rc, -1.0, 1.0, 0.0, 5);
  const pss::ScaleSelection c = pss::selectScales(positionsOf(cyl), pss::ScaleSelectionOptions());
  EXPECT_LT(median(c.noise), 1e-3 * Rc);
  EXPECT_NEAR(median(c.curvature) * Rc * std::sqrt(2.0), 1.0, 0.05);
}

// The optimum before smoothing against its closed form with the sphere's own sigma, rho and
// kappa; the radii are the optimum within the clamps.
TEST(ScaleSelection, OptimumMatchesClosedForm) {
  const double R = 1.0, n = 12000, s = std::sqrt(4 * kPi / n), sigma = 0.3 * s;
  const Cloud sph = pss::test::sphere(std::size_t(n), R, sigma, 11);
  pss::ScaleSelectionOptions o;
  o.residual_bias = 0.5;
  o.max_scale = 4.0;
  const pss::ScaleSelection sel = pss::selectScales(positionsOf(sph), o);
  const double a = 1.0 / 12.0, c = 25.0 / 9.0, g = 0.5, rho = n / (4 * kPi * R * R), kappa = 1.0 / R;
  const double h = std::pow(c * sigma * sigma / (2 * kPi * rho * g * g * a * a * kappa * kappa), 1.0 / 6.0);
  EXPECT_NEAR(median(sel.optimal) / h, 1.0, 0.1);
  EXPECT_NEAR(sel.median / h, 1.0, 0.1);
}

// Clean data gets the smallest support, a noisy plane the largest; neighbours differ by at
// most L times their distance (or the lower clamp).
TEST(ScaleSelection, ClampsAndRateLimit) {
  const pss::ScaleSelectionOptions o;
  const Cloud clean = pss::test::sphere(8000, 1.0, 0.0, 2);
  const auto pc = positionsOf(clean);
  const pss::ScaleSelection a = pss::selectScales(pc, o);
  const std::vector<double> d10 = kthDistance(pc, o.min_neighbors), d64 = kthDistance(pc, o.neighbors);
  std::size_t at_min = 0;
  for (std::size_t i = 0; i < pc.size(); ++i) {
    EXPECT_GE(a.radii[i], o.min_scale * d10[i] * (1 - 1e-12));
    EXPECT_LE(a.radii[i], o.max_scale * d64[i] * (1 + 1e-12));
    at_min += a.radii[i] <= o.min_scale * d10[i] * (1 + 1e-12);
  }
  EXPECT_GT(at_min, pc.size() * 9 / 10);

  const Cloud plane = noisyPlane(0.01, 60, 0.002, 4);
  const auto pp = positionsOf(plane);
  const pss::ScaleSelection b = pss::selectScales(pp, o);
  const std::vector<double> p64 = kthDistance(pp, o.neighbors), p10 = kthDistance(pp, o.min_neighbors);
  // h* grows as kappa^(-1/3): the little curvature left in the estimate keeps it finite, but
  // the interior is near the largest support.
  std::vector<double> rel;
  for (std::size_t i = 0; i < pp.size(); ++i) rel.push_back(b.radii[i] / (o.max_scale * p64[i]));
  std::vector<double> opt;
  for (std::size_t i = 0; i < pp.size(); ++i) opt.push_back(std::min(10.0, b.optimal[i] / (o.max_scale * p64[i])));
  std::printf("[ measured ] noisy plane: radius / largest support: median %.3f (before the rate limit %.3f), kappa median %.3f\n", median(rel), median(opt), median(b.curvature));
  EXPECT_GT(median(rel), 0.8);

  // A torus with noise: radii vary, and the rate limit holds over each K neighbourhood.
  const Cloud tor = pss::test::torus(20000, 1.0, 0.25, 0.004, 6);
  const auto pt = positionsOf(tor);
  const pss::ScaleSelection t = pss::selectScales(pt, o);
  EXPECT_GT(t.max, 1.3 * t.min);
  const pss::NeighborGraph g = pss::kNearestNeighborGraph(pt, o.neighbors);
  const std::vector<double> t10 = kthDistance(pt, o.min_neighbors);
  std::size_t violations = 0;
  for (std::size_t i = 0; i < pt.size(); ++i)
    for (const int* j = g.begin(i); j != g.end(i); ++j)
      violations += t.radii[i] > std::max(o.min_scale * t10[i], t.radii[*j] + o.lipschitz * (pt[*j] - pt[i]).norm()) * (1 + 1e-12);
  EXPECT_EQ(violations, 0u);
}

TEST(ScaleSelection, IdenticalForOneAndTwoThreads) {
  const Cloud tor = pss::test::torus(10000, 1.0, 0.3, 0.004, 8);
  const auto p = positionsOf(tor);
  const pss::ScaleSelection a = pss::selectScales(p, pss::ScaleSelectionOptions(), 1);
  const pss::ScaleSelection b = pss::selectScales(p, pss::ScaleSelectionOptions(), 2);
  ASSERT_EQ(a.radii.size(), b.radii.size());
  for (std::size_t i = 0; i < a.radii.size(); ++i) ASSERT_EQ(a.radii[i], b.radii[i]) << i;
}

// The claim of the selection: without bias correction its projection error is near that of
// the best global radius of a sweep (which a user would have to find by hand against a truth
// they do not have); with it, below k = 16's, and near the best radius with the residual bias
// of an exact correction (0.12).
// One test per shape, so that ctest runs them side by side.
struct RadiusShape {
  const char* name;
  Cloud::Ptr cloud;
  double spacing;
  std::function<double(const Eigen::Vector3d&)> truth;
};

void expectNearBestGlobalRadius(const RadiusShape& sh) {
  for (bool corrected : {false, true}) {
    auto withCorrection = [&](pss::PSSProjection<pcl::PointNormal>& p) {
      auto o = p.getOptions();
      o.bias_correction = corrected;
      p.setOptions(o);
    };
    const double selected = projectionError<pcl::PointNormal>(sh.cloud, withCorrection, sh.truth);
    double best = 1e300, best_h = 0;
    for (double hs : corrected ? std::vector<double>{4, 6, 8, 10, 12} : std::vector<double>{3, 4, 5, 6}) {
      const double e = projectionError<pcl::PointNormal>(sh.cloud, [&](pss::PSSProjection<pcl::PointNormal>& p) {
        p.setSearchRadius(hs * sh.spacing);
        withCorrection(p);
      }, sh.truth);
      if (e < best) best = e, best_h = hs;
    }
    const double k16 = projectionError<pcl::PointNormal>(sh.cloud, [&](pss::PSSProjection<pcl::PointNormal>& p) {
      p.setKSearch(16);
      withCorrection(p);
    }, sh.truth);
    std::printf("[ measured ] %s, bias correction %s: selected radii %.3e, best global radius (%.0f spacings) %.3e, "
                "k = 16 %.3e\n",
                sh.name, corrected ? "on" : "off", selected, best_h, best, k16);
    if (!corrected) {
      EXPECT_LT(selected, 1.12 * best) << sh.name;
    } else {
      // The defaults of corrected projections (kCorrectedResidualBias, max_scale_curvature)
      // are set for real models (pss_bench fidelity), where thin parts and close sheets limit
      // the support. On these analytic shapes the correction is exact to higher order and the
      // best global radius is 12 spacings, beyond the selection's largest support (2 x d64,
      // ~9 spacings): the selection beats k = 16, and without the h kappa limit and with a
      // small residual bias it comes within 2 x of that radius (measured 1.6 x sphere, 1.9 x torus).
      EXPECT_LT(selected, 0.8 * k16) << sh.name;
      pss::PSSProjectionOptions o;
      o.support.scale.residual_bias = 0.12;
      o.support.scale.max_scale_curvature = 0.0;
      const double small_gamma = projectionError<pcl::PointNormal>(sh.cloud, [&](pss::PSSProjection<pcl::PointNormal>& p) {
        p.setOptions(o);
      }, sh.truth);
      std::printf("[ measured ] %s, bias correction on, residual_bias 0.12, no h kappa limit: %.3e\n", sh.name, small_gamma);
      EXPECT_LT(small_gamma, 2.0 * best) << sh.name;
      EXPECT_LT(small_gamma, selected) << sh.name;
    }
  }
}

TEST(ScaleSelection, ProjectionErrorNearBestGlobalRadiusSphere) {
  const double ss = std::sqrt(4 * kPi / 12000);
  expectNearBestGlobalRadius({"sphere", Cloud::Ptr(new Cloud(pss::test::sphere(12000, 1.0, 0.2 * ss, 7))), ss,
                              [](const Eigen::Vector3d& x) { return pss::test::sphereDistance(x, 1.0); }});
}

TEST(ScaleSelection, ProjectionErrorNearBestGlobalRadiusTorus) {
  const double st = std::sqrt(4 * kPi * kPi * 0.3 / 24000);
  expectNearBestGlobalRadius({"torus", Cloud::Ptr(new Cloud(pss::test::torus(24000, 1.0, 0.3, 0.2 * st, 9))), st,
                              [](const Eigen::Vector3d& x) { return pss::test::torusDistance(x, 1.0, 0.3); }});
}

// The adapter's default (no radius, no k) is the selection, with the kernel of its surface.
TEST(ScaleSelection, AdapterDefaultIsTheSelection) {
  const Cloud tor = pss::test::torus(6000, 1.0, 0.3, 0.013, 12);  // noise 0.3 spacings
  pcl::PointCloud<pcl::PointXYZ>::Ptr xyz(new pcl::PointCloud<pcl::PointXYZ>(pss::test::positionsOnly(tor)));
  pss::PSSProjection<pcl::PointXYZ> proj;
  proj.setInputCloud(xyz);
  pss::PSSProjectionOptions o;
  o.surface.kernel = pss::Kernel::Wendland;
  o.bias_correction = false;
  proj.setOptions(o);
  pcl::PointCloud<pcl::PointNormal> out;
  proj.process(out);
  // The h kappa limit puts the tube (r = 0.3, 0.3 spacings of noise) at the smallest
  // supports, where a point of the 6000 may fail (measured: 1).
  EXPECT_LE(proj.getFailedCount(), 3u);
  const auto arrays = proj.getSurface()->samples();
  ASSERT_EQ(arrays.mode, pss::SupportMode::PerPoint);
  std::vector<Eigen::Vector3d> p = positionsOf(tor);
  const Eigen::Vector3d origin = p.front();
  for (auto& q : p) q -= origin;
  pss::ScaleSelectionOptions so;
  so.kernel = pss::Kernel::Wendland;
  const pss::ScaleSelection sel = pss::selectScales(p, so);
  // The surface keeps its samples in its own (spatial) order: compare the sorted radii.
  ASSERT_EQ(arrays.size, sel.radii.size());
  std::vector<double> got(arrays.radius, arrays.radius + arrays.size), want = sel.radii;
  std::sort(got.begin(), got.end());
  std::sort(want.begin(), want.end());
  for (std::size_t i = 0; i < want.size(); ++i) ASSERT_NEAR(got[i], want[i], 1e-12 * want[i]) << i;
  so.kernel = pss::Kernel::Poly4;
  EXPECT_NE(pss::selectScales(p, so).median, sel.median);
}

// The bundled Kinect scan: the noise estimate is a fraction of the spacing, the radii are
// within their clamps, and the default projection leaves no interior point behind.
TEST(ScaleSelection, RealScan) {
  pcl::PointCloud<pcl::PointXYZ>::Ptr milk(new pcl::PointCloud<pcl::PointXYZ>);
  ASSERT_EQ(pcl::io::loadPCDFile(std::string(PSS_DATA_DIR) + "/milk.pcd", *milk), 0);
  std::vector<Eigen::Vector3d> p;
  for (const auto& q : *milk)
    if (std::isfinite(q.x)) p.emplace_back(q.x - (*milk)[0].x, q.y - (*milk)[0].y, q.z - (*milk)[0].z);
  const pss::ScaleSelection sel = pss::selectScales(p, pss::ScaleSelectionOptions());
  const std::vector<double> d1 = kthDistance(p, 1);
  const double spacing = median(d1), noise = median(sel.noise);
  std::printf("[ measured ] milk: spacing %.2e m, noise %.2e m (%.2f spacings), radii %.2e .. %.2e (median %.2e = %.1f spacings)\n",
              spacing, noise, noise / spacing, sel.min, sel.max, sel.median, sel.median / spacing);
  EXPECT_GT(noise, 0.02 * spacing);
  EXPECT_LT(noise, spacing);
  pss::PSSProjection<pcl::PointXYZ> proj;
  proj.setInputCloud(milk);
  pcl::PointCloud<pcl::PointNormal> out;
  proj.process(out);
  EXPECT_LT(proj.getFailedCount(), milk->size() / 100);
}

TEST(ScaleSelection, BadOptionsThrowNamingTheOption) {
  const auto p = positionsOf(pss::test::sphere(500, 1.0, 0.0, 1));
  auto expectThrow = [&](const std::function<void(pss::ScaleSelectionOptions&)>& f, const std::string& part) {
    pss::ScaleSelectionOptions o;
    f(o);
    try {
      pss::selectScales(p, o);
      ADD_FAILURE() << "no exception, expected one with '" << part << "'";
    } catch (const pss::InvalidInputError& e) {
      EXPECT_NE(std::string(e.what()).find(part), std::string::npos) << e.what();
    }
  };
  expectThrow([](auto& o) { o.neighbors = 5; }, "neighbors = 5");
  expectThrow([](auto& o) { o.noise_neighbors = 100; }, "noise_neighbors = 100");
  expectThrow([](auto& o) { o.min_neighbors = 2; }, "min_neighbors = 2");
  expectThrow([](auto& o) { o.max_scale = 1.0; }, "min_scale <= max_scale");
  expectThrow([](auto& o) { o.residual_bias = 1.5; }, "residual_bias");
  expectThrow([](auto& o) { o.lipschitz = 0.0; }, "lipschitz");
  try {
    pss::selectScales(std::vector<Eigen::Vector3d>(5, Eigen::Vector3d::Zero()), pss::ScaleSelectionOptions());
    ADD_FAILURE() << "no exception for 5 points";
  } catch (const pss::InvalidInputError& e) {
    EXPECT_NE(std::string(e.what()).find("at least 13 points"), std::string::npos) << e.what();
  }
  try {
    pss::selectScales(std::vector<Eigen::Vector3d>(50, Eigen::Vector3d::Ones()), pss::ScaleSelectionOptions());
    ADD_FAILURE() << "no exception for coincident points";
  } catch (const pss::InvalidInputError& e) {
    EXPECT_NE(std::string(e.what()).find("coincide"), std::string::npos) << e.what();
  }
}

}  // namespace
