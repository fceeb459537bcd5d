// PointSetSurface curvature: principal curvatures from the analytic gradient (math.md
// section 5) and the smoothed mean-curvature field of the bias correction (section 2, r*).
#include <pss/common/detail/util.h>
#include "pss/surface/point_set_surface.h"

#include "curvature_field.h"

#include <pss/common/symmetric_eigen.h>

#include <Eigen/Geometry>

#include <omp.h>

#include <cmath>
#include <limits>

namespace pss {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

}  // namespace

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
  return curvatureLocal(x - origin_, freshNeighborhood());
}

SurfaceCurvature PointSetSurface::curvature(const Eigen::Vector3d& x, Neighborhood& nb) const {
  return curvatureLocal(x - origin_, nb);
}

SurfaceCurvature PointSetSurface::curvatureLocal(const Eigen::Vector3d& xl, Neighborhood& nb) const {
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
      nb.clear();  // gathered at the sample itself: independent of the thread's history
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


}  // namespace pss
