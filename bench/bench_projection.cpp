// Suite "projection": pss::PSSProjection against pcl::MovingLeastSquares (order 2, SIMPLE
// projection, the same radius), single threaded and with all cores, on the same clouds.
#include "bench_common.h"

#include <pss/surface/pss_projection.h>
#include "support/samplers.h"

#include <pcl/io/pcd_io.h>
#include <pcl/search/kdtree.h>
#include <pcl/surface/mls.h>

#include <omp.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstdio>
#include <cstring>
#include <functional>
#include <string>
#include <vector>

namespace pss {
namespace bench {
namespace {

using Cloud = pcl::PointCloud<pcl::PointXYZ>;
using Distance = std::function<double(const Eigen::Vector3d&)>;

struct Case {
  std::string name;
  Cloud::Ptr cloud;
  Distance distance;  // null: no ground truth
};

struct Run {
  double seconds = 0;
  double cpu = 0;
  double mean_err = std::nan("");
  double peak_mib = std::nan("");
  std::size_t failed = 0;
};

double meanError(const pcl::PointCloud<pcl::PointNormal>& out, const Distance& dist, std::size_t& failed) {
  failed = 0;
  double sum = 0;
  std::size_t n = 0;
  for (const auto& p : out) {
    if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z)) {
      ++failed;
      continue;
    }
    if (dist) {
      sum += dist(Eigen::Vector3d(p.x, p.y, p.z));
      ++n;
    }
  }
  return (dist && n > 0) ? sum / double(n) : std::nan("");
}

Run runPss(const Case& c, double radius, int threads, bool curvature) {
  resetPeakMemory();
  const double t0 = now(), c0 = cpuSeconds();
  pss::PSSProjection<pcl::PointXYZ> proj;
  proj.setInputCloud(c.cloud);
  proj.setSearchRadius(radius);
  pss::PSSProjectionOptions opt;
  opt.threads = threads;
  opt.projection.compute_curvature = curvature;
  proj.setOptions(opt);
  pcl::PointCloud<pcl::PointNormal> out;
  proj.process(out);
  Run r;
  r.seconds = now() - t0;
  r.cpu = cpuSeconds() - c0;
  r.peak_mib = peakMemoryMiB();
  r.mean_err = meanError(out, c.distance, r.failed);
  return r;
}

Run runMls(const Case& c, double radius, int threads) {
  resetPeakMemory();
  const double t0 = now(), c0 = cpuSeconds();
  pcl::MovingLeastSquares<pcl::PointXYZ, pcl::PointNormal> mls;
  mls.setInputCloud(c.cloud);
  mls.setSearchMethod(pcl::search::KdTree<pcl::PointXYZ>::Ptr(new pcl::search::KdTree<pcl::PointXYZ>));
  mls.setSearchRadius(radius);
  mls.setPolynomialOrder(2);
  mls.setProjectionMethod(pcl::MLSResult::SIMPLE);
  mls.setComputeNormals(true);
  mls.setNumberOfThreads(threads);
  pcl::PointCloud<pcl::PointNormal> out;
  mls.process(out);
  Run r;
  r.seconds = now() - t0;
  r.cpu = cpuSeconds() - c0;
  r.peak_mib = peakMemoryMiB();
  r.mean_err = meanError(out, c.distance, r.failed);
  return r;
}

Cloud::Ptr toXYZ(const pcl::PointCloud<pcl::PointNormal>& c) {
  Cloud::Ptr out(new Cloud(pss::test::positionsOnly(c)));
  return out;
}

}  // namespace

int runProjection(int argc, char** argv) {
  bool quick = false;
  bool curvature = true;
  std::string only;
  bool pss_only = false;  // profiling aid: skip the peer
  int repeats = 3;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "-case") && i + 1 < argc) only = argv[++i];
    if (!std::strcmp(argv[i], "-pss_only")) pss_only = true;
    if (!std::strcmp(argv[i], "-repeats") && i + 1 < argc) repeats = std::max(1, std::atoi(argv[++i]));
    if (!std::strcmp(argv[i], "-quick")) quick = true;
    if (!std::strcmp(argv[i], "-no_curvature")) curvature = false;
  }
  const double radius = 0.05;
  const double sigma = 0.003;
  const std::size_t scale = quick ? 10 : 1;
  std::vector<Case> cases;
  cases.push_back({"sphere", toXYZ(pss::test::sphere(100000 / scale, 1.0, sigma, 1)),
                   [](const Eigen::Vector3d& x) { return pss::test::sphereDistance(x, 1.0); }});
  cases.push_back({"torus", toXYZ(pss::test::torus(200000 / scale, 1.0, 0.3, sigma, 2)),
                   [](const Eigen::Vector3d& x) { return pss::test::torusDistance(x, 1.0, 0.3); }});
  const std::string shared = sharedDataDir();
  const std::string scan = "cturtle";
  if (shared.empty()) {
    std::printf("BENCH projection case=%s skipped (no ../shared/data)\n", scan.c_str());
  } else {
    Cloud::Ptr raw(new Cloud);
    if (pcl::io::loadPCDFile(shared + "/pcl/" + scan + ".pcd", *raw) != 0) {
      std::printf("BENCH projection case=%s skipped (cannot read %s/pcl/%s.pcd)\n", scan.c_str(), shared.c_str(),
                  scan.c_str());
    } else {
      Cloud::Ptr finite(new Cloud);
      for (const auto& p : *raw)
        if (std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z)) finite->push_back(p);
      if (quick) {
        Cloud::Ptr sub(new Cloud);
        for (std::size_t i = 0; i < finite->size(); i += scale) sub->push_back((*finite)[i]);
        finite = sub;
      }
      cases.push_back({scan, finite, nullptr});
    }
  }

  const int all = omp_get_num_procs();
  std::vector<int> thread_counts = {1};
  if (all > 1) thread_counts.push_back(all);
  for (const Case& c : cases) {
    if (!only.empty() && c.name != only) continue;
    double pss_single = 0;
    for (int t : thread_counts) {
      // Best of `repeats` runs of each (machines are noisy; the first run also pays for
      // first-touch page faults). Errors and memory come from the last run. The main line
      // compares like with like: both compute points and normals (MLS's curvature field is
      // its plane's surface variation, a by-product). The _curvature line adds PSS's
      // principal curvatures and directions (two more exact gradients per point).
      auto best = [&](auto run) {
        Run r = run();
        for (int k = 1; k < repeats; ++k) r.seconds = std::min(r.seconds, run().seconds);
        return r;
      };
      const Run p = best([&] { return runPss(c, radius, t, false); });
      const Run m = pss_only ? Run() : best([&] { return runMls(c, radius, t); });
      const Run pc = curvature ? best([&] { return runPss(c, radius, t, true); }) : Run();
      const double n = double(c.cloud->size());
      const double pps = n / p.seconds, mps = n / m.seconds;
      if (t == 1) pss_single = p.seconds;
      std::printf("BENCH projection case=%s threads=%d pss_pts_per_s=%s mls_pts_per_s=%s speedup=%s pss_mean_err=%s "
                  "mls_mean_err=%s\n",
                  c.name.c_str(), t, fmt(pps, 6).c_str(), fmt(mps, 6).c_str(), fmt(pps / mps, 3).c_str(),
                  fmt(p.mean_err, 4).c_str(), fmt(m.mean_err, 4).c_str());
      if (curvature)
        std::printf("BENCH projection_curvature case=%s threads=%d pss_pts_per_s=%s mls_pts_per_s=%s speedup=%s\n",
                    c.name.c_str(), t, fmt(n / pc.seconds, 6).c_str(), fmt(mps, 6).c_str(),
                    fmt((n / pc.seconds) / mps, 3).c_str());
      std::printf("BENCH projection_detail case=%s threads=%d points=%zu pss_s=%s mls_s=%s pss_failed=%zu "
                  "mls_failed=%zu pss_cpu_s=%s mls_cpu_s=%s pss_peak_mib=%s mls_peak_mib=%s\n",
                  c.name.c_str(), t, c.cloud->size(), fmt(p.seconds).c_str(), fmt(m.seconds).c_str(), p.failed,
                  m.failed, fmt(p.cpu).c_str(), fmt(m.cpu).c_str(), fmt(p.peak_mib).c_str(), fmt(m.peak_mib).c_str());
      if (t > 1)
        std::printf("BENCH projection_scaling case=%s threads=1_to_%d pss_scaling=%s\n", c.name.c_str(), t,
                    fmt(pss_single / p.seconds, 3).c_str());
      std::fflush(stdout);
    }
  }
  return 0;
}

}  // namespace bench
}  // namespace pss
