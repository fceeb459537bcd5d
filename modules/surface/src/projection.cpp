#include <pss/common/detail/util.h>
#include "pss/surface/projection.h"

#include "pss/surface/point_set_surface.h"


#include <pss/common/exceptions.h>

#include <algorithm>
#include <cctype>
#include <cmath>

namespace pss {

ProjectionOperator projectionOperatorFromString(const std::string& name) {
  std::string s = name;
  s = detail::toLower(s);
  if (s == "simple") return ProjectionOperator::Simple;
  if (s == "almost" || s == "almost_orthogonal" || s == "almost-orthogonal") return ProjectionOperator::AlmostOrthogonal;
  if (s == "orthogonal") return ProjectionOperator::Orthogonal;
  throw InvalidInputError("projectionOperatorFromString: unknown operator '" + name +
                          "' (expected simple, almost or orthogonal)");
}

const char* toString(ProjectionOperator op) {
  switch (op) {
    case ProjectionOperator::Simple: return "simple";
    case ProjectionOperator::AlmostOrthogonal: return "almost";
    case ProjectionOperator::Orthogonal: return "orthogonal";
  }
  return "unknown";
}

ProjectionResult PointSetSurface::project(const Eigen::Vector3d& x, const ProjectionOptions& options) const {
  return project(x, options, freshNeighborhood());
}

ProjectionResult PointSetSurface::project(const Eigen::Vector3d& x, const ProjectionOptions& options,
                                          Neighborhood& nb) const {
  ProjectionResult r = projectLocal(x - origin_, options, nb);
  r.point += origin_;
  return r;
}

ProjectionResult PointSetSurface::projectLocal(const Eigen::Vector3d& xl, const ProjectionOptions& options,
                                               Neighborhood& nb) const {
  if (!(options.tolerance > 0.0))
    throw InvalidInputError("PointSetSurface::project: tolerance must be positive");
  if (options.max_iterations < 1)
    throw InvalidInputError("PointSetSurface::project: max_iterations = " + std::to_string(options.max_iterations) +
                            " must be at least 1");
  return projectImpl(xl, options, nb);
}

ProjectionResult PointSetSurface::projectImpl(const Eigen::Vector3d& xl, const ProjectionOptions& opt,
                                              Neighborhood& nb) const {
  ProjectionResult r;
  if (!xl.allFinite()) {
    r.status = PointStatus::InvalidInput;
    r.point = xl;
    return r;
  }
  Eigen::Vector3d q = xl;
  // Runs one operator from the current q: 1 converged, 0 iteration limit, -1 left the domain.
  auto run = [&](ProjectionOperator method) -> int {
  const bool orthogonal = method == ProjectionOperator::Orthogonal;
  Eigen::Vector3d prev_step = Eigen::Vector3d::Zero();
  bool extrapolated = false;
  double damping = 1.0;
  for (int it = 0; it < opt.max_iterations; ++it) {
    r.reach = std::max(r.reach, (q - xl).cwiseAbs().maxCoeff());
    const SurfaceEvaluation e = evaluateLocal(q, orthogonal, nb);
    ++r.iterations;
    if (!e.defined()) {
      r.status = e.status;
      r.point = q;
      return -1;
    }
    const Eigen::Vector3d& n = e.normal;
    const Eigen::Vector3d& c = e.centroid;  // local coordinates here
    Eigen::Vector3d next;
    switch (method) {
      case ProjectionOperator::Simple:
        next = q + e.value * n;  // onto the local plane of the moving point [SGP03]
        break;
      case ProjectionOperator::Orthogonal: {
        const double g2 = e.gradient.squaredNorm();
        if (g2 > 1e-16) {
          // Newton onto f = 0, then the input point onto the tangent plane there [SPBG04].
          const Eigen::Vector3d qn = q - e.value * e.gradient / g2;
          const Eigen::Vector3d nu = e.gradient / std::sqrt(g2);
          next = xl - nu * nu.dot(xl - qn);
          break;
        }
        next = xl - n * n.dot(xl - c);  // vanishing gradient: fall back to almost-orthogonal
        break;
      }
      case ProjectionOperator::AlmostOrthogonal:
      default:
        next = xl - n * n.dot(xl - c);  // the input point onto the plane (c(q), n(q)) [SPBG04 4.2]
        break;
    }
    Eigen::Vector3d sv = next - q;
    double step = sv.norm();
    // A step that does not shrink means the plain iteration is not contracting here (noisy
    // neighbourhoods with a nearly isotropic frame can make it cycle): from then on take half
    // steps. q + (T(q) - q) / 2 has the same fixed points and contracts where T overshoots.
    if (prev_step.norm() > 0.0 && step >= prev_step.norm()) damping = 0.5;
    if (damping < 1.0 && !(step < opt.tolerance * e.scale)) {
      sv *= damping;
      next = q + sv;
      step = sv.norm();
    }
    q = next;
    if (step < opt.tolerance * e.scale) return 1;
    // Where the local frame is poorly conditioned (noisy, nearly isotropic neighbourhoods) the
    // iteration still converges, but linearly with a rate near one. When two successive steps
    // point the same way and shrink by rho, the remaining steps form a geometric series:
    // jump by its sum, rho / (1 - rho) times the last step (Aitken's extrapolation). The fixed
    // point is unchanged; only the path to it is shortened. Never twice in a row.
    const double pn = prev_step.norm();
    if (!extrapolated && pn > 0.0) {
      const double rho = step / pn;
      const double cosine = sv.dot(prev_step) / (step * pn);
      if (rho > 0.3 && rho < 0.95 && cosine > 0.95) {
        q += sv * std::min(rho / (1.0 - rho), 10.0);
        extrapolated = true;
        prev_step.setZero();
        continue;
      }
    }
    extrapolated = false;
    prev_step = sv;
  }
  return 0;
  };
  int outcome = run(opt.method);
  // The almost-orthogonal and orthogonal iterations keep x fixed; where the local frame turns
  // quickly (occlusion edges, neighbourhoods spanning two sheets of a noisy scan) they can
  // cycle. The simple operator moves the point itself and settles there: continue with it
  // from the last iterate, and say so in the result.
  if (outcome == 0 && opt.fallback_to_simple && opt.method != ProjectionOperator::Simple) {
    r.used_fallback = true;
    outcome = run(ProjectionOperator::Simple);
  }
  if (outcome < 0) return r;
  const bool converged = outcome == 1;
  r.point = q;
  const bool need_grad = opt.compute_normal || opt.compute_curvature;
  r.reach = std::max(r.reach, (q - xl).cwiseAbs().maxCoeff());
  const SurfaceEvaluation fin = evaluateLocal(q, need_grad, nb);
  if (!fin.defined()) {
    r.status = fin.status;
    return r;
  }
  // The curvature's central differences evaluate a step of curvature_step x the local scale off q.
  if (opt.compute_curvature) r.reach += 2.0 * options_.curvature_step * fin.scale;
  r.frame_normal = fin.normal;
  if (need_grad) {
    const double gn = fin.gradient.norm();
    if (!(gn > 1e-12)) {
      r.status = PointStatus::Degenerate;
      return r;
    }
    r.normal = -fin.gradient / gn;  // grad f ~ -n near the surface: orient like n(q)
  } else {
    r.normal = fin.normal;
  }
  if (options_.bias_correction) {
    // The plane through c(q) lies a = -tr(II M) / 2 off the sampled surface (math.md 2b):
    // step onto f_c = f + a = 0 along n.
    r.bias_shift = biasLocal(q, fin, nb).offset;
    r.point = q + fin.normal * r.bias_shift;
  }
  if (opt.compute_curvature) {
    const SurfaceCurvature k = curvatureLocal(q, fin, nb);
    if (k.status != PointStatus::Ok) {
      r.status = k.status;
      return r;
    }
    r.k1 = k.k1;
    r.k2 = k.k2;
    r.direction1 = k.direction1;
    r.direction2 = k.direction2;
  }
  if (!converged) {
    r.status = PointStatus::NoConvergence;
    return r;
  }
  r.status = fin.status;  // Ok, or OffCenter (eq. 8.10)
  return r;
}

}  // namespace pss
