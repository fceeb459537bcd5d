// The smoothing bias of f and its correction (math.md section 2b) [recon]: the second-order
// fit of the weighted samples in the frame of the centroid's plane.
#include "pss/surface/point_set_surface.h"

#include "accumulate.h"
#include "curvature_field.h"

#include <pss/common/symmetric_eigen.h>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <limits>

namespace pss {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
// h kappa (SurfaceBias::scale_curvature) at which the taper starts and where it reaches zero:
// beyond ~1.5 the supports of thin parts reach around them (math.md 2b).
constexpr double kTaperStart = 1.2, kTaperEnd = 2.0;
// The quadratic model over-estimates the offset by c (h kappa)^2: measured c = 0.070 on the
// sphere and 0.054 on the cylinder for h kappa 0.4 to 1.6 (test_surface_bias), nearly constant.
constexpr double kHigherOrder = 0.06;
// Without normals: the field's II up to this h kappa, the heights' from kHeightsFrom.
constexpr double kFieldUntil = 0.4, kHeightsFrom = 0.8;
// Without normals, below this h kappa of the field the offset needs no pass of its own.
constexpr double kFastBelow = 0.15;

// sum w u1^i u2^j from QuadricSums::U (i + j in 1..4), W for i = j = 0.
double moment(const detail::QuadricSums& q, int i, int j) {
  static const int offset[5] = {-1, 0, 2, 5, 9};  // first U index of degree i + j
  const int d = i + j;
  if (d == 0) return q.W;
  return q.U[offset[d] + j];
}

}  // namespace

SurfaceBias PointSetSurface::biasLocal(const Eigen::Vector3d& xl, const SurfaceEvaluation& e, Neighborhood& nb,
                                       bool full) const {
  SurfaceBias b;
  b.status = e.status;
  if (!e.defined()) return b;
  const Eigen::Vector3d n = e.normal;
  if (!full && curvature_field_ && !has_normals_ && std::isfinite(e.tangential_moment)) {
    // The field's II where h kappa is small: a = (kappa.n) m2 / 2 with m2 = tr M from the value
    // pass, no further pass (the heights' II would not enter below h kappa 0.4, nor the
    // taper). The full estimate differs only in the last digits there.
    const Eigen::Vector3d kappa = curvature_field_->at(xl);
    const double k = kappa.dot(n), hk = std::abs(k) * std::sqrt(6.0 * e.tangential_moment);
    if (kappa.allFinite() && hk < kFastBelow) {
      b.from_field = true;
      b.scale_curvature = hk;
      b.taper = 1.0;
      b.raw_offset = 0.5 * k * e.tangential_moment / (1.0 + kHigherOrder * hk * hk);
      b.offset = b.raw_offset;
      const Eigen::Matrix3d P = Eigen::Matrix3d::Identity() - n * n.transpose();
      b.shape = -k * P;
      b.moments = 0.5 * e.tangential_moment * P;  // isotropic: the value pass has only tr M
      return b;
    }
  }
  // A tangent frame from n (any one: the results below do not depend on its turn).
  const Eigen::Vector3d t0 = std::abs(n.x()) < 0.6 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  const Eigen::Vector3d e1 = (t0 - n * n.dot(t0)).normalized(), e2 = n.cross(e1);
  detail::QuadricFrame f;
  Eigen::Map<Eigen::Vector3d>(f.c) = e.centroid - xl;
  Eigen::Map<Eigen::Vector3d>(f.n) = n;
  Eigen::Map<Eigen::Vector3d>(f.e1) = e1;
  Eigen::Map<Eigen::Vector3d>(f.e2) = e2;
  if (!nb.covers(*this, xl)) nb.gather(*this, xl);
  const detail::NeighborView v = detail::viewOf(nb.arrays(), global_inv_r2_);
  detail::QuadricSums q;
  accumulators_.quadric(v, xl.x(), xl.y(), xl.z(), f, q);
  if (!(q.W > 0.0)) return b;

  const double W = q.W;
  // M about the centroid (the weighted mean of u is ~0 there; taken out exactly).
  const Eigen::Vector2d ubar(moment(q, 1, 0) / W, moment(q, 0, 1) / W);
  Eigen::Matrix2d M;
  M << moment(q, 2, 0) / W, moment(q, 1, 1) / W, moment(q, 1, 1) / W, moment(q, 0, 2) / W;
  M -= ubar * ubar.transpose();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> me(M, Eigen::EigenvaluesOnly);
  const double m_max = std::max(me.eigenvalues()(1), 0.0);
  if (!(m_max > 0.0)) return b;
  const double L2 = M.trace();  // a length^2 scale for the regularisation

  // S from the slope fit of the sample normals when there are enough of them facing n, else
  // from the height quadric. A small ridge on S keeps directions without spread (a strip of
  // samples) at zero curvature instead of undetermined.
  Eigen::Matrix2d S;
  Eigen::Vector2d slope0;  // b
  b.from_normals = has_normals_ && q.NW[0] > 0.5 * W;
  Eigen::Vector3d kappa = Eigen::Vector3d::Constant(kNaN);
  if (!b.from_normals && curvature_field_) kappa = curvature_field_->at(xl);
  // The height quadric: II without normals where there is no field, and always the h kappa of
  // the taper (the field's H is smoothed over cells of the support's size and falls behind
  // on small radii of curvature).
  Eigen::Matrix2d Sh = Eigen::Matrix2d::Zero();
  Eigen::Vector2d bh = Eigen::Vector2d::Zero();
  bool heights_ok = false;
  {
    // z = a + b.u + (s11 u1^2 + 2 s12 u1 u2 + s22 u2^2) / 2, basis (1, u1, u2, u1^2/2, u1 u2, u2^2/2)
    static const int ex[6][2] = {{0, 0}, {1, 0}, {0, 1}, {2, 0}, {1, 1}, {0, 2}};
    static const double cf[6] = {1.0, 1.0, 1.0, 0.5, 1.0, 0.5};
    Eigen::Matrix<double, 6, 6> A;
    Eigen::Matrix<double, 6, 1> r;
    for (int i = 0; i < 6; ++i) {
      for (int j = 0; j < 6; ++j) A(i, j) = cf[i] * cf[j] * moment(q, ex[i][0] + ex[j][0], ex[i][1] + ex[j][1]);
      r(i) = cf[i] * q.Z[i];
    }
    const double ridge = 1e-6 * W * L2 * L2;
    for (int k = 3; k < 6; ++k) A(k, k) += ridge;
    const Eigen::LDLT<Eigen::Matrix<double, 6, 6>> ldlt(A);
    if (ldlt.info() == Eigen::Success) {
      const Eigen::Matrix<double, 6, 1> x = ldlt.solve(r);
      bh << x(1), x(2);
      Sh << x(3), x(4), x(4), x(5);
      heights_ok = Sh.allFinite() && bh.allFinite();
    }
  }
  if (b.from_normals) {
    Eigen::Matrix<double, 5, 5> A = Eigen::Matrix<double, 5, 5>::Zero();
    const double w0 = q.NW[0], w1 = q.NW[1], w2 = q.NW[2], w11 = q.NW[3], w12 = q.NW[4], w22 = q.NW[5];
    // unknowns (b1, b2, s11, s12, s22); rows [1, 0, u1, u2, 0] and [0, 1, 0, u1, u2]
    A(0, 0) = w0, A(0, 2) = w1, A(0, 3) = w2;
    A(1, 1) = w0, A(1, 3) = w1, A(1, 4) = w2;
    A(2, 2) = w11, A(2, 3) = w12;
    A(3, 3) = w22 + w11, A(3, 4) = w12;
    A(4, 4) = w22;
    A = A.selfadjointView<Eigen::Upper>();
    const double ridge = 1e-6 * w0 * L2;
    for (int k = 2; k < 5; ++k) A(k, k) += ridge;
    Eigen::Matrix<double, 5, 1> r;
    r << q.NG[0], q.NG[1], q.NG[2], q.NG[3] + q.NG[4], q.NG[5];
    const Eigen::LDLT<Eigen::Matrix<double, 5, 5>> ldlt(A);
    if (ldlt.info() != Eigen::Success) return b;
    const Eigen::Matrix<double, 5, 1> x = ldlt.solve(r);
    slope0 << x(0), x(1);
    S << x(2), x(3), x(3), x(4);
  } else if (kappa.allFinite()) {
    // Without sample normals II from the heights is too noisy on noisy scans (math.md 2b):
    // the smoothed mean-curvature field, isotropic II = -(kappa.n) I on the tangent plane.
    // The field is smoothed over cells of the support's size and falls behind where the radius
    // of curvature nears the support (-8 % at h kappa 0.4, -30 % at 0.9 on a sphere): from h
    // kappa 0.4 to 0.8 (by the heights) the heights' II takes over.
    b.from_field = true;
    slope0.setZero();
    S = -kappa.dot(n) * Eigen::Matrix2d::Identity();
    if (heights_ok) {
      const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> se(Sh, Eigen::EigenvaluesOnly);
      const double hk = std::max(std::abs(se.eigenvalues()(0)), std::abs(se.eigenvalues()(1))) * std::sqrt(12.0 * m_max);
      const double t = std::min(std::max((hk - kFieldUntil) / (kHeightsFrom - kFieldUntil), 0.0), 1.0);
      const double w = t * t * (3.0 - 2.0 * t);
      if (w > 0.0) {
        S = (1.0 - w) * S + w * Sh;
        slope0 = w * bh;
        b.from_field = w < 1.0;
      }
    }
  } else {
    if (!heights_ok) return b;
    S = Sh;
    slope0 = bh;
  }
  if (!S.allFinite() || !slope0.allFinite()) return b;
  // a = zbar - b.ubar - tr(S M2) / 2 with M2 the raw second moments (about the centroid's
  // foot): the height of the fit at the foot of the centroid.
  Eigen::Matrix2d M2;
  M2 << moment(q, 2, 0) / W, moment(q, 1, 1) / W, moment(q, 1, 1) / W, moment(q, 0, 2) / W;
  const double a = q.Z[0] / W - slope0.dot(ubar) - 0.5 * (S.array() * M2.array()).sum();
  auto largest = [](const Eigen::Matrix2d& m) {
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> se(m, Eigen::EigenvaluesOnly);
    return std::max(std::abs(se.eigenvalues()(0)), std::abs(se.eigenvalues()(1)));
  };
  const double radius = std::sqrt(12.0 * m_max);  // = h for poly4 weights on a flat disc
  const double hk = largest(S) * radius;
  b.scale_curvature = heights_ok ? std::max(hk, largest(Sh) * radius) : hk;
  Eigen::Matrix<double, 3, 2> T;
  T.col(0) = e1;
  T.col(1) = e2;
  b.shape = T * S * T.transpose();
  b.moments = T * M * T.transpose();
  b.raw_offset = a / (1.0 + kHigherOrder * hk * hk);
  const double s = (b.scale_curvature - kTaperStart) / (kTaperEnd - kTaperStart);
  b.taper = s <= 0.0 ? 1.0 : s >= 1.0 ? 0.0 : 1.0 - s * s * (3.0 - 2.0 * s);
  // More than a quarter of the support off the plane is not a smoothing bias.
  if (!(std::abs(a) < 0.25 * radius)) b.taper = 0.0;
  b.offset = std::isfinite(b.raw_offset) ? b.taper * b.raw_offset : 0.0;
  return b;
}

SurfaceBias PointSetSurface::bias(const Eigen::Vector3d& x) const {
  Neighborhood& nb = freshNeighborhood();
  const Eigen::Vector3d xl = x - origin_;
  const SurfaceEvaluation e = evaluateLocal(xl, false, nb);
  return biasLocal(xl, e, nb, true);
}

double PointSetSurface::correctedValue(const Eigen::Vector3d& x) const {
  Neighborhood& nb = freshNeighborhood();
  const Eigen::Vector3d xl = x - origin_;
  const SurfaceEvaluation e = evaluateLocal(xl, false, nb);
  if (!e.defined() || !options_.bias_correction) return e.value;
  return e.value + biasLocal(xl, e, nb).offset;
}

}  // namespace pss
