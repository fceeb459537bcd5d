// RayIntersection, stage 4: root finding within one candidate segment (plane iteration,
// sphere tracing, marching; math.md section 4) and the acceptance of a hit.
#include <pss/common/detail/util.h>
#include "pss/surface/ray_intersection.h"

#include <pss/common/exceptions.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>

namespace pss {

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

bool RayIntersection::accept(const Eigen::Vector3d& y, double t, const SurfaceEvaluation& e, RayHit& hit) const {
  // The ray starts at t_min: a root behind it (within the segment slack) is not a hit. This
  // matters to rays that start on the surface (shadow and occlusion rays, RayTracer), whose
  // own starting point is such a root.
  if (t < options_.t_min) {
    hit.status = PointStatus::OutOfDomain;
    return false;
  }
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
  hit.off_center = e.off_center;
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

bool RayIntersection::refineBracket(const Eigen::Vector3d& o, const Eigen::Vector3d& d, double lo, double hi,
                                    double t, SurfaceEvaluation e, int& evaluations, RayHit& hit,
                                    PointSetSurface::Neighborhood& nb) const {
  const PointSetSurface& s = *surface_;
  // Safeguarded plane iteration: the oriented g = f sign(-n^T d) is < 0 at lo and >= 0 at hi;
  // each evaluation shrinks the bracket, and a plane step that leaves it (or is grazing) is
  // replaced by the bisection. Stops when the plane step or the bracket falls below the
  // tolerance; the root then has to pass accept().
  for (int k = 0; k < 4 * options_.max_iterations + 60; ++k) {
    const double dn = e.normal.dot(d);
    const double g = dn < 0.0 ? e.value : -e.value;
    if (g < 0.0)
      lo = t;
    else
      hi = t;
    const double tol = options_.tolerance * e.scale;
    double next = std::abs(dn) >= options_.min_cosine ? t + e.value / dn : lo - 1.0;
    if (std::abs(next - t) < tol && next >= lo - tol && next <= hi + tol) {
      ++evaluations;
      return finish(o, d, next, hit, nb);
    }
    if (!(next > lo && next < hi)) next = 0.5 * (lo + hi);
    if (hi - lo < tol) {
      // Bisected to the tolerance: a root only where f vanishes there (a sign change of the
      // orientation n^T d alone, a ray passing a silhouette, brackets a jump, not a root).
      const double mid = 0.5 * (lo + hi);
      const Eigen::Vector3d y = o + mid * d;
      const SurfaceEvaluation ef = s.evaluateLocal(y, true, nb);
      ++evaluations;
      if (ef.defined() && !(std::abs(ef.value) <= tol)) {
        hit.status = PointStatus::NoConvergence;
        return false;
      }
      return accept(y, mid, ef, hit);
    }
    t = next;
    e = s.evaluateLocal(o + t * d, false, nb);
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
  const double step = options_.entry_step * h;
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
    // The reference: fixed fine steps through the whole segment; f oriented per evaluation so
    // that n^T d < 0: then f < 0 before a crossing and f > 0 after it, whatever the
    // orientation of the frame (math.md section 2). Every bracket of a sign change, front to
    // back, is refined; the first valid root is the hit.
    const double mstep = options_.march_step * march_scale_;
    bool have_prev = false;
    double t_prev = 0.0, g_prev = 0.0;
    for (std::int64_t k = 0; !found; ++k) {
      if (e.defined()) {
        const double g = e.normal.dot(d) < 0.0 ? e.value : -e.value;
        if (have_prev && g_prev < 0.0 && g >= 0.0) {
          const double ts = t_prev + (t - t_prev) * (-g_prev) / (g - g_prev);  // linear interpolation
          SurfaceEvaluation es = eval(ts);
          if (es.defined() && refineBracket(o, d, t_prev, t, ts, es, evaluations, hit, nb)) {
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
      // Steps from t_in by index (no accumulated rounding).
      t = std::min(a + double(k + 1) * mstep, b);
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

}  // namespace pss
