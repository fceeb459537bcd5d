#include "mesh_distance.h"

#include <omp.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>

namespace pss {
namespace bench {
namespace {

Eigen::Vector3d closestPointOnSegment(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  const Eigen::Vector3d ab = b - a;
  const double l2 = ab.squaredNorm();
  if (!(l2 > 0.0)) return a;
  const double t = std::clamp((p - a).dot(ab) / l2, 0.0, 1.0);
  return a + t * ab;
}

// Squared distance of p to the box [lo, hi] (0 inside).
double boxDistance2(const Eigen::Vector3d& p, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) {
  double d2 = 0.0;
  for (int k = 0; k < 3; ++k) {
    const double e = p[k] < lo[k] ? lo[k] - p[k] : (p[k] > hi[k] ? p[k] - hi[k] : 0.0);
    d2 += e * e;
  }
  return d2;
}

}  // namespace

Eigen::Vector3d closestPointOnTriangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                       const Eigen::Vector3d& c) {
  const Eigen::Vector3d ab = b - a, ac = c - a;
  const double e2 = std::max({ab.squaredNorm(), ac.squaredNorm(), (c - b).squaredNorm()});
  // A (near) zero-area triangle: its closest point lies on one of its edges.
  if (!(ab.cross(ac).squaredNorm() > 1e-24 * e2 * e2)) {
    const Eigen::Vector3d q[3] = {closestPointOnSegment(p, a, b), closestPointOnSegment(p, b, c), closestPointOnSegment(p, c, a)};
    int best = 0;
    for (int k = 1; k < 3; ++k)
      if ((q[k] - p).squaredNorm() < (q[best] - p).squaredNorm()) best = k;
    return q[best];
  }
  // Which Voronoi region of the triangle (3 vertices, 3 edges, the face) holds p.
  const Eigen::Vector3d ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0.0 && d2 <= 0.0) return a;
  const Eigen::Vector3d bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0.0 && d4 <= d3) return b;
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0) return a + (d1 / (d1 - d3)) * ab;
  const Eigen::Vector3d cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0.0 && d5 <= d6) return c;
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0) return a + (d2 / (d2 - d6)) * ac;
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0.0 && d4 - d3 >= 0.0 && d5 - d6 >= 0.0) return b + ((d4 - d3) / ((d4 - d3) + (d5 - d6))) * (c - b);
  // Inside the face: barycentric coordinates from the signed areas.
  const double s = 1.0 / (va + vb + vc);
  return a + ab * (vb * s) + ac * (vc * s);
}

MeshDistance::MeshDistance(const std::vector<Eigen::Vector3d>& v, const std::vector<Eigen::Vector3i>& f) {
  const int nv = int(v.size());
  double edge_sum = 0.0;
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::max()), hi = -lo;
  for (std::size_t i = 0; i < f.size(); ++i) {
    const Eigen::Vector3i& t = f[i];
    if (t.minCoeff() < 0 || t.maxCoeff() >= nv) continue;
    Tri r;
    r.a = v[t[0]], r.b = v[t[1]], r.c = v[t[2]];
    if (!r.a.allFinite() || !r.b.allFinite() || !r.c.allFinite()) continue;
    r.lo = r.a.cwiseMin(r.b).cwiseMin(r.c);
    r.hi = r.a.cwiseMax(r.b).cwiseMax(r.c);
    r.id = int(i);
    lo = lo.cwiseMin(r.lo);
    hi = hi.cwiseMax(r.hi);
    edge_sum += (r.b - r.a).norm() + (r.c - r.b).norm() + (r.a - r.c).norm();
    tri_.push_back(r);
  }
  if (tri_.empty()) {
    start_.assign(2, 0);
    return;
  }
  // Cells of about two mean edges, at most 128 along the longest side.
  const Eigen::Vector3d ext = hi - lo;
  const double mean_edge = edge_sum / (3.0 * double(tri_.size()));
  h_ = std::max(2.0 * mean_edge, ext.maxCoeff() / 128.0);
  if (!(h_ > 0.0)) h_ = 1.0;
  origin_ = lo;
  for (int k = 0; k < 3; ++k) dims_[k] = std::clamp(int(std::ceil(ext[k] / h_)), 1, 128);
  const std::size_t cells = std::size_t(dims_[0]) * dims_[1] * dims_[2];
  auto cellRange = [&](const Tri& t, Eigen::Vector3i& c0, Eigen::Vector3i& c1) {
    for (int k = 0; k < 3; ++k) {
      c0[k] = std::clamp(int(std::floor((t.lo[k] - origin_[k]) / h_)), 0, dims_[k] - 1);
      c1[k] = std::clamp(int(std::floor((t.hi[k] - origin_[k]) / h_)), 0, dims_[k] - 1);
    }
  };
  auto cellIndex = [&](int x, int y, int z) { return (std::size_t(z) * dims_[1] + y) * dims_[0] + x; };
  start_.assign(cells + 1, 0);
  Eigen::Vector3i c0, c1;
  for (const Tri& t : tri_) {
    cellRange(t, c0, c1);
    for (int z = c0[2]; z <= c1[2]; ++z)
      for (int y = c0[1]; y <= c1[1]; ++y)
        for (int x = c0[0]; x <= c1[0]; ++x) ++start_[cellIndex(x, y, z) + 1];
  }
  for (std::size_t i = 0; i < cells; ++i) start_[i + 1] += start_[i];
  items_.resize(start_[cells]);
  std::vector<std::size_t> fill(start_.begin(), start_.end() - 1);
  for (std::size_t i = 0; i < tri_.size(); ++i) {
    cellRange(tri_[i], c0, c1);
    for (int z = c0[2]; z <= c1[2]; ++z)
      for (int y = c0[1]; y <= c1[1]; ++y)
        for (int x = c0[0]; x <= c1[0]; ++x) items_[fill[cellIndex(x, y, z)]++] = int(i);
  }
}

double MeshDistance::distance(const Eigen::Vector3d& p, int* triangle) const {
  if (triangle) *triangle = -1;
  if (!p.allFinite()) return std::numeric_limits<double>::quiet_NaN();
  if (tri_.empty()) return std::numeric_limits<double>::infinity();
  Eigen::Vector3i c;
  for (int k = 0; k < 3; ++k) {
    const double g = std::floor((p[k] - origin_[k]) / h_);
    c[k] = int(std::clamp(g, 0.0, double(dims_[k] - 1)));
  }
  double best2 = std::numeric_limits<double>::infinity();
  int best = -1;
  auto visit = [&](int x, int y, int z) {
    const Eigen::Vector3d lo = origin_ + h_ * Eigen::Vector3d(x, y, z);
    if (boxDistance2(p, lo, lo + Eigen::Vector3d::Constant(h_)) >= best2) return;
    const std::size_t cell = (std::size_t(z) * dims_[1] + y) * dims_[0] + x;
    for (std::size_t j = start_[cell]; j < start_[cell + 1]; ++j) {
      const Tri& t = tri_[items_[j]];
      if (boxDistance2(p, t.lo, t.hi) >= best2) continue;
      const double d2 = (closestPointOnTriangle(p, t.a, t.b, t.c) - p).squaredNorm();
      if (d2 < best2) best2 = d2, best = items_[j];
    }
  };
  for (int r = 0;; ++r) {
    Eigen::Vector3i lo, hi;
    for (int k = 0; k < 3; ++k) lo[k] = std::max(c[k] - r, 0), hi[k] = std::min(c[k] + r, dims_[k] - 1);
    // The cells at Chebyshev distance exactly r from c (the ones within r - 1 were visited).
    for (int x = lo[0]; x <= hi[0]; ++x)
      for (int y = lo[1]; y <= hi[1]; ++y) {
        if (std::abs(x - c[0]) == r || std::abs(y - c[1]) == r) {
          for (int z = lo[2]; z <= hi[2]; ++z) visit(x, y, z);
        } else {
          if (c[2] - r >= 0) visit(x, y, c[2] - r);
          if (r > 0 && c[2] + r < dims_[2]) visit(x, y, c[2] + r);
        }
      }
    // Every unvisited cell lies beyond one of the open sides of the visited box.
    bool open = false;
    double bound = std::numeric_limits<double>::infinity();
    for (int k = 0; k < 3; ++k) {
      if (lo[k] > 0) open = true, bound = std::min(bound, std::max(0.0, p[k] - (origin_[k] + lo[k] * h_)));
      if (hi[k] < dims_[k] - 1) open = true, bound = std::min(bound, std::max(0.0, origin_[k] + (hi[k] + 1) * h_ - p[k]));
    }
    if (!open || best2 <= bound * bound) break;
  }
  if (triangle && best >= 0) *triangle = tri_[best].id;
  return std::sqrt(best2);
}

std::vector<double> MeshDistance::distances(const std::vector<Eigen::Vector3d>& points, int threads) const {
  std::vector<double> d(points.size());
  const std::int64_t n = std::int64_t(points.size());
#pragma omp parallel for schedule(dynamic, 1024) num_threads(std::max(1, threads))
  for (std::int64_t i = 0; i < n; ++i) d[i] = distance(points[i]);
  return d;
}

DistanceStats distanceStats(const std::vector<double>& d) {
  DistanceStats s;
  std::vector<double> ok;
  ok.reserve(d.size());
  for (double x : d)
    if (std::isfinite(x)) ok.push_back(x);
  s.count = ok.size();
  s.failed = d.empty() ? 1.0 : 1.0 - double(ok.size()) / double(d.size());
  if (ok.empty()) {
    s.mean = s.p99 = s.max = std::numeric_limits<double>::quiet_NaN();
    return s;
  }
  double sum = 0.0;
  for (double x : ok) sum += x;
  s.mean = sum / double(ok.size());
  s.max = *std::max_element(ok.begin(), ok.end());
  const std::size_t k = std::min(ok.size() - 1, std::size_t(std::ceil(0.99 * double(ok.size()))) - 1);
  std::nth_element(ok.begin(), ok.begin() + k, ok.end());
  s.p99 = ok[k];
  return s;
}

}  // namespace bench
}  // namespace pss
