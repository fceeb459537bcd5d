// The normal orientation of pss/common/normal_orientation.h on plain data and clouds, the PCA
// normals it is usually applied to, and a measure of consistency.
#include <pss/common/detail/util.h>
#include "pss/surface/orient_normals.h"

#include <pss/common/ellipsoid.h>
#include <pss/common/exceptions.h>
#include <pss/common/neighbor_graph.h>
#include <pss/common/neighborhood.h>
#include <pss/common/point_types.h>
#include <pss/common/symmetric_eigen.h>

#include <pcl/point_types.h>

#include <omp.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <type_traits>

namespace pss {
namespace {

bool usableNormal(const Eigen::Vector3d& n) { return n.allFinite() && n.squaredNorm() > 1e-24; }

// The samples with a finite position and a usable normal.
std::vector<int> usableSamples(const std::vector<Eigen::Vector3d>& positions, const std::vector<Eigen::Vector3d>& normals) {
  std::vector<int> use;
  for (std::size_t i = 0; i < positions.size(); ++i)
    if (positions[i].allFinite() && usableNormal(normals[i])) use.push_back(static_cast<int>(i));
  return use;
}

/** The PCA normals' kNN search runs on floats; centring first keeps far-from-origin scans accurate. */
pcl::PointCloud<pcl::PointXYZ> centredCloud(const std::vector<Eigen::Vector3d>& positions) {
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& p : positions) mean += p;
  mean /= static_cast<double>(positions.size());
  pcl::PointCloud<pcl::PointXYZ> cloud;
  cloud.resize(positions.size());
  for (std::size_t i = 0; i < positions.size(); ++i) {
    const Eigen::Vector3d d = positions[i] - mean;
    cloud[i] = pcl::PointXYZ(static_cast<float>(d.x()), static_cast<float>(d.y()), static_cast<float>(d.z()));
  }
  return cloud;
}

}  // namespace

OrientNormalsResult orientNormals(const std::vector<Eigen::Vector3d>& positions, std::vector<Eigen::Vector3d>& normals,
                                  const OrientNormalsOptions& options) {
  if (positions.size() != normals.size())
    throw InvalidInputError("orientNormals: " + std::to_string(normals.size()) + " normals for " +
                            std::to_string(positions.size()) + " positions");
  if (options.k < 1) throw InvalidInputError("orientNormals: k = " + std::to_string(options.k) + " must be at least 1");
  OrientNormalsResult result;
  const std::vector<int> use = usableSamples(positions, normals);
  result.skipped = positions.size() - use.size();
  if (use.size() < 2)
    throw InvalidInputError("orientNormals: " + std::to_string(use.size()) +
                            " samples with a finite position and normal; need at least 2");
  const int n = static_cast<int>(use.size());
  std::vector<Eigen::Vector3d> p(n);
  for (int i = 0; i < n; ++i) p[i] = positions[use[i]];
  // Working order: Morton order of the usable samples (compact blocks for the orientation).
  const MortonOrder mo = mortonOrder(p);
  const int kk = std::min(options.k, n - 1);
  const SymmetricNeighborGraph graph =
      symmetricNeighborGraph(kNearestNeighborGraph(mo, kk, options.threads), true, /*clean=*/true, options.threads);
  LargeVector<Eigen::Vector3d> u(n);
  const LargeVector<char> usable(n, 1);
  for (int w = 0; w < n; ++w) u[w] = normals[use[mo.order[w]]].normalized();
  NormalOrientationOptions o;
  o.seed = options.seed;
  o.viewpoint = options.viewpoint;
  o.threads = options.threads;
  o.exact_costs = true;  // the exact minimum spanning forest: the orientations of the past
  const NormalOrientationResult r = propagateNormalOrientation(u, usable, mo.sorted, graph, o);
  result.components = r.components;
  for (int w = 0; w < n; ++w)
    if (r.flipped[w]) {
      Eigen::Vector3d& v = normals[use[mo.order[w]]];
      v = -v;
      ++result.flipped;
    }
  return result;
}

template <typename PointT>
OrientNormalsResult orientNormals(pcl::PointCloud<PointT>& cloud, const OrientNormalsOptions& options) {
  std::vector<Eigen::Vector3d> pos(cloud.size()), nor(cloud.size());
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const PointT& q = cloud[i];
    pos[i] = Eigen::Vector3d(q.x, q.y, q.z);
    nor[i] = Eigen::Vector3d(q.normal_x, q.normal_y, q.normal_z);
  }
  std::vector<Eigen::Vector3d> before = nor;
  const OrientNormalsResult r = orientNormals(pos, nor, options);
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    if (!(nor[i].dot(before[i]) < 0.0)) continue;
    PointT& q = cloud[i];
    if constexpr (std::is_same<PointT, PointEllipsoid>::value) {
      flip(q);  // t2 with the normal: [t1 t2 n] stays right-handed
    } else {
      q.normal_x = -q.normal_x;
      q.normal_y = -q.normal_y;
      q.normal_z = -q.normal_z;
    }
  }
  return r;
}

std::vector<Eigen::Vector3d> estimateNormals(const std::vector<Eigen::Vector3d>& positions, int k, int threads) {
  if (k < 2) throw InvalidInputError("estimateNormals: k = " + std::to_string(k) + " must be at least 2");
  if (static_cast<int>(positions.size()) <= k)
    throw InvalidInputError("estimateNormals: k = " + std::to_string(k) + " needs more than k samples, got " +
                            std::to_string(positions.size()));
  // pcl::search's lists, in its order: the sums below follow it, and so do the bits of every
  // mesh made from these normals.
  const std::vector<std::vector<int>> knn = kNearestNeighbors(centredCloud(positions), k, nullptr, threads);
  const std::int64_t n = static_cast<std::int64_t>(positions.size());
  std::vector<Eigen::Vector3d> normals(n, Eigen::Vector3d::Zero());
#pragma omp parallel for schedule(static) num_threads(detail::threadCount(threads))
  for (std::int64_t i = 0; i < n; ++i) {
    Eigen::Vector3d mean = positions[i];
    for (int j : knn[i]) mean += positions[j];
    mean /= static_cast<double>(knn[i].size() + 1);
    Eigen::Matrix3d cov = (positions[i] - mean) * (positions[i] - mean).transpose();
    for (int j : knn[i]) cov += (positions[j] - mean) * (positions[j] - mean).transpose();
    if (!(cov.trace() > 0.0)) continue;
    normals[i] = eigenSymmetric3(cov).vectors.col(0);
  }
  return normals;
}

double orientationConsistency(const std::vector<Eigen::Vector3d>& positions, const std::vector<Eigen::Vector3d>& normals,
                              int k, int threads) {
  if (positions.size() != normals.size())
    throw InvalidInputError("orientationConsistency: " + std::to_string(normals.size()) + " normals for " +
                            std::to_string(positions.size()) + " positions");
  const std::vector<int> use = usableSamples(positions, normals);
  if (use.size() < 2) return 1.0;
  std::vector<Eigen::Vector3d> p(use.size());
  for (std::size_t i = 0; i < use.size(); ++i) p[i] = positions[use[i]];
  const int kk = std::min(std::max(1, k), static_cast<int>(p.size()) - 1);
  const NeighborGraph adj = symmetrizeNeighborGraph(kNearestNeighborGraph(p, kk, threads), threads);
  std::size_t edges = 0, good = 0;
  for (std::size_t i = 0; i < adj.size(); ++i)
    for (const int* it = adj.begin(i); it != adj.end(i); ++it) {
      const int j = *it;
      if (static_cast<std::size_t>(j) <= i) continue;
      ++edges;
      if (normals[use[i]].dot(normals[use[j]]) >= 0.0) ++good;
    }
  return edges > 0 ? static_cast<double>(good) / static_cast<double>(edges) : 1.0;
}

#define PSS_INSTANTIATE_ORIENT(T) \
  template OrientNormalsResult orientNormals<T>(pcl::PointCloud<T>&, const OrientNormalsOptions&);
PSS_INSTANTIATE_ORIENT(pcl::PointNormal)
PSS_INSTANTIATE_ORIENT(pcl::PointXYZRGBNormal)
PSS_INSTANTIATE_ORIENT(pss::PointRadius)
PSS_INSTANTIATE_ORIENT(pss::PointEllipsoid)

}  // namespace pss
