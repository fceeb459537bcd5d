// RayIntersection, stage 3: the traversal. Candidate segments front to back, from the
// occupancy grid (3-D DDA) or the volume hierarchy (merged intervals), handed to the root
// finders of ray_roots.cpp; intersect() ties the stages together.
#include <pss/common/detail/util.h>
#include "pss/surface/ray_intersection.h"

#include "ray_workspace.h"

#include <omp.h>

#include <algorithm>
#include <cmath>
#include <limits>

namespace pss {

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
  std::vector<std::pair<double, double>>& crossings = detail::rayWorkspace().crossings;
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
    RayInterval seg{a, b, a, 0.0, sparse_run, std::numeric_limits<double>::infinity()};
    double first = std::numeric_limits<double>::infinity();
    for (const auto& c : crossings) {
      if (c.second >= 0.1) first = std::min(first, c.first);
      if (c.second >= 0.01) seg.front = std::min(seg.front, c.first);
    }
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
  detail::RayWorkspace& w = detail::rayWorkspace();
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
      RayInterval seg{pending[0].t_in, group_end, 0.0, 0.0, false, 0.0};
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

bool RayIntersection::marchRange(const Eigen::Vector3d& o, const Eigen::Vector3d& d, double a, double b, double step_scale,
                                 RayHit& hit, PointSetSurface::Neighborhood& nb, int& evaluations) const {
  const PointSetSurface& s = *surface_;
  const double smin = step_scale * march_scale_;
  bool found = false;
  traverse(o, d, [&](const RayInterval& seg) {
    if (seg.t_in > b) return true;
    if (seg.t_out < a) return false;
    const double lo = std::max(seg.t_in, a), hi = std::min(seg.t_out, b);
    bool have_prev = false;
    double t = lo, t_prev = 0.0, g_prev = 0.0;
    while (true) {
      const SurfaceEvaluation e = s.evaluateLocal(o + t * d, false, nb);
      ++evaluations;
      double step = smin;
      if (e.defined()) {
        const double g = e.normal.dot(d) < 0.0 ? e.value : -e.value;
        if (have_prev && g_prev < 0.0 && g >= 0.0) {
          const double ts = t_prev + (t - t_prev) * (-g_prev) / (g - g_prev);
          const SurfaceEvaluation es = s.evaluateLocal(o + ts * d, false, nb);
          ++evaluations;
          if (es.defined() && refineBracket(o, d, t_prev, t, ts, es, evaluations, hit, nb)) return found = true;
        }
        have_prev = true;
        t_prev = t;
        g_prev = g;
        // |f| is the distance to the local plane and changes at most about as fast as t
        // (|grad f| ~ 1 near the surface): a step of half of it does not pass a root.
        step = std::max(smin, 0.5 * std::abs(e.value));
      } else {
        have_prev = false;
      }
      if (t >= hi) break;
      t = std::min(t + step, hi);
    }
    return false;
  });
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
  PointSetSurface::Neighborhood& nb = detail::rayWorkspace().neighborhood;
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
  if (!options_.use_grid || options_.method == RayOperator::Marching) {
    // Marching, the reference, walks the hierarchy's merged segments (the exact volumes).
    traverse(o, d, on_segment);
  } else {
    const bool plane = options_.method == RayOperator::PlaneIteration && options_.start_from_estimate;
    const double delta = options_.segment_slack * s.typicalRadius();
    // certify_front: a hit of the plane iteration that ended more than h / 2 from its start,
    // or at a grazing angle, may have passed a root in front of it (a thin part, a silhouette):
    // then the march from the run's entry to the hit decides.
    auto certify = [&](const RayInterval& run, RayHit& h, int& evaluations) {
      if (!options_.certify_front) return;
      const double hh = s.typicalRadius();
      if (!(std::abs(h.t - run.guess) > 0.5 * hh || std::abs(h.normal.dot(d)) < 0.2)) return;
      RayHit front = h;
      if (marchRange(o, d, run.t_in, h.t, options_.safeguard_step, front, nb, evaluations) && front.t < h.t) {
        front.segments = h.segments;
        h = front;
      }
    };
    // A sheet in front of the hit whose cell planes the ray passes only off-centre (weights
    // below the estimate's 0.1, e.g. the near side of a thin double-sided sheet): a second
    // plane iteration from the first crossing of weight >= 0.01 when that lies more than h / 2
    // in front of the hit; its root wins when valid and nearer.
    auto frontRestart = [&](const RayInterval& run, RayHit& h, int& evaluations) {
      if (!options_.front_restart || !(run.front < h.t - 0.5 * s.typicalRadius())) return;
      const double t0 = std::max(run.front, run.t_in);
      const SurfaceEvaluation e = s.evaluateLocal(o + t0 * d, false, nb);
      ++evaluations;
      if (!e.defined()) return;
      RayHit alt = h;
      if (planeIterate(o, d, t0, e, run.t_in - delta, h.t, evaluations, alt, nb) && alt.t < h.t) {
        alt.segments = h.segments;
        h = alt;
      }
    };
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
            frontRestart(run, hit, evaluations);
            certify(run, hit, evaluations);
            hit.iterations = evaluations;
            return true;
          }
          iterations += evaluations;
          // The iteration left the run from a start in the domain: the ray passes the surface
          // (a silhouette), no fallback. (The fallback finds a valid hit for ~1 % of these
          // rays, ~0.03 % of the hits, at ~4x the cost of the rest of the fallbacks; the march
          // of march_failed_runs for 2.5 % of them on the sphere of pss_bench render, at ~100
          // evaluations each, which would cost more than the rest of the image.)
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
      if (plane && found) {
        frontRestart(run, hit, hit.iterations);
        certify(run, hit, hit.iterations);
      } else if (plane && entered && options_.march_failed_runs) {
        // The plane iteration failed from every start of the hierarchy's segments (left them,
        // did not converge, or converged to an invalid point) although the run reached the
        // domain: the march through the run finds the valid root that the iteration missed
        // (the pinholes of ellipsoidal supports: sphere_ellipsoids of pss_bench render 1918
        // of 262 144 pixels missed, 20 with it; +0.44 evaluations per ray on the plain sphere).
        int evaluations = 0;
        found = marchRange(o, d, run.t_in, run.t_out, options_.safeguard_step, hit, nb, evaluations);
        if (found)
          hit.iterations = evaluations;
        else
          iterations += evaluations;
      }
      return found;
    });
  }
  if (!hit.hit()) {
    hit.iterations = iterations;
  } else if (options_.bias_correction && s.biasCorrected()) {
    // The corrected surface f_c = f + a = 0 (math.md 2b) lies a along n from the root of f:
    // along the ray that is a / (n^T d), limited at grazing angles to four times a.
    const Eigen::Vector3d y = hit.point - s.origin();
    const SurfaceEvaluation e = s.evaluateLocal(y, false, nb);
    if (e.defined()) {
      const double a = s.biasLocal(y, e, nb).offset;
      const double dn = e.normal.dot(d);
      const double dt = a / std::copysign(std::max(std::abs(dn), 0.25), dn);
      if (std::isfinite(dt)) {
        hit.t += dt;
        hit.point += dt * d;
      }
    }
  }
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
