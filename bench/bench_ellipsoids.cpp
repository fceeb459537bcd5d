// Suites "ellipsoids" and "compact".
//  ellipsoids: pss::CovarianceEllipsoidEstimation (kNN graph, symmetrisation, eq. 8.11-8.14,
//    MST orientation) against pcl::NormalEstimation / NormalEstimationOMP with the same k, on
//    the same clouds; points per second, best of N runs.
//  compact: the fewest samples with which the ellipsoidal PSS and the spherical PSS reach the
//    same mean error to the analytic surface (cylinder, torus), each with the better of the
//    two neighbourhoods of the estimation (kNN covariance, sector neighbourhood); see runCompact.
#include "bench_common.h"

#include <pss/ellipsoids/covariance_ellipsoid_estimation.h>
#include <pss/io/cloud_io.h>
#include <pss/surface/cloud_samples.h>
#include <pss/surface/point_set_surface.h>
#include "support/samplers.h"

#include <pcl/features/normal_3d.h>
#include <pcl/features/normal_3d_omp.h>
#include <pcl/search/kdtree.h>

#include <omp.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <limits>
#include <string>
#include <vector>

namespace pss {
namespace bench {
namespace {

using Cloud = pcl::PointCloud<pcl::PointXYZ>;

double bestOf(int repeats, const std::function<void()>& f) {
  double best = std::numeric_limits<double>::infinity();
  for (int r = 0; r < repeats; ++r) {
    const double t0 = now();
    f();
    best = std::min(best, now() - t0);
  }
  return best;
}

double timePss(const Cloud::Ptr& cloud, int k, int threads, int repeats) {
  return bestOf(repeats, [&] {
    pss::CovarianceEllipsoidEstimation<pcl::PointXYZ> est;
    est.setInputCloud(cloud);
    est.setKSearch(k);
    pss::CovarianceEllipsoidOptions opt;
    opt.threads = threads;
    est.setOptions(opt);
    pcl::PointCloud<pss::PointEllipsoid> out;
    est.compute(out);
  });
}

double timePcl(const Cloud::Ptr& cloud, int k, int threads, int repeats) {
  return bestOf(repeats, [&] {
    pcl::PointCloud<pcl::Normal> out;
    if (threads == 1) {
      pcl::NormalEstimation<pcl::PointXYZ, pcl::Normal> ne;
      ne.setInputCloud(cloud);
      ne.setKSearch(k);
      ne.compute(out);
    } else {
      pcl::NormalEstimationOMP<pcl::PointXYZ, pcl::Normal> ne(threads);
      ne.setInputCloud(cloud);
      ne.setKSearch(k);
      ne.compute(out);
    }
  });
}

}  // namespace

int runEllipsoids(int argc, char** argv) {
  const SuiteOptions so = parseSuiteOptions(argc, argv);
  const bool quick = so.quick;
  const std::string only = so.only;
  const int repeats = so.repeats;
  const int k = 16;
  struct Case {
    std::string name;
    Cloud::Ptr cloud;
  };
  std::vector<Case> cases;
  cases.push_back({"sphere", Cloud::Ptr(new Cloud(pss::test::positionsOnly(
                                 pss::test::sphere(quick ? 10000 : 100000, 1.0, 0.003, 1))))});
  const std::string shared = sharedDataDir();
  // A real scan from PCL's data (the Stanford range scan bun000.ply does not load: pss::io
  // counts its range_grid element as vertices).
  const std::string scan = "cturtle";
  if (shared.empty()) {
    std::printf("BENCH ellipsoids case=%s skipped (no ../shared/data)\n", scan.c_str());
  } else {
    try {
      Cloud raw;
      pss::io::loadCloud(shared + "/pcl/" + scan + ".pcd", raw);
      Cloud::Ptr finite(new Cloud);
      for (const auto& p : raw)
        if (std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z)) finite->push_back(p);
      cases.push_back({scan, finite});
    } catch (const std::exception& e) {
      std::printf("BENCH ellipsoids case=%s skipped (%s)\n", scan.c_str(), e.what());
    }
  }
  const int all = omp_get_max_threads();
  std::vector<int> thread_counts{1};
  if (all > 1) thread_counts.push_back(all);
  for (const auto& c : cases) {
    if (!only.empty() && only != c.name) continue;
    for (int threads : thread_counts) {
      const double n = double(c.cloud->size());
      // Interleaved, best of each: both see the same machine state (load, heap, caches).
      double ours = std::numeric_limits<double>::infinity(), peer = ours;
      for (int r = 0; r < repeats; ++r) {
        ours = std::min(ours, timePss(c.cloud, k, threads, 1));
        peer = std::min(peer, timePcl(c.cloud, k, threads, 1));
      }
      std::printf("BENCH ellipsoids case=%s k=%d threads=%d pts_per_s=%s pcl_normals_pts_per_s=%s ratio=%s points=%zu\n",
                  c.name.c_str(), k, threads, fmt(n / ours).c_str(), fmt(n / peer).c_str(), fmt(peer / ours, 3).c_str(),
                  c.cloud->size());
      std::fflush(stdout);
    }
  }
  return 0;
}

// -------------------------------------------------------------------------------------------
// compact

namespace {

struct Shape {
  std::string name;
  // Point and outward normal at parameters (u, v) in [0, 1)^2; u is the curved direction.
  std::function<void(double, double, Eigen::Vector3d&, Eigen::Vector3d&)> at;
  std::function<double(const Eigen::Vector3d&)> distance;
  std::function<bool(const Eigen::Vector3d&)> evaluated;  // where the error is measured
  double target_err;
};

// Samples of the dense grid (every a-th of `dense` along u, every b-th along v).
pcl::PointCloud<pcl::PointNormal> gridSamples(const Shape& s, int dense, int nu, int nv) {
  pcl::PointCloud<pcl::PointNormal> c;
  for (int j = 0; j < nv; ++j)
    for (int i = 0; i < nu; ++i) {
      Eigen::Vector3d p, n;
      // Alternate rows shifted by half a column: the dense grid holds these when a is even.
      s.at((i + 0.5 * (j % 2)) / nu, (j + 0.5) / nv, p, n);
      pcl::PointNormal q;
      q.x = float(p.x()), q.y = float(p.y()), q.z = float(p.z());
      q.normal_x = float(n.x()), q.normal_y = float(n.y()), q.normal_z = float(n.z());
      c.push_back(q);
    }
  c.width = c.size();
  c.height = 1;
  return c;
}

// Mean distance to the analytic surface of projected query points (near the surface, seeded);
// NaN when more than 1 % fail.
double meanError(const Shape& s, const pcl::PointCloud<pss::PointEllipsoid>& ell) {
  pss::SampleExtraction ex;
  const pss::SurfaceSamples smp = pss::samplesFromCloud(ell, nullptr, ex, true);
  if (smp.size() < 10) return std::nan("");
  std::unique_ptr<pss::PointSetSurface> surf;
  try {
    surf.reset(new pss::PointSetSurface(smp));
  } catch (const std::exception&) {
    return std::nan("");
  }
  pss::test::Rng rng(7);
  double sum = 0;
  int n = 0, failed = 0;
  for (int q = 0; q < 4000 && n < 1500; ++q) {
    Eigen::Vector3d p, nr;
    s.at(rng.uniform(), rng.uniform(), p, nr);
    if (!s.evaluated(p)) continue;
    const auto r = surf->project(p + nr * rng.uniform(-0.02, 0.02));
    if (!r.ok()) {
      ++failed;
      continue;
    }
    sum += s.distance(r.point);
    ++n;
  }
  if (n == 0 || failed > 0.01 * (n + failed)) return std::nan("");
  return sum / n;
}

pcl::PointCloud<pss::PointEllipsoid> estimate(const pcl::PointCloud<pcl::PointNormal>& c, bool spheres, int k,
                                              int sectors) {
  pss::CovarianceEllipsoidEstimation<pcl::PointNormal> est;
  est.setInputCloud(c.makeShared());
  est.setKSearch(k);
  pss::CovarianceEllipsoidOptions opt;
  if (spheres) opt.sphere_ratio = 0.0;  // every support the sphere of radius a1 (conservative)
  opt.sectors = sectors;  // 0: the seed's kNN covariance; 8: the sector neighbourhood
  est.setOptions(opt);
  pcl::PointCloud<pss::PointEllipsoid> out;
  est.compute(out);
  return out;
}

}  // namespace

int runCompact(int argc, char** argv) {
  std::string only;
  bool verbose = false, all = false;
  int k = 16;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "-case") && i + 1 < argc) only = argv[++i];
    if (!std::strcmp(argv[i], "-k") && i + 1 < argc) k = std::max(3, std::atoi(argv[++i]));
    if (!std::strcmp(argv[i], "-v")) verbose = true;
    if (!std::strcmp(argv[i], "-all")) all = true;  // with -v: every configuration, none skipped
  }
  const double R = 1.0, L = 4.0, Rt = 1.0, rt = 0.35;
  std::vector<Shape> shapes;
  shapes.push_back({"cylinder",
                    [=](double u, double v, Eigen::Vector3d& p, Eigen::Vector3d& n) {
                      const double phi = 2 * M_PI * u;
                      n = Eigen::Vector3d(std::cos(phi), std::sin(phi), 0);
                      p = R * n + Eigen::Vector3d(0, 0, L * (v - 0.5));
                    },
                    [=](const Eigen::Vector3d& x) { return pss::test::cylinderDistance(x, R); },
                    [=](const Eigen::Vector3d& x) { return std::abs(x.z()) < 0.25 * L; }, 1e-3});
  shapes.push_back({"torus",
                    [=](double u, double v, Eigen::Vector3d& p, Eigen::Vector3d& n) {
                      const double a = 2 * M_PI * u, b = 2 * M_PI * v;  // a around the tube
                      const Eigen::Vector3d radial(std::cos(b), std::sin(b), 0);
                      n = std::cos(a) * radial + std::sin(a) * Eigen::Vector3d::UnitZ();
                      p = Rt * radial + rt * n;
                    },
                    [=](const Eigen::Vector3d& x) { return pss::test::torusDistance(x, Rt, rt); },
                    [](const Eigen::Vector3d&) { return true; }, 1e-3});
  // Subsamplings of a dense 384 x 384 parametric grid: 384 / a columns by 384 / b rows.
  const std::vector<int> counts{8, 12, 16, 24, 32, 48, 64, 96, 128, 192};
  for (const auto& s : shapes) {
    if (!only.empty() && only != s.name) continue;
    // Each representation with either neighbourhood of the estimation (the seed's kNN
    // covariance, or the sector neighbourhood of CovarianceEllipsoidOptions::sectors): the
    // fewest samples of the better one counts.
    std::size_t best[2] = {0, 0};
    const char* mode[2] = {"none", "none"};
    for (int rep = 0; rep < 2; ++rep) {  // 0 ellipsoids, 1 spheres
      for (int sectors : {0, 8})
        for (int nu : counts)
          for (int nv : counts) {
            const std::size_t n = std::size_t(nu) * nv;
            if (!all && best[rep] && n >= best[rep]) continue;
            const auto cloud = gridSamples(s, 384, nu, nv);
            const double err = meanError(s, estimate(cloud, rep == 1, k, sectors));
            if (verbose)
              std::printf("  %s %s %s %d x %d = %zu: mean err %s\n", s.name.c_str(), rep ? "spheres" : "ellipsoids",
                          sectors ? "sectors" : "knn", nu, nv, n, fmt(err).c_str());
            if (std::isfinite(err) && err <= s.target_err && (!best[rep] || n < best[rep])) {
              best[rep] = n;
              mode[rep] = sectors ? "sectors" : "knn";
            }
          }
    }
    const double ratio = best[0] && best[1] ? double(best[0]) / double(best[1]) : std::nan("");
    std::printf("BENCH compact case=%s target_err=%s ellipsoid_samples=%zu sphere_samples=%zu ratio=%s k=%d "
                "ellipsoid_neighbourhood=%s sphere_neighbourhood=%s\n",
                s.name.c_str(), fmt(s.target_err).c_str(), best[0], best[1], fmt(ratio, 3).c_str(), k, mode[0], mode[1]);
    std::fflush(stdout);
  }
  return 0;
}

}  // namespace bench
}  // namespace pss
