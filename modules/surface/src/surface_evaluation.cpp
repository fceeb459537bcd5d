// PointSetSurface::evaluate: the weighted sums of one neighbourhood turned into c(x), n(x),
// f(x) and grad f (seed eqs. 8.7 - 8.9, math.md sections 2 and 5).
#include "pss/surface/point_set_surface.h"

#include "accumulate.h"

#include <pss/common/symmetric_eigen.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>

namespace pss {
namespace {

using Vec6 = Eigen::Matrix<double, 6, 1>;

// Orients unoriented frames (no input normals): (3, 2, 1) / sqrt(14), off every axis and
// diagonal, so that axis-aligned and symmetric data do not sit on the sign switch.
const Eigen::Vector3d kReferenceDirection(0.80178372573727319, 0.53452248382484879, 0.26726124191242440);

inline Eigen::Matrix3d fromSym(const Vec6& v) {
  Eigen::Matrix3d m;
  m << v(0), v(1), v(2), v(1), v(3), v(4), v(2), v(4), v(5);
  return m;
}

// The gradient part of evaluateImpl, from the value pass's sums \a a and frame (e.normal,
// the eigenvectors \a eig, or |sum w n| = \a mnorm for the oriented average).
void addGradient(detail::GradientFn gradient, NormalMethod method, CovarianceCenter center,
                 const detail::NeighborView& v, const Eigen::Vector3d& x, const detail::LocalSums& a,
                 const SymmetricEigen3& eig, double mnorm, SurfaceEvaluation& e) {
  const double W = a.W;
  const Eigen::Vector3d S(a.S[0], a.S[1], a.S[2]);
  const Eigen::Vector3d c = S / W;  // c(x) - x
  const Eigen::Vector3d nrm = e.normal;
  const int k = 0;  // n(x) is eigenvector 0 of the frame
  // grad f = J_c^T n - n + J_n^T (c - x)   (math.md section 5), from one more pass that
  // contracts the derivative sums with the frame just found (twelve sums instead of ~60).
  detail::GradientFrame f;
  const int l1 = (k + 1) % 3, l2 = (k + 2) % 3;
  const Eigen::Vector3d cperp = c - nrm * nrm.dot(c);
  Eigen::Map<Eigen::Vector3d>(f.c) = c;
  Eigen::Map<Eigen::Vector3d>(f.n) = nrm;
  switch (method) {
    case NormalMethod::OrientedAverage:  // J_n = (I - n n^T) sum n_i grad w_i^T / |m|
      f.un = 1.0, f.a1 = 1.0;
      Eigen::Map<Eigen::Vector3d>(f.e1) = cperp;
      break;
    case NormalMethod::InputNormals:  // d_j N = sum d_j w_i n_i n_i^T (d_j of tr(N) I - N: the negative)
      f.un = 1.0;
      break;
    default:  // d_j C = sum d_j w_i u_i u_i^T, u_i = p_i - c (centroid) or p_i - x (query)
      f.shift = center == CovarianceCenter::Centroid ? 1.0 : 0.0;
      break;
  }
  if (method != NormalMethod::OrientedAverage) {
    Eigen::Map<Eigen::Vector3d>(f.e1) = eig.vectors.col(l1);
    Eigen::Map<Eigen::Vector3d>(f.e2) = eig.vectors.col(l2);
  }
  detail::GradientSums gs;
  gradient(v, x.x(), x.y(), x.z(), f, gs);
  const Eigen::Vector3d G(gs.G[0], gs.G[1], gs.G[2]), T(gs.T[0], gs.T[1], gs.T[2]);
  const Eigen::Vector3d P1(gs.P1[0], gs.P1[1], gs.P1[2]), P2(gs.P2[0], gs.P2[1], gs.P2[2]);
  const Eigen::Vector3d JcTn = (T - G * c.dot(nrm)) / W;
  Eigen::Vector3d JnTc = Eigen::Vector3d::Zero();
  if (method == NormalMethod::OrientedAverage) {
    JnTc = P1 / mnorm;
  } else {
    double div = 0.0;
    const Eigen::Vector3d P[2] = {P1, P2};
    const int ls[2] = {l1, l2};
    for (int q = 0; q < 2; ++q) {
      const Eigen::Vector3d el = eig.vectors.col(ls[q]);
      const double gap = eig.values(k) - eig.values(ls[q]);
      if (gap == 0.0) continue;
      // proj_j = e_l^T (d_j M) e_k; for input normals M = tr(N) I - N, so d_j M contributes
      // -d_j N off the diagonal of the frame.
      Eigen::Vector3d proj = method == NormalMethod::InputNormals ? Eigen::Vector3d(-P[q]) : P[q];
      if (method != NormalMethod::InputNormals && center == CovarianceCenter::Query)
        proj -= el * S.dot(nrm) + nrm * el.dot(S);  // d_j C_x has -(e_j S^T + S e_j^T)
      JnTc += proj * (el.dot(c) / gap);
      div += proj.dot(el) / gap;
    }
    e.normal_divergence = div;
  }
  e.gradient = JcTn - nrm + JnTc;
}

}  // namespace

SurfaceEvaluation PointSetSurface::evaluateImpl(const Neighborhood& nb, const Eigen::Vector3d& x, bool grad) const {
  SurfaceEvaluation e;
  const detail::NeighborView v = detail::viewOf(nb.arrays(), global_inv_r2_);
  detail::LocalSums a;
  accumulators_.value(v, x.x(), x.y(), x.z(), a);

  const double W = a.W;
  const int count = static_cast<int>(a.count + 0.5);
  e.neighbors = count;
  e.weight_sum = W;
  if (count < options_.min_neighbors || !(W > options_.min_weight)) {
    e.status = PointStatus::OutOfDomain;
    return e;
  }
  const Eigen::Vector3d S(a.S[0], a.S[1], a.S[2]), O(a.O[0], a.O[1], a.O[2]), Ns(a.Ns[0], a.Ns[1], a.Ns[2]);
  const Eigen::Vector3d c = S / W;  // c(x) - x
  e.centroid = x + c;
  if (mode_ == SupportMode::Global) {
    e.scale = radius_.front();
    e.off_center = c.norm() * global_inv_r_;  // c' = (x - c) / h for one radius
  } else {
    e.scale = a.Hs / W;
    e.off_center = O.norm() / W;  // eq. 8.9: sum w M (x - p) / W = -sum w M d / W
  }

  SymmetricEigen3 eig;
  Eigen::Vector3d nrm = Eigen::Vector3d::Zero();  // set by every case below
  double mnorm = 0.0;
  switch (normal_method_) {
    case NormalMethod::Covariance:
    case NormalMethod::Auto:
    case NormalMethod::InputNormals: {
      // Covariance: normal = smallest eigenvector of C. Input normals (eq. 8.8): largest of N,
      // found as the smallest of tr(N) I - N (same eigenvectors, same gaps).
      const bool from_normals = normal_method_ == NormalMethod::InputNormals;
      Eigen::Matrix3d M;
      if (from_normals) {
        const Eigen::Matrix3d N = fromSym(Eigen::Map<const Vec6>(a.NN));
        M = Eigen::Matrix3d::Identity() * N.trace() - N;
      } else {
        const Eigen::Matrix3d C2 = fromSym(Eigen::Map<const Vec6>(a.C2));
        M = options_.covariance_center == CovarianceCenter::Centroid ? Eigen::Matrix3d(C2 - W * c * c.transpose())
                                                                     : C2;
      }
      const double tr = std::max(from_normals ? M.trace() / 2.0 : M.trace(), 0.0);  // trace of N or C
      double l0 = 0.0, l1 = 0.0;
      // Value-only fits need just the normal and the gap: the trigonometry-free smallest
      // eigenpair; the gradient needs the whole frame.
      if (!grad && smallestEigenpair(M, l0, l1, nrm)) {
        if (!(l1 - l0 > options_.eigen_gap * tr)) {
          e.status = PointStatus::Degenerate;
          return e;
        }
      } else {
        eig = eigenSymmetric3(M);
        if (!(eig.values(1) - eig.values(0) > options_.eigen_gap * tr)) {
          e.status = PointStatus::Degenerate;
          return e;
        }
        nrm = eig.vectors.col(0);
      }
      // Orientation: by the input normals when there are any; else a fixed reference
      // direction, so that f has the same sign whichever eigen solver produced n.
      if (has_normals_) {
        if (nrm.dot(Ns) < 0) nrm = -nrm;
      } else if (nrm.dot(kReferenceDirection) < 0) {
        nrm = -nrm;
      }
      break;
    }
    case NormalMethod::OrientedAverage: {
      mnorm = Ns.norm();
      if (!(mnorm > 1e-12 * W)) {
        e.status = PointStatus::Degenerate;
        return e;
      }
      nrm = Ns / mnorm;
      break;
    }
  }
  e.normal = nrm;
  e.value = nrm.dot(c);
  {
    const Eigen::Matrix3d C = fromSym(Eigen::Map<const Vec6>(a.C2)) - W * c * c.transpose();
    e.tangential_moment = std::max(C.trace() - nrm.dot(C * nrm), 0.0) / W;
  }
  // The bounded surface (math.md section 6): the off-center limit (eq. 8.10) and, for
  // covariance frames, the weight limit (SurfaceOptions::min_valid_weight).
  const bool covariance_frame = normal_method_ == NormalMethod::Covariance;
  e.status = (options_.off_center_limit && !(e.off_center < 1.0 - options_.off_center_epsilon)) ||
                     (covariance_frame && W < options_.min_valid_weight)
                 ? PointStatus::OffCenter
                 : PointStatus::Ok;
  if (!grad) return e;
  addGradient(accumulators_.gradient, normal_method_, options_.covariance_center, v, x, a, eig, mnorm, e);
  return e;
}

PointSetSurface::Neighborhood& PointSetSurface::freshNeighborhood() {
  // Every public query without a workspace gathers at its own point: the neighbourhood, and
  // with it the order of every sum, then depends on the query alone, so results are identical
  // whichever thread runs it and whatever it ran before. Only the buffers are reused.
  static thread_local Neighborhood nb;
  nb.clear();
  return nb;
}

SurfaceEvaluation PointSetSurface::evaluateLocal(const Eigen::Vector3d& xl, bool with_gradient, Neighborhood& nb) const {
  if (!xl.allFinite()) {
    SurfaceEvaluation e;
    e.status = PointStatus::InvalidInput;
    return e;
  }
  if (!nb.covers(*this, xl)) nb.gather(*this, xl);
  return evaluateImpl(nb, xl, with_gradient);
}

SurfaceEvaluation PointSetSurface::evaluate(const Eigen::Vector3d& x, bool with_gradient) const {
  return evaluate(x, with_gradient, freshNeighborhood());
}

SurfaceEvaluation PointSetSurface::evaluate(const Eigen::Vector3d& x, bool with_gradient, Neighborhood& nb) const {
  SurfaceEvaluation e = evaluateLocal(x - origin_, with_gradient, nb);
  e.centroid += origin_;
  return e;
}

}  // namespace pss
