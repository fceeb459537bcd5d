// PointSetSurface construction: validation, the samples in local coordinates and in the
// support index's order, and the public read-only view of them.
#include <pss/common/detail/util.h>
#include "pss/surface/point_set_surface.h"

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

using detail::formatNumber;

// Validates the samples and options (in the order of the messages users see) and returns
// the origin of the local frame: the box centre, which keeps sums well conditioned for
// far-from-origin scans.
Eigen::Vector3d checkedOrigin(const SurfaceSamples& s, const SurfaceOptions& options) {
  const std::size_t n = s.positions.size();
  if (n == 0) throw InvalidInputError("PointSetSurface: the sample set is empty");
  if (options.min_neighbors < 0)
    throw InvalidInputError("PointSetSurface: min_neighbors = " + std::to_string(options.min_neighbors) +
                            " must be at least 1 (or 0: automatic)");
  if (!(options.off_center_epsilon >= 0.0 && options.off_center_epsilon < 1.0))
    throw InvalidInputError("PointSetSurface: off_center_epsilon = " + formatNumber(options.off_center_epsilon) +
                            " must be in [0, 1)");
  if (!(options.min_valid_weight >= 0.0 && std::isfinite(options.min_valid_weight)))
    throw InvalidInputError("PointSetSurface: min_valid_weight = " + formatNumber(options.min_valid_weight) +
                            " must be finite and not negative");
  if (!(options.curvature_step > 0.0))
    throw InvalidInputError("PointSetSurface: curvature_step = " + formatNumber(options.curvature_step) +
                            " must be positive");
  const SurfaceFrame& frame = options.frame;
  if (n < 3 && !frame.enabled)
    throw InvalidInputError("PointSetSurface: need at least 3 samples, got " + std::to_string(n));
  for (std::size_t i = 0; i < n; ++i)
    if (!s.positions[i].allFinite())
      throw InvalidInputError("PointSetSurface: sample " + std::to_string(i) + " has a non-finite coordinate");
  if (!s.normals.empty() && s.normals.size() != n)
    throw InvalidInputError("PointSetSurface: " + std::to_string(s.normals.size()) + " normals for " +
                            std::to_string(n) + " samples");
  Eigen::Vector3d lo = s.positions[0], hi = s.positions[0];
  for (const auto& p : s.positions) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  if (frame.enabled) {
    // A part of a larger set: the whole set's frame, whose checks were the caller's.
    if (s.mode == SupportMode::Ellipsoid)
      throw InvalidInputError("PointSetSurface: a frame (tile) needs global or per-point supports, not ellipsoids");
    if (!((lo.array() >= frame.lo.array()).all() && (hi.array() <= frame.hi.array()).all()))
      throw InvalidInputError("PointSetSurface: a sample lies outside the frame's bounding box");
    if (!(frame.typical_radius > 0.0 && frame.min_radius > 0.0 && frame.min_radius <= frame.typical_radius &&
          frame.typical_radius <= frame.max_radius && std::isfinite(frame.max_radius)))
      throw InvalidInputError("PointSetSurface: the frame's radii must satisfy 0 < min <= typical <= max < inf");
    return 0.5 * (frame.lo + frame.hi);
  }
  const Eigen::Vector3d origin = 0.5 * (lo + hi);
  const double diag = (hi - lo).norm();
  if (!(diag > 0.0))
    throw InvalidInputError("PointSetSurface: all " + std::to_string(n) + " samples are identical");
  {
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (const auto& p : s.positions) mean += p - origin;
    mean /= double(n);
    Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
    for (const auto& p : s.positions) {
      const Eigen::Vector3d d = p - origin - mean;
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
  return origin;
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
  origin_ = checkedOrigin(s, options);
  const std::size_t n = s.positions.size();
  n_ = n;
  mode_ = s.mode;
  has_normals_ = !s.normals.empty();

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
  storeSupports(s, extents);
  if (options.frame.enabled) {
    typical_radius_ = options.frame.typical_radius;
    for (std::size_t i = 0; i < n; ++i)
      if (!(radius_[i] >= options.frame.min_radius && radius_[i] <= options.frame.max_radius))
        throw InvalidInputError("PointSetSurface: the radius of sample " + std::to_string(i) +
                                " lies outside the frame's radii");
  } else {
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
  if (options.frame.enabled) {
    SupportIndex::Frame f;
    f.lo = options.frame.lo - origin_;  // = the smallest centre of the whole set (rounding is monotone)
    f.hi = options.frame.hi - origin_;
    f.min_extent = options.frame.min_radius + margin_;
    f.max_extent = options.frame.max_radius + margin_;
    index_.build(centers, extents, threads, &f);
  } else {
    index_.build(centers, extents, threads);
  }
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

  // The domain: the thesis's union of the supports (T8 8.2) for ellipsoids, whose supports are
  // fitted to the data and bounded by the off-center limit; spherical supports overreach at
  // boundaries and need several samples (the rule of MeshLab's APSS); so does variant (a).
  if (options_.min_neighbors == 0)
    options_.min_neighbors = mode_ == SupportMode::Ellipsoid && normal_method_ != NormalMethod::Covariance ? 1 : 4;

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
  accumulators_.quadric = acc.quadric;
  // II of the bias correction comes from the sample normals where there are any; the
  // smoothed field serves spherical supports without them (math.md 2b).
  if (options.bias_correction && !has_normals_ && mode_ != SupportMode::Ellipsoid) {
    if (options.frame.enabled)
      throw InvalidInputError("PointSetSurface: bias correction without sample normals builds a field from a "
                              "subsample of the whole set, which a frame (tile) cannot reproduce");
    buildCurvatureField();
  }
}

void PointSetSurface::storeSupports(const SurfaceSamples& s, std::vector<Eigen::Vector3d>& extents) {
  const std::size_t n = n_;
  switch (mode_) {
    case SupportMode::Global:
      if (!(s.radius > 0.0) || !std::isfinite(s.radius))
        throw InvalidInputError("PointSetSurface: radius = " + formatNumber(s.radius) + " must be positive and finite");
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
          throw InvalidInputError("PointSetSurface: radius of sample " + std::to_string(i) + " = " + formatNumber(r) +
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
}

}  // namespace pss
