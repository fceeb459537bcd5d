#pragma once
// Triangle meshes of the benchmark suites (floaters, fidelity): OFF files, pcl::PolygonMesh
// outputs, and area-uniform samples of them.
#include <pcl/PolygonMesh.h>
#include <pcl/conversions.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <random>
#include <string>
#include <vector>

namespace pss {
namespace bench {

/** A triangle mesh from an OFF file (vertices and triangular faces; polygons are fanned). */
inline bool loadOff(const std::string& path, std::vector<Eigen::Vector3d>& v, std::vector<Eigen::Vector3i>& f) {
  std::ifstream in(path);
  std::string magic;
  if (!(in >> magic) || magic != "OFF") return false;
  std::size_t nv = 0, nf = 0, ne = 0;
  if (!(in >> nv >> nf >> ne)) return false;
  v.resize(nv);
  for (auto& p : v)
    if (!(in >> p.x() >> p.y() >> p.z())) return false;
  for (std::size_t i = 0; i < nf; ++i) {
    int k = 0;
    if (!(in >> k) || k < 3) return false;
    std::vector<int> idx(k);
    for (int& j : idx) in >> j;
    for (int t = 1; t + 1 < k; ++t) f.emplace_back(idx[0], idx[t], idx[t + 1]);
  }
  return bool(in);
}

/** The vertices and triangles of a pcl::PolygonMesh (polygons fanned; faces with an index out
 *  of range or a non-finite vertex are dropped). */
inline void fromPolygonMesh(const pcl::PolygonMesh& mesh, std::vector<Eigen::Vector3d>& v, std::vector<Eigen::Vector3i>& f) {
  pcl::PointCloud<pcl::PointXYZ> c;
  pcl::fromPCLPointCloud2(mesh.cloud, c);
  v.resize(c.size());
  for (std::size_t i = 0; i < c.size(); ++i) v[i] = c[i].getVector3fMap().cast<double>();
  f.clear();
  const int nv = int(v.size());
  for (const auto& poly : mesh.polygons) {
    const auto& id = poly.vertices;
    for (std::size_t t = 1; t + 1 < id.size(); ++t) {
      const Eigen::Vector3i tri(int(id[0]), int(id[t]), int(id[t + 1]));
      if (tri.minCoeff() < 0 || tri.maxCoeff() >= nv) continue;
      if (!v[tri[0]].allFinite() || !v[tri[1]].allFinite() || !v[tri[2]].allFinite()) continue;
      f.push_back(tri);
    }
  }
}

/** Total area of the triangles. */
inline double meshArea(const std::vector<Eigen::Vector3d>& v, const std::vector<Eigen::Vector3i>& f) {
  double total = 0.0;
  for (const auto& t : f) total += 0.5 * (v[t[1]] - v[t[0]]).cross(v[t[2]] - v[t[0]]).norm();
  return total;
}

/** n points area-uniform on the mesh (fixed seed), with the face normals. With \a phong, the
 *  same triangles and barycentric coordinates are placed on the mesh's Phong tessellation
 *  instead (Boubekeur and Alexa 2008, shape factor 3/4: the flat point pulled towards its
 *  projections onto the tangent planes of the three vertices, with area-weighted vertex
 *  normals), a smooth surface through the vertices, with the normals of that quadratic patch. */
inline pcl::PointCloud<pcl::PointNormal>::Ptr sampleMesh(const std::vector<Eigen::Vector3d>& v,
                                                         const std::vector<Eigen::Vector3i>& f, std::size_t n,
                                                         std::uint64_t seed, bool phong = false) {
  using Cloud = pcl::PointCloud<pcl::PointNormal>;
  std::vector<double> cdf(f.size());
  std::vector<Eigen::Vector3d> vn(phong ? v.size() : 0, Eigen::Vector3d::Zero());
  double total = 0.0;
  for (std::size_t i = 0; i < f.size(); ++i) {
    const Eigen::Vector3d c = (v[f[i][1]] - v[f[i][0]]).cross(v[f[i][2]] - v[f[i][0]]);
    total += 0.5 * c.norm();
    cdf[i] = total;
    if (phong)
      for (int k = 0; k < 3; ++k) vn[f[i][k]] += c;  // area-weighted
  }
  for (Eigen::Vector3d& m : vn)
    if (m.norm() > 0.0) m.normalize();
  Cloud::Ptr c(new Cloud);
  if (f.empty() || !(total > 0.0)) return c;
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (std::size_t s = 0; s < n; ++s) {
    const std::size_t i = std::min<std::size_t>(f.size() - 1, std::lower_bound(cdf.begin(), cdf.end(), u(rng) * total) - cdf.begin());
    double a = u(rng), b = u(rng);
    if (a + b > 1.0) a = 1.0 - a, b = 1.0 - b;
    const Eigen::Vector3d &p0 = v[f[i][0]], &p1 = v[f[i][1]], &p2 = v[f[i][2]];
    Eigen::Vector3d p = p0 + a * (p1 - p0) + b * (p2 - p0), nrm = (p1 - p0).cross(p2 - p0).normalized();
    if (phong) {
      // p*(w) = (1 - s) p(w) + s sum_k w_k pi_k(p(w)), pi_k the projection onto vertex k's tangent
      // plane; the normal from the derivatives of p* in (a, b) (central differences, step 1e-4).
      const Eigen::Vector3d* q[3] = {&p0, &p1, &p2};
      const Eigen::Vector3d* m[3] = {&vn[f[i][0]], &vn[f[i][1]], &vn[f[i][2]]};
      auto at = [&](double aa, double bb) {
        const double w[3] = {1.0 - aa - bb, aa, bb};
        const Eigen::Vector3d flat = w[0] * p0 + w[1] * p1 + w[2] * p2;
        Eigen::Vector3d proj = Eigen::Vector3d::Zero();
        for (int k = 0; k < 3; ++k) proj += w[k] * (flat - m[k]->dot(flat - *q[k]) * *m[k]);
        return Eigen::Vector3d(0.25 * flat + 0.75 * proj);
      };
      const double h = 1e-4;
      const Eigen::Vector3d du = at(a + h, b) - at(a - h, b), dv = at(a, b + h) - at(a, b - h);
      const Eigen::Vector3d sn = du.cross(dv);
      p = at(a, b);
      if (sn.norm() > 0.0 && sn.dot(nrm) > 0.0) nrm = sn.normalized();
    }
    pcl::PointNormal q;
    q.getVector3fMap() = p.cast<float>();
    q.getNormalVector3fMap() = nrm.cast<float>();
    c->push_back(q);
  }
  return c;
}

}  // namespace bench
}  // namespace pss
