// Assignment cost, proxy refit and the per-point data of the reduction (seed 8.3.2, math.md
// section 8).
#include "reduction_internal.h"

#include <pss/common/detail/util.h>
#include <pss/common/exceptions.h>
#include <pss/common/neighbor_graph.h>
#include <pss/common/normal_orientation.h>
#include <pss/common/symmetric_eigen.h>

#include <Eigen/Cholesky>
#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <string>

namespace pss {

double assignmentCost(const Eigen::Vector3d& p, const Eigen::Vector3d& n, double area, const ProxyShape& proxy,
                      double lambda) {
  const double en = (n - proxy.ellipsoid.normal).squaredNorm();
  const double de2 = (proxy.inverse * (p - proxy.ellipsoid.center)).squaredNorm();
  return area * (en + lambda * de2);
}

namespace {

/** Height c0 at (0, 0) of the weighted least-squares quadric h = c0 + c1 u + c2 v + c3 u^2 +
 *  c4 uv + c5 v^2 of the points over the plane (c, n) in the frame (t1, t2); 0 when the fit is
 *  ill-conditioned (too few or collinear points). */
double osculatingOffset(const ReductionPoints& points, const std::vector<int>& idx, const Eigen::Vector3d& c,
                        const Eigen::Vector3d& n, const Eigen::Vector3d& t1, const Eigen::Vector3d& t2) {
  if (idx.size() < 12) return 0.0;
  Eigen::Matrix<double, 6, 6> A = Eigen::Matrix<double, 6, 6>::Zero();
  Eigen::Matrix<double, 6, 1> b = Eigen::Matrix<double, 6, 1>::Zero();
  double scale = 0.0, hmax = 0.0;
  for (int i : idx) scale = std::max(scale, (points.positions[i] - c).squaredNorm());
  scale = std::sqrt(scale);
  if (!(scale > 0.0)) return 0.0;
  for (int i : idx) {
    const Eigen::Vector3d d = (points.positions[i] - c) / scale;  // unit box: a well-scaled system
    const double u = t1.dot(d), v = t2.dot(d), h = n.dot(d);
    Eigen::Matrix<double, 6, 1> m;
    m << 1.0, u, v, u * u, u * v, v * v;
    A.noalias() += points.areas[i] * (m * m.transpose());
    b += points.areas[i] * h * m;
    hmax = std::max(hmax, std::abs(h));
  }
  const Eigen::LDLT<Eigen::Matrix<double, 6, 6>> ldlt(A);
  if (ldlt.info() != Eigen::Success || !(ldlt.rcond() > 1e-10)) return 0.0;
  const double c0 = ldlt.solve(b)(0);
  return std::isfinite(c0) && std::abs(c0) <= hmax ? c0 * scale : 0.0;
}

}  // namespace

Ellipsoid refitProxy(const ReductionPoints& points, const std::vector<int>& region, const std::vector<int>& region_plus,
                     const Ellipsoid& previous, const ProxyReductionOptions& options) {
  Ellipsoid e = previous;
  double wsum = 0.0;
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (int i : region_plus) {
    wsum += points.areas[i];
    c += points.areas[i] * points.positions[i];
  }
  if (!(wsum > 0.0)) return e;
  c /= wsum;
  // The L^{2,1} optimum of the region itself (not of R_j+): the refit then never raises the energy.
  Eigen::Vector3d m = Eigen::Vector3d::Zero();
  for (int i : region) m += points.areas[i] * points.normals[i];
  const Eigen::Vector3d n = m.norm() > 1e-12 * wsum ? Eigen::Vector3d(m.normalized()) : previous.normal;
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  const Eigen::Matrix3d P = Eigen::Matrix3d::Identity() - n * n.transpose();
  for (int i : region_plus) {
    const Eigen::Vector3d u = P * (points.positions[i] - c);
    cov.noalias() += points.areas[i] * (u * u.transpose());
  }
  cov /= wsum;
  const SymmetricEigen3 eig = eigenSymmetric3(cov);
  Eigen::Vector3d t1 = P * eig.vectors.col(2);
  if (!(t1.norm() >= 1e-9)) {  // all points at the centre (or no eigenvector): any tangent direction
    Eigen::Vector3d a, b;
    orthonormalFrame(n, a, b);
    t1 = a;
  }
  t1.normalize();
  const Eigen::Vector3d t2 = n.cross(t1);
  // The area-weighted mean of a curved region lies below the surface (towards the centre of
  // curvature) by about half the region's sagitta; so would the proxy's plane, and the blend of
  // the proxies with it. Moved along N to the height of an osculating quadric of R_j+ at the
  // tangential centroid, the proxy touches the surface there. N stays: the L^{2,1} optimum.
  if (options.osculating_center) c += osculatingOffset(points, region_plus, c, n, t1, t2) * n;
  double l1 = t1.dot(cov * t1), l2 = t2.dot(cov * t2);
  // Floors for regions that are (nearly) a single point or a line: a2 / a1 >= 0.05.
  const double tiny = 1e-24 * std::max(1.0, c.squaredNorm());
  l1 = std::max(l1, tiny);
  l2 = std::max(l2, 2.5e-3 * l1);
  double a1 = std::sqrt(l1), a2 = std::sqrt(l2);
  // Cover R_j+, but reach at most twice as far as R_j itself: in sparse parts of uneven scans
  // graph neighbours can be far away, and one huge support would smear the surface there.
  auto reach = [&](const std::vector<int>& idx) {
    double r = 0.0;
    for (int i : idx) {
      const Eigen::Vector3d u = points.positions[i] - c;
      const double x = t1.dot(u) / a1, y = t2.dot(u) / a2;
      r = std::max(r, x * x + y * y);
    }
    return std::sqrt(r);
  };
  double s = std::min(reach(region_plus), 2.0 * reach(region));
  if (!(s > 0.0)) s = 1.0;
  a1 *= s * options.overlap;
  a2 *= s * options.overlap;
  // a3 such that every point of R_j+ is inside the whole ellipsoid, not only its tangential
  // ellipse: |h_i| / a3 <= sqrt(1 - r_i^2) with r_i the tangential radius (at most 1 / overlap;
  // r_i^2 capped at 3/4 so that overlap near 1 does not blow a3 up).
  double spread = 0.0;
  for (int i : region_plus) {
    const Eigen::Vector3d u = points.positions[i] - c;
    const double x = t1.dot(u) / a1, y = t2.dot(u) / a2;
    spread = std::max(spread, std::abs(n.dot(u)) / std::sqrt(1.0 - std::min(x * x + y * y, 0.75)));
  }
  e.center = c;
  e.normal = n;
  e.t1 = t1;
  e.t2 = t2;
  e.a1 = a1;
  e.a2 = a2;
  e.a3 = std::max({(1.0 + options.normal_margin) * spread, options.normal_axis_ratio * a2, 1e-6 * a1});
  return e.isValid() ? e : previous;  // a degenerate fit keeps the proxy it had
}

namespace detail {

RegionIndex::RegionIndex(const std::vector<int>& labels, std::size_t regions) : offsets(regions + 1, 0) {
  for (int l : labels)
    if (l >= 0) ++offsets[l + 1];
  for (std::size_t j = 0; j < regions; ++j) offsets[j + 1] += offsets[j];
  members.resize(offsets[regions]);
  std::vector<int> fill(offsets.begin(), offsets.end() - 1);
  for (std::size_t i = 0; i < labels.size(); ++i)
    if (labels[i] >= 0) members[fill[labels[i]]++] = static_cast<int>(i);
}

void regionPlus(const ReductionPoints& points, const RegionIndex& regions, std::size_t j, std::vector<int>& stamp,
                int mark, std::vector<int>& region, std::vector<int>& out) {
  region.assign(regions.members.begin() + regions.offsets[j], regions.members.begin() + regions.offsets[j + 1]);
  out = region;
  for (int i : region) stamp[i] = mark;
  for (int i : region)
    for (const int* a = points.graph.begin(i); a != points.graph.end(i); ++a)
      if (stamp[*a] != mark) {
        stamp[*a] = mark;
        out.push_back(*a);
      }
}

}  // namespace detail

namespace {

/** PCA normals of the working positions from the first \a k entries of every list of \a knn
 *  (sorted by distance): the smallest eigenvector of the covariance of the point and those
 *  neighbours; zero where they all coincide. Parallel, per point: thread-count independent. */
LargeVector<Eigen::Vector3d> pcaNormals(const std::vector<Eigen::Vector3d>& p, const NeighborGraph& knn, int k,
                                        int threads) {
  const long count = static_cast<long>(p.size());
  LargeVector<Eigen::Vector3d> normals(p.size(), Eigen::Vector3d::Zero());
#pragma omp parallel for schedule(static) num_threads(threads)
  for (long i = 0; i < count; ++i) {
    const int* b = knn.begin(i);
    const int* e = std::min(knn.end(i), b + k);
    Eigen::Vector3d mean = p[i];
    for (const int* a = b; a != e; ++a) mean += p[*a];
    mean /= static_cast<double>(e - b + 1);
    Eigen::Matrix3d cov = (p[i] - mean) * (p[i] - mean).transpose();
    for (const int* a = b; a != e; ++a) cov.noalias() += (p[*a] - mean) * (p[*a] - mean).transpose();
    if (cov.trace() > 0.0) normals[i] = eigenSymmetric3(cov).vectors.col(0);
  }
  return normals;
}

/** The first \a k entries of every list (lists sorted by distance). */
NeighborGraph truncated(const NeighborGraph& knn, int k) {
  NeighborGraph g;
  g.offsets.resize(knn.size() + 1);
  g.offsets[0] = 0;
  for (std::size_t i = 0; i < knn.size(); ++i)
    g.offsets[i + 1] = g.offsets[i] + static_cast<int>(std::min<std::size_t>(knn.degree(i), k));
  g.indices.resize(g.offsets.back());
  for (std::size_t i = 0; i < knn.size(); ++i) std::copy(knn.begin(i), knn.begin(i) + g.degree(i), g.indices.begin() + g.offsets[i]);
  return g;
}

/** Oriented unit PCA normals in r.normals (Hoppe orientation over r.graph, exact costs, each
 *  component's sign from its sample farthest from the centroid: the choice of orientNormals).
 *  Degenerate neighbourhoods take a neighbour's normal. */
void estimateOrientedNormals(ReductionPoints& r, const NeighborGraph& knn, int normal_k, int threads) {
  const std::size_t n = r.size();
  LargeVector<Eigen::Vector3d> normals = pcaNormals(r.positions, knn, normal_k, threads);
  LargeVector<char> usable(n);
  for (std::size_t i = 0; i < n; ++i) usable[i] = normals[i].squaredNorm() > 1e-24;
  const LargeVector<Eigen::Vector3d> positions(r.positions.begin(), r.positions.end());
  NormalOrientationOptions oo;
  oo.seed = OrientationSeed::FarthestFromCentroid;
  oo.exact_costs = true;
  oo.threads = threads;
  propagateNormalOrientation(normals, usable, positions, r.graph, oo);
  r.normals.assign(normals.begin(), normals.end());
  for (std::size_t i = 0; i < n; ++i)
    if (!usable[i]) {
      r.normals[i] = Eigen::Vector3d::Zero();
      for (const int* a = r.graph.begin(i); a != r.graph.end(i); ++a)
        if (usable[*a]) {
          r.normals[i] = normals[*a];
          break;
        }
      if (!(r.normals[i].squaredNorm() > 0.0)) r.normals[i] = Eigen::Vector3d::UnitZ();
    }
}

}  // namespace

ReductionPoints prepareReductionPoints(const std::vector<Eigen::Vector3d>& positions,
                                       const std::vector<Eigen::Vector3d>& normals, const ProxyReductionOptions& options,
                                       const NeighborGraph* knn) {
  const std::string fn = "prepareReductionPoints: ";
  const std::size_t n = positions.size();
  if (options.k < 3) throw InvalidInputError(fn + "k = " + std::to_string(options.k) + " must be at least 3");
  if (n <= static_cast<std::size_t>(options.k))
    throw InvalidInputError(fn + "k = " + std::to_string(options.k) + " needs more than k points, got " +
                            std::to_string(n));
  for (std::size_t i = 0; i < n; ++i)
    if (!positions[i].allFinite())
      throw InvalidInputError(fn + "point " + std::to_string(i) + " has a non-finite coordinate");
  if (!normals.empty() && normals.size() != n)
    throw InvalidInputError(fn + std::to_string(normals.size()) + " normals for " + std::to_string(n) + " points");
  if (knn && knn->size() != n)
    throw InvalidInputError(fn + "kNN graph of " + std::to_string(knn->size()) + " lists for " + std::to_string(n) +
                            " points");
  const bool estimate = normals.empty();
  if (estimate && (options.normal_k < 3 || n <= static_cast<std::size_t>(options.normal_k)))
    throw InvalidInputError(fn + "normal_k = " + std::to_string(options.normal_k) +
                            " must be at least 3 and below the point count " + std::to_string(n));
  const int threads = detail::threadCount(options.threads);
  ReductionPoints r;
  // Working order: the Morton order of the shared graph (graph neighbours near in memory).
  MortonOrder mo = mortonOrder(positions);
  r.order.assign(mo.order.begin(), mo.order.end());
  r.positions.assign(mo.sorted.begin(), mo.sorted.end());
  // One grid kNN search for both the graph (k) and the PCA normals (normal_k) unless the
  // caller gives the graph's lists.
  const int search_k = estimate ? std::max(options.k, options.normal_k) : options.k;
  NeighborGraph searched;
  if (!knn || estimate) searched = kNearestNeighborGraph(mo, knn ? options.normal_k : search_k, threads);
  mo = MortonOrder();
  NeighborGraph g;
  if (knn) {
    std::vector<int> inverse(n);
    for (std::size_t w = 0; w < n; ++w) inverse[r.order[w]] = static_cast<int>(w);
    std::vector<std::vector<int>> lists(n);
    for (std::size_t w = 0; w < n; ++w)
      for (const int* a = knn->begin(r.order[w]); a != knn->end(r.order[w]); ++a) lists[w].push_back(inverse[*a]);
    g = NeighborGraph::fromLists(lists);
  } else {
    g = search_k == options.k ? searched : truncated(searched, options.k);
  }
  const std::vector<Eigen::Vector3d>& positions_w = r.positions;
  // A_i = pi d_k^2 / k from the farthest of the kNN list.
  r.areas.resize(n);
  const long count = static_cast<long>(n);
#pragma omp parallel for schedule(static) num_threads(threads)
  for (long i = 0; i < count; ++i) {
    double d2 = 0.0;
    for (const int* a = g.begin(i); a != g.end(i); ++a) d2 = std::max(d2, (positions_w[*a] - positions_w[i]).squaredNorm());
    const std::size_t deg = std::max<std::size_t>(1, g.degree(i));
    r.areas[i] = M_PI * d2 / static_cast<double>(deg);
  }
  {
    std::vector<double> sorted(r.areas);
    std::nth_element(sorted.begin(), sorted.begin() + n / 2, sorted.end());
    const double med = sorted[n / 2];
    if (!(med > 0.0))
      throw InvalidInputError(fn + "more than half of the points coincide with their k = " + std::to_string(options.k) +
                              " nearest neighbours");
    for (double& a : r.areas)
      if (!(a > 0.0)) a = med;
  }
  r.graph = symmetrizeNeighborGraph(g, threads);
  g = NeighborGraph();
  if (estimate) {
    estimateOrientedNormals(r, searched, options.normal_k, threads);
  } else {
    r.normals.resize(n);
    for (std::size_t w = 0; w < n; ++w) {
      const int i = r.order[w];
      const double len = normals[i].norm();
      if (!(len > 0.0) || !std::isfinite(len))
        throw InvalidInputError(fn + "normal " + std::to_string(i) + " is zero or not finite");
      r.normals[w] = normals[i] / len;
    }
  }
  return r;
}

}  // namespace pss
