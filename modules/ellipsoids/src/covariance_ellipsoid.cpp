// One covariance ellipsoid from a neighbourhood (eq. 8.11-8.14, the clamps of math.md section 7,
// and the sector neighbourhood).
#include "pss/ellipsoids/covariance_ellipsoid.h"

#include "pss/common/symmetric_eigen.h"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>
#include <vector>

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

}  // namespace pss
