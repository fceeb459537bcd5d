#include "pss/surface/scale_selection.h"
#include "pss/surface/scale_selection_graph.h"

#include <pss/common/exceptions.h>
#include <pss/common/neighbor_graph.h>
#include <pss/common/symmetric_eigen.h>

#include <Eigen/Cholesky>

#include <omp.h>

#include <algorithm>
#include <cmath>
#include <limits>

namespace pss {
namespace {

constexpr double kPi = 3.14159265358979323846;

/** A least-squares quadric height field z = c0 + c1 u + c2 v + c3 u^2 + c4 u v + c5 v^2 over
 *  points in a local frame (u, v scaled by R for conditioning). */
struct QuadricFit {
  bool ok = false;
  double rss = 0.0;      ///< residual sum of squares
  double kappa2 = 0.0;   ///< (k1^2 + k2^2) / 2 of the fitted Hessian, in unscaled units
  double kappa2_var = 0.0;  ///< the same form of the coefficients' covariance per unit noise variance
};

QuadricFit fitQuadric(const Eigen::Vector3d* local, int m, double R) {
  QuadricFit fit;
  if (m < 7 || !(R > 0.0)) return fit;
  Eigen::Matrix<double, 6, 6> A = Eigen::Matrix<double, 6, 6>::Zero();
  Eigen::Matrix<double, 6, 1> b = Eigen::Matrix<double, 6, 1>::Zero();
  const double inv = 1.0 / R;
  for (int j = 0; j < m; ++j) {
    const double u = local[j].x() * inv, v = local[j].y() * inv, z = local[j].z();
    Eigen::Matrix<double, 6, 1> row;
    row << 1.0, u, v, u * u, u * v, v * v;
    A.selfadjointView<Eigen::Lower>().rankUpdate(row);
    b += z * row;
  }
  A = A.selfadjointView<Eigen::Lower>();
  Eigen::LDLT<Eigen::Matrix<double, 6, 6>> ldlt(A);
  if (ldlt.info() != Eigen::Success || !(ldlt.vectorD().minCoeff() > 1e-12 * ldlt.vectorD().maxCoeff())) return fit;
  const Eigen::Matrix<double, 6, 1> c = ldlt.solve(b);
  double rss = 0.0;
  for (int j = 0; j < m; ++j) {
    const double u = local[j].x() * inv, v = local[j].y() * inv;
    const double r = local[j].z() - (c[0] + c[1] * u + c[2] * v + c[3] * u * u + c[4] * u * v + c[5] * v * v);
    rss += r * r;
  }
  const Eigen::Matrix<double, 6, 6> cov = ldlt.solve(Eigen::Matrix<double, 6, 6>::Identity());
  const double s4 = inv * inv * inv * inv;  // Hessian entries scale by 1 / R^2
  fit.ok = std::isfinite(rss);
  fit.rss = rss;
  fit.kappa2 = 0.5 * (4.0 * c[3] * c[3] + 2.0 * c[4] * c[4] + 4.0 * c[5] * c[5]) * s4;
  fit.kappa2_var = 0.5 * (4.0 * cov(3, 3) + 2.0 * cov(4, 4) + 4.0 * cov(5, 5)) * s4;
  return fit;
}

double medianOf(std::vector<double>& v) {
  if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

}  // namespace

KernelMoments kernelDiscMoments(Kernel kernel) {
  // Area-uniform samples of the unit disc have s = r^2 uniform on [0, 1).
  const WeightKernel w(kernel);
  const int n = 20000;
  double ew = 0.0, ews = 0.0, ew2 = 0.0;
  for (int i = 0; i < n; ++i) {
    const double s = (i + 0.5) / n, v = w.value(std::sqrt(s));
    ew += v;
    ews += v * s;
    ew2 += v * v;
  }
  KernelMoments m;
  m.second_moment_per_axis = 0.5 * ews / ew;
  m.variance_factor = ew2 * n / (ew * ew);
  return m;
}

ScaleNeighborCounts scaleNeighborCounts(const ScaleSelectionOptions& o, std::size_t n, const std::string& fn) {
  if (o.neighbors < 12) throw InvalidInputError(fn + ": scale selection neighbors = " + std::to_string(o.neighbors) + " must be at least 12");
  if (o.noise_neighbors < 8 || o.noise_neighbors > o.neighbors)
    throw InvalidInputError(fn + ": scale selection noise_neighbors = " + std::to_string(o.noise_neighbors) +
                            " must be in [8, neighbors]");
  if (o.min_neighbors < 3 || o.min_neighbors > o.neighbors)
    throw InvalidInputError(fn + ": scale selection min_neighbors = " + std::to_string(o.min_neighbors) +
                            " must be in [3, neighbors]");
  if (!(o.min_scale > 0.0) || !std::isfinite(o.min_scale) || !(o.max_scale >= o.min_scale) || !std::isfinite(o.max_scale))
    throw InvalidInputError(fn + ": scale selection needs 0 < min_scale <= max_scale");
  if (!(o.max_scale_curvature >= 0.0) || !std::isfinite(o.max_scale_curvature))
    throw InvalidInputError(fn + ": scale selection max_scale_curvature must be finite and >= 0 (0: no limit)");
  if (!(o.residual_bias >= 0.0) || !(o.residual_bias <= 1.0))
    throw InvalidInputError(fn + ": scale selection residual_bias must be in (0, 1] (or 0: automatic)");
  if (!(o.lipschitz > 0.0) || !std::isfinite(o.lipschitz))
    throw InvalidInputError(fn + ": scale selection lipschitz must be positive");
  if (n < static_cast<std::size_t>(kScaleSelectionMinPoints))
    throw InvalidInputError(fn + ": scale selection needs at least " + std::to_string(kScaleSelectionMinPoints) +
                            " points, got " + std::to_string(n) + " (give a radius or k)");
  // On small clouds every neighbourhood shrinks in proportion.
  ScaleNeighborCounts c;
  const int K = std::min<int>(o.neighbors, static_cast<int>(n) - 1);
  const double shrink = double(K) / o.neighbors;
  const int Kn = std::max(8, std::min(K, static_cast<int>(std::lround(o.noise_neighbors * shrink))));
  const int Km = std::max(3, std::min(K, static_cast<int>(std::lround(o.min_neighbors * shrink))));
  c.K = K, c.Kn = Kn, c.Km = Km;
  return c;
}

ScaleSelection selectScales(const std::vector<Eigen::Vector3d>& positions, const ScaleSelectionOptions& o, int threads,
                            const std::string& fn) {
  const std::size_t n = positions.size();
  const ScaleNeighborCounts counts = scaleNeighborCounts(o, n, fn);
  const int nthreads = threads > 0 ? threads : omp_get_max_threads();
  const NeighborGraph g = kNearestNeighborGraph(positions, counts.K, nthreads);
  ScaleSelection s;
  scaleRadiiOnGraph(positions, g, counts, o, nthreads, s);
  std::vector<double>& h = s.radii;
  const int K = counts.K;
  // Duplicated points (all K neighbours at distance 0) get the median radius.
  std::vector<double> pos;
  pos.reserve(n);
  for (double v : h)
    if (v > 0.0 && std::isfinite(v)) pos.push_back(v);
  const double med = medianOf(pos);
  if (!(med > 0.0))
    throw InvalidInputError(fn + ": more than half of the points coincide with their " + std::to_string(K) +
                            " nearest neighbours");
  for (double& v : h)
    if (!(v > 0.0) || !std::isfinite(v)) v = med;
  s.median = med;
  s.min = *std::min_element(s.radii.begin(), s.radii.end());
  s.max = *std::max_element(s.radii.begin(), s.radii.end());
  return s;
}

void scaleRadiiOnGraph(const std::vector<Eigen::Vector3d>& positions, const NeighborGraph& g,
                       const ScaleNeighborCounts& counts, const ScaleSelectionOptions& o, int threads,
                       ScaleSelection& s) {
  const std::size_t n = positions.size();
  const int K = counts.K, Kn = counts.Kn, Km = counts.Km;
  const int nthreads = threads > 0 ? threads : omp_get_max_threads();
  const KernelMoments km = kernelDiscMoments(o.kernel);
  const double a = km.second_moment_per_axis, c = km.variance_factor;
  const double gamma = o.residual_bias > 0.0 ? o.residual_bias : 1.0;
  s.radii.assign(n, 0.0);
  s.noise.assign(n, std::numeric_limits<double>::quiet_NaN());
  s.curvature.assign(n, std::numeric_limits<double>::quiet_NaN());
  s.optimal.assign(n, std::numeric_limits<double>::quiet_NaN());
  std::vector<double> hmin(n, 0.0), hmax(n, 0.0);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  std::vector<double> sigma2(n, nan), kappa2(n, nan), rho(n, nan);
  const double inf = std::numeric_limits<double>::infinity();

#pragma omp parallel num_threads(nthreads)
  {
    std::vector<Eigen::Vector3d> local(K + 1);
#pragma omp for schedule(static, 256)
    for (std::ptrdiff_t ii = 0; ii < static_cast<std::ptrdiff_t>(n); ++ii) {
      const std::size_t i = static_cast<std::size_t>(ii);
      const Eigen::Vector3d& p = positions[i];
      const int* nb = g.begin(i);
      const double dK = (positions[nb[K - 1]] - p).norm(), dKn = (positions[nb[Kn - 1]] - p).norm();
      hmin[i] = o.min_scale * (positions[nb[Km - 1]] - p).norm();
      hmax[i] = o.max_scale * dK;
      if (!(dKn > 0.0)) continue;
      // The frame: principal axes of the K neighbourhood (normal = least spread).
      Eigen::Vector3d mean = p;
      for (int j = 0; j < K; ++j) mean += positions[nb[j]];
      mean /= double(K + 1);
      Eigen::Matrix3d C = (p - mean) * (p - mean).transpose();
      for (int j = 0; j < K; ++j) {
        const Eigen::Vector3d d = positions[nb[j]] - mean;
        C += d * d.transpose();
      }
      const SymmetricEigen3 eig = eigenSymmetric3(C);
      const Eigen::Vector3d nrm = eig.vectors.col(0);
      Eigen::Vector3d t1, t2;
      orthonormalFrame(nrm, t1, t2);
      local[0] = Eigen::Vector3d::Zero();
      for (int j = 0; j < K; ++j) {
        const Eigen::Vector3d d = positions[nb[j]] - p;
        local[j + 1] = Eigen::Vector3d(d.dot(t1), d.dot(t2), d.dot(nrm));
      }
      const QuadricFit small = fitQuadric(local.data(), Kn + 1, dKn);
      const QuadricFit big = fitQuadric(local.data(), K + 1, dK);
      if (!small.ok || !big.ok) continue;
      sigma2[i] = small.rss / double(Kn + 1 - 6);
      // The noise part of the curvature estimate removed; left signed, to be averaged below.
      kappa2[i] = big.kappa2 - sigma2[i] * big.kappa2_var;
      rho[i] = double(K) / (kPi * dK * dK);
    }
  }

  // The estimates averaged over the noise neighbourhood (the signed kappa^2 so that the noise
  // of a flat region averages out instead of being clipped to a positive curvature), then h*.
#pragma omp parallel for num_threads(nthreads) schedule(static, 256)
  for (std::ptrdiff_t ii = 0; ii < static_cast<std::ptrdiff_t>(n); ++ii) {
    const std::size_t i = static_cast<std::size_t>(ii);
    double ss = 0.0, kk = 0.0, rr = 0.0;
    int m = 0;
    auto add = [&](std::size_t j) {
      if (std::isnan(sigma2[j])) return;
      ss += sigma2[j], kk += kappa2[j], rr += rho[j], ++m;
    };
    add(i);
    for (const int* j = g.begin(i); j != g.begin(i) + Kn; ++j) add(static_cast<std::size_t>(*j));
    if (m == 0) continue;
    const double sg2 = ss / m, k2 = std::max(0.0, kk / m), rh = rr / m;
    s.noise[i] = std::sqrt(sg2);
    s.curvature[i] = std::sqrt(k2);
    s.optimal[i] = k2 > 0.0 ? std::pow(c * sg2 / (2.0 * kPi * rh * gamma * gamma * a * a * k2), 1.0 / 6.0) : inf;
  }

  // The clamps (no estimate: the smallest support).
  std::vector<double> h(n), next(n);
  for (std::size_t i = 0; i < n; ++i)
    h[i] = std::isnan(s.optimal[i]) ? hmin[i] : std::min(hmax[i], std::max(hmin[i], s.optimal[i]));
  // Thin parts and close sheets: h kappa at most max_scale_curvature (math.md 2b).
  if (o.max_scale_curvature > 0.0)
    for (std::size_t i = 0; i < n; ++i)
      if (s.curvature[i] > 0.0) h[i] = std::max(hmin[i], std::min(h[i], o.max_scale_curvature / s.curvature[i]));
  // Rate limit h_i <= h_j + L d_ij over the K neighbours (Jacobi passes: thread-independent).
  for (int pass = 0; pass < kScaleRateLimitPasses; ++pass) {
    int changed = 0;
#pragma omp parallel for num_threads(nthreads) schedule(static, 256) reduction(+ : changed)
    for (std::ptrdiff_t ii = 0; ii < static_cast<std::ptrdiff_t>(n); ++ii) {
      const std::size_t i = static_cast<std::size_t>(ii);
      double v = h[i];
      for (const int* j = g.begin(i); j != g.end(i); ++j) v = std::min(v, h[*j] + o.lipschitz * (positions[*j] - positions[i]).norm());
      v = std::max(v, hmin[i]);
      if (v < h[i]) ++changed;
      next[i] = v;
    }
    h.swap(next);
    if (!changed) break;
  }
  s.radii = std::move(h);
}

double medianSampleSpacing(const std::vector<Eigen::Vector3d>& positions, int threads) {
  constexpr int k = 8;
  if (positions.size() <= static_cast<std::size_t>(k)) return 0.0;
  const Eigen::Vector3d origin = positions.front();
  std::vector<Eigen::Vector3d> p(positions.size());
  for (std::size_t i = 0; i < p.size(); ++i) p[i] = positions[i] - origin;
  const int nthreads = threads > 0 ? threads : omp_get_max_threads();
  const NeighborGraph g = kNearestNeighborGraph(p, k, nthreads);
  std::vector<double> d(p.size());
  for (std::size_t i = 0; i < p.size(); ++i) d[i] = (p[*(g.end(i) - 1)] - p[i]).norm();
  return medianOf(d) * std::sqrt(kPi / k);
}

}  // namespace pss
