// Suite "floaters": pss::FloaterResampling (seed 8.3.3, Table 8.1) at rho = 0.3 and 0.5 from
// 10 000 floaters on 2 threads, against pcl::UniformSampling tuned to the same count. Delta is
// the seed's: every original sample projected onto the surface of the new samples (theirs the
// radii the resampling gives; UniformSampling's points per-point radii from their 16th
// neighbour, as pss_project -k 16). nn_cv: the coefficient of variation of each sample's
// nearest-neighbour distance divided by its target spacing. input_delta_avg: the input
// samples projected onto their own surface, the floor of Delta on that data.
#include "bench_common.h"
#include "bench_decimation.h"
#include "bench_meshdata.h"

#include <pss/floaters/floater_resampling.h>
#include <pss/io/cloud_io.h>
#include <pss/surface/pss_projection.h>
#include "support/samplers.h"

#include <pcl/common/common.h>
#include <pcl/common/point_tests.h>
#include <pcl/filters/filter.h>
#include <pcl/filters/uniform_sampling.h>
#include <pcl/kdtree/kdtree_flann.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>
#include <vector>

namespace pss {
namespace bench {
namespace {

using Cloud = pcl::PointCloud<pcl::PointNormal>;

struct Case {
  std::string name;
  Cloud::Ptr cloud;
};

/** CV of nearest-neighbour distance / target spacing. */
double nnCv(const pcl::PointCloud<pss::PointRadius>& s, const std::vector<double>& spacing) {
  pcl::PointCloud<pcl::PointXYZ>::Ptr c(new pcl::PointCloud<pcl::PointXYZ>);
  for (const auto& p : s) c->push_back(pcl::PointXYZ(p.x, p.y, p.z));
  pcl::KdTreeFLANN<pcl::PointXYZ> tree;
  tree.setInputCloud(c);
  pcl::Indices idx(2);
  std::vector<float> d2(2);
  double sum = 0.0, sum2 = 0.0;
  for (std::size_t i = 0; i < c->size(); ++i) {
    tree.nearestKSearch((*c)[i], 2, idx, d2);
    const double r = std::sqrt(double(d2[1])) / spacing[i];
    sum += r;
    sum2 += r * r;
  }
  const double n = double(c->size()), mean = sum / n;
  return std::sqrt(std::max(0.0, sum2 / n - mean * mean)) / mean;
}

}  // namespace

int runFloaters(int argc, char** argv) {
  const SuiteOptions so = parseSuiteOptions(argc, argv);
  std::vector<Case> cases;
  const std::string shared = sharedDataDir();
  const std::size_t n = so.quick ? 20000 : 100000;
  if (shared.empty()) {
    std::printf("BENCH floaters case=torso skipped (no ../shared/data)\n");
    std::printf("BENCH floaters case=cturtle skipped (no ../shared/data)\n");
  } else {
    std::vector<Eigen::Vector3d> v;
    std::vector<Eigen::Vector3i> f;
    if (loadOff(shared + "/cgal/man.off", v, f)) {
      cases.push_back({"torso", sampleMesh(v, f, so.quick ? 20000 : 142348, 8)});
      // On request only (not one of the cases): the same samples on the mesh's Phong
      // tessellation, a smooth surface through its vertices. Its Delta and input floor are
      // those of the flat facets (0.000254 and 0.000104 at rho = 0.3), so the facets are not
      // what keeps Delta above the seed's figure.
      if (so.only == "torso_phong") cases.push_back({"torso_phong", sampleMesh(v, f, 142348, 8, true)});
    } else
      std::printf("BENCH floaters case=torso skipped (cannot read cgal/man.off)\n");
    try {
      pcl::PointCloud<pcl::PointXYZ> raw;
      pss::io::loadCloud(shared + "/pcl/cturtle.pcd", raw);
      Cloud::Ptr c(new Cloud);
      for (std::size_t i = 0; i < raw.size(); i += so.quick ? 8 : 1)
        if (pcl::isFinite(raw[i])) {
          pcl::PointNormal p;
          p.getVector3fMap() = raw[i].getVector3fMap();
          p.normal_x = p.normal_y = p.normal_z = std::nanf("");
          c->push_back(p);
        }
      cases.push_back({"cturtle", c});
    } catch (const std::exception& e) {
      std::printf("BENCH floaters case=cturtle skipped (%s)\n", e.what());
    }
  }
  cases.push_back({"sphere", pss::test::sphere(n, 1.0, 0.0, 41).makeShared()});
  cases.push_back({"torus", pss::test::torus(n, 1.0, 0.35, 0.0, 42).makeShared()});

  for (const Case& c : cases) {
    if (!so.only.empty() && so.only != c.name) continue;
    Eigen::Vector4f mn, mx;
    pcl::getMinMax3D(*c.cloud, mn, mx);
    const double diagonal = (mx - mn).head<3>().norm();
    // The floor of Delta: the input samples projected onto the surface of all of them (per-point
    // radii from the 16th neighbour). On a mesh of flat facets the smooth surface of any
    // resampling stays this far from them.
    const DenseCloud::Ptr all = pss::test::positionsOnly(*c.cloud).makeShared();
    const Delta floor = projectDense<pcl::PointXYZ>(all, all, false, nullptr);
    const Delta floor_corrected = projectDense<pcl::PointXYZ>(all, all, false, nullptr, true);
    for (double rho : {0.3, 0.5}) {
      pss::FloaterResampling<pcl::PointNormal> fr;
      fr.setInputCloud(c.cloud);
      fr.setKSearch(16);
      pss::FloaterOptions o;
      o.rho = rho;
      o.initial_count = 10000;
      o.threads = 2;
      if (rho >= 0.5) o.dt = 0.1;  // the seed's setting at rho = 0.5
      fr.setOptions(o);
      pcl::PointCloud<pss::PointRadius>::Ptr out(new pcl::PointCloud<pss::PointRadius>);
      const double t0 = now();
      try {
        fr.process(*out);
      } catch (const std::exception& e) {
        std::printf("BENCH floaters case=%s failed (%s)\n", c.name.c_str(), e.what());
        continue;
      }
      const double seconds = now() - t0;
      const pss::FloaterResult& r = fr.getResult();
      const DenseCloud::Ptr dense = pss::test::positionsOnly(*c.cloud).makeShared();
      const Delta dp = projectDense<pss::PointRadius>(out, dense, true, nullptr);
      double uniform_leaf = 0.0, uniform_s = 0.0;
      const auto uni = decimateTo<pcl::UniformSampling<pcl::PointXYZ>>(dense, out->size(), uniform_leaf, uniform_s);
      const Delta du = projectDense<pcl::PointXYZ>(uni, dense, false, nullptr);
      std::printf("BENCH floaters case=%s points=%zu rho=%g initial=%d seconds=%s iterations=%d samples=%zu "
                  "samples_pct=%s delta_avg=%s delta_max=%s delta_avg_rel=%s nn_cv=%s uniform_delta_avg=%s\n",
                  c.name.c_str(), c.cloud->size(), rho, o.initial_count, fmt(seconds).c_str(), r.iterations, out->size(),
                  fmt(100.0 * double(out->size()) / double(c.cloud->size()), 3).c_str(), fmt(dp.avg).c_str(),
                  fmt(dp.max).c_str(), fmt(dp.avg / diagonal).c_str(), fmt(nnCv(*out, r.spacing), 3).c_str(),
                  fmt(du.avg).c_str());
      std::printf("INFO floaters case=%s rho=%g bbox_diagonal=%s stop=%s resample_s=%s lfs_s=%s final_s=%s lfs_sites=%zu lfs_min=%s "
                  "lfs_median=%s lfs_max=%s uniform_points=%zu failed=%s uniform_failed=%s ratio=%s input_delta_avg=%s "
                  "input_delta_avg_rel=%s\n",
                  c.name.c_str(), rho, fmt(diagonal).c_str(), pss::toString(r.stop), fmt(r.seconds).c_str(),
                  fmt(r.lfs_seconds).c_str(), fmt(r.final_seconds).c_str(), r.lfs_sites,
                  fmt(r.lfs_min).c_str(), fmt(r.lfs_median).c_str(), fmt(r.lfs_max).c_str(), uni->size(),
                  fmt(dp.failed, 3).c_str(), fmt(du.failed, 3).c_str(), fmt(dp.avg / du.avg, 3).c_str(),
                  fmt(floor.avg).c_str(), fmt(floor.avg / diagonal).c_str());
      // The same Delta with the bias-corrected projection (pss_project's default; math.md
      // section 2), for this resampling, UniformSampling's points and the input itself.
      const Delta dpc = projectDense<pss::PointRadius>(out, dense, true, nullptr, true);
      const Delta duc = projectDense<pcl::PointXYZ>(uni, dense, false, nullptr, true);
      std::printf("INFO floaters_bias_corrected case=%s rho=%g delta_avg=%s delta_max=%s delta_avg_rel=%s "
                  "uniform_delta_avg=%s ratio=%s input_delta_avg_rel=%s\n"
                  "INFO floaters_delta case=%s rho=%g median=%s p99=%s top1_share=%s uniform_median=%s input_median=%s input_p99=%s\n",
                  c.name.c_str(), rho, fmt(dpc.avg).c_str(), fmt(dpc.max).c_str(), fmt(dpc.avg / diagonal).c_str(),
                  fmt(duc.avg).c_str(), fmt(dpc.avg / duc.avg, 3).c_str(), fmt(floor_corrected.avg / diagonal).c_str(), c.name.c_str(), rho,
                  fmt(dp.median).c_str(), fmt(dp.p99).c_str(), fmt(dp.top1_share, 3).c_str(), fmt(du.median).c_str(),
                  fmt(floor.median).c_str(), fmt(floor.p99).c_str());
      std::fflush(stdout);
    }
  }
  return 0;
}

}  // namespace bench
}  // namespace pss
