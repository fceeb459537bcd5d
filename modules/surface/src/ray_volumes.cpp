// RayIntersection, stage 1: the sample volumes (supports cut by their slabs, seed 8.4 /
// math.md section 4), their hierarchy, and the ray's interval through one volume or a leaf.
#include <pss/common/detail/util.h>
#include "pss/surface/ray_intersection.h"

#include <pss/common/exceptions.h>

#include <Eigen/Eigenvalues>
#include <Eigen/LU>

#include <omp.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

namespace pss {

using detail::formatNumber;

RayIntersection::RayIntersection(PointSetSurface::ConstPtr surface, const RayIntersectionOptions& o)
    : surface_(std::move(surface)), options_(o) {
  const char* fn = "RayIntersection: ";
  if (!surface_) throw InvalidInputError(std::string(fn) + "the surface is null");
  if (!(o.tolerance > 0.0))
    throw InvalidInputError(fn + std::string("tolerance = ") + formatNumber(o.tolerance) + " must be positive");
  if (o.max_iterations < 1)
    throw InvalidInputError(fn + std::string("max_iterations = ") + std::to_string(o.max_iterations) +
                            " must be at least 1");
  if (!(o.min_cosine >= 0.0 && o.min_cosine < 1.0))
    throw InvalidInputError(fn + std::string("min_cosine = ") + formatNumber(o.min_cosine) + " must be in [0, 1)");
  if (!(o.segment_slack >= 0.0) || !std::isfinite(o.segment_slack))
    throw InvalidInputError(fn + std::string("segment_slack = ") + formatNumber(o.segment_slack) + " must be >= 0");
  if (!(o.slab_margin >= 0.0) || !std::isfinite(o.slab_margin))
    throw InvalidInputError(fn + std::string("slab_margin = ") + formatNumber(o.slab_margin) + " must be >= 0");
  if (!(o.kappa > 0.0 && o.kappa <= 1.0))
    throw InvalidInputError(fn + std::string("kappa = ") + formatNumber(o.kappa) + " must be in (0, 1]");
  if (!(o.march_step > 0.0 && o.march_step <= 0.5))
    throw InvalidInputError(fn + std::string("march_step = ") + formatNumber(o.march_step) + " must be in (0, 0.5]");
  if (!(o.safeguard_step > 0.0 && o.safeguard_step <= 0.5))
    throw InvalidInputError(fn + std::string("safeguard_step = ") + formatNumber(o.safeguard_step) + " must be in (0, 0.5]");
  if (!(o.entry_step > 0.0 && o.entry_step <= 0.5))
    throw InvalidInputError(fn + std::string("entry_step = ") + formatNumber(o.entry_step) + " must be in (0, 0.5]");
  if (o.max_steps < 1)
    throw InvalidInputError(fn + std::string("max_steps = ") + std::to_string(o.max_steps) + " must be at least 1");
  if (o.leaf_size < 1)
    throw InvalidInputError(fn + std::string("leaf_size = ") + std::to_string(o.leaf_size) + " must be at least 1");
  if (!std::isfinite(o.t_min) || !(o.t_max >= o.t_min))
    throw InvalidInputError(fn + std::string("[t_min, t_max] = [") + formatNumber(o.t_min) + ", " +
                            formatNumber(o.t_max) + "] must be a range with a finite start");
  if (!(o.grid_cell > 0.0) || !std::isfinite(o.grid_cell))
    throw InvalidInputError(fn + std::string("grid_cell = ") + formatNumber(o.grid_cell) + " must be positive");
  if (o.threads < 0)
    throw InvalidInputError(fn + std::string("threads = ") + std::to_string(o.threads) + " must be >= 0");
  const PointSetSurface& s = *surface_;
  if (o.method == RayOperator::SphereTracing && s.normalMethod() == NormalMethod::Covariance)
    throw InvalidInputError(std::string(fn) +
                            "sphere tracing needs consistently oriented normals (samples with normals and the "
                            "normals or oriented normal method), the surface uses covariance normals");

  gradient_step_ = std::sqrt(o.tolerance);
  const PointSetSurface::SampleArrays sa = s.samples();
  const std::size_t n = sa.size;
  slabs_ = sa.hasNormals() && o.use_slabs;
  ellipsoids_ = sa.mode == SupportMode::Ellipsoid;

  // Slab half-thickness (section 4): the largest height of a support neighbour over the
  // sample's tangent plane, plus a margin for the sagitta between samples and for noise.
  tau_.assign(n, 0.0);
  if (slabs_) {
#pragma omp parallel for schedule(dynamic, 256)
    for (std::int64_t ii = 0; ii < static_cast<std::int64_t>(n); ++ii) {
      const std::size_t i = static_cast<std::size_t>(ii);
      const Eigen::Vector3d p(sa.px[i], sa.py[i], sa.pz[i]);
      const Eigen::Vector3d nn(sa.nx[i], sa.ny[i], sa.nz[i]);
      const double r = sa.radius[i];
      const double* m = ellipsoids_ ? &sa.inverse_transform[9 * i] : nullptr;
      double tau = 0.0;
      s.index().forEachRange(p, [&](std::uint32_t first, std::uint32_t last) {
        for (std::uint32_t j = first; j < last; ++j) {
          const double dx = sa.px[j] - p.x(), dy = sa.py[j] - p.y(), dz = sa.pz[j] - p.z();
          bool inside;
          if (m) {
            const double a = m[0] * dx + m[1] * dy + m[2] * dz;
            const double b = m[3] * dx + m[4] * dy + m[5] * dz;
            const double c = m[6] * dx + m[7] * dy + m[8] * dz;
            inside = a * a + b * b + c * c < 1.0;
          } else {
            inside = dx * dx + dy * dy + dz * dz < r * r;
          }
          if (inside) tau = std::max(tau, std::abs(nn.x() * dx + nn.y() * dy + nn.z() * dz));
        }
      });
      tau_[i] = tau + o.slab_margin * r;
    }
  }

  // Bounding boxes of the volumes.
  std::vector<Eigen::Vector3d> lo(n), hi(n);
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d p(sa.px[i], sa.py[i], sa.pz[i]);
    const double r = sa.radius[i];
    Eigen::Vector3d ext = Eigen::Vector3d::Constant(r);
    if (ellipsoids_) {
      Eigen::Matrix3d m;
      for (int a = 0; a < 3; ++a)
        for (int b = 0; b < 3; ++b) m(a, b) = sa.inverse_transform[9 * i + 3 * a + b];
      ext = m.inverse().rowwise().norm();  // sqrt((H H^T)_kk), math.md section 1
    }
    if (slabs_) {
      // The slab cut of the ball of radius r (which holds the support) is a disc of radius r
      // and half-thickness tau: its box is r sqrt(1 - n_k^2) + tau |n_k| along axis k.
      const Eigen::Vector3d nn(sa.nx[i], sa.ny[i], sa.nz[i]);
      for (int k = 0; k < 3; ++k)
        ext(k) = std::min(ext(k), r * std::sqrt(std::max(0.0, 1.0 - nn(k) * nn(k))) + tau_[i] * std::abs(nn(k)));
    }
    lo[i] = p - ext;
    hi[i] = p + ext;
  }
  // Marching: its step scale, the 10 % quantile of the smallest support half-axes (for an
  // ellipsoid 1 / the largest singular value of M_i = H_i^-1).
  {
    std::vector<double> axis(n);
    for (std::size_t i = 0; i < n; ++i) {
      axis[i] = sa.radius[i];
      if (ellipsoids_) {
        Eigen::Matrix3d m;
        for (int a = 0; a < 3; ++a)
          for (int b = 0; b < 3; ++b) m(a, b) = sa.inverse_transform[9 * i + 3 * a + b];
        const double top = std::sqrt(std::max((m.transpose() * m).eigenvalues().real().maxCoeff(), 0.0));
        if (top > 0.0) axis[i] = std::min(axis[i], 1.0 / top);
      }
    }
    std::nth_element(axis.begin(), axis.begin() + n / 10, axis.end());
    march_scale_ = axis[n / 10];
  }
  bvh_.build(lo, hi, o.leaf_size);
  if (o.use_grid) buildGrid(lo, hi);

  // Volumes in hierarchy order: a leaf's volumes are contiguous.
  const std::vector<std::uint32_t>& order = bvh_.order();
  cx_.resize(n), cy_.resize(n), cz_.resize(n), r2_.resize(n);
  if (slabs_) nx_.resize(n), ny_.resize(n), nz_.resize(n), slab_.resize(n);
  if (ellipsoids_) m_.resize(9 * n);
  for (std::size_t k = 0; k < n; ++k) {
    const std::uint32_t i = order[k];
    cx_[k] = sa.px[i], cy_[k] = sa.py[i], cz_[k] = sa.pz[i];
    r2_[k] = sa.radius[i] * sa.radius[i];
    if (slabs_) nx_[k] = sa.nx[i], ny_[k] = sa.ny[i], nz_[k] = sa.nz[i], slab_[k] = tau_[i];
    if (ellipsoids_) std::copy(&sa.inverse_transform[9 * i], &sa.inverse_transform[9 * i] + 9, &m_[9 * k]);
  }
}

bool RayIntersection::primitiveInterval(std::uint32_t k, const Eigen::Vector3d& o, const Eigen::Vector3d& d,
                                        RayInterval& out) const {
  const double ox = o.x() - cx_[k], oy = o.y() - cy_[k], oz = o.z() - cz_[k];
  double t0, t1, depth;  // depth in [0, 1]: how centrally the ray passes the support
  if (ellipsoids_) {
    // |M (o - p + t d)| <= 1: the ray in the ellipsoid's unit-sphere frame.
    const double* m = &m_[9 * k];
    const double u0 = m[0] * ox + m[1] * oy + m[2] * oz, v0 = m[0] * d.x() + m[1] * d.y() + m[2] * d.z();
    const double u1 = m[3] * ox + m[4] * oy + m[5] * oz, v1 = m[3] * d.x() + m[4] * d.y() + m[5] * d.z();
    const double u2 = m[6] * ox + m[7] * oy + m[8] * oz, v2 = m[6] * d.x() + m[7] * d.y() + m[8] * d.z();
    const double A = v0 * v0 + v1 * v1 + v2 * v2, B = u0 * v0 + u1 * v1 + u2 * v2;
    const double C = u0 * u0 + u1 * u1 + u2 * u2 - 1.0;
    const double disc = B * B - A * C;
    if (!(disc >= 0.0)) return false;
    const double sq = std::sqrt(disc);
    t0 = (-B - sq) / A;
    t1 = (-B + sq) / A;
    depth = disc / A;  // 1 - min_t |M (y(t) - p)|^2
  } else {
    const double B = ox * d.x() + oy * d.y() + oz * d.z();
    const double C = ox * ox + oy * oy + oz * oz - r2_[k];
    const double disc = B * B - C;
    if (!(disc >= 0.0)) return false;
    const double sq = std::sqrt(disc);
    t0 = -B - sq;
    t1 = -B + sq;
    depth = disc / r2_[k];  // 1 - (distance of the ray from p / r)^2
  }
  // Where the ray meets this sample's surface estimate: the middle of the chord, or with a
  // slab its mid-plane (the sample's tangent plane).
  double guess = 0.5 * (t0 + t1);
  if (slabs_) {
    const double dn = nx_[k] * d.x() + ny_[k] * d.y() + nz_[k] * d.z();
    const double hn = nx_[k] * ox + ny_[k] * oy + nz_[k] * oz;
    const double tau = slab_[k];
    if (dn == 0.0) {
      if (std::abs(hn) > tau) return false;
    } else {
      double a = (-tau - hn) / dn, b = (tau - hn) / dn;
      if (a > b) std::swap(a, b);
      t0 = std::max(t0, a);
      t1 = std::min(t1, b);
      guess = -hn / dn;
    }
  }
  t0 = std::max(t0, options_.t_min);
  t1 = std::min(t1, options_.t_max);
  if (!(t0 <= t1)) return false;
  out.t_in = t0;
  out.t_out = t1;
  out.weight = depth * depth;
  out.guess = std::min(std::max(guess, t0), t1);
  return true;
}

namespace {

/** Sphere (and slab) intervals of n volumes: the arithmetic of RayIntersection::primitiveInterval
 *  without branches, so that the loops vectorise (built for AVX2 and baseline, picked at load
 *  time). Writes t0 > t1 for volumes the ray misses. */
__attribute__((target_clones("avx2", "default"))) void sphereSlabIntervals(
    int n, const double* cx, const double* cy, const double* cz, const double* r2, const double* nx,
    const double* ny, const double* nz, const double* tau, double o0, double o1, double o2, double d0, double d1,
    double d2, double* t0, double* t1, double* guess, double* weight) {
  const double inf = std::numeric_limits<double>::infinity();
  for (int j = 0; j < n; ++j) {
    const double ox = o0 - cx[j], oy = o1 - cy[j], oz = o2 - cz[j];
    const double B = ox * d0 + oy * d1 + oz * d2;
    const double disc = B * B - (ox * ox + oy * oy + oz * oz - r2[j]);
    const double sq = std::sqrt(std::max(disc, 0.0));
    const double depth = disc / r2[j];
    t0[j] = disc >= 0.0 ? -B - sq : inf;
    t1[j] = disc >= 0.0 ? -B + sq : -inf;
    guess[j] = -B;
    weight[j] = depth * depth;
  }
  if (!nx) return;
  for (int j = 0; j < n; ++j) {
    const double ox = o0 - cx[j], oy = o1 - cy[j], oz = o2 - cz[j];
    const double dn = nx[j] * d0 + ny[j] * d1 + nz[j] * d2;
    const double hn = nx[j] * ox + ny[j] * oy + nz[j] * oz;
    // A ray parallel to the slab is inside it for all t or for none (case analysis of
    // primitiveInterval); otherwise the slab gives [lo, hi].
    const double inv = 1.0 / (dn == 0.0 ? 1.0 : dn);
    const double a = (-tau[j] - hn) * inv, b = (tau[j] - hn) * inv;
    const bool outside = std::abs(hn) > tau[j];
    const double lo = dn == 0.0 ? (outside ? inf : -inf) : std::min(a, b);
    const double hi = dn == 0.0 ? (outside ? -inf : inf) : std::max(a, b);
    t0[j] = std::max(t0[j], lo);
    t1[j] = std::min(t1[j], hi);
    guess[j] = dn == 0.0 ? guess[j] : -hn * inv;
  }
}

}  // namespace

int RayIntersection::leafIntervals(std::uint32_t first, std::uint32_t count, const Eigen::Vector3d& o,
                                   const Eigen::Vector3d& d, RayInterval* out) const {
  double t0[kLeafBatch], t1[kLeafBatch], guess[kLeafBatch], weight[kLeafBatch];
  const int n = static_cast<int>(count);
  sphereSlabIntervals(n, &cx_[first], &cy_[first], &cz_[first], &r2_[first], slabs_ ? &nx_[first] : nullptr,
                      slabs_ ? &ny_[first] : nullptr, slabs_ ? &nz_[first] : nullptr,
                      slabs_ ? &slab_[first] : nullptr, o.x(), o.y(), o.z(), d.x(), d.y(), d.z(), t0, t1, guess,
                      weight);
  const double tmin = options_.t_min, tmax = options_.t_max;
  int m = 0;
  for (int j = 0; j < n; ++j) {
    const double a = std::max(t0[j], tmin), b = std::min(t1[j], tmax);
    if (!(a <= b)) continue;
    out[m].t_in = a;
    out[m].t_out = b;
    out[m].weight = weight[j];
    out[m].guess = std::min(std::max(guess[j], a), b);
    ++m;
  }
  return m;
}

}  // namespace pss
