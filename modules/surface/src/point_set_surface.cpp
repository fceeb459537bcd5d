#include "pss/surface/point_set_surface.h"

#include <pss/common/eigen3.h>
#include <pss/common/exceptions.h>

#include <Eigen/Geometry>
#include <Eigen/LU>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <string>

namespace pss {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

std::string num(double v) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%g", v);
  return buf;
}

enum ModeTag : int { kGlobal = 0, kPerPoint = 1, kEllipsoid = 2 };

}  // namespace

NormalMethod normalMethodFromString(const std::string& name) {
  std::string s = name;
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
  if (s == "auto") return NormalMethod::Auto;
  if (s == "covariance") return NormalMethod::Covariance;
  if (s == "normals" || s == "input_normals") return NormalMethod::InputNormals;
  if (s == "oriented" || s == "oriented_average") return NormalMethod::OrientedAverage;
  throw InvalidInputError("normalMethodFromString: unknown normal method '" + name +
                          "' (expected auto, covariance, normals or oriented)");
}

const char* toString(NormalMethod m) {
  switch (m) {
    case NormalMethod::Auto: return "auto";
    case NormalMethod::Covariance: return "covariance";
    case NormalMethod::InputNormals: return "normals";
    case NormalMethod::OrientedAverage: return "oriented";
  }
  return "unknown";
}

PointSetSurface::PointSetSurface(const SurfaceSamples& s, const SurfaceOptions& options) : options_(options) {
  const std::size_t n = s.positions.size();
  if (n == 0) throw InvalidInputError("PointSetSurface: the sample set is empty");
  if (options.min_neighbors < 1)
    throw InvalidInputError("PointSetSurface: min_neighbors = " + std::to_string(options.min_neighbors) +
                            " must be at least 1");
  if (!(options.off_center_epsilon >= 0.0 && options.off_center_epsilon < 1.0))
    throw InvalidInputError("PointSetSurface: off_center_epsilon = " + num(options.off_center_epsilon) +
                            " must be in [0, 1)");
  if (!(options.curvature_step > 0.0))
    throw InvalidInputError("PointSetSurface: curvature_step = " + num(options.curvature_step) + " must be positive");
  if (n < 3)
    throw InvalidInputError("PointSetSurface: need at least 3 samples, got " + std::to_string(n));
  for (std::size_t i = 0; i < n; ++i)
    if (!s.positions[i].allFinite())
      throw InvalidInputError("PointSetSurface: sample " + std::to_string(i) + " has a non-finite coordinate");
  if (!s.normals.empty() && s.normals.size() != n)
    throw InvalidInputError("PointSetSurface: " + std::to_string(s.normals.size()) + " normals for " +
                            std::to_string(n) + " samples");
  n_ = n;
  mode_ = s.mode;
  has_normals_ = !s.normals.empty();

  // Local frame: the box centre. Keeps sums well conditioned for far-from-origin scans.
  Eigen::Vector3d lo = s.positions[0], hi = s.positions[0];
  for (const auto& p : s.positions) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  origin_ = 0.5 * (lo + hi);
  const double diag = (hi - lo).norm();
  if (!(diag > 0.0))
    throw InvalidInputError("PointSetSurface: all " + std::to_string(n) + " samples are identical");
  {
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (const auto& p : s.positions) mean += p - origin_;
    mean /= double(n);
    Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
    for (const auto& p : s.positions) {
      const Eigen::Vector3d d = p - origin_ - mean;
      cov += d * d.transpose();
    }
    const SymmetricEigen3 eig = eigenSymmetric3(cov / double(n));
    if (!(eig.values(1) > 1e-12 * eig.values(2)))
      throw InvalidInputError("PointSetSurface: the " + std::to_string(n) +
                              " samples are collinear; a surface needs a two-dimensional spread");
  }

  px_.resize(n);
  py_.resize(n);
  pz_.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d p = s.positions[i] - origin_;
    px_[i] = p.x();
    py_[i] = p.y();
    pz_[i] = p.z();
  }
  if (has_normals_) {
    nx_.resize(n);
    ny_.resize(n);
    nz_.resize(n);
    for (std::size_t i = 0; i < n; ++i) {
      const Eigen::Vector3d& v = s.normals[i];
      const double len = v.norm();
      if (!(len > 0.0) || !std::isfinite(len))
        throw InvalidInputError("PointSetSurface: normal of sample " + std::to_string(i) +
                                " is zero or not finite");
      nx_[i] = v.x() / len;
      ny_[i] = v.y() / len;
      nz_[i] = v.z() / len;
    }
  }

  std::vector<Eigen::Vector3d> centers(n), extents(n);
  radius_.resize(n);
  switch (mode_) {
    case SupportMode::Global:
      if (!(s.radius > 0.0) || !std::isfinite(s.radius))
        throw InvalidInputError("PointSetSurface: radius = " + num(s.radius) + " must be positive and finite");
      global_inv_r2_ = 1.0 / (s.radius * s.radius);
      std::fill(radius_.begin(), radius_.end(), s.radius);
      break;
    case SupportMode::PerPoint:
      if (s.radii.size() != n)
        throw InvalidInputError("PointSetSurface: " + std::to_string(s.radii.size()) + " radii for " +
                                std::to_string(n) + " samples");
      inv_r2_.resize(n);
      inv_r_.resize(n);
      for (std::size_t i = 0; i < n; ++i) {
        const double r = s.radii[i];
        if (!(r > 0.0) || !std::isfinite(r))
          throw InvalidInputError("PointSetSurface: radius of sample " + std::to_string(i) + " = " + num(r) +
                                  " must be positive and finite");
        radius_[i] = r;
        inv_r_[i] = 1.0 / r;
        inv_r2_[i] = 1.0 / (r * r);
      }
      break;
    case SupportMode::Ellipsoid:
      if (s.inverse_transforms.size() != n)
        throw InvalidInputError("PointSetSurface: " + std::to_string(s.inverse_transforms.size()) +
                                " ellipsoids for " + std::to_string(n) + " samples");
      m_.resize(9 * n);
      for (std::size_t i = 0; i < n; ++i) {
        const Eigen::Matrix3d& m = s.inverse_transforms[i];
        const double det = m.determinant();
        if (!m.allFinite() || !(std::abs(det) > 0.0) || !std::isfinite(det))
          throw InvalidInputError("PointSetSurface: ellipsoid of sample " + std::to_string(i) +
                                  " is not finite or not invertible");
        const Eigen::Matrix3d h = m.inverse();
        radius_[i] = h.colwise().norm().maxCoeff();
        for (int r = 0; r < 3; ++r)
          for (int c = 0; c < 3; ++c) m_[9 * i + 3 * r + c] = m(r, c);
        extents[i] = h.rowwise().norm();
      }
      break;
  }
  for (std::size_t i = 0; i < n; ++i) {
    centers[i] = Eigen::Vector3d(px_[i], py_[i], pz_[i]);
    if (mode_ != SupportMode::Ellipsoid) extents[i] = Eigen::Vector3d::Constant(radius_[i]);
  }
  {
    std::vector<double> tmp(radius_);
    std::nth_element(tmp.begin(), tmp.begin() + n / 2, tmp.end());
    typical_radius_ = tmp[n / 2];
  }

  normal_method_ = options.normal_method;
  if (normal_method_ == NormalMethod::Auto)
    normal_method_ = has_normals_ ? NormalMethod::InputNormals : NormalMethod::Covariance;
  if (!has_normals_ && normal_method_ != NormalMethod::Covariance)
    throw InvalidInputError(std::string("PointSetSurface: normal method '") + toString(normal_method_) +
                            "' needs samples with normals");

  index_.build(centers, extents);
}

template <typename K, int Mode, bool Grad>
SurfaceEvaluation PointSetSurface::evaluateImpl(const Eigen::Vector3d& x) const {
  SurfaceEvaluation e;
  const SupportIndex::Span span = index_.candidates(x);
  const bool use_normals = has_normals_;
  const double* M = m_.data();

  double W = 0, Hs = 0;
  int count = 0;
  Eigen::Vector3d S = Eigen::Vector3d::Zero(), O = Eigen::Vector3d::Zero(), Ns = Eigen::Vector3d::Zero();
  Eigen::Matrix3d C2 = Eigen::Matrix3d::Zero(), NN = Eigen::Matrix3d::Zero();
  Eigen::Vector3d G = Eigen::Vector3d::Zero();
  Eigen::Matrix3d DG = Eigen::Matrix3d::Zero(), NG = Eigen::Matrix3d::Zero();
  Eigen::Matrix3d dC2[3] = {Eigen::Matrix3d::Zero(), Eigen::Matrix3d::Zero(), Eigen::Matrix3d::Zero()};
  Eigen::Matrix3d dNN[3] = {Eigen::Matrix3d::Zero(), Eigen::Matrix3d::Zero(), Eigen::Matrix3d::Zero()};

  for (const std::int32_t i : span) {
    const Eigen::Vector3d d(px_[i] - x.x(), py_[i] - x.y(), pz_[i] - x.z());
    double s;
    Eigen::Vector3d md, ad;  // M d (off-center term) and A d = M^T M d (gradient direction)
    if (Mode == kEllipsoid) {
      const double* m = M + 9 * i;
      md = Eigen::Vector3d(m[0] * d.x() + m[1] * d.y() + m[2] * d.z(), m[3] * d.x() + m[4] * d.y() + m[5] * d.z(),
                           m[6] * d.x() + m[7] * d.y() + m[8] * d.z());
      s = md.squaredNorm();
      if (s >= 1.0) continue;
      if (Grad)
        ad = Eigen::Vector3d(m[0] * md.x() + m[3] * md.y() + m[6] * md.z(), m[1] * md.x() + m[4] * md.y() + m[7] * md.z(),
                             m[2] * md.x() + m[5] * md.y() + m[8] * md.z());
    } else {
      const double ir2 = (Mode == kGlobal) ? global_inv_r2_ : inv_r2_[i];
      s = d.squaredNorm() * ir2;
      if (s >= 1.0) continue;
      md = d * ((Mode == kGlobal) ? 1.0 / radius_[i] : inv_r_[i]);
      if (Grad) ad = d * ir2;
    }
    const double w = K::value(s);
    W += w;
    ++count;
    S += w * d;
    C2.noalias() += (w * d) * d.transpose();
    O += w * md;
    Hs += w * radius_[i];
    Eigen::Vector3d nrm;
    if (use_normals) {
      nrm = Eigen::Vector3d(nx_[i], ny_[i], nz_[i]);
      Ns += w * nrm;
      NN.noalias() += (w * nrm) * nrm.transpose();
    }
    if (Grad) {
      // grad_x w_i = theta'(r)/r * grad_x (r^2)/2 = -(theta'/r) A_i d  (d = p_i - x)
      const Eigen::Vector3d gw = -K::derivativeOverR(s) * ad;
      G += gw;
      DG.noalias() += d * gw.transpose();
      const Eigen::Matrix3d dd = d * d.transpose();
      for (int j = 0; j < 3; ++j) dC2[j] += gw(j) * dd;
      if (use_normals) {
        NG.noalias() += nrm * gw.transpose();
        const Eigen::Matrix3d nn = nrm * nrm.transpose();
        for (int j = 0; j < 3; ++j) dNN[j] += gw(j) * nn;
      }
    }
  }

  e.neighbors = count;
  e.weight_sum = W;
  if (count < options_.min_neighbors || !(W > options_.min_weight)) {
    e.status = PointStatus::OutOfDomain;
    return e;
  }
  const Eigen::Vector3d c = S / W;  // c(x) - x
  e.centroid = x + c;
  e.scale = Hs / W;
  e.off_center = O.norm() / W;  // ||c'||: sum w M (x - p) = -sum w M d

  SymmetricEigen3 eig;
  int k = 0;
  Eigen::Vector3d n;
  double mnorm = 0.0;
  switch (normal_method_) {
    case NormalMethod::Covariance:
    case NormalMethod::Auto: {
      const Eigen::Matrix3d C =
          options_.covariance_center == CovarianceCenter::Centroid ? Eigen::Matrix3d(C2 - W * c * c.transpose()) : C2;
      eig = eigenSymmetric3(C);
      const double tr = std::max(eig.values.sum(), 0.0);
      if (!(eig.values(1) - eig.values(0) > options_.eigen_gap * tr)) {
        e.status = PointStatus::Degenerate;
        return e;
      }
      k = 0;
      n = eig.vectors.col(0);
      if (use_normals && n.dot(Ns) < 0) n = -n;
      break;
    }
    case NormalMethod::InputNormals: {
      eig = eigenSymmetric3(NN);
      const double tr = std::max(eig.values.sum(), 0.0);
      if (!(eig.values(2) - eig.values(1) > options_.eigen_gap * tr)) {
        e.status = PointStatus::Degenerate;
        return e;
      }
      k = 2;
      n = eig.vectors.col(2);
      if (n.dot(Ns) < 0) n = -n;
      break;
    }
    case NormalMethod::OrientedAverage: {
      mnorm = Ns.norm();
      if (!(mnorm > 1e-12 * W)) {
        e.status = PointStatus::Degenerate;
        return e;
      }
      n = Ns / mnorm;
      break;
    }
  }
  e.normal = n;
  e.value = n.dot(c);
  e.status = (options_.off_center_limit && !(e.off_center < 1.0 - options_.off_center_epsilon))
                 ? PointStatus::OffCenter
                 : PointStatus::Ok;

  if (Grad) {
    // grad f = J_c^T n - n + J_n^T (c - x)   (math.md section 5)
    const Eigen::Matrix3d Jc = (DG - c * G.transpose()) / W;
    Eigen::Matrix3d Jn;
    if (normal_method_ == NormalMethod::OrientedAverage) {
      Jn = (Eigen::Matrix3d::Identity() - n * n.transpose()) * NG / mnorm;
    } else {
      eig.vectors.col(k) = n;  // oriented, so that the derivative has the same sign
      for (int j = 0; j < 3; ++j) {
        Eigen::Matrix3d dM;
        if (normal_method_ == NormalMethod::InputNormals) {
          dM = dNN[j];
        } else if (options_.covariance_center == CovarianceCenter::Centroid) {
          const Eigen::Vector3d dgj = DG.col(j);  // sum d_i dw_i/dx_j
          dM = dC2[j] - dgj * c.transpose() - c * dgj.transpose() + G(j) * c * c.transpose();
        } else {
          dM = dC2[j];
          dM.row(j) -= S.transpose();
          dM.col(j) -= S;
        }
        Jn.col(j) = eigenvectorDerivative(eig, k, dM);
      }
    }
    e.gradient = Jc.transpose() * n - n + Jn.transpose() * c;
  }
  return e;
}

SurfaceEvaluation PointSetSurface::evaluateLocal(const Eigen::Vector3d& xl, bool with_gradient) const {
  if (!xl.allFinite()) {
    SurfaceEvaluation e;
    e.status = PointStatus::InvalidInput;
    return e;
  }
  return visitKernel(options_.kernel, [&](auto kernel) {
    using K = decltype(kernel);
    if (with_gradient) {
      switch (mode_) {
        case SupportMode::Global: return evaluateImpl<K, kGlobal, true>(xl);
        case SupportMode::PerPoint: return evaluateImpl<K, kPerPoint, true>(xl);
        default: return evaluateImpl<K, kEllipsoid, true>(xl);
      }
    }
    switch (mode_) {
      case SupportMode::Global: return evaluateImpl<K, kGlobal, false>(xl);
      case SupportMode::PerPoint: return evaluateImpl<K, kPerPoint, false>(xl);
      default: return evaluateImpl<K, kEllipsoid, false>(xl);
    }
  });
}

SurfaceEvaluation PointSetSurface::evaluate(const Eigen::Vector3d& x, bool with_gradient) const {
  SurfaceEvaluation e = evaluateLocal(x - origin_, with_gradient);
  e.centroid += origin_;
  return e;
}

SurfaceCurvature PointSetSurface::curvatureLocal(const Eigen::Vector3d& xl, const SurfaceEvaluation& e) const {
  SurfaceCurvature out;
  if (!e.defined() || !e.gradient.allFinite()) return out;
  const double gn = e.gradient.norm();
  if (!(gn > 1e-12)) return out;
  const Eigen::Vector3d nu = e.gradient / gn;
  Eigen::Vector3d t[2];
  orthonormalFrame(nu, t[0], t[1]);
  // Central differences of the analytic gradient along the tangent plane give H t_a; only
  // the tangential block of the Hessian enters the shape operator (4 gradients, not 6).
  const double delta = options_.curvature_step * e.scale;
  Eigen::Vector3d Ht[2];
  for (int a = 0; a < 2; ++a) {
    const SurfaceEvaluation ep = evaluateLocal(xl + delta * t[a], true);
    const SurfaceEvaluation em = evaluateLocal(xl - delta * t[a], true);
    if (!ep.defined() || !em.defined()) return out;
    Ht[a] = (ep.gradient - em.gradient) / (2.0 * delta);
  }
  // Level set of F = -f (F grows outward): shape operator W_ab = t_a^T H_F t_b / |grad F|.
  Eigen::Matrix2d Wm;
  for (int a = 0; a < 2; ++a)
    for (int b = 0; b < 2; ++b) Wm(a, b) = -t[a].dot(Ht[b]) / gn;
  const double off = 0.5 * (Wm(0, 1) + Wm(1, 0));
  const double mean = 0.5 * (Wm(0, 0) + Wm(1, 1));
  const double diff = 0.5 * (Wm(0, 0) - Wm(1, 1));
  const double rad = std::sqrt(diff * diff + off * off);
  out.k1 = mean + rad;
  out.k2 = mean - rad;
  // Eigenvector of the symmetric 2x2 for k1: angle phi with tan(2 phi) = 2 off / (W00 - W11).
  const double phi = 0.5 * std::atan2(2.0 * off, Wm(0, 0) - Wm(1, 1));
  out.direction1 = std::cos(phi) * t[0] + std::sin(phi) * t[1];
  out.direction2 = nu.cross(out.direction1);
  out.normal = -nu;
  out.status = PointStatus::Ok;
  return out;
}

SurfaceCurvature PointSetSurface::curvature(const Eigen::Vector3d& x) const {
  const Eigen::Vector3d xl = x - origin_;
  const SurfaceEvaluation e = evaluateLocal(xl, true);
  SurfaceCurvature c = curvatureLocal(xl, e);
  if (c.status == PointStatus::Ok && e.status == PointStatus::OffCenter) c.status = PointStatus::OffCenter;
  if (!e.defined()) c.status = e.status;
  return c;
}

}  // namespace pss
