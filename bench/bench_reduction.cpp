// Suite "reduction": pss::ProxyReduction (seed 8.3.2) against decimation by pcl::VoxelGrid and
// pcl::UniformSampling tuned to the same count. Every method's points define a point set
// surface (the proxies their ellipsoids, the decimated points per-point radii from their 16th
// neighbour, as pss_project -k 16); every dense input point is projected onto it:
// delta_avg / delta_max are the distances moved. Analytic cases also give the mean distance of
// the projected points to the exact surface (INFO lines, with failures, counts and memory).
#include "bench_common.h"
#include "bench_decimation.h"

#include <pss/ellipsoids/covariance_ellipsoid_estimation.h>
#include <pss/io/cloud_io.h>
#include <pss/reduction/proxy_reduction.h>
#include <pss/surface/pss_projection.h>
#include "support/samplers.h"

#include <pcl/common/common.h>
#include <pcl/filters/filter.h>
#include <pcl/filters/uniform_sampling.h>
#include <pcl/filters/voxel_grid.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <limits>
#include <string>
#include <vector>

namespace pss {
namespace bench {
namespace {

using Cloud = pcl::PointCloud<pcl::PointXYZ>;

struct Case {
  std::string name;
  Cloud::Ptr cloud;
  std::function<double(const Eigen::Vector3d&)> truth;  // exact distance, or null
  std::vector<double> ratios;
};

Cloud::Ptr toCloud(const pcl::PointCloud<pcl::PointNormal>& c) { return pss::test::positionsOnly(c).makeShared(); }

// The height field of terrain() and its gradient.
double terrainHeight(double x, double y, Eigen::Vector2d* gradient = nullptr) {
  if (gradient)
    *gradient = Eigen::Vector2d(0.3 * std::cos(2.0 * x) * std::cos(1.5 * y) + 0.36 * std::cos(9.0 * x + 1.0) * std::sin(7.0 * y) -
                                    0.31 * std::sin(31.0 * x) * std::cos(27.0 * y),
                                -0.225 * std::sin(2.0 * x) * std::sin(1.5 * y) + 0.28 * std::sin(9.0 * x + 1.0) * std::cos(7.0 * y) -
                                    0.27 * std::cos(31.0 * x) * std::sin(27.0 * y));
  return 0.15 * std::sin(2.0 * x) * std::cos(1.5 * y) + 0.04 * std::sin(9.0 * x + 1.0) * std::sin(7.0 * y) +
         0.01 * std::cos(31.0 * x) * std::cos(27.0 * y);
}

// Distance to the terrain, to first order in the height offset: |z - h| / sqrt(1 + |grad h|^2).
double terrainDistance(const Eigen::Vector3d& p) {
  Eigen::Vector2d g;
  const double h = terrainHeight(p.x(), p.y(), &g);
  return std::abs(p.z() - h) / std::sqrt(1.0 + g.squaredNorm());
}

// A terrain-like height field with detail at three scales, 2 x 2, noise sigma.
Cloud::Ptr terrain(std::size_t n, double sigma, std::uint64_t seed) {
  pss::test::Rng rng(seed);
  Cloud::Ptr c(new Cloud);
  c->reserve(n);
  for (std::size_t i = 0; i < n; ++i) {
    const double x = rng.uniform(0, 2), y = rng.uniform(0, 2);
    const double h = terrainHeight(x, y);
    c->push_back(pcl::PointXYZ(float(x), float(y), float(h + sigma * rng.normal())));
  }
  return c;
}

}  // namespace

int runReduction(int argc, char** argv) {
  const SuiteOptions so = parseSuiteOptions(argc, argv);
  const bool quick = so.quick;
  std::vector<Case> cases;
  const std::size_t n = quick ? 20000 : 200000;
  const double sigma = 0.001;
  cases.push_back({"cylinder", toCloud(pss::test::cylinder(n, 1.0, -2.0, 2.0, sigma, 1)),
                   [](const Eigen::Vector3d& x) { return pss::test::cylinderDistance(x, 1.0); }, {0.01, 0.03}});
  cases.push_back({"torus", toCloud(pss::test::torus(n, 1.0, 0.35, sigma, 2)),
                   [](const Eigen::Vector3d& x) { return pss::test::torusDistance(x, 1.0, 0.35); }, {0.01, 0.03}});
  const std::string shared = sharedDataDir();
  for (const std::string scan : {"cturtle", "room_scan1"}) {
    if (shared.empty()) {
      std::printf("BENCH reduction case=%s skipped (no ../shared/data)\n", scan.c_str());
      continue;
    }
    try {
      Cloud raw;
      pss::io::loadCloud(shared + "/pcl/" + scan + ".pcd", raw);
      Cloud::Ptr finite(new Cloud);
      pcl::Indices kept;
      pcl::removeNaNFromPointCloud(raw, *finite, kept);
      if (quick) {
        Cloud::Ptr sub(new Cloud);
        for (std::size_t i = 0; i < finite->size(); i += 8) sub->push_back((*finite)[i]);
        finite = sub;
      }
      cases.push_back({scan, finite, nullptr, {0.01, 0.03}});
    } catch (const std::exception& e) {
      std::printf("BENCH reduction case=%s skipped (%s)\n", scan.c_str(), e.what());
    }
  }
  {
    // Noise 0.2 x the mean spacing, the noisy-scan level of the fidelity suite (the other
    // cases have 0.1 to 0.2). At 0.5 spacings (sigma = 0.001) the noise alone, E|n| = 0.8
    // sigma, is 0.51 x VoxelGrid's delta: no surface that does not follow the noise gets the
    // ratio under 0.5 there.
    const std::size_t nm = quick ? 100000 : 1000000;
    cases.push_back({"million", terrain(nm, 0.2 * std::sqrt(4.0 / double(nm)), 3), terrainDistance, {0.01}});
  }

  for (const Case& c : cases) {
    if (!so.only.empty() && so.only != c.name) continue;
    const std::size_t np = c.cloud->size();
    // One ellipsoid pass over the same input, for time and memory.
    resetPeakMemory();
    const double base_mib = peakMemoryMiB();
    double t0 = now();
    {
      pss::CovarianceEllipsoidEstimation<pcl::PointXYZ> est;
      est.setInputCloud(c.cloud);
      est.setKSearch(16);
      pcl::PointCloud<pss::PointEllipsoid> out;
      est.compute(out);
    }
    const double ellipsoid_s = now() - t0;
    const double ellipsoid_mib = peakMemoryMiB();
    for (double ratio : c.ratios) {
      const std::size_t target = std::max<std::size_t>(1, std::size_t(std::lround(ratio * double(np))));
      pss::ProxyReduction<pcl::PointXYZ> red;
      red.setInputCloud(c.cloud);
      pss::ProxyReductionOptions o;
      o.target_count = int(target);
      red.setOptions(o);
      pcl::PointCloud<pss::PointEllipsoid>::Ptr proxies(new pcl::PointCloud<pss::PointEllipsoid>);
      resetPeakMemory();
      t0 = now();
      try {
        red.process(*proxies);
      } catch (const std::exception& e) {
        std::printf("BENCH reduction case=%s points=%zu failed (%s)\n", c.name.c_str(), np, e.what());
        continue;
      }
      const double pss_s = now() - t0;
      const double pss_mib = peakMemoryMiB();
      double voxel_leaf = 0, voxel_s = 0, uniform_leaf = 0, uniform_s = 0;
      const Cloud::Ptr voxel = decimateTo<pcl::VoxelGrid<pcl::PointXYZ>>(c.cloud, target, voxel_leaf, voxel_s);
      const Cloud::Ptr uniform = decimateTo<pcl::UniformSampling<pcl::PointXYZ>>(c.cloud, target, uniform_leaf, uniform_s);
      const Delta dp = projectDense<pss::PointEllipsoid>(proxies, c.cloud, true, c.truth);
      const Delta dv = projectDense<pcl::PointXYZ>(voxel, c.cloud, false, c.truth);
      const Delta du = projectDense<pcl::PointXYZ>(uniform, c.cloud, false, c.truth);
      std::printf("BENCH reduction case=%s points=%zu proxies=%zu pss_s=%s ellipsoid_pass_s=%s pss_delta_avg=%s "
                  "voxel_delta_avg=%s uniform_delta_avg=%s pss_delta_max=%s voxel_delta_max=%s ratio=%s\n",
                  c.name.c_str(), np, proxies->size(), fmt(pss_s).c_str(), fmt(ellipsoid_s).c_str(), fmt(dp.avg).c_str(),
                  fmt(dv.avg).c_str(), fmt(du.avg).c_str(), fmt(dp.max).c_str(), fmt(dv.max).c_str(),
                  fmt(dp.avg / dv.avg, 3).c_str());
      std::printf("INFO reduction case=%s ratio_target=%g voxel_points=%zu voxel_leaf=%s voxel_s=%s uniform_points=%zu "
                  "uniform_leaf=%s uniform_s=%s pss_truth=%s voxel_truth=%s uniform_truth=%s uniform_delta_max=%s "
                  "failed_pss=%s failed_voxel=%s failed_uniform=%s pss_iterations=%d pss_rounds=%d "
                  "time_vs_ellipsoid=%s prepare_s=%s flood_s=%s refit_s=%s peak_mib_pss=%s peak_mib_ellipsoid=%s peak_mib_before=%s\n",
                  c.name.c_str(), ratio, voxel->size(), fmt(voxel_leaf).c_str(), fmt(voxel_s).c_str(), uniform->size(),
                  fmt(uniform_leaf).c_str(), fmt(uniform_s).c_str(), fmt(dp.truth).c_str(), fmt(dv.truth).c_str(),
                  fmt(du.truth).c_str(), fmt(du.max).c_str(), fmt(dp.failed, 3).c_str(), fmt(dv.failed, 3).c_str(),
                  fmt(du.failed, 3).c_str(), red.getResult().iterations, red.getResult().rounds,
                  fmt(pss_s / ellipsoid_s, 3).c_str(), fmt(red.getResult().prepare_seconds).c_str(),
                  fmt(red.getResult().flood_seconds).c_str(), fmt(red.getResult().refit_seconds).c_str(), fmt(pss_mib).c_str(), fmt(ellipsoid_mib).c_str(),
                  fmt(base_mib).c_str());
      std::fflush(stdout);
    }
  }
  return 0;
}

}  // namespace bench
}  // namespace pss
