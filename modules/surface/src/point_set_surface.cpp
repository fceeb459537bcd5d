#include <pss/common/detail/util.h>
#include "pss/surface/point_set_surface.h"

#include "curvature_field.h"

#include "accumulate.h"

#include <pss/common/symmetric_eigen.h>
#include <pss/common/exceptions.h>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <Eigen/LU>

#include <omp.h>

#include <algorithm>
#include <atomic>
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


}  // namespace

NormalMethod normalMethodFromString(const std::string& name) {
  std::string s = name;
  s = detail::toLower(s);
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
    // Iterative QR, not the closed form of eigenSymmetric3: the closed form returns the two
    // vanishing eigenvalues of a collinear set as ~1e-9 of the largest, which hides collinearity.
    const Eigen::Vector3d ev =
        Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(cov / double(n), Eigen::EigenvaluesOnly).eigenvalues();
    if (!(ev(1) > 1e-12 * ev(2)))
      throw InvalidInputError("PointSetSurface: the " + std::to_string(n) +
                              " samples are collinear; a surface needs a two-dimensional spread");
  }

  // Construction is O(n) passes over the samples, one sort and one gather: the loops that
  // cannot throw run on options.threads threads (each element is written by one iteration,
  // so nothing depends on the thread count).
  const int threads = detail::threadCount(options.threads);
  const std::int64_t count = static_cast<std::int64_t>(n);
  px_.resize(n);
  py_.resize(n);
  pz_.resize(n);
#pragma omp parallel for schedule(static) num_threads(threads)
  for (std::int64_t i = 0; i < count; ++i) {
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
      m_norm_.resize(n);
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
        m_norm_[i] = 1.0 / h.colwise().norm().minCoeff();  // ||M||_2 for H = R diag(a)
      }
      break;
  }
  {
    std::vector<double> tmp(radius_);
    std::nth_element(tmp.begin(), tmp.begin() + n / 2, tmp.end());
    typical_radius_ = tmp[n / 2];
  }
  if (mode_ == SupportMode::Global) global_inv_r_ = 1.0 / s.radius;
  // Iterates of a projection usually stay within a tenth of h of the start (noise-sized
  // moves); a larger margin only fattens every neighbourhood. Leaving it re-gathers.
  margin_ = 0.1 * typical_radius_;
  static std::atomic<std::uint64_t> next_serial{1};
  serial_ = next_serial.fetch_add(1);

#pragma omp parallel for schedule(static) num_threads(threads)
  for (std::int64_t i = 0; i < count; ++i) {
    centers[i] = Eigen::Vector3d(px_[i], py_[i], pz_[i]);
    if (mode_ != SupportMode::Ellipsoid) extents[i] = Eigen::Vector3d::Constant(radius_[i]);
    extents[i].array() += margin_;  // neighbourhoods gathered at c serve every x within margin_ of c
  }
  index_.build(centers, extents, threads);
  // Store the samples in the index's order: a cell is then a contiguous run of memory.
  {
    const std::vector<std::int32_t>& order = index_.order();
    std::vector<double>* const arrays[] = {&px_, &py_, &pz_, &nx_, &ny_, &nz_, &inv_r2_, &inv_r_, &radius_, &m_norm_, &m_};
    std::vector<double> permuted[11];
    for (int a = 0; a < 11; ++a) permuted[a].resize(arrays[a]->size());
    // One parallel region, independent loops without barriers between them.
#pragma omp parallel num_threads(threads)
    for (int a = 0; a < 11; ++a) {
      if (arrays[a]->empty()) continue;
      const std::vector<double>& v = *arrays[a];
      std::vector<double>& out = permuted[a];
      const std::size_t stride = a == 10 ? 9 : 1;
#pragma omp for schedule(static) nowait
      for (std::int64_t j = 0; j < count; ++j)
        std::copy(&v[stride * order[j]], &v[stride * order[j]] + stride, &out[stride * j]);
    }
    for (int a = 0; a < 11; ++a) arrays[a]->swap(permuted[a]);
  }

  normal_method_ = options.normal_method;
  if (normal_method_ == NormalMethod::Auto)
    normal_method_ = has_normals_ ? NormalMethod::InputNormals : NormalMethod::Covariance;
  if (!has_normals_ && normal_method_ != NormalMethod::Covariance)
    throw InvalidInputError(std::string("PointSetSurface: normal method '") + toString(normal_method_) +
                            "' needs samples with normals");

  const int kernel = options.kernel == Kernel::Wendland ? detail::kWendland
                     : options.kernel == Kernel::Gaussian ? detail::kGaussian
                                                          : detail::kPoly4;
  const int mode = mode_ == SupportMode::Global ? detail::kGlobal
                   : mode_ == SupportMode::PerPoint ? detail::kPerPoint
                                                    : detail::kEllipsoid;
  static const bool avx2 = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
  const detail::Accumulators acc = avx2 ? detail::accumulatorsAvx2(kernel, mode, has_normals_)
                                        : detail::accumulatorsGeneric(kernel, mode, has_normals_);
  accumulators_.value = acc.value;
  accumulators_.gradient = acc.gradient;
  if (options.bias_correction) buildCurvatureField();
}


struct PointSetSurface::Neighborhood {
  std::uint64_t serial = 0;  ///< surface the data belongs to; 0 = nothing gathered
  Eigen::Vector3d center = Eigen::Vector3d::Zero();
  int n = 0;
  std::vector<double> dx, dy, dz;  ///< p_i in local coordinates (not relative to center: results
                                   ///< must not depend on where the neighbourhood was gathered)
  std::vector<double> nx, ny, nz;  ///< normals
  std::vector<double> ir2, ir, rad;  ///< PerPoint: 1/h^2, 1/h; support radius
  std::vector<double> m[9];          ///< Ellipsoid: entry (r, c) of M_i in m[3 r + c]
  void ensure(std::size_t k, bool normals, SupportMode mode) {
    if (dx.size() < k) {
      dx.resize(k), dy.resize(k), dz.resize(k);
      rad.resize(k);
    }
    if (normals && nx.size() < k) nx.resize(k), ny.resize(k), nz.resize(k);
    if (mode == SupportMode::PerPoint && ir2.size() < k) ir2.resize(k), ir.resize(k);
    if (mode == SupportMode::Ellipsoid && m[0].size() < k)
      for (auto& v : m) v.resize(k);
  }
};

PointSetSurface::Neighborhood& PointSetSurface::freshNeighborhood() {
  // Every public query gathers at its own point: the neighbourhood, and with it the order of
  // every sum, then depends on the query alone, so results are identical whichever thread
  // runs it and whatever it ran before. Only the buffers are reused.
  static thread_local Neighborhood nb;
  nb.serial = 0;
  return nb;
}

void PointSetSurface::gather(const Eigen::Vector3d& c, Neighborhood& nb) const {
  nb.center = c;
  nb.serial = serial_;
  int k = 0;
  const double margin = margin_;
  index_.forEachRange(c, [&](std::uint32_t first, std::uint32_t last) {
    nb.ensure(static_cast<std::size_t>(k) + (last - first) + 1, has_normals_, mode_);
    // Branch-free filter: every candidate is written at slot k, and k advances only when it
    // passes, so the unpredictable accept/reject costs no mispredictions.
    for (std::uint32_t i = first; i < last; ++i) {
      const double dx = px_[i] - c.x(), dy = py_[i] - c.y(), dz = pz_[i] - c.z();
      bool pass;
      if (mode_ == SupportMode::Ellipsoid) {
        const double* mi = &m_[9 * i];
        const double a = mi[0] * dx + mi[1] * dy + mi[2] * dz;
        const double b = mi[3] * dx + mi[4] * dy + mi[5] * dz;
        const double e = mi[6] * dx + mi[7] * dy + mi[8] * dz;
        const double lim = 1.0 + margin * m_norm_[i];
        pass = a * a + b * b + e * e < lim * lim;
        for (int j = 0; j < 9; ++j) nb.m[j][k] = mi[j];
      } else {
        const double lim = radius_[i] + margin;
        pass = dx * dx + dy * dy + dz * dz < lim * lim;
        if (mode_ == SupportMode::PerPoint) {
          nb.ir2[k] = inv_r2_[i];
          nb.ir[k] = inv_r_[i];
        }
      }
      nb.dx[k] = px_[i];
      nb.dy[k] = py_[i];
      nb.dz[k] = pz_[i];
      nb.rad[k] = radius_[i];
      if (has_normals_) {
        nb.nx[k] = nx_[i];
        nb.ny[k] = ny_[i];
        nb.nz[k] = nz_[i];
      }
      k += pass ? 1 : 0;
    }
  });
  nb.n = k;
}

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


}  // namespace

SurfaceEvaluation PointSetSurface::evaluateImpl(const Neighborhood& nb, const Eigen::Vector3d& x, bool grad) const {
  SurfaceEvaluation e;
  detail::NeighborView v;
  v.n = nb.n;
  v.px = nb.dx.data(), v.py = nb.dy.data(), v.pz = nb.dz.data();
  if (has_normals_) v.nx = nb.nx.data(), v.ny = nb.ny.data(), v.nz = nb.nz.data();
  v.rad = nb.rad.data();
  if (mode_ == SupportMode::PerPoint) v.ir2 = nb.ir2.data(), v.ir = nb.ir.data();
  if (mode_ == SupportMode::Ellipsoid)
    for (int j = 0; j < 9; ++j) v.m[j] = nb.m[j].data();
  v.global_ir2 = global_inv_r2_;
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
  int k = 0;
  Eigen::Vector3d nrm;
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
      k = 0;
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
  e.status = (options_.off_center_limit && !(e.off_center < 1.0 - options_.off_center_epsilon))
                 ? PointStatus::OffCenter
                 : PointStatus::Ok;
  if (!grad) return e;

  // grad f = J_c^T n - n + J_n^T (c - x)   (math.md section 5), from one more pass that
  // contracts the derivative sums with the frame just found (twelve sums instead of ~60).
  detail::GradientFrame f;
  const int l1 = (k + 1) % 3, l2 = (k + 2) % 3;
  const Eigen::Vector3d cperp = c - nrm * nrm.dot(c);
  Eigen::Map<Eigen::Vector3d>(f.c) = c;
  Eigen::Map<Eigen::Vector3d>(f.n) = nrm;
  switch (normal_method_) {
    case NormalMethod::OrientedAverage:  // J_n = (I - n n^T) sum n_i grad w_i^T / |m|
      f.un = 1.0, f.a1 = 1.0;
      Eigen::Map<Eigen::Vector3d>(f.e1) = cperp;
      break;
    case NormalMethod::InputNormals:  // d_j N = sum d_j w_i n_i n_i^T (d_j of tr(N) I - N: the negative)
      f.un = 1.0;
      break;
    default:  // d_j C = sum d_j w_i u_i u_i^T, u_i = p_i - c (centroid) or p_i - x (query)
      f.shift = options_.covariance_center == CovarianceCenter::Centroid ? 1.0 : 0.0;
      break;
  }
  if (normal_method_ != NormalMethod::OrientedAverage) {
    Eigen::Map<Eigen::Vector3d>(f.e1) = eig.vectors.col(l1);
    Eigen::Map<Eigen::Vector3d>(f.e2) = eig.vectors.col(l2);
  }
  detail::GradientSums gs;
  accumulators_.gradient(v, x.x(), x.y(), x.z(), f, gs);
  const Eigen::Vector3d G(gs.G[0], gs.G[1], gs.G[2]), T(gs.T[0], gs.T[1], gs.T[2]);
  const Eigen::Vector3d P1(gs.P1[0], gs.P1[1], gs.P1[2]), P2(gs.P2[0], gs.P2[1], gs.P2[2]);
  const Eigen::Vector3d JcTn = (T - G * c.dot(nrm)) / W;
  Eigen::Vector3d JnTc = Eigen::Vector3d::Zero();
  if (normal_method_ == NormalMethod::OrientedAverage) {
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
      Eigen::Vector3d proj = normal_method_ == NormalMethod::InputNormals ? Eigen::Vector3d(-P[q]) : P[q];
      if (normal_method_ != NormalMethod::InputNormals && options_.covariance_center == CovarianceCenter::Query)
        proj -= el * S.dot(nrm) + nrm * el.dot(S);  // d_j C_x has -(e_j S^T + S e_j^T)
      JnTc += proj * (el.dot(c) / gap);
      div += proj.dot(el) / gap;
    }
    e.normal_divergence = div;
  }
  e.gradient = JcTn - nrm + JnTc;
  return e;
}

SurfaceEvaluation PointSetSurface::evaluateLocal(const Eigen::Vector3d& xl, bool with_gradient, Neighborhood& nb) const {
  if (!xl.allFinite()) {
    SurfaceEvaluation e;
    e.status = PointStatus::InvalidInput;
    return e;
  }
  if (nb.serial != serial_ || (xl - nb.center).squaredNorm() > margin_ * margin_) gather(xl, nb);
  return evaluateImpl(nb, xl, with_gradient);
}

SurfaceEvaluation PointSetSurface::evaluate(const Eigen::Vector3d& x, bool with_gradient) const {
  Neighborhood& nb = freshNeighborhood();
  SurfaceEvaluation e = evaluateLocal(x - origin_, with_gradient, nb);
  e.centroid += origin_;
  return e;
}

SurfaceCurvature PointSetSurface::curvatureLocal(const Eigen::Vector3d& xl, const SurfaceEvaluation& e,
                                                 Neighborhood& nb) const {
  SurfaceCurvature out;
  if (!e.defined() || !e.gradient.allFinite()) return out;
  const double gn = e.gradient.norm();
  if (!(gn > 1e-12)) return out;
  const Eigen::Vector3d nu = e.gradient / gn;
  Eigen::Vector3d t[2];
  orthonormalFrame(nu, t[0], t[1]);
  // Forward differences of the analytic gradient along the tangent plane give H t_a to
  // O(delta) = 1e-3 h relative accuracy; only the tangential block of the Hessian enters the
  // shape operator, so two gradients suffice (six for the full central-difference Hessian).
  const double delta = options_.curvature_step * e.scale;
  Eigen::Vector3d Ht[2];
  for (int a = 0; a < 2; ++a) {
    const SurfaceEvaluation ep = evaluateLocal(xl + delta * t[a], true, nb);
    if (!ep.defined()) return out;
    Ht[a] = (ep.gradient - e.gradient) / delta;
  }
  // Level set of F = -f (F grows along n): shape operator W_ab = t_a^T H_F t_b / |grad F|.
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
  Neighborhood& nb = freshNeighborhood();
  const SurfaceEvaluation e = evaluateLocal(xl, true, nb);
  SurfaceCurvature c = curvatureLocal(xl, e, nb);
  if (c.status == PointStatus::Ok && e.status == PointStatus::OffCenter) c.status = PointStatus::OffCenter;
  if (!e.defined()) c.status = e.status;
  return c;
}

void PointSetSurface::buildCurvatureField() {
  // Estimates at every eighth stored sample: the index order is spatial, so the subset is
  // spread evenly, and a 3 x 3 x 3 block of support-sized cells still holds dozens of them.
  constexpr std::size_t stride = 8;
  const std::int64_t m = static_cast<std::int64_t>((n_ + stride - 1) / stride);
  std::vector<Eigen::Vector3d> pos(m), nor(m, Eigen::Vector3d::Zero());
  std::vector<double> mean(m, kNaN);
  const int threads = detail::threadCount(options_.threads);
#pragma omp parallel num_threads(threads)
  {
    Neighborhood nb;
#pragma omp for schedule(dynamic, 256)
    for (std::int64_t j = 0; j < m; ++j) {
      const std::size_t i = static_cast<std::size_t>(j) * stride;
      pos[j] = Eigen::Vector3d(px_[i], py_[i], pz_[i]);
      nb.serial = 0;  // gathered at the sample itself: independent of the thread's history
      const SurfaceEvaluation e = evaluateLocal(pos[j], true, nb);
      // The tangential divergence of the frame normal is twice the mean curvature (math.md 5).
      if (e.defined() && std::isfinite(e.normal_divergence)) {
        mean[j] = 0.5 * e.normal_divergence;
        nor[j] = e.normal;
      }
    }
  }
  auto field = std::make_shared<detail::CurvatureField>();
  field->build(pos, nor, mean, typical_radius_, threads);
  curvature_field_ = field;
}

Eigen::Vector3d PointSetSurface::meanCurvatureVector(const Eigen::Vector3d& x) const {
  if (!curvature_field_) return Eigen::Vector3d::Constant(kNaN);
  return curvature_field_->at(x - origin_);
}

}  // namespace pss
