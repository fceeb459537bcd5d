// Ray intersection of a point-sampled cell complex by sphere tracing on its projection and
// plane iteration on its patches (see complex_ray.h, math.md section 10).
#include "pss/cellcomplex/complex_ray.h"

#include "pss/common/detail/util.h"
#include "pss/common/exceptions.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <utility>

namespace pss {
namespace {

constexpr int kMaxPlaneSteps = 50;  // plane iterations per piece of the ray
constexpr double kMinCurvatureRadius = 0.5;  // x h: the tightest bend a patch is assumed to make

/** Entry and exit of the ray o + t d through the box [lo, hi], clipped to t >= 0; false when
 *  it misses. */
bool clipBox(const Eigen::Vector3d& o, const Eigen::Vector3d& d, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi,
             double& t0, double& t1) {
  t0 = 0.0;
  t1 = std::numeric_limits<double>::infinity();
  for (int k = 0; k < 3; ++k) {
    if (d(k) == 0.0) {
      if (o(k) < lo(k) || o(k) > hi(k)) return false;
      continue;
    }
    double a = (lo(k) - o(k)) / d(k), b = (hi(k) - o(k)) / d(k);
    if (a > b) std::swap(a, b);
    t0 = std::max(t0, a);
    t1 = std::min(t1, b);
    if (t0 > t1) return false;
  }
  return true;
}

}  // namespace

ComplexRayCaster::ComplexRayCaster(const CellComplex& complex, const ComplexRayOptions& o) : cc_(complex), options_(o) {
  if (!complex.built()) throw InvalidInputError("ComplexRayCaster: the complex is not built (call build() first)");
  const auto bad = [](const char* name, double v) {
    throw InvalidInputError(std::string("ComplexRayCaster: ") + name + " = " + detail::formatNumber(v) + " out of range");
  };
  if (!(o.tolerance > 0.0)) bad("tolerance", o.tolerance);
  if (o.max_steps < 1) bad("max_steps", o.max_steps);
  if (!(o.kappa > 0.0 && o.kappa <= 1.0)) bad("kappa", o.kappa);
  if (!(o.max_step > 0.0 && o.max_step <= 1.0)) bad("max_step", o.max_step);
  if (!(o.newton_range >= 0.0)) bad("newton_range", o.newton_range);
  if (!(o.min_cosine > 0.0 && o.min_cosine <= 1.0)) bad("min_cosine", o.min_cosine);
  const int n = complex.size();
  lo_.resize(std::size_t(n));
  hi_.resize(std::size_t(n));
  patches_.assign(std::size_t(n), {});
  min_h_ = std::numeric_limits<double>::infinity();
  for (int id = 0; id < n; ++id) {
    complex.cellBounds(id, lo_[std::size_t(id)], hi_[std::size_t(id)]);
    min_h_ = std::min(min_h_, complex.cell(id).h);
    if (complex.cell(id).dim != 2) continue;
    // The closure of the patch: its curves and their points.
    std::vector<int> stack{id};
    std::vector<char> seen(std::size_t(n), 0);
    seen[std::size_t(id)] = 1;
    while (!stack.empty()) {
      const int c = stack.back();
      stack.pop_back();
      patches_[std::size_t(c)].push_back(id);
      for (int b : complex.cell(c).boundary)
        if (!seen[std::size_t(b)]) {
          seen[std::size_t(b)] = 1;
          stack.push_back(b);
        }
    }
  }
}

void ComplexRayCaster::patchNormal(const Eigen::Vector3d& point, const Eigen::Vector3d& dir, ComplexRayHit& hit) const {
  if (hit.dim == 2) {
    hit.patch = hit.cell;
    return;
  }
  // A hit on a curve or a point (an edge seen exactly): probe each adjacent patch a little
  // away from the hit, in the directions of the axes and against the ray, and keep the
  // normal most facing the ray.
  const double eps = 1e-4 * cc_.cell(hit.cell).h;
  double best = -1.0;
  for (int p : patches_[std::size_t(hit.cell)]) {
    for (int k = 0; k < 7; ++k) {
      Eigen::Vector3d u = -dir;
      if (k < 6) u = Eigen::Vector3d::Unit(k / 2) * (k % 2 ? -1.0 : 1.0);
      const CellProjection r = cc_.projectOntoCell(p, point + eps * u);
      if (r.status != PointStatus::Ok || r.dim != 2 || r.cell != p) continue;
      const double c = std::abs(r.normal.dot(dir));
      if (c > best) {
        best = c;
        hit.normal = r.normal;
        hit.patch = p;
      }
      break;
    }
  }
}

ComplexRayHit ComplexRayCaster::intersect(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction) const {
  ComplexRayHit hit;
  const double len = direction.norm();
  if (!origin.allFinite() || !direction.allFinite() || !(len > 0.0)) {
    hit.status = PointStatus::InvalidInput;
    return hit;
  }
  const Eigen::Vector3d d = direction / len;
  const int n = cc_.size();

  // The ray's pieces inside the cells' boxes, merged.
  std::vector<std::pair<double, double>> pieces;
  for (int id = 0; id < n; ++id) {
    double t0, t1;
    if (clipBox(origin, d, lo_[std::size_t(id)], hi_[std::size_t(id)], t0, t1)) pieces.push_back({t0, t1});
  }
  if (pieces.empty()) return hit;
  std::sort(pieces.begin(), pieces.end());
  std::vector<std::pair<double, double>> merged{pieces.front()};
  for (const auto& p : pieces) {
    if (p.first <= merged.back().second) merged.back().second = std::max(merged.back().second, p.second);
    else merged.push_back(p);
  }

  const ComplexRayOptions& o = options_;
  for (const auto& piece : merged) {
    double t = piece.first;
    double t_free = piece.first;  // [piece.first, t_free] is known to be free of the complex
    int newton = 0;
    while (t <= piece.second) {
      if (hit.steps >= o.max_steps) {
        hit.status = PointStatus::NoConvergence;
        return hit;
      }
      const Eigen::Vector3d y = origin + t * d;
      // The smallest support among the cells whose box holds y: a step never passes more
      // than a fraction of a support that may hold the surface in front.
      double h_local = std::numeric_limits<double>::infinity();
      for (int id = 0; id < n; ++id) {
        const Eigen::Vector3d& lo = lo_[std::size_t(id)];
        const Eigen::Vector3d& hi = hi_[std::size_t(id)];
        if ((y.array() >= lo.array()).all() && (y.array() <= hi.array()).all())
          h_local = std::min(h_local, cc_.cell(id).h);
      }
      if (!std::isfinite(h_local)) h_local = min_h_;
      const CellProjection p = cc_.project(y);
      ++hit.steps;
      double step = o.max_step * h_local;
      // The part of the step known free: all of it where no cell has support (OutOfDomain);
      // none where a cell in reach failed (NoConvergence, Degenerate: geometry may be there,
      // and a later plane iteration may come back to it).
      double free = p.status == PointStatus::OutOfDomain ? step : 0.0;
      if (p.status == PointStatus::Ok) {
        const double h = cc_.cell(p.cell).h;
        const double dist = (p.point - y).norm();
        if (dist < o.tolerance * h) {
          hit.status = PointStatus::Ok;
          hit.point = p.point;
          hit.t = d.dot(p.point - origin);
          hit.cell = p.cell;
          hit.dim = p.dim;
          if (p.dim == 2) hit.normal = p.normal;
          patchNormal(p.point, d, hit);
          // A unit normal or none: at coordinates near the float range's end (fuzzed complexes,
          // 1e-23 here) the frame's normal can come out of unit length.
          const double nn = hit.normal.norm();
          if (hit.normal.allFinite() && nn > 0.0 && std::isfinite(nn)) {
            hit.normal /= nn;
            if (hit.normal.dot(d) > 0.0) hit.normal = -hit.normal;
          } else {
            hit.normal = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
          }
          return hit;
        }
        const double cosine = p.dim == 2 ? p.normal.dot(d) : 0.0;
        if (p.dim == 2 && dist < o.newton_range * h && std::abs(cosine) >= o.min_cosine && newton < kMaxPlaneSteps) {
          // Plane iteration: the crossing of the tangent plane at P(y). Forwards at most the
          // longest step (as far as sphere tracing may go blind) and not beyond the distance to
          // the rest of the complex (P's other_distance: a wall ahead that is not this patch's
          // would be passed); backwards only to t_free, the part of the ray the free balls of
          // sphere tracing have cleared (a crossing further back is the plane's extension
          // beyond the patch, where the ray was already seen to pass).
          const double dt = p.normal.dot(p.point - y) / cosine;
          ++newton;
          const double next = t + dt;
          const double slack = o.tolerance * h;
          const bool forward = dt >= 0.0 && dt <= std::min(step, p.other_distance);
          const bool back = dt < 0.0 && next >= t_free - slack;
          if (std::isfinite(next) && (forward || back) && next >= piece.first - slack && next <= piece.second + slack) {
            t = std::clamp(next, piece.first, piece.second);
            continue;
          }
        }
        double safe = o.kappa * dist;
        if (p.dim == 2) {
          // The ball of radius dist around y is free of the patch, and so is, for a patch
          // whose curvature radius is at least kMinCurvatureRadius x h, the stretch of the
          // ray that stays kappa dist above the parabola through P(y) that bends towards it:
          // c x + x^2 / (2 rho) <= kappa dist, c the ray's approach rate to the tangent plane.
          // It lets rays that pass a patch nearly parallel go on in steps of sqrt(dist h)
          // instead of dist; not beyond kappa x the distance to the other cells' candidates.
          // A patch crossed anyway (a tighter bend) is the nearest candidate behind y at the
          // next point, and the plane iteration goes back.
          const Eigen::Vector3d away = (y - p.point) / dist;
          const double c = std::max(0.0, -away.dot(d));
          const double two_rho = 2.0 * kMinCurvatureRadius * h;
          const double bent = 0.5 * two_rho * (std::sqrt(c * c + 4.0 * o.kappa * dist / two_rho) - c);
          safe = std::max(safe, std::min(bent, o.kappa * p.other_distance));
        }
        step = std::min(step, safe);
        free = std::min(step, o.kappa * std::min(dist, p.other_distance));
      }
      if (!(t + step > t)) break;  // the step vanished against t (a ray far from its origin)
      t_free = std::max(t_free, t + free);
      t += step;
    }
  }
  return hit;
}

std::vector<ComplexRayHit> ComplexRayCaster::intersectRays(const Eigen::Ref<const Eigen::Matrix3Xd>& origins,
                                                           const Eigen::Ref<const Eigen::Matrix3Xd>& directions) const {
  if (origins.cols() != directions.cols())
    throw InvalidInputError("ComplexRayCaster::intersectRays: " + std::to_string(origins.cols()) + " origins but " +
                            std::to_string(directions.cols()) + " directions");
  const long n = long(origins.cols());
  std::vector<ComplexRayHit> out(static_cast<std::size_t>(n));
  const int threads = detail::threadCount(options_.threads);
#pragma omp parallel for schedule(dynamic, 16) num_threads(threads)
  for (long i = 0; i < n; ++i) out[std::size_t(i)] = intersect(Eigen::Vector3d(origins.col(i)), Eigen::Vector3d(directions.col(i)));
  return out;
}

}  // namespace pss
