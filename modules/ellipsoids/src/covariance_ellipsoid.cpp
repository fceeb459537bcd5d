#include "pss/ellipsoids/covariance_ellipsoid.h"

#include "pss/common/eigen3.h"
#include "pss/common/exceptions.h"
#include "pss/common/neighborhood.h"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

#include <pss/common/morton.h>

#include <omp.h>

#include <algorithm>
#include <limits>
#include <cmath>
#include <numeric>
#include <queue>
#include <string>
#include <tuple>

namespace pss {

double covarianceGamma(int k) {
  const double s = std::sqrt(static_cast<double>(std::max(k, 1)));
  return (2.0 + s) / (3.0 * s);
}

namespace {

// Largest |eigenvalue| of the symmetric 2x2 [a b; b c].
double maxAbsEigen2(double a, double b, double c) {
  const double m = 0.5 * (a + c), d = std::sqrt(0.25 * (a - c) * (a - c) + b * b);
  return std::max(std::abs(m + d), std::abs(m - d));
}

// Osculating quadric h = (A u^2 + 2 B uv + C v^2) / 2 over the frame (t1, t2, n) at p, by
// least squares; returns false when the neighbours do not determine it (e.g. one row).
bool fitQuadric(const Eigen::Vector3d& p, const Eigen::Ref<const Eigen::Matrix3Xd>& nb, const Eigen::Vector3d& t1,
                const Eigen::Vector3d& t2, const Eigen::Vector3d& n, double& A, double& B, double& C) {
  Eigen::Matrix3d m = Eigen::Matrix3d::Zero();
  Eigen::Vector3d r = Eigen::Vector3d::Zero();
  for (Eigen::Index j = 0; j < nb.cols(); ++j) {
    const Eigen::Vector3d d = nb.col(j) - p;
    const double u = t1.dot(d), v = t2.dot(d), h = n.dot(d);
    const Eigen::Vector3d b(0.5 * u * u, u * v, 0.5 * v * v);
    m.noalias() += b * b.transpose();
    r.noalias() += b * h;
  }
  const double tr = m.trace();
  if (!(tr > 0.0)) return false;
  // Pivoted LDLT: a pivot below 1e-9 of the trace means the quadric is not determined.
  const Eigen::LDLT<Eigen::Matrix3d> ldlt(m);
  if (ldlt.info() != Eigen::Success || !(ldlt.vectorD().minCoeff() > 1e-9 * tr)) return false;
  const Eigen::Vector3d q = ldlt.solve(r);
  A = q(0);
  B = q(1);
  C = q(2);
  return q.allFinite();
}

int threadCount(int threads) { return threads > 0 ? threads : omp_get_max_threads(); }

}  // namespace

EllipsoidEstimate estimateCovarianceEllipsoid(const Eigen::Vector3d& p, const Eigen::Ref<const Eigen::Matrix3Xd>& nb,
                                              const CovarianceEllipsoidOptions& o) {
  EllipsoidEstimate est;
  est.ellipsoid.center = p;
  const int k = static_cast<int>(nb.cols());
  est.neighbors = k;
  if (k < 3) return est;
  // Sigma_i about p_i (eq. 8.11).
  Eigen::Matrix3d sigma = Eigen::Matrix3d::Zero();
  for (int j = 0; j < k; ++j) {
    const Eigen::Vector3d d = nb.col(j) - p;
    sigma.noalias() += d * d.transpose();
  }
  sigma /= static_cast<double>(k);
  const SymmetricEigen3 eig = eigenSymmetric3(sigma);
  const double l1 = eig.values(2), l2 = eig.values(1), l3 = std::max(eig.values(0), 0.0);
  // Collinear or identical neighbours: no second tangential axis.
  // (1e-6: the closed-form roots of a doubly repeated zero eigenvalue are only sqrt(eps) accurate.)
  if (!(l1 > 0.0) || !(l2 > 1e-6 * l1) || !std::isfinite(l1)) return est;

  Ellipsoid& e = est.ellipsoid;
  e.t1 = eig.vectors.col(2).normalized();
  e.normal = eig.vectors.col(0).normalized();
  e.t2 = e.normal.cross(e.t1).normalized();  // right-handed [t1 t2 n]
  const double g = covarianceGamma(k), s = o.scale;
  // eq. 8.14: a_j = s sqrt(lambda_j / gamma_k).
  e.a1 = s * std::sqrt(l1 / g);
  e.a2 = s * std::sqrt(l2 / g);
  double a3 = s * std::sqrt(l3 / g);

  double A = 0, B = 0, C = 0;
  if (fitQuadric(p, nb, e.t1, e.t2, e.normal, A, B, C)) {
    est.k_max = maxAbsEigen2(A, B, C);
    est.sagitta = 0.5 * maxAbsEigen2(A * e.a1 * e.a1, B * e.a1 * e.a2, C * e.a2 * e.a2);
  } else {
    // Not enough spread for a quadric: the largest normal offset of a neighbour.
    for (int j = 0; j < k; ++j) est.sagitta = std::max(est.sagitta, std::abs(e.normal.dot(nb.col(j) - p)));
  }
  a3 = std::max({a3, o.normal_axis_ratio * e.a2, o.sagitta_factor * est.sagitta});
  e.a3 = a3;

  if (o.min_coverage > 0.0) {
    // Normalised distances r_j = ||H^{-1}(p_j - p)||; the q-th smallest must end below 1.
    const Eigen::Matrix3d m = e.inverseTransform();
    thread_local std::vector<double> r;  // no allocation per sample
    r.resize(k);
    for (int j = 0; j < k; ++j) r[j] = (m * (nb.col(j) - p)).norm();
    const int q = std::min(k, static_cast<int>(std::ceil(o.min_coverage * k - 1e-9)));
    if (q >= 1) {
      std::nth_element(r.begin(), r.begin() + (q - 1), r.end());
      const double need = r[q - 1] * (1.0 + 1e-6);
      if (need >= 1.0 && std::isfinite(need)) {
        est.coverage_scale = need;
        e.a1 *= need;
        e.a2 *= need;
        e.a3 *= need;
      }
    }
  }

  if (e.a2 >= o.sphere_ratio * e.a1) {
    e.a2 = e.a1;
    e.a3 = e.a1;
    est.status = EllipsoidStatus::Sphere;
  } else {
    est.status = EllipsoidStatus::Ok;
  }
  return est;
}

namespace {
void flip(Ellipsoid& e) {
  e.normal = -e.normal;
  e.t2 = -e.t2;  // keeps t1 x t2 = n
}
}  // namespace

void orientEllipsoidNormals(std::vector<EllipsoidEstimate>& estimates, const std::vector<Eigen::Vector3d>& reference) {
  const std::size_t n = std::min(estimates.size(), reference.size());
  for (std::size_t i = 0; i < n; ++i)
    if (estimates[i].status != EllipsoidStatus::Degenerate && estimates[i].ellipsoid.normal.dot(reference[i]) < 0.0)
      flip(estimates[i].ellipsoid);
}

void propagateEllipsoidOrientation(std::vector<EllipsoidEstimate>& est, const std::vector<Eigen::Vector3d>& positions,
                                   const NeighborGraph& graph) {
  const int n = static_cast<int>(est.size());
  // The walk touches a normal per edge: keep them in one compact array (24 bytes a sample
  // instead of a whole estimate), NaN-free, with the sign applied so far.
  std::vector<Eigen::Vector3d> nrm(n);
  std::vector<char> usable(n);
  for (int i = 0; i < n; ++i) {
    usable[i] = est[i].status != EllipsoidStatus::Degenerate;
    nrm[i] = usable[i] ? est[i].ellipsoid.normal : Eigen::Vector3d::Zero();
  }
  std::vector<int> order;
  order.reserve(n);
  for (int i = 0; i < n; ++i)
    if (usable[i]) order.push_back(i);
  // Seeds in decreasing z: the first unvisited sample is the highest of its component.
  std::sort(order.begin(), order.end(), [&](int a, int b) {
    if (positions[a].z() != positions[b].z()) return positions[a].z() > positions[b].z();
    return a < b;
  });
  std::vector<char> done(n, 0), flipped(n, 0);
  // Prim with a bucket queue: the edge cost 1 - |n_i . n_j| is quantised on the scale of the
  // angle (sqrt of the cost, 1024 levels, about 0.1 degree apart near zero), so a push and a
  // pop cost O(1) instead of a heap's O(log E). Within a level the newest entry goes first;
  // the walk is serial, so the result is deterministic. A tree within one level of the
  // minimum spanning tree orients as well: what matters is to cross sharp bends last.
  constexpr int kLevels = 1024;
  auto level = [](double cost) {
    const double q = std::sqrt(std::max(cost, 0.0)) * (kLevels - 1);
    return q < kLevels - 1 ? static_cast<int>(q) : kLevels - 1;
  };
  struct Item {
    int sample, parent;
  };
  std::vector<std::vector<Item>> buckets(kLevels);
  std::vector<int> key(n, kLevels);
  int lowest = kLevels;  // no non-empty bucket below this one
  std::size_t queued = 0;
  for (int seed : order) {
    if (done[seed]) continue;
    if (nrm[seed].z() < 0.0) {
      nrm[seed] = -nrm[seed];
      flipped[seed] = 1;
    }
    key[seed] = 0;
    buckets[0].push_back({seed, -1});
    lowest = 0;
    queued = 1;
    while (queued > 0) {
      while (buckets[lowest].empty()) ++lowest;
      const Item top = buckets[lowest].back();
      buckets[lowest].pop_back();
      --queued;
      const int i = top.sample;
      if (done[i]) continue;
      done[i] = 1;
      if (top.parent >= 0 && nrm[i].dot(nrm[top.parent]) < 0.0) {
        nrm[i] = -nrm[i];
        flipped[i] ^= 1;
      }
      const Eigen::Vector3d ni = nrm[i];
      for (const int* it = graph.begin(i); it != graph.end(i); ++it) {
        const int j = *it;
        if (done[j] || !usable[j]) continue;
        const int l = level(1.0 - std::abs(ni.dot(nrm[j])));
        if (l < key[j]) {
          key[j] = l;
          buckets[l].push_back({j, i});
          ++queued;
          lowest = std::min(lowest, l);
        }
      }
    }
  }
  for (int i = 0; i < n; ++i)
    if (flipped[i]) flip(est[i].ellipsoid);
}

std::vector<std::vector<int>> NeighborGraph::toLists() const {
  std::vector<std::vector<int>> out(size());
  for (std::size_t i = 0; i < size(); ++i) out[i].assign(begin(i), end(i));
  return out;
}

NeighborGraph NeighborGraph::fromLists(const std::vector<std::vector<int>>& lists) {
  NeighborGraph g;
  g.offsets.resize(lists.size() + 1);
  g.offsets[0] = 0;
  for (std::size_t i = 0; i < lists.size(); ++i) g.offsets[i + 1] = g.offsets[i] + static_cast<int>(lists[i].size());
  g.indices.reserve(g.offsets.back());
  for (const auto& l : lists) g.indices.insert(g.indices.end(), l.begin(), l.end());
  return g;
}

NeighborGraph symmetrizeNeighborGraph(const NeighborGraph& knn, int threads) {
  const int n = static_cast<int>(knn.size());
  // Reverse lists in CSR form, filled in increasing i: each comes out sorted ascending. Each
  // N_i is then the merge of two sorted lists (its own kNN, sorted, and its reverse list),
  // with duplicates dropped: linear in the edges, no per-sample sort of the union.
  std::vector<int> roff(n + 1, 0);
  for (int i = 0; i < n; ++i)
    for (const int* it = knn.begin(i); it != knn.end(i); ++it)
      if (*it >= 0 && *it < n) ++roff[*it + 1];
  for (int i = 0; i < n; ++i) roff[i + 1] += roff[i];
  std::vector<int> rev(roff[n]);
  {
    std::vector<int> fill(roff.begin(), roff.end() - 1);
    for (int i = 0; i < n; ++i)
      for (const int* it = knn.begin(i); it != knn.end(i); ++it)
        if (*it >= 0 && *it < n) rev[fill[*it]++] = i;
  }
  std::vector<int> room(n + 1, 0);
  for (int i = 0; i < n; ++i) room[i + 1] = room[i] + static_cast<int>(knn.degree(i)) + (roff[i + 1] - roff[i]);
  std::vector<int> buf(room[n]);
  std::vector<int> len(n);
#pragma omp parallel num_threads(threadCount(threads))
  {
    std::vector<int> own;
#pragma omp for schedule(dynamic, 4096)
    for (int i = 0; i < n; ++i) {
      own.clear();
      for (const int* it = knn.begin(i); it != knn.end(i); ++it)
        if (*it >= 0 && *it < n) own.push_back(*it);
      std::sort(own.begin(), own.end());
      const int* r = rev.data() + roff[i];
      const int* re = rev.data() + roff[i + 1];
      int* out = buf.data() + room[i];
      int* o = out;
      std::size_t a = 0;
      while (a < own.size() || r != re) {
        int v;
        if (r == re || (a < own.size() && own[a] <= *r)) {
          v = own[a++];
          if (r != re && *r == v) ++r;
        } else {
          v = *r++;
        }
        if (o == out || o[-1] != v) *o++ = v;
      }
      len[i] = static_cast<int>(o - out);
    }
  }
  NeighborGraph out;
  out.offsets.resize(n + 1);
  out.offsets[0] = 0;
  for (int i = 0; i < n; ++i) out.offsets[i + 1] = out.offsets[i] + len[i];
  out.indices.resize(out.offsets[n]);
  for (int i = 0; i < n; ++i) std::copy(buf.begin() + room[i], buf.begin() + room[i] + len[i], out.indices.begin() + out.offsets[i]);
  return out;
}

namespace {

// The estimation proper, on points whose index order is the caller's choice (spatial order
// when it is ours: see below).
std::vector<EllipsoidEstimate> estimateInOrder(const std::vector<Eigen::Vector3d>& positions,
                                               const std::vector<Eigen::Vector3d>& normals, int k,
                                               const CovarianceEllipsoidOptions& o,
                                               const std::vector<std::vector<int>>* knn, NeighborGraph* graph_out) {
  const int n = static_cast<int>(positions.size());
  NeighborGraph graph;
  {
    const NeighborGraph plain = knn ? NeighborGraph::fromLists(*knn) : kNearestNeighborGraph(positions, k, o.threads);
    graph = o.symmetrize ? symmetrizeNeighborGraph(plain, o.threads) : plain;
  }

  std::vector<EllipsoidEstimate> out(n);
#pragma omp parallel num_threads(threadCount(o.threads))
  {
    Eigen::Matrix3Xd buf;
#pragma omp for schedule(dynamic, 512)
    for (int i = 0; i < n; ++i) {
      const int* list = graph.begin(i);
      const Eigen::Index deg = static_cast<Eigen::Index>(graph.degree(i));
      if (buf.cols() < deg) buf.resize(3, std::max<Eigen::Index>(deg, 2 * buf.cols()));  // grows rarely
      for (Eigen::Index j = 0; j < deg; ++j) buf.col(j) = positions[list[j]];
      out[i] = estimateCovarianceEllipsoid(positions[i], buf.leftCols(deg), o);
    }
  }
  if (!normals.empty())
    orientEllipsoidNormals(out, normals);
  else if (o.orient)
    propagateEllipsoidOrientation(out, positions, graph);
  if (graph_out) *graph_out = std::move(graph);
  return out;
}

}  // namespace

std::vector<EllipsoidEstimate> estimateCovarianceEllipsoids(const std::vector<Eigen::Vector3d>& positions,
                                                            const std::vector<Eigen::Vector3d>& normals, int k,
                                                            const CovarianceEllipsoidOptions& o,
                                                            const std::vector<std::vector<int>>* knn,
                                                            NeighborGraph* graph_out) {
  const std::string fn = "estimateCovarianceEllipsoids: ";
  const int n = static_cast<int>(positions.size());
  if (n == 0) throw InvalidInputError(fn + "the point set is empty");
  if (k < 3) throw InvalidInputError(fn + "k = " + std::to_string(k) + " must be at least 3");
  if (k >= n)
    throw InvalidInputError(fn + "k = " + std::to_string(k) + " needs more than k points, got " + std::to_string(n));
  for (int i = 0; i < n; ++i)
    if (!positions[i].allFinite())
      throw InvalidInputError(fn + "point " + std::to_string(i) + " has a non-finite coordinate");
  if (!normals.empty() && normals.size() != positions.size())
    throw InvalidInputError(fn + std::to_string(normals.size()) + " normals for " + std::to_string(n) + " points");
  if (knn && knn->size() != positions.size())
    throw InvalidInputError(fn + std::to_string(knn->size()) + " neighbour lists for " + std::to_string(n) + " points");
  if (!(o.scale > 0.0) || !std::isfinite(o.scale))
    throw InvalidInputError(fn + "scale = " + std::to_string(o.scale) + " must be positive");
  if (!(o.min_coverage >= 0.0) || !(o.min_coverage <= 1.0))
    throw InvalidInputError(fn + "min_coverage = " + std::to_string(o.min_coverage) + " must be in [0, 1]");
  if (!(o.normal_axis_ratio >= 0.0) || !(o.sagitta_factor >= 0.0) || !(o.sphere_ratio >= 0.0))
    throw InvalidInputError(fn + "normal_axis_ratio, sagitta_factor and sphere_ratio must be >= 0");

  if (knn) return estimateInOrder(positions, normals, k, o, knn, graph_out);
  // Work in Morton order: neighbours are then near in memory, so the symmetrisation, the
  // covariance gathers and the orientation walk stay in cache instead of missing on every
  // edge of a scan stored in acquisition (or random) order. Ties of the kNN are broken by the
  // spatial index instead of the input index; nothing else depends on the order.
  Eigen::Vector3d lo = positions[0], hi = positions[0];
  for (const auto& p : positions) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  const double cell = std::max((hi - lo).maxCoeff(), 1e-300) / 1023.0;
  std::vector<std::pair<std::uint64_t, int>> keyed(n);
  for (int i = 0; i < n; ++i) keyed[i] = {mortonKey(positions[i], lo, cell), i};
  std::sort(keyed.begin(), keyed.end());
  std::vector<int> perm(n), rank(n);
  std::vector<Eigen::Vector3d> sp(n), sn(normals.empty() ? 0 : n);
  for (int q = 0; q < n; ++q) {
    perm[q] = keyed[q].second;
    rank[perm[q]] = q;
    sp[q] = positions[perm[q]];
    if (!normals.empty()) sn[q] = normals[perm[q]];
  }
  NeighborGraph sorted_graph;
  const std::vector<EllipsoidEstimate> sorted = estimateInOrder(sp, sn, k, o, nullptr, graph_out ? &sorted_graph : nullptr);
  std::vector<EllipsoidEstimate> out(n);
  for (int q = 0; q < n; ++q) out[perm[q]] = sorted[q];
  if (graph_out) {
    // Back to input indices, each list ascending as documented.
    NeighborGraph g;
    g.offsets.assign(n + 1, 0);
    for (int i = 0; i < n; ++i) g.offsets[i + 1] = g.offsets[i] + static_cast<int>(sorted_graph.degree(rank[i]));
    g.indices.resize(g.offsets[n]);
#pragma omp parallel for schedule(dynamic, 4096) num_threads(threadCount(o.threads))
    for (int i = 0; i < n; ++i) {
      int* dst = g.indices.data() + g.offsets[i];
      const int* first = sorted_graph.begin(rank[i]);
      const int* last = sorted_graph.end(rank[i]);
      for (const int* it = first; it != last; ++it) *dst++ = perm[*it];
      std::sort(g.indices.data() + g.offsets[i], dst);
    }
    *graph_out = std::move(g);
  }
  return out;
}

}  // namespace pss
