// Suite "mesh": pss::PSSReconstruction (sparse marching cubes on the PSS) against PCL's
// pcl::MarchingCubesHoppe at the same grid resolution and pcl::Poisson at depth 8, on the noisy
// sphere and torus of the projection suite. All three get the sampler's exact (oriented) normals.
// Errors are the mean distance of the mesh vertices to the analytic surface.
#include "bench_common.h"

#include <pss/surface/pss_reconstruction.h>
#include "support/samplers.h"

#include <pcl/conversions.h>
#include <pcl/search/kdtree.h>
#include <pcl/surface/marching_cubes_hoppe.h>
#include <pcl/surface/poisson.h>

#include <omp.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <string>
#include <vector>

namespace pss {
namespace bench {
namespace {

using CloudN = pcl::PointCloud<pcl::PointNormal>;
using Distance = std::function<double(const Eigen::Vector3d&)>;

struct MeshCase {
  std::string name;
  CloudN::Ptr cloud;
  Distance distance;
};

struct MeshRun {
  double seconds = 0;
  double mean_err = std::nan("");
  std::size_t vertices = 0, faces = 0;
};

double meanVertexError(const pcl::PolygonMesh& mesh, const Distance& dist, std::size_t& vertices) {
  pcl::PointCloud<pcl::PointXYZ> v;
  pcl::fromPCLPointCloud2(mesh.cloud, v);
  vertices = v.size();
  double sum = 0;
  std::size_t n = 0;
  for (const auto& p : v) {
    if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z)) continue;
    sum += dist(Eigen::Vector3d(p.x, p.y, p.z));
    ++n;
  }
  return n ? sum / double(n) : std::nan("");
}

template <typename Build>
MeshRun timed(const MeshCase& c, int repeats, Build build) {
  MeshRun r;
  pcl::PolygonMesh mesh;
  for (int k = 0; k < repeats; ++k) {
    pcl::PolygonMesh m;
    const double t0 = now();
    build(m);
    const double s = now() - t0;
    if (k == 0 || s < r.seconds) r.seconds = s;
    if (k == 0) mesh = std::move(m);
  }
  r.mean_err = meanVertexError(mesh, c.distance, r.vertices);
  r.faces = mesh.polygons.size();
  return r;
}

}  // namespace

int runMesh(int argc, char** argv) {
  const SuiteOptions so = parseSuiteOptions(argc, argv);
  const bool quick = so.quick;
  const std::string only = so.only;
  const int repeats = so.repeats;
  const double radius = 0.05;
  const double sigma = 0.003;
  const int res = 128;
  const std::size_t scale = quick ? 10 : 1;
  std::vector<MeshCase> cases;
  cases.push_back({"sphere", CloudN::Ptr(new CloudN(pss::test::sphere(100000 / scale, 1.0, sigma, 1))),
                   [](const Eigen::Vector3d& x) { return pss::test::sphereDistance(x, 1.0); }});
  cases.push_back({"torus", CloudN::Ptr(new CloudN(pss::test::torus(200000 / scale, 1.0, 0.3, sigma, 2))),
                   [](const Eigen::Vector3d& x) { return pss::test::torusDistance(x, 1.0, 0.3); }});
  const int threads = omp_get_max_threads();
  for (const MeshCase& c : cases) {
    if (!only.empty() && c.name != only) continue;
    // PSS: global radius, cell = longest bounding-box side / 128, interpolated vertices (no projection).
    double pss_cell = 0;
    const MeshRun p = timed(c, repeats, [&](pcl::PolygonMesh& m) {
      pss::PSSReconstruction<pcl::PointNormal> rec;
      rec.setInputCloud(c.cloud);
      rec.setSearchRadius(radius);
      pss::PSSReconstructionOptions o;
      o.grid_resolution = res;
      o.bias_correction = false;  // interpolated vertices on f = 0, as Hoppe's
      rec.setOptions(o);
      rec.reconstruct(m);
      pss_cell = rec.getCellSize();
    });
    // Hoppe: signed distance to the nearest sample's tangent plane on the dense 128^3 grid over the
    // bounding box (PCL's own grid), single threaded (PCL has no parallel path for it).
    const MeshRun h = timed(c, repeats, [&](pcl::PolygonMesh& m) {
      pcl::MarchingCubesHoppe<pcl::PointNormal> mc;
      mc.setInputCloud(c.cloud);
      mc.setSearchMethod(pcl::search::KdTree<pcl::PointNormal>::Ptr(new pcl::search::KdTree<pcl::PointNormal>));
      mc.setGridResolution(res, res, res);
      mc.setIsoLevel(0.0f);
      mc.reconstruct(m);
    });
    const MeshRun q = timed(c, repeats, [&](pcl::PolygonMesh& m) {
      pcl::Poisson<pcl::PointNormal> poisson;
      poisson.setInputCloud(c.cloud);
      poisson.setSearchMethod(pcl::search::KdTree<pcl::PointNormal>::Ptr(new pcl::search::KdTree<pcl::PointNormal>));
      poisson.setDepth(8);
      poisson.setThreads(threads);
      poisson.reconstruct(m);
    });
    std::printf("BENCH mesh case=%s res=%d pss_s=%s hoppe_s=%s poisson_s=%s speedup_vs_hoppe=%s pss_mean_err=%s "
                "hoppe_mean_err=%s poisson_mean_err=%s\n",
                c.name.c_str(), res, fmt(p.seconds).c_str(), fmt(h.seconds).c_str(), fmt(q.seconds).c_str(),
                fmt(h.seconds / p.seconds, 3).c_str(), fmt(p.mean_err).c_str(), fmt(h.mean_err).c_str(),
                fmt(q.mean_err).c_str());
    std::printf("BENCH mesh_detail case=%s points=%zu threads=%d normals=exact radius=%s pss_cell=%s "
                "pss_vertices=%zu pss_faces=%zu hoppe_vertices=%zu hoppe_faces=%zu poisson_vertices=%zu "
                "poisson_faces=%zu\n",
                c.name.c_str(), c.cloud->size(), threads, fmt(radius).c_str(), fmt(pss_cell).c_str(), p.vertices,
                p.faces, h.vertices, h.faces, q.vertices, q.faces);
    std::fflush(stdout);
  }
  return 0;
}

}  // namespace bench
}  // namespace pss
