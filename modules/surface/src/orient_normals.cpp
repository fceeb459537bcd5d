#include <pss/common/detail/util.h>
#include "pss/surface/orient_normals.h"

#include <pss/common/symmetric_eigen.h>
#include <pss/common/exceptions.h>
#include <pss/common/neighborhood.h>
#include <pss/common/point_types.h>

#include <pcl/point_types.h>
#include <pcl/type_traits.h>

#include <omp.h>

#include <cmath>
#include <functional>
#include <queue>
#include <string>
#include <tuple>

namespace pss {
namespace {

bool usableNormal(const Eigen::Vector3d& n) { return n.allFinite() && n.squaredNorm() > 1e-24; }

/** The kNN search runs on floats; centring first keeps far-from-origin scans accurate. */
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

std::vector<std::vector<int>> knnGraph(const std::vector<Eigen::Vector3d>& positions, int k, int threads) {
  const int kk = std::min<int>(k, static_cast<int>(positions.size()) - 1);
  return symmetrize(kNearestNeighbors(centredCloud(positions), kk, nullptr, threads));
}

}  // namespace

OrientNormalsResult orientNormals(const std::vector<Eigen::Vector3d>& positions, std::vector<Eigen::Vector3d>& normals,
                                  const OrientNormalsOptions& options) {
  if (positions.size() != normals.size())
    throw InvalidInputError("orientNormals: " + std::to_string(normals.size()) + " normals for " +
                            std::to_string(positions.size()) + " positions");
  if (options.k < 1) throw InvalidInputError("orientNormals: k = " + std::to_string(options.k) + " must be at least 1");
  OrientNormalsResult result;
  // Only samples with a finite position and a usable normal take part.
  std::vector<int> use;
  for (std::size_t i = 0; i < positions.size(); ++i) {
    if (positions[i].allFinite() && usableNormal(normals[i]))
      use.push_back(static_cast<int>(i));
    else
      ++result.skipped;
  }
  if (use.size() < 2)
    throw InvalidInputError("orientNormals: " + std::to_string(use.size()) +
                            " samples with a finite position and normal; need at least 2");
  const int n = static_cast<int>(use.size());
  std::vector<Eigen::Vector3d> p(n), u(n);
  for (int i = 0; i < n; ++i) {
    p[i] = positions[use[i]];
    u[i] = normals[use[i]].normalized();
  }
  const std::vector<std::vector<int>> adj = knnGraph(p, options.k, options.threads);

  // Connected components, labelled in index order (so their order does not depend on anything else).
  std::vector<int> comp(n, -1);
  std::vector<std::vector<int>> members;
  for (int s = 0; s < n; ++s) {
    if (comp[s] >= 0) continue;
    const int c = static_cast<int>(members.size());
    members.emplace_back();
    std::vector<int> stack{s};
    comp[s] = c;
    while (!stack.empty()) {
      const int v = stack.back();
      stack.pop_back();
      members[c].push_back(v);
      for (int w : adj[v])
        if (comp[w] < 0) {
          comp[w] = c;
          stack.push_back(w);
        }
    }
  }
  result.components = members.size();

  std::vector<char> flip(n, 0), done(n, 0);
  // (weight, vertex, parent): the smallest weight first, ties by index, so the tree is unique.
  using Item = std::tuple<double, int, int>;
  for (const std::vector<int>& m : members) {
    // The seed and its sign.
    int seed = m.front();
    double sign = 1.0;
    auto maxZ = [&] {
      int best = m.front();
      for (int v : m)
        if (p[v].z() > p[best].z() || (p[v].z() == p[best].z() && v < best)) best = v;
      return best;
    };
    if (options.seed == OrientationSeed::Viewpoint) {
      for (int v : m)
        if ((p[v] - options.viewpoint).squaredNorm() < (p[seed] - options.viewpoint).squaredNorm()) seed = v;
      sign = u[seed].dot(options.viewpoint - p[seed]) >= 0.0 ? 1.0 : -1.0;
    } else {
      bool use_max_z = options.seed == OrientationSeed::MaxZ;
      if (!use_max_z) {
        Eigen::Vector3d c = Eigen::Vector3d::Zero();
        for (int v : m) c += p[v];
        c /= static_cast<double>(m.size());
        for (int v : m)
          if ((p[v] - c).squaredNorm() > (p[seed] - c).squaredNorm()) seed = v;
        const Eigen::Vector3d d = p[seed] - c;
        const double cosine = d.norm() > 0.0 ? u[seed].dot(d) / d.norm() : 0.0;
        // A tangent normal at the farthest point: an open, flat-ish patch; there "outward" means nothing.
        if (std::abs(cosine) < 0.1)
          use_max_z = true;
        else
          sign = cosine > 0.0 ? 1.0 : -1.0;
      }
      if (use_max_z) {
        seed = maxZ();
        sign = u[seed].z() >= 0.0 ? 1.0 : -1.0;
      }
    }
    if (sign < 0.0) {
      flip[seed] = 1;
      u[seed] = -u[seed];
    }
    // Prim's minimum spanning tree from the seed; each vertex takes its sign from its tree parent.
    std::priority_queue<Item, std::vector<Item>, std::greater<Item>> queue;
    queue.emplace(0.0, seed, -1);
    while (!queue.empty()) {
      const auto [w, v, parent] = queue.top();
      queue.pop();
      if (done[v]) continue;
      done[v] = 1;
      if (parent >= 0 && u[parent].dot(u[v]) < 0.0) {
        flip[v] = 1;
        u[v] = -u[v];
      }
      for (int x : adj[v])
        if (!done[x]) queue.emplace(1.0 - std::abs(u[v].dot(u[x])), x, v);
    }
  }
  for (int i = 0; i < n; ++i)
    if (flip[i]) {
      normals[use[i]] = -normals[use[i]];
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
    q.normal_x = -q.normal_x;
    q.normal_y = -q.normal_y;
    q.normal_z = -q.normal_z;
    if constexpr (std::is_same<PointT, PointEllipsoid>::value) {
      q.t2_x = -q.t2_x;  // keeps [t1 t2 n] right-handed
      q.t2_y = -q.t2_y;
      q.t2_z = -q.t2_z;
    }
  }
  return r;
}

std::vector<Eigen::Vector3d> estimateNormals(const std::vector<Eigen::Vector3d>& positions, int k, int threads) {
  if (k < 2) throw InvalidInputError("estimateNormals: k = " + std::to_string(k) + " must be at least 2");
  if (static_cast<int>(positions.size()) <= k)
    throw InvalidInputError("estimateNormals: k = " + std::to_string(k) + " needs more than k samples, got " +
                            std::to_string(positions.size()));
  const std::vector<std::vector<int>> knn =
      kNearestNeighbors(centredCloud(positions), k, nullptr, threads);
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
  std::vector<int> use;
  for (std::size_t i = 0; i < positions.size(); ++i)
    if (positions[i].allFinite() && usableNormal(normals[i])) use.push_back(static_cast<int>(i));
  if (use.size() < 2) return 1.0;
  std::vector<Eigen::Vector3d> p(use.size());
  for (std::size_t i = 0; i < use.size(); ++i) p[i] = positions[use[i]];
  const auto adj = knnGraph(p, std::max(1, k), threads);
  std::size_t edges = 0, good = 0;
  for (std::size_t i = 0; i < adj.size(); ++i)
    for (int j : adj[i]) {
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
