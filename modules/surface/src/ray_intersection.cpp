#include <pss/common/detail/util.h>
#include "pss/surface/ray_intersection.h"

#include <pss/common/exceptions.h>

#include <Eigen/LU>

#include <omp.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <string>

namespace pss {
namespace {

std::string num(double v) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%g", v);
  return buf;
}

/** Per-thread buffers of the traversal (reused, so a ray allocates nothing). */
struct Workspace {
  std::vector<RayInterval> pending;
  std::vector<std::pair<double, double>> crossings;  ///< grid walk: (t, weight) of the run's cell planes
  PointSetSurface::Neighborhood neighborhood;  ///< the surface queries of one ray (or one grid plane)
};

Workspace& workspace() {
  static thread_local Workspace w;
  return w;
}

}  // namespace

RayOperator rayOperatorFromString(const std::string& name) {
  std::string s = name;
  s = detail::toLower(s);
  if (s == "plane" || s == "plane_iteration") return RayOperator::PlaneIteration;
  if (s == "sphere" || s == "sphere_tracing") return RayOperator::SphereTracing;
  if (s == "march" || s == "marching") return RayOperator::Marching;
  throw InvalidInputError("rayOperatorFromString: unknown operator '" + name + "' (expected plane, sphere or march)");
}

const char* toString(RayOperator op) {
  switch (op) {
    case RayOperator::PlaneIteration: return "plane";
    case RayOperator::SphereTracing: return "sphere";
    case RayOperator::Marching: return "march";
  }
  return "unknown";
}

RayIntersection::RayIntersection(PointSetSurface::ConstPtr surface, const RayIntersectionOptions& o)
    : surface_(std::move(surface)), options_(o) {
  const char* fn = "RayIntersection: ";
  if (!surface_) throw InvalidInputError(std::string(fn) + "the surface is null");
  if (!(o.tolerance > 0.0)) throw InvalidInputError(fn + std::string("tolerance = ") + num(o.tolerance) + " must be positive");
  if (o.max_iterations < 1)
    throw InvalidInputError(fn + std::string("max_iterations = ") + std::to_string(o.max_iterations) +
                            " must be at least 1");
  if (!(o.min_cosine >= 0.0 && o.min_cosine < 1.0))
    throw InvalidInputError(fn + std::string("min_cosine = ") + num(o.min_cosine) + " must be in [0, 1)");
  if (!(o.segment_slack >= 0.0) || !std::isfinite(o.segment_slack))
    throw InvalidInputError(fn + std::string("segment_slack = ") + num(o.segment_slack) + " must be >= 0");
  if (!(o.slab_margin >= 0.0) || !std::isfinite(o.slab_margin))
    throw InvalidInputError(fn + std::string("slab_margin = ") + num(o.slab_margin) + " must be >= 0");
  if (!(o.kappa > 0.0 && o.kappa <= 1.0))
    throw InvalidInputError(fn + std::string("kappa = ") + num(o.kappa) + " must be in (0, 1]");
  if (!(o.march_step > 0.0 && o.march_step <= 0.5))
    throw InvalidInputError(fn + std::string("march_step = ") + num(o.march_step) + " must be in (0, 0.5]");
  if (o.max_steps < 1)
    throw InvalidInputError(fn + std::string("max_steps = ") + std::to_string(o.max_steps) + " must be at least 1");
  if (o.leaf_size < 1)
    throw InvalidInputError(fn + std::string("leaf_size = ") + std::to_string(o.leaf_size) + " must be at least 1");
  if (!std::isfinite(o.t_min) || !(o.t_max >= o.t_min))
    throw InvalidInputError(fn + std::string("[t_min, t_max] = [") + num(o.t_min) + ", " + num(o.t_max) +
                            "] must be a range with a finite start");
  if (!(o.grid_cell > 0.0) || !std::isfinite(o.grid_cell))
    throw InvalidInputError(fn + std::string("grid_cell = ") + num(o.grid_cell) + " must be positive");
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

void RayIntersection::buildGrid(const std::vector<Eigen::Vector3d>& lo, const std::vector<Eigen::Vector3d>& hi) {
  const PointSetSurface& s = *surface_;
  const PointSetSurface::SampleArrays sa = s.samples();
  const std::size_t n = sa.size;
  Eigen::Vector3d blo = lo[0], bhi = hi[0];
  for (std::size_t i = 0; i < n; ++i) blo = blo.cwiseMin(lo[i]), bhi = bhi.cwiseMax(hi[i]);
  // A pad far above rounding and far below any cell: flags stay conservative.
  const double pad = 1e-9 * std::max((bhi - blo).norm(), 1e-300);
  blo.array() -= pad;
  bhi.array() += pad;
  const Eigen::Vector3d ext = bhi - blo;
  double cell = options_.grid_cell * s.typicalRadius();
  auto count = [&](double c) {
    double total = 1.0;
    for (int k = 0; k < 3; ++k) total *= std::floor(ext(k) / c) + 1.0;
    return total;
  };
  while (count(cell) > double(1 << 25)) cell *= 1.25;
  grid_cell_ = cell;
  grid_origin_ = blo;
  for (int k = 0; k < 3; ++k) grid_dims_[k] = static_cast<std::int64_t>(std::floor(ext(k) / cell)) + 1;
  const std::int64_t nx = grid_dims_[0], ny = grid_dims_[1];
  grid_.assign(static_cast<std::size_t>(nx * ny * grid_dims_[2]), 0u);
  // Cells flagged by a support larger than the typical (median) one lie in a sparse region.
  grid_sparse_.assign(grid_.size(), 0);
  const double sparse_radius = 1.1 * s.typicalRadius();
  auto cellOf = [&](double v, int k) {
    const double g = std::floor((v - grid_origin_(k)) / cell);
    return std::min(std::max(static_cast<std::int64_t>(g), std::int64_t(0)), grid_dims_[k] - 1);
  };
  // Flags: the cells of a volume's box that also meet its ball (radius r holds every support)
  // and, with slabs, its slab. Each test is conservative, so every point of a volume lies in
  // a flagged cell.
  const double half = 0.5 * cell;
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d p(sa.px[i], sa.py[i], sa.pz[i]);
    const double r = sa.radius[i] + pad;
    std::int64_t a[3], b[3];
    for (int k = 0; k < 3; ++k) a[k] = cellOf(lo[i](k) - pad, k), b[k] = cellOf(hi[i](k) + pad, k);
    for (std::int64_t z = a[2]; z <= b[2]; ++z)
      for (std::int64_t y = a[1]; y <= b[1]; ++y)
        for (std::int64_t x = a[0]; x <= b[0]; ++x) {
          const Eigen::Vector3d cl = grid_origin_ + cell * Eigen::Vector3d(double(x), double(y), double(z));
          double d2 = 0.0;
          for (int k = 0; k < 3; ++k) {
            const double g = std::max(std::max(cl(k) - p(k), p(k) - (cl(k) + cell)), 0.0);
            d2 += g * g;
          }
          if (d2 > r * r) continue;
          if (slabs_) {
            const Eigen::Vector3d nn(sa.nx[i], sa.ny[i], sa.nz[i]);
            const Eigen::Vector3d cc = cl + Eigen::Vector3d::Constant(half);
            if (std::abs(nn.dot(cc - p)) > tau_[i] + half * nn.cwiseAbs().sum() + pad) continue;
          }
          std::uint32_t& v = grid_[static_cast<std::size_t>((z * ny + y) * nx + x)];
          if (v == 0) v = 1;
          if (sa.radius[i] > sparse_radius) grid_sparse_[static_cast<std::size_t>((z * ny + y) * nx + x)] = 1;
        }
  }
  // Surface planes: in every cell that holds sample centres, (c(x), n(x)) at their centroid.
  std::vector<Eigen::Vector3d> sum;
  std::vector<int> members;
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d p(sa.px[i], sa.py[i], sa.pz[i]);
    std::uint32_t& v = grid_[static_cast<std::size_t>((cellOf(p.z(), 2) * ny + cellOf(p.y(), 1)) * nx + cellOf(p.x(), 0))];
    if (v < 2) {
      v = 2 + static_cast<std::uint32_t>(sum.size());
      sum.push_back(Eigen::Vector3d::Zero());
      members.push_back(0);
    }
    sum[v - 2] += p;
    ++members[v - 2];
  }
  // Where the samples are sparse compared with the cells (supports much larger than the
  // typical one), a run of flagged cells can pass no cell that holds samples and would get no
  // start estimate. Flagged cells without a sample-holding cell in their 3 x 3 x 3 block get a
  // plane of their own, evaluated at the cell centre (on dense samplings there are none).
  const std::size_t sample_planes = sum.size();
  grid_sample_planes_ = sample_planes;
  std::vector<Eigen::Vector3d> at(sum.size());
  for (std::size_t k = 0; k < sum.size(); ++k) at[k] = sum[k] / double(members[k]);
  const std::int64_t nz = grid_dims_[2];
  for (std::int64_t z = 0; z < nz; ++z)
    for (std::int64_t y = 0; y < ny; ++y)
      for (std::int64_t x = 0; x < nx; ++x) {
        std::uint32_t& v = grid_[static_cast<std::size_t>((z * ny + y) * nx + x)];
        if (v != 1) continue;
        bool near = false;
        for (std::int64_t dz = -1; dz <= 1 && !near; ++dz)
          for (std::int64_t dy = -1; dy <= 1 && !near; ++dy)
            for (std::int64_t dx = -1; dx <= 1 && !near; ++dx) {
              const std::int64_t xx = x + dx, yy = y + dy, zz = z + dz;
              if (xx < 0 || yy < 0 || zz < 0 || xx >= nx || yy >= ny || zz >= nz) continue;
              const std::uint32_t w = grid_[static_cast<std::size_t>((zz * ny + yy) * nx + xx)];
              near = w >= 2 && w - 2 < sample_planes;
            }
        if (near) continue;
        v = 2 + static_cast<std::uint32_t>(at.size());
        at.push_back(grid_origin_ + cell * Eigen::Vector3d(double(x) + 0.5, double(y) + 0.5, double(z) + 0.5));
      }
  grid_plane_.assign(7 * at.size(), 0.0);
  const int threads = detail::threadCount(options_.threads);
#pragma omp parallel for schedule(dynamic, 256) num_threads(threads)
  for (std::int64_t k = 0; k < static_cast<std::int64_t>(at.size()); ++k) {
    // A fresh neighbourhood per cell: the planes do not depend on the thread count.
    PointSetSurface::Neighborhood& nb = workspace().neighborhood;
    nb.clear();
    const SurfaceEvaluation e = s.evaluateLocal(at[k], false, nb);
    if (!e.defined()) continue;  // zero normal: the cell gives no estimate
    for (int j = 0; j < 3; ++j) grid_plane_[7 * k + j] = e.centroid(j), grid_plane_[7 * k + 3 + j] = e.normal(j);
    grid_plane_[7 * k + 6] = e.scale;  // the local support radius: sparse regions have larger planes
  }
}

template <typename Segment>
void RayIntersection::walkGrid(const Eigen::Vector3d& o, const Eigen::Vector3d& d, Segment&& on_segment) const {
  if (grid_.empty()) return;
  const double cell = grid_cell_;
  // The ray within the grid's box and [t_min, t_max].
  double t0 = options_.t_min, t1 = options_.t_max;
  double inv[3];
  for (int k = 0; k < 3; ++k) {
    const double lo = grid_origin_(k), hi = lo + double(grid_dims_[k]) * cell;
    inv[k] = 1.0 / d(k);
    if (d(k) == 0.0) {
      if (!(o(k) >= lo && o(k) <= hi)) return;
      continue;
    }
    double a = (lo - o(k)) * inv[k], b = (hi - o(k)) * inv[k];
    if (a > b) std::swap(a, b);
    t0 = std::max(t0, a);
    t1 = std::min(t1, b);
  }
  if (!(t0 <= t1)) return;
  // 3-D DDA from the cell of o + t0 d; each cell's parameter range is [t_enter, t_exit).
  const Eigen::Vector3d start = o + t0 * d;
  std::int64_t idx[3], step[3];
  double next[3];
  for (int k = 0; k < 3; ++k) {
    const double g = std::floor((start(k) - grid_origin_(k)) / cell);
    idx[k] = std::min(std::max(static_cast<std::int64_t>(g), std::int64_t(0)), grid_dims_[k] - 1);
    step[k] = d(k) > 0.0 ? 1 : d(k) < 0.0 ? -1 : 0;
    next[k] = step[k] == 0 ? std::numeric_limits<double>::infinity()
                           : (grid_origin_(k) + double(idx[k] + (step[k] > 0 ? 1 : 0)) * cell - o(k)) * inv[k];
  }
  const std::int64_t nx = grid_dims_[0], ny = grid_dims_[1];
  const double h = surface_->typicalRadius();
  bool in_run = false;
  double run_in = 0.0;
  std::vector<std::pair<double, double>>& crossings = workspace().crossings;
  // A run of flagged cells is a segment. The ray crosses its cells' planes (c, n) at t_k,
  // weights w_k = (1 - (distance of the ray from c / h_c)^2)^2 |n^T d| (h_c the local support
  // radius at c); a run can hold a front
  // and a back sheet (a chord shorter than the supports), so the start estimate is the
  // weighted mean of the crossings within h / 2 of the first one of weight >= 0.1 (weight 0,
  // no estimate, when there is none: a ray passing the planes far or at a grazing angle).
  // (A threshold relative to the largest weight was measured ~25 % slower, with fewer hits.)
  // A run through a sparse region (a cell flagged by a support of more than 1.1 times the
  // typical radius) is marked sparse: skip_far_runs does not apply to it, and without an
  // estimate it goes to the hierarchy, whose per-sample estimates do not depend on the cells.
  bool sparse_run = false;
  auto emit = [&](double a, double b) {
    RayInterval seg{a, b, a, 0.0, sparse_run};
    double first = std::numeric_limits<double>::infinity();
    for (const auto& c : crossings)
      if (c.second >= 0.1) first = std::min(first, c.first);
    if (std::isfinite(first)) {
      double wt = 0.0;
      for (const auto& c : crossings)
        if (c.first < first + 0.5 * h) seg.weight += c.second, wt += c.second * c.first;
      seg.guess = std::min(std::max(wt / seg.weight, a), b);
    }
    return on_segment(seg);
  };
  double t_enter = t0;
  while (true) {
    const int axis = next[0] <= next[1] ? (next[0] <= next[2] ? 0 : 2) : (next[1] <= next[2] ? 1 : 2);
    const std::size_t cell_index = static_cast<std::size_t>((idx[2] * ny + idx[1]) * nx + idx[0]);
    const std::uint32_t v = grid_[cell_index];
    if (v != 0) {
      if (!in_run) {
        in_run = true;
        run_in = t_enter;
        crossings.clear();
        sparse_run = false;
      }
      sparse_run = sparse_run || grid_sparse_[cell_index] != 0;
      if (v >= 2) {
        const double* pl = &grid_plane_[7 * static_cast<std::size_t>(v - 2)];
        const double dn = pl[3] * d.x() + pl[4] * d.y() + pl[5] * d.z();
        const double vx = pl[0] - o.x(), vy = pl[1] - o.y(), vz = pl[2] - o.z();
        const double along = vx * d.x() + vy * d.y() + vz * d.z();
        // Distance of the ray from the plane's centre in units of its local support radius
        // (not the typical one: where samples are sparse the radii, and the gaps between cells
        // holding samples, are larger).
        const double q = (vx * vx + vy * vy + vz * vz - along * along) / (pl[6] * pl[6]);
        if (std::abs(dn) > 1e-3 && pl[6] > 0.0 && q < 1.0)
          crossings.emplace_back((pl[3] * vx + pl[4] * vy + pl[5] * vz) / dn, (1.0 - q) * (1.0 - q) * std::abs(dn));
      }
    } else if (in_run) {
      in_run = false;
      if (emit(run_in, t_enter)) return;
    }
    const double t_exit = std::max(std::min(next[axis], t1), t_enter);
    if (next[axis] >= t1) break;  // the ray ends in this cell
    idx[axis] += step[axis];
    if (idx[axis] < 0 || idx[axis] >= grid_dims_[axis]) break;
    next[axis] = (grid_origin_(axis) + double(idx[axis] + (step[axis] > 0 ? 1 : 0)) * cell - o(axis)) * inv[axis];
    t_enter = t_exit;
  }
  if (in_run) emit(run_in, std::max(t1, run_in));
}

template <typename Segment>
void RayIntersection::traverse(const Eigen::Vector3d& o, const Eigen::Vector3d& d, Segment&& on_segment) const {
  const std::vector<BoundingVolumeHierarchy::Node>& nodes = bvh_.nodes();
  if (nodes.empty()) return;
  const float of[3] = {static_cast<float>(o.x()), static_cast<float>(o.y()), static_cast<float>(o.z())};
  float inv[3];
  for (int k = 0; k < 3; ++k) inv[k] = 1.0f / static_cast<float>(d(k));  // +-inf for a zero component
  // The float box test is only a filter: widen its range a little so rounding never drops a box.
  const float fmin = static_cast<float>(options_.t_min) - 1e-4f * (1.0f + std::abs(static_cast<float>(options_.t_min)));
  const float fmax = std::isfinite(options_.t_max) ? static_cast<float>(options_.t_max) * 1.0001f + 1e-4f
                                                   : std::numeric_limits<float>::infinity();
  // Front to back: a depth-first stack that opens the nearer child first. Every volume not
  // yet met starts at or after the smallest box entry on the stack (kept per entry as the
  // minimum of it and everything below), so a merged group of intervals that ends before
  // that bound is complete, and the frontmost left. (A heap ordered by entry opens fewer
  // boxes but costs more per box; measured ~30 % slower.)
  Workspace& w = workspace();
  std::vector<RayInterval>& pending = w.pending;  // sorted by t_in
  pending.clear();
  float t_root;
  if (!BoundingVolumeHierarchy::intersect(nodes[0], of, inv, fmin, fmax, t_root)) return;
  // Depth-first stack, nearer child on top; each entry also carries the smallest entry
  // parameter of itself and everything below it, the bound on volumes not yet met.
  struct Item {
    float t, below;
    std::uint32_t node;
  };
  Item stack[2 * BoundingVolumeHierarchy::kMaxDepth];
  int top = 0;
  stack[top++] = {t_root, t_root, 0};
  auto push = [&](float t, std::uint32_t node) {
    const float below = top > 0 ? std::min(t, stack[top - 1].below) : t;
    stack[top++] = {t, below, node};
  };
  // The first merged group: pending[0, group_size), ending at group_end. Kept up to date on
  // every insertion (amortised O(1)), so the completeness test after each pop is O(1).
  double group_end = 0.0;
  std::size_t group_size = 0;
  auto extend = [&] {
    while (group_size < pending.size() && pending[group_size].t_in <= group_end)
      group_end = std::max(group_end, pending[group_size++].t_out);
  };
  auto insert = [&](const RayInterval& iv) {
    const double a = iv.t_in, b = iv.t_out;
    pending.push_back(iv);
    std::size_t j = pending.size() - 1;
    for (; j > 0 && pending[j - 1].t_in > a; --j) pending[j] = pending[j - 1];
    pending[j] = iv;
    if (pending.size() == 1 || (j == 0 && b < pending[1].t_in)) {
      group_size = 1;  // a new first group before the old one
      group_end = b;
    } else if (a <= group_end || j == 0) {
      ++group_size;  // inside, before or right after the first group, and touching it
      group_end = std::max(group_end, b);
    } else {
      return;
    }
    extend();
  };
  while (true) {
    while (!pending.empty() && (top == 0 || group_end < static_cast<double>(stack[top - 1].below))) {
      // The merged segment, with the weighted mean of its samples' crossing estimates.
      RayInterval seg{pending[0].t_in, group_end, 0.0, 0.0, false};
      double wt = 0.0;
      for (std::size_t k = 0; k < group_size; ++k) {
        seg.weight += pending[k].weight;
        wt += pending[k].weight * pending[k].guess;
      }
      seg.guess = seg.weight > 0.0 ? std::min(std::max(wt / seg.weight, seg.t_in), seg.t_out) : seg.t_in;
      pending.erase(pending.begin(), pending.begin() + static_cast<std::ptrdiff_t>(group_size));
      group_size = 0;
      if (!pending.empty()) {
        group_size = 1;
        group_end = pending[0].t_out;
        extend();
      }
      if (on_segment(seg)) return;
    }
    if (top == 0) return;
    const Item e = stack[--top];
    const BoundingVolumeHierarchy::Node& node = nodes[e.node];
    if (node.leaf()) {
      if (ellipsoids_ || node.count > kLeafBatch) {
        for (std::uint32_t k = node.first; k < node.first + node.count; ++k) {
          RayInterval iv;
          if (primitiveInterval(k, o, d, iv)) insert(iv);
        }
      } else {
        RayInterval batch[kLeafBatch];
        const int m = leafIntervals(node.first, node.count, o, d, batch);
        for (int j = 0; j < m; ++j) insert(batch[j]);
      }
      continue;
    }
    const std::uint32_t left = e.node + 1, right = node.first;
    float tl, tr;
    const bool hl = BoundingVolumeHierarchy::intersect(nodes[left], of, inv, fmin, fmax, tl);
    const bool hr = BoundingVolumeHierarchy::intersect(nodes[right], of, inv, fmin, fmax, tr);
    if (hl && hr) {
      if (tl <= tr) {
        push(tr, right);
        push(tl, left);
      } else {
        push(tl, left);
        push(tr, right);
      }
    } else if (hl) {
      push(tl, left);
    } else if (hr) {
      push(tr, right);
    }
  }
}

bool RayIntersection::accept(const Eigen::Vector3d& y, double t, const SurfaceEvaluation& e, RayHit& hit) const {
  // Valid hits pass the domain and off-center tests of section 6 (status Ok).
  if (!e.ok()) {
    hit.status = e.status;
    return false;
  }
  const double gn = e.gradient.norm();
  if (!(gn > 1e-12)) {
    hit.status = PointStatus::Degenerate;
    return false;
  }
  hit.t = t;
  hit.point = surface_->toWorld(y);
  hit.normal = -e.gradient / gn;  // grad f ~ -n near the surface: orient like n(x)
  hit.frame_normal = e.normal;
  hit.status = PointStatus::Ok;
  return true;
}

bool RayIntersection::finish(const Eigen::Vector3d& o, const Eigen::Vector3d& d, double t, RayHit& hit,
                             PointSetSurface::Neighborhood& nb) const {
  const Eigen::Vector3d y = o + t * d;
  return accept(y, t, surface_->evaluateLocal(y, true, nb), hit);
}

bool RayIntersection::planeIterate(const Eigen::Vector3d& o, const Eigen::Vector3d& d, double t, SurfaceEvaluation e,
                                   double lo, double hi, int& evaluations, RayHit& hit,
                                   PointSetSurface::Neighborhood& nb) const {
  const PointSetSurface& s = *surface_;
  bool with_gradient = false;  // whether e carries grad f
  for (int k = 0; k < options_.max_iterations; ++k) {
    // [SGP03, SMI03]: intersect the ray with the local plane (c(y), n(y)).
    const double dn = e.normal.dot(d);
    if (!(std::abs(dn) >= options_.min_cosine)) {
      hit.status = PointStatus::Degenerate;  // grazing: the plane step is ill-conditioned
      return false;
    }
    const double dt = e.value / dn;
    t += dt;
    if (!(t >= lo && t <= hi)) {
      hit.status = PointStatus::OutOfDomain;  // left the segment: the root belongs to another one
      return false;
    }
    if (std::abs(dt) < options_.tolerance * e.scale) {
      // Converged (section 4: |t_{k+1} - t_k| < eps). The result is t_{k+1}; its normals are
      // those of y(t_k) when that evaluation already has the gradient (they differ by O(eps)).
      if (with_gradient) return accept(o + t * d, t, e, hit);
      ++evaluations;
      return finish(o, d, t, hit, nb);
    }
    // The iteration converges quadratically: once a step is below sqrt(eps) h the next one is
    // expected below eps h, so evaluate the gradient with it (it is needed at the hit anyway)
    // and save the separate final evaluation.
    with_gradient = std::abs(dt) < gradient_step_ * e.scale;
    e = s.evaluateLocal(o + t * d, with_gradient, nb);
    ++evaluations;
    if (!e.defined()) {
      hit.status = e.status;
      return false;
    }
  }
  hit.status = PointStatus::NoConvergence;
  return false;
}

bool RayIntersection::processSegment(const Eigen::Vector3d& o, const Eigen::Vector3d& d, const RayInterval& seg,
                                     RayHit& hit, PointSetSurface::Neighborhood& nb, bool* entered) const {
  const PointSetSurface& s = *surface_;
  const double a = seg.t_in, b = seg.t_out;
  const double h = s.typicalRadius();
  const double delta = options_.segment_slack * h;
  const double step = options_.march_step * h;
  int evaluations = 0;
  auto eval = [&](double t) {
    ++evaluations;
    SurfaceEvaluation e = s.evaluateLocal(o + t * d, false, nb);
    if (entered && e.defined()) *entered = true;
    return e;
  };
  bool found = false;
  // Plane iteration starts at the weighted mean of the samples' own crossings (their tangent
  // planes, or chord middles) when asked, else at t_in as in section 4; marching and sphere
  // tracing walk from t_in.
  const bool from_guess = options_.method == RayOperator::PlaneIteration && options_.start_from_estimate;
  double t = from_guess ? seg.guess : a;
  SurfaceEvaluation e = eval(t);
  if (from_guess && !e.defined()) e = eval(t = a);  // the estimate can sit in a hole: fall back
  if (options_.method == RayOperator::Marching) {
    // Fixed steps; f oriented per evaluation so that n^T d < 0: then f < 0 before a crossing
    // and f > 0 after it, whatever the orientation of the frame (math.md section 2).
    bool have_prev = false;
    double t_prev = 0.0, g_prev = 0.0;
    for (int k = 0; k < options_.max_steps && !found; ++k) {
      if (e.defined()) {
        const double g = e.normal.dot(d) < 0.0 ? e.value : -e.value;
        if (have_prev && g_prev < 0.0 && g >= 0.0) {
          const double ts = t_prev + (t - t_prev) * (-g_prev) / (g - g_prev);  // linear refinement
          SurfaceEvaluation es = eval(ts);
          if (es.defined() && planeIterate(o, d, ts, es, t_prev - delta, t + delta, evaluations, hit, nb)) {
            found = true;
            break;
          }
        }
        have_prev = true;
        t_prev = t;
        g_prev = g;
      } else {
        have_prev = false;
        hit.status = e.status;
      }
      if (t >= b) break;
      t = std::min(t + step, b);
      e = eval(t);
    }
    if (!found && hit.status == PointStatus::Ok) hit.status = PointStatus::NoConvergence;
  } else {
    // The entry of a volume can lie just outside the domain (few supports reach it): step in.
    while (!e.defined() && t < b) {
      t = std::min(t + step, b);
      e = eval(t);
    }
    if (!e.defined()) {
      hit.status = e.status;
    } else if (options_.method == RayOperator::PlaneIteration) {
      found = planeIterate(o, d, t, e, a - delta, b + delta, evaluations, hit, nb);
      if (!found && t != a) {
        // The estimate did not lead to a valid hit: the iteration of section 4, from t_in.
        t = a;
        e = eval(t);
        while (!e.defined() && t < b) {
          t = std::min(t + step, b);
          e = eval(t);
        }
        if (e.defined()) found = planeIterate(o, d, t, e, a - delta, b + delta, evaluations, hit, nb);
      }
    } else {
      // Sphere tracing: f ~ -(signed distance) with oriented normals, |grad f| ~ 1 near the
      // surface, so a step of kappa |f| does not pass the first root from either side.
      double f_prev = e.value;
      int k = 0;
      for (; k < options_.max_steps; ++k) {
        const double f = e.value;
        if (std::abs(f) < options_.tolerance * e.scale) {
          found = finish(o, d, t, hit, nb);
          break;
        }
        if ((f > 0.0) != (f_prev > 0.0)) {
          // The step passed the root after all (f is only distance-like): finish on the plane.
          found = planeIterate(o, d, t, e, a - delta, b + delta, evaluations, hit, nb);
          break;
        }
        f_prev = f;
        t += options_.kappa * std::abs(f);
        if (t > b + delta) {
          hit.status = PointStatus::OutOfDomain;
          break;
        }
        e = eval(t);
        if (!e.defined()) {
          hit.status = e.status;
          break;
        }
      }
      if (k == options_.max_steps) hit.status = PointStatus::NoConvergence;
    }
  }
  hit.iterations = found ? evaluations : hit.iterations + evaluations;
  return found;
}

RayHit RayIntersection::intersect(const Ray& ray) const {
  RayHit hit;
  const double len = ray.direction.norm();
  if (!ray.origin.allFinite() || !ray.direction.allFinite() || !(len > 0.0)) {
    hit.status = PointStatus::InvalidInput;
    return hit;
  }
  const PointSetSurface& s = *surface_;
  const Eigen::Vector3d d = ray.direction / len;
  const Eigen::Vector3d o = ray.origin - s.origin();
  // A fresh neighbourhood per ray, reused along it: the result depends on the ray alone.
  PointSetSurface::Neighborhood& nb = workspace().neighborhood;
  nb.clear();
  int iterations = 0;
  bool entered = false;
  auto on_segment = [&](const RayInterval& seg) {
    ++hit.segments;
    hit.iterations = 0;
    const bool found = processSegment(o, d, seg, hit, nb, &entered);
    if (!found) iterations += hit.iterations;
    return found;
  };
  if (!options_.use_grid) {
    traverse(o, d, on_segment);
  } else {
    const bool plane = options_.method == RayOperator::PlaneIteration && options_.start_from_estimate;
    const double delta = options_.segment_slack * s.typicalRadius();
    walkGrid(o, d, [&](const RayInterval& run) {
      if (options_.skip_far_runs && !run.sparse && !(run.weight > 0.0)) return false;  // passes far from a dense run
      entered = false;
      if (plane) {
        // Plane iteration: from the run's plane estimate only; when that yields no valid hit,
        // the hierarchy's segments inside the run (below) with their own starts and the
        // restart from t_in.
        if (run.weight > 0.0) {
          ++hit.segments;
          int evaluations = 1;
          const SurfaceEvaluation e = s.evaluateLocal(o + run.guess * d, false, nb);
          bool found = false;
          if (e.defined()) {
            entered = true;
            found = planeIterate(o, d, run.guess, e, run.t_in - delta, run.t_out + delta, evaluations, hit, nb);
          } else {
            hit.status = e.status;
          }
          if (found) {
            hit.iterations = evaluations;
            return true;
          }
          iterations += evaluations;
          // The iteration left the run from a start in the domain: the ray passes the surface
          // (a silhouette), no fallback. (The fallback finds a valid hit for ~1 % of these
          // rays, ~0.03 % of the hits, at ~4x the cost of the rest of the fallbacks.)
          if (entered && hit.status == PointStatus::OutOfDomain && options_.skip_far_runs && !run.sparse) return false;
        }
      } else {
        if (on_segment(run)) return true;
        // No fallback when the run never reached the domain (steps of march_step x h): a miss.
        if (!entered) return false;
      }
      // A run can join several merged segments (a silhouette, close sheets), and a start in
      // the wrong one can fail: then the hierarchy's segments inside the run, front to back.
      // Every volume interval met in a run lies in it, so these are exactly the hierarchy's.
      bool found = false;
      traverse(o, d, [&](const RayInterval& seg) {
        if (seg.t_in > run.t_out) return true;
        if (seg.t_in < run.t_in) return false;
        return found = on_segment(seg);
      });
      return found;
    });
  }
  if (!hit.hit()) hit.iterations = iterations;
  return hit;
}

void RayIntersection::intersect(const std::vector<Ray>& rays, std::vector<RayHit>& hits) const {
  hits.resize(rays.size());
  const int threads = detail::threadCount(options_.threads);
#pragma omp parallel for schedule(dynamic, 64) num_threads(threads)
  for (std::int64_t i = 0; i < static_cast<std::int64_t>(rays.size()); ++i) hits[i] = intersect(rays[i]);
}

std::vector<std::pair<double, double>> RayIntersection::segments(const Ray& ray) const {
  std::vector<std::pair<double, double>> out;
  const double len = ray.direction.norm();
  if (!ray.origin.allFinite() || !ray.direction.allFinite() || !(len > 0.0)) return out;
  traverse(ray.origin - surface_->origin(), ray.direction / len, [&](const RayInterval& seg) {
    out.emplace_back(seg.t_in, seg.t_out);
    return false;
  });
  return out;
}

}  // namespace pss
