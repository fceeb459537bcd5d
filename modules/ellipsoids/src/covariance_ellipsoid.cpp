#include <pss/common/detail/util.h>
#include "pss/ellipsoids/covariance_ellipsoid.h"

#include "pss/common/symmetric_eigen.h"
#include "pss/common/exceptions.h"
#include "pss/common/neighborhood.h"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

#include <pss/common/morton.h>

#include "knn_graph.h"
#include "orientation.h"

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


}  // namespace

namespace {
EllipsoidEstimate estimateFrom(const Eigen::Vector3d& p, const Eigen::Ref<const Eigen::Matrix3Xd>& nb,
                               const CovarianceEllipsoidOptions& o);
}  // namespace

EllipsoidEstimate estimateCovarianceEllipsoid(const Eigen::Vector3d& p, const Eigen::Ref<const Eigen::Matrix3Xd>& nb,
                                              const CovarianceEllipsoidOptions& o) {
  const int k = static_cast<int>(nb.cols());
  if (o.sectors <= 0 || k < 3) return estimateFrom(p, nb, o);
  // Sector neighbourhood (CovarianceEllipsoidOptions::sectors): in the tangent plane of the
  // whole neighbourhood, the sector_count nearest in each of `sectors` equal angular sectors,
  // the first centred on t1 (grid rows then fall in sector centres, not on their edges).
  Eigen::Matrix3d sigma = Eigen::Matrix3d::Zero();
  for (int j = 0; j < k; ++j) {
    const Eigen::Vector3d d = nb.col(j) - p;
    sigma.noalias() += d * d.transpose();
  }
  const SymmetricEigen3 eig = eigenSymmetric3(sigma);
  if (!(eig.values(1) > 1e-6 * eig.values(2))) return estimateFrom(p, nb, o);
  const Eigen::Vector3d u = eig.vectors.col(2).normalized(), v = eig.vectors.col(0).cross(u).normalized();
  const int S = o.sectors, per = std::max(1, o.sector_count);
  thread_local std::vector<std::pair<double, int>> best;
  best.assign(static_cast<std::size_t>(S) * per, {std::numeric_limits<double>::infinity(), -1});
  for (int j = 0; j < k; ++j) {
    const Eigen::Vector3d d = nb.col(j) - p;
    const double a = std::atan2(v.dot(d), u.dot(d));
    int sec = static_cast<int>(std::floor(a / (2 * M_PI) * S + 0.5));
    sec = ((sec % S) + S) % S;
    std::pair<double, int> c{d.squaredNorm(), j};
    auto* b = best.data() + static_cast<std::size_t>(sec) * per;
    for (int q = 0; q < per; ++q)
      if (c < b[q]) std::swap(c, b[q]);
  }
  thread_local Eigen::Matrix3Xd sel;
  sel.resize(3, S * per);
  int m = 0;
  for (const auto& b : best)
    if (b.second >= 0) sel.col(m++) = nb.col(b.second);
  if (m < 3) return estimateFrom(p, nb, o);
  return estimateFrom(p, sel.leftCols(m), o);
}

namespace {
EllipsoidEstimate estimateFrom(const Eigen::Vector3d& p, const Eigen::Ref<const Eigen::Matrix3Xd>& nb,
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
}  // namespace

namespace {

void validate(const std::vector<Eigen::Vector3d>& positions, const std::vector<Eigen::Vector3d>& normals, int k,
              const CovarianceEllipsoidOptions& o, const std::vector<std::vector<int>>* knn) {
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
  if (o.sectors < 0 || o.sectors == 1 || o.sectors == 2)
    throw InvalidInputError(fn + "sectors = " + std::to_string(o.sectors) + " must be 0 (off) or at least 3");
  if (o.sectors > 0 && o.sector_count < 1)
    throw InvalidInputError(fn + "sector_count = " + std::to_string(o.sector_count) + " must be at least 1");
}

}  // namespace

namespace detail {

void EstimateVectorSink::put(int i, const EllipsoidEstimate& e) { out[i] = e; }
void EstimateVectorSink::flip(int i) { orientation::flip(out[i].ellipsoid); }

void estimateCovarianceEllipsoids(const std::vector<Eigen::Vector3d>& positions, const std::vector<Eigen::Vector3d>& normals,
                                  int k, const CovarianceEllipsoidOptions& o, const std::vector<std::vector<int>>* knn,
                                  EllipsoidSink& sink, SymmetricNeighborGraph* graph_out) {
  validate(positions, normals, k, o, knn);
  const int n = static_cast<int>(positions.size());
  // Our own graph is built in Morton order: neighbours are then near in memory, so the kNN
  // queries, the symmetrisation, the covariance gathers and the orientation walk stay in cache
  // instead of missing on every edge of a scan stored in acquisition (or random) order. Ties
  // of the kNN are broken by the spatial index instead of the input index; nothing else
  // depends on the order. A caller's graph is used in the caller's order.
  LargeVector<int> order;  // working index -> caller index (empty: identity)
  LargeVector<Eigen::Vector3d> sorted_positions;
  // Fine cells of 2^-20 of the extent: the kNN grid uses Morton blocks of them as its cells.
  Eigen::Vector3d lo = positions[0];
  double cell = 1.0;
  if (!knn) {
    MortonOrder mo = mortonOrder(positions);
    lo = mo.lo;
    cell = mo.fine;
    order = std::move(mo.order);
    sorted_positions = std::move(mo.sorted);
  } else {
    sorted_positions.assign(positions.begin(), positions.end());
  }
  const LargeVector<Eigen::Vector3d>& pos = sorted_positions;
  auto caller = [&](int w) { return order.empty() ? w : order[w]; };

  SymmetricNeighborGraph graph =
      symmetricGraph(knn ? NeighborGraph::fromLists(*knn) : kNearestNeighborGraphOnGrid(pos, k, o.threads, lo, cell),
                     o.symmetrize, /*clean=*/knn == nullptr, o.threads);

  // Estimates straight to the sink; the normals stay here, compactly, for the orientation walk.
  const bool orient_by_reference = !normals.empty();
  const bool propagate = !orient_by_reference && o.orient;
  LargeVector<Eigen::Vector3d> nrm(propagate ? n : 0);
  LargeVector<char> usable(propagate ? n : 0);
#pragma omp parallel num_threads(detail::threadCount(o.threads))
  {
    Eigen::Matrix3Xd buf(3, 64);
#pragma omp for schedule(dynamic, 512)
    for (int w = 0; w < n; ++w) {
      Eigen::Index deg = 0;
      graph.forEach(w, [&](int j) {
        if (deg == buf.cols()) buf.conservativeResize(3, 2 * buf.cols());  // grows rarely
        buf.col(deg++) = pos[j];
      });
      EllipsoidEstimate e = estimateCovarianceEllipsoid(pos[w], buf.leftCols(deg), o);
      const int i = caller(w);
      if (e.status != EllipsoidStatus::Degenerate) {
        if (orient_by_reference && e.ellipsoid.normal.dot(normals[i]) < 0.0) orientation::flip(e.ellipsoid);
        if (propagate) {
          nrm[w] = e.ellipsoid.normal;
          usable[w] = 1;
        }
      } else if (propagate) {
        nrm[w] = Eigen::Vector3d::Zero();
        usable[w] = 0;
      }
      sink.put(i, e);
    }
  }
  if (propagate) {
    const std::vector<char> flipped = orientation::propagateOrientationInBlocks(
        nrm, usable, pos, [&](int i, const auto& f) { graph.forEach(i, f); }, o.threads);
    for (int w = 0; w < n; ++w)
      if (flipped[w]) sink.flip(caller(w));
  }
  if (graph_out) {
    graph.order = std::move(order);
    *graph_out = std::move(graph);
  }
}

}  // namespace detail

std::vector<EllipsoidEstimate> estimateCovarianceEllipsoids(const std::vector<Eigen::Vector3d>& positions,
                                                            const std::vector<Eigen::Vector3d>& normals, int k,
                                                            const CovarianceEllipsoidOptions& o,
                                                            const std::vector<std::vector<int>>* knn,
                                                            NeighborGraph* graph_out) {
  detail::EstimateVectorSink sink(positions.size());
  SymmetricNeighborGraph graph;
  detail::estimateCovarianceEllipsoids(positions, normals, k, o, knn, sink, graph_out ? &graph : nullptr);
  if (graph_out) *graph_out = NeighborGraph::fromLists(graph.toLists());
  return std::move(sink.out);
}

}  // namespace pss
