// The inductive projection onto a point-sampled cell complex (seed 9.1-9.7, math.md section 10).
#include "pss/cellcomplex/cell_complex.h"

#include "cell_grid.h"
#include "pss/cellcomplex/cell_weights.h"
#include "pss/common/detail/util.h"
#include "pss/common/exceptions.h"
#include "pss/common/symmetric_eigen.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <utility>
#include <vector>

namespace pss {
namespace {

const double kNaN = std::numeric_limits<double>::quiet_NaN();
const Eigen::Vector3d kNaN3 = Eigen::Vector3d::Constant(kNaN);

/// Below this distance (relative to h) a boundary projection is the pole of omega (9.3).
constexpr double kPole = 1e-12;

/** What one sweep knows about one cell at the current point y. */
struct CellEval {
  bool done = false;
  bool valid = false;       // a finite projection P_M(y) exists
  bool in_support = false;  // y lies in the cell's support (own samples or boundary projections weigh)
  Eigen::Vector3d point = kNaN3;      // the candidate P_M(y) (eq. 9.4)
  Eigen::Vector3d local = kNaN3;      // a 1-cell's Q^inf(y) before 9.4 (a start nearby)
  Eigen::Vector3d reference = kNaN3;  // q passed to the cells this one bounds: P_M(y), or S_M(y) of eq. 9.6
  int landed = -1;  // the cell P_M(y) lies on (this cell, or one of its boundary cells after 9.4)
  Eigen::Vector3d normal = kNaN3;   // frame of the landed cell: normal of a 2-cell
  Eigen::Vector3d tangent = kNaN3;  // ... tangent of a 1-cell
  Eigen::Vector3d fit_tangent = kNaN3;  // a 1-cell's own tangent at Q^inf (b_j of attached patches)
  Eigen::Vector3d constraint_normal = Eigen::Vector3d::Zero();   // interpolated normal constraint
  Eigen::Vector3d constraint_tangent = Eigen::Vector3d::Zero();  // a 0-cell's tangent constraint
  PointStatus status = PointStatus::OutOfDomain;
};

/** A boundary projection q_j(z) as seen from one cell during its local iteration. */
struct BoundaryTerm {
  int id;
  Eigen::Vector3d q;
  const CellEval* eval;  // the memoised evaluation at the sweep point, or one in Workspace::pool
};

/** The weighted fit of one cell at the iterate z: centroid (9.2) and frame (9.7). */
struct Fit {
  double weight = 0.0;      // sum of all weights (omega of a pole counts as infinite)
  double own_weight = 0.0;  // sum of theta
  Eigen::Vector3d own_centroid = kNaN3;
  Eigen::Vector3d c = kNaN3;
  int pole = -1;  // index into the boundary terms of a pole, or -1
  std::vector<double> omega;  // per boundary term
  Eigen::Vector3d dir = kNaN3;  // tangent (1-cell) or normal (2-cell)
  bool degenerate = false;
};

/** The reusable storage of the queries of one thread. Every evaluation level (cell
 *  dimension) has its own scratch: a d-cell's evaluation calls only (d-1)-cells', so none is
 *  re-entered. The stamps count sweeps over all queries of the thread, so memoised
 *  evaluations of an earlier query (of any complex) are never taken for current ones. */
struct Workspace {
  std::vector<CellEval> evals;         // per cell, at the sweep point, valid where stamps[id] == stamp
  std::vector<std::uint64_t> stamps;   // per cell
  std::uint64_t counter = 0;           // the last stamp handed out
  std::vector<BoundaryTerm> terms[3];  // per dimension: the boundary terms of the last gather
  std::vector<CellEval> pool[3];       // per dimension: the boundary evaluations at an iterate
  Fit fits[3];                         // per dimension
  std::vector<int> weighted[3];        // per dimension: the boundary terms that weigh
  std::vector<std::pair<int, Eigen::Vector3d>> warm[3];  // per dimension: the boundary's Q^inf at the previous iterate
  std::vector<std::pair<int, double>> samples;           // fitCell's weighted samples
  std::vector<double> hj;                                // the half-space distances (9.5) of a patch's terms
  std::vector<int> hj_corner;                            // per term: the corner whose side signed it, or -1
};

Workspace& threadWorkspace(std::size_t cells) {
  static thread_local Workspace ws;
  if (ws.evals.size() != cells) {
    ws.evals.assign(cells, CellEval());
    ws.stamps.assign(cells, 0);  // below every stamp still to come
  }
  return ws;
}

/** The natural tangent T(x) of a curve (before constraints, seed 9.3.2): the largest
 *  eigenvector of its covariance. */
Eigen::Vector3d naturalTangent(const Eigen::Matrix3d& cov) { return eigenSymmetric3(cov).vectors.col(2); }

}  // namespace

/** The work of one query: the cell evaluations at the sweep point y0, memoised (boundary
 *  cells are shared), and fresh evaluations at the iterates of the local operators. */
struct CellComplex::Query {
  explicit Query(const CellComplex& cc) : self(cc), ws(threadWorkspace(cc.cells_.size())), evals(ws.evals) {}
  const CellComplex& self;
  Workspace& ws;
  std::vector<CellEval>& evals;  // at y0, valid where done(id)
  std::uint64_t stamp = 0;       // the current sweep's: a new sweep invalidates all evals at once
  Eigen::Vector3d y0;
  bool done(int id) const { return ws.stamps[std::size_t(id)] == stamp; }
  void newSweep(const Eigen::Vector3d& y) {
    y0 = y;
    stamp = ++ws.counter;
  }

  const CellEval& eval(int id);
  CellEval evalCell(int id, const Eigen::Vector3d& y, const Eigen::Vector3d* warm = nullptr);
  void gather(int id, const Eigen::Vector3d& z, std::vector<BoundaryTerm>& terms, bool warm = false);
  bool inSupport(int id, const Eigen::Vector3d& y, const std::vector<BoundaryTerm>& terms) const;
  bool fitCell(int id, const Eigen::Vector3d& z, const std::vector<BoundaryTerm>& terms, Fit& fit) const;
};

const CellEval& CellComplex::Query::eval(int id) {
  CellEval& e = evals[std::size_t(id)];
  if (!done(id)) {
    e = evalCell(id, y0);
    e.done = true;
    ws.stamps[std::size_t(id)] = stamp;
  }
  return e;
}

void CellComplex::Query::gather(int id, const Eigen::Vector3d& z, std::vector<BoundaryTerm>& terms, bool warm) {
  const bool at_sweep_point = (z.array() == y0.array()).all();
  const Cell& cell = self.cells_[std::size_t(id)];
  // The boundary curves' projections at the previous iterate of this cell (the terms of the
  // last gather) start their iterations here [recon: the iterates of the local operator move
  // less and less, and so do the curve projections that follow them].
  std::vector<std::pair<int, Eigen::Vector3d>>& starts = ws.warm[std::size_t(cell.dim)];
  starts.clear();
  if (warm && cell.dim == 2)
    for (const BoundaryTerm& t : terms)
      if (t.eval->local.allFinite()) starts.emplace_back(t.id, t.eval->local);
  terms.clear();
  std::vector<CellEval>& pool = ws.pool[std::size_t(cell.dim)];
  pool.clear();
  pool.reserve(cell.boundary.size());  // no reallocation below: the terms point into it
  for (int b : cell.boundary) {
    // Outside a curve's box no sample and no end point weighs at z: it has no projection
    // there, so skipping it changes nothing (0-cells are constant and always taken).
    if (self.cells_[std::size_t(b)].dim > 0 && !at_sweep_point &&
        ((z.array() < self.box_min_[std::size_t(b)].array()).any() ||
         (z.array() > self.box_max_[std::size_t(b)].array()).any()))
      continue;
    if (at_sweep_point) {
      const CellEval& be = eval(b);
      if (be.valid) terms.push_back({b, be.reference, &be});
    } else {
      const Eigen::Vector3d* start = nullptr;
      for (const auto& st : starts)
        if (st.first == b) start = &st.second;
      pool.push_back(evalCell(b, z, start));
      if (pool.back().valid)
        terms.push_back({b, pool.back().reference, &pool.back()});
      else
        pool.pop_back();
    }
  }
}

bool CellComplex::Query::fitCell(int id, const Eigen::Vector3d& z, const std::vector<BoundaryTerm>& terms, Fit& fit) const {
  const Cell& cell = self.cells_[std::size_t(id)];
  const CellComplexOptions& opt = self.options_;
  const double h = cell.h;
  const WeightKernel theta(opt.kernel);
  const detail::CellGrid& grid = *self.grids_[std::size_t(id)];

  // Centroid (9.2): theta over the own samples, omega over the boundary projections.
  Eigen::Vector3d own_sum = Eigen::Vector3d::Zero();
  double own_w = 0.0;
  std::vector<std::pair<int, double>>& weighted = ws.samples;  // the samples that weigh, in grid order
  weighted.clear();
  grid.forEachInBall(z, [&](int i, double d2) {
    const double w = theta.value(std::sqrt(d2) / h);
    if (w > 0.0) {
      own_sum += w * grid.points()[std::size_t(i)];
      own_w += w;
      weighted.push_back({i, w});
    }
  });
  fit.omega.assign(terms.size(), 0.0);
  fit.pole = -1;
  double bw = 0.0;
  Eigen::Vector3d b_sum = Eigen::Vector3d::Zero();
  for (std::size_t k = 0; k < terms.size(); ++k) {
    const double r = (z - terms[k].q).norm();
    if (r < kPole * h) {
      if (fit.pole < 0) fit.pole = int(k);
      continue;
    }
    const double w = singularWeight(r, h);
    fit.omega[k] = w;
    bw += w;
    b_sum += w * terms[k].q;
  }
  fit.own_weight = own_w;
  fit.own_centroid = own_w > 0.0 ? Eigen::Vector3d(own_sum / own_w) : kNaN3;
  fit.weight = own_w + bw;
  if (fit.pole < 0 && !(fit.weight > 0.0)) return false;
  // The pole: omega is infinite, so c is q_j itself (q_j(x) = x implies c(x) = x, 9.2).
  fit.c = fit.pole >= 0 ? terms[std::size_t(fit.pole)].q : Eigen::Vector3d((own_sum + b_sum) / fit.weight);

  // Covariance (9.7). The boundary projections enter as weighted points too [recon: the seed
  // prints only the samples and the constraint frames, but a cell sampled by one point (Fig.
  // 9.6) has no frame without them]; a pole's term vanishes in the limit (c -> q_j).
  const Eigen::Vector3d centre = opt.covariance_at_centroid ? fit.c : z;
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const auto& iw : weighted) {  // the same samples and weights in the same order as above
    const Eigen::Vector3d d = grid.points()[std::size_t(iw.first)] - centre;
    cov.noalias() += iw.second * d * d.transpose();
  }
  for (std::size_t k = 0; k < terms.size(); ++k) {
    if (fit.omega[k] > 0.0) {
      const Eigen::Vector3d d = terms[k].q - centre;
      cov.noalias() += fit.omega[k] * d * d.transpose();
    }
  }

  // Tangent constraints of the boundary samples (seed 9.3), weighted by omega h^2 so that
  // they are commensurate with the sample terms (p - c)(p - c)^T [recon: the seed adds
  // omega T_j T_j^T unscaled].
  Eigen::Vector3d pole_frame = Eigen::Vector3d::Zero();
  if (opt.use_constraints) {
    Eigen::Matrix3d extra = Eigen::Matrix3d::Zero();
    bool have_natural = false;
    Eigen::Vector3d natural = Eigen::Vector3d::Zero();
    for (std::size_t k = 0; k < terms.size(); ++k) {
      const bool is_pole = int(k) == fit.pole;
      const double w = fit.omega[k] * h * h;
      if (!is_pole && !(w > 0.0)) continue;
      const CellEval& b = *terms[k].eval;
      if (cell.dim == 1) {
        Eigen::Vector3d t = Eigen::Vector3d::Zero();
        if (b.constraint_tangent.squaredNorm() > 0.0) {
          t = b.constraint_tangent.normalized();  // 9.3.1: a prescribed curve tangent
        } else if (b.constraint_normal.squaredNorm() > 0.0) {
          // 9.3.2: the natural tangent T projected into the plane of the point's normal,
          // t^ = (n x T) x n, instead of the 2-D frame itself (unstable near q).
          if (!have_natural) {
            natural = naturalTangent(cov);
            have_natural = true;
          }
          const Eigen::Vector3d n = b.constraint_normal.normalized();
          t = n.cross(natural).cross(n);
          if (t.norm() < 1e-12) continue;
          t.normalize();
        } else {
          continue;
        }
        if (is_pole) pole_frame = t;
        else extra.noalias() += w * t * t.transpose();
      } else if (cell.dim == 2 && b.constraint_normal.squaredNorm() > 0.0) {
        const Eigen::Vector3d n = b.constraint_normal.normalized();
        if (is_pole) pole_frame = n;
        else extra.noalias() += w * (Eigen::Matrix3d::Identity() - n * n.transpose());
      }
    }
    cov += extra;
  }

  // The frame: a patch's normal is the smallest eigenvector of cov, a curve's tangent the
  // largest, i.e. the smallest of trace I - cov (eigenvalues lambda_0 + lambda_1 <= ... ,
  // positive semi-definite, the same gap). The Newton solver of the smallest pair is a fifth
  // of the closed form; it declines a nearly repeated pair, which the closed form then judges.
  const double trace = cov.trace();
  if (!std::isfinite(trace)) return false;
  double gap = 0.0;
  bool solved = false;
  if (trace > 0.0) {
    double l0 = 0.0, l1 = 0.0;
    Eigen::Vector3d v;
    const Eigen::Matrix3d m = cell.dim == 1 ? Eigen::Matrix3d(trace * Eigen::Matrix3d::Identity() - cov) : cov;
    if (smallestEigenpair(m, l0, l1, v)) {
      gap = l1 - l0;
      fit.dir = v;
      solved = true;
    }
  }
  if (!solved) {
    const SymmetricEigen3 eig = eigenSymmetric3(cov);
    gap = cell.dim == 1 ? eig.values(2) - eig.values(1) : eig.values(1) - eig.values(0);
    fit.dir = cell.dim == 1 ? eig.vectors.col(2) : eig.vectors.col(0);
  }
  // A spread of the weighted points below 1e-7 h is one point: the covariance of a single
  // sample (a curve at the rim of its support) is rounding noise of about 1e-34, whose
  // eigenvectors passed the relative gap, and the curve projected onto a line in an arbitrary
  // direction; its term, 0.17 from the curve and next to the query, pulled the patch it bounds
  // (a noisy cube face failed). A pole's frame is set below.
  const double min_trace = fit.pole >= 0 ? 0.0 : 1e-14 * h * h * fit.weight;
  fit.degenerate = !(trace > min_trace) || !(gap > opt.eigen_gap * trace);
  if (pole_frame.squaredNorm() > 0.0) {
    // At the pole omega is infinite: the prescribed frame is the frame [recon: exact
    // interpolation of the constraint instead of a dominant but finite term].
    fit.dir = pole_frame;
    fit.degenerate = false;
  }
  return true;
}

bool CellComplex::Query::inSupport(int id, const Eigen::Vector3d& y, const std::vector<BoundaryTerm>& terms) const {
  const Cell& cell = self.cells_[std::size_t(id)];
  for (const BoundaryTerm& t : terms)
    if ((y - t.q).norm() < cell.h) return true;  // omega > 0, or the pole
  return self.grids_[std::size_t(id)]->anyInBall(y);
}

CellEval CellComplex::Query::evalCell(int id, const Eigen::Vector3d& y, const Eigen::Vector3d* warm) {
  const Cell& cell = self.cells_[std::size_t(id)];
  const CellComplexOptions& opt = self.options_;
  CellEval out;
  const double h = cell.h;

  if (cell.dim == 0) {
    // Step 1 of the induction: a 0-cell projects to its location, wherever y is; whether it
    // is a candidate depends on its support.
    const CellSample& s = cell.samples.front();
    out.valid = true;
    out.point = s.position;
    out.reference = s.position;
    out.in_support = (y - s.position).norm() < h;
    out.landed = id;
    out.constraint_normal = s.normal;
    out.constraint_tangent = s.tangent;
    out.status = PointStatus::Ok;
    return out;
  }

  // Q^inf(y): the almost-orthogonal form keeps y and refits at the iterate z (seed 3.1, 9.2),
  // the boundary projections included: q_j(z) is recomputed at every iterate, so that the
  // fixed point z* has P_M(z*) = z* (a point of the cell), not only of the geometry frozen at
  // q_j(y) [recon].
  std::vector<BoundaryTerm>& terms = ws.terms[std::size_t(cell.dim)];
  Fit& fit = ws.fits[std::size_t(cell.dim)];
  Eigen::Vector3d z = y;
  if (warm) {
    // Started at a nearby fixed point: whether y is in the support is decided at y itself, as
    // the first fit would (some sample or boundary projection within h).
    gather(id, y, terms);
    if (!inSupport(id, y, terms)) {
      out.status = PointStatus::OutOfDomain;
      return out;
    }
    out.in_support = true;
    z = *warm;
  }
  Eigen::Vector3d q = kNaN3;
  bool converged = false;
  Eigen::Vector3d prev_step = Eigen::Vector3d::Zero();
  bool extrapolated = false;
  for (int it = 0; it < opt.max_local_iterations; ++it) {
    gather(id, z, terms, it > 0);
    if (!fitCell(id, z, terms, fit)) {
      out.status = PointStatus::OutOfDomain;  // no weight at y (not in support) or the iterate left it
      return out;
    }
    if (it == 0) out.in_support = true;
    // Only boundary projections weigh: the boundary is the geometry (below). Iterating on with
    // the frame of boundary points alone went astray: a fandisk curve, queried past its end
    // point, took a frame from its end point alone, stepped back onto its samples, and cycled
    // between the two, so the face it bounds lost that term every other step and never
    // converged either (a ray passed through the face there).
    if (fit.own_weight == 0.0) break;
    if (fit.degenerate) break;
    if (cell.dim == 1) q = fit.c + fit.dir * fit.dir.dot(y - fit.c);
    else q = y - fit.dir * fit.dir.dot(y - fit.c);
    if (!q.allFinite()) break;
    const Eigen::Vector3d sv = q - z;
    const double step = sv.norm();
    z = q;
    if (step < opt.local_tolerance * h) {
      converged = true;
      break;
    }
    // Where a coarsely sampled patch moves its plane nearly as fast as the iterate, the
    // iteration converges linearly with a rate near one, or oscillates about the fixed point
    // (the fandisk's largest patch: steps alternating in direction, each 0.945 of the last,
    // over 100 iterations). When two successive steps are (anti-)parallel and shrink by rho,
    // the rest is a geometric series of ratio r = +-rho: jump by its sum, r / (1 - r) times
    // the last step (Aitken), as the surface's projection does; the fixed point is the same,
    // the iteration goes on to confirm it. Only after 8 iterations, so that the usual few
    // are untouched; never twice in a row.
    const double pn = prev_step.norm();
    if (it >= 8 && !extrapolated && pn > 0.0) {
      const double rho = step / pn;
      const double cosine = sv.dot(prev_step) / (step * pn);
      if (rho > 0.3 && rho < 0.99 && std::abs(cosine) > 0.95) {
        const double r = cosine > 0.0 ? rho : -rho;
        z += sv * std::min(r / (1.0 - r), 100.0);
        extrapolated = true;
        prev_step.setZero();
        continue;
      }
    }
    extrapolated = false;
    prev_step = sv;
  }

  // Nearest weighted boundary projection to y, for the degenerate fallback.
  const auto nearestBoundary = [&](const std::vector<int>& which) {
    int best = -1;
    double bd = std::numeric_limits<double>::infinity();
    for (int k : which) {
      const double d = (y - terms[std::size_t(k)].q).norm();
      if (d < bd) {
        bd = d;
        best = k;
      }
    }
    return best;
  };
  const auto landOnBoundary = [&](int k) {
    const CellEval& b = *terms[std::size_t(k)].eval;
    out.valid = true;
    out.point = b.point;
    out.reference = b.point;
    out.landed = b.landed;
    out.normal = b.normal;
    out.tangent = b.tangent;
    out.status = PointStatus::Ok;
  };
  std::vector<int>& weighted = ws.weighted[std::size_t(cell.dim)];
  weighted.clear();
  for (std::size_t k = 0; k < terms.size(); ++k)
    if (fit.omega[k] > 0.0 || int(k) == fit.pole) weighted.push_back(int(k));

  if (!weighted.empty() && fit.own_weight == 0.0) {
    // Only boundary projections weigh: none of the cell's own samples is in reach, so the cell
    // has no geometry of its own here and the nearest boundary projection is the candidate
    // [recon]. The centroid and frame of boundary points alone (collinear points along a
    // curve, a frame from their constraints) would extend the cell as a plane through its
    // boundary on either side of it, and the half-space (9.4) would take its side from a
    // centroid of boundary points: on the fandisk a flat face reached on past its top edge,
    // and a trimmed patch went on as the curve's tangent plane beyond the trimming curve.
    landOnBoundary(nearestBoundary(weighted));
    if (cell.dim == 1) out.fit_tangent = kNaN3;
    return out;
  }
  if (fit.degenerate) {
    out.status = PointStatus::Degenerate;  // too few points for a frame
    return out;
  }
  if (!converged || !q.allFinite()) {
    out.status = q.allFinite() ? PointStatus::NoConvergence : PointStatus::Degenerate;
    return out;
  }

  if (cell.dim == 1) out.local = q;

  // Interpolated constraint normal of a curve (passed on to the patches it bounds, 9.3.1):
  // the theta-weighted average of its samples' normals, sign-aligned to the first.
  if (cell.dim == 1 && opt.use_constraints && self.has_normals_[std::size_t(id)]) {
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    Eigen::Vector3d ref = Eigen::Vector3d::Zero();
    const WeightKernel theta(opt.kernel);
    const detail::CellGrid& grid = *self.grids_[std::size_t(id)];
    grid.forEachInBall(q, [&](int i, double d2) {
      const Eigen::Vector3d& n = cell.samples[std::size_t(i)].normal;
      if (n.squaredNorm() == 0.0) return;
      if (ref.squaredNorm() == 0.0) ref = n;
      sum += theta.value(std::sqrt(d2) / h) * (n.dot(ref) < 0.0 ? Eigen::Vector3d(-n) : n);
    });
    if (sum.norm() > 0.0) out.constraint_normal = sum.normalized();
  }

  // Half-space restriction (9.4, 9.5): b_j tangent to the cell and normal to the boundary
  // frame at q_j, signed so that the centroid lies on its positive side.
  const std::vector<PatchCorner>& corners = self.corners_[std::size_t(id)];
  std::vector<double>& hjs = ws.hj;
  std::vector<int>& hj_corner = ws.hj_corner;
  hjs.assign(terms.size(), std::numeric_limits<double>::infinity());  // infinity: no restriction
  hj_corner.assign(terms.size(), -1);
  for (int k : weighted) {
    const BoundaryTerm& t = terms[std::size_t(k)];
    Eigen::Vector3d b;
    if (cell.dim == 1) {
      b = fit.dir;
    } else {
      const Eigen::Vector3d& tj = t.eval->fit_tangent;
      if (!tj.allFinite()) continue;
      b = tj.cross(fit.dir);
      const double bn = b.norm();
      if (!(bn > 1e-12)) continue;
      b /= bn;
    }
    // Within h of a corner of the patch, the patch's side of the curve is the one found at the
    // corner (build(): the side of the samples alongside the curve there) [recon]. Elsewhere it is
    // the side of the cell's own samples' centroid [recon; the seed signs b_j by c_M, which also
    // holds the other boundary projections: next to a reflex corner those of the other curve
    // lie beyond this one's line and turned b_j round, so a fandisk face went on into the notch
    // between its two curves]. The same as c_M's with one boundary term.
    int corner = -1;
    double corner_d = h;
    for (std::size_t c = 0; c < corners.size(); ++c) {
      const PatchCorner& pc = corners[c];
      const int a = pc.curve[0] == t.id ? 0 : pc.curve[1] == t.id ? 1 : -1;
      if (a < 0) continue;
      const double d = (t.q - self.cells_[std::size_t(pc.point)].samples.front().position).norm();
      if (d < corner_d && std::abs(b.dot(pc.side[a])) > 0.1) {
        corner_d = d;
        corner = int(c);
      }
    }
    double side;
    if (corner >= 0) {
      const PatchCorner& pc = corners[std::size_t(corner)];
      side = b.dot(pc.side[pc.curve[0] == t.id ? 0 : 1]);
    } else {
      side = b.dot(fit.own_centroid - t.q);
      if (std::abs(side) <= 1e-14 * h) side = b.dot(fit.c - t.q);
      if (std::abs(side) <= 1e-14 * h) continue;
    }
    if (side < 0.0) b = -b;
    hjs[std::size_t(k)] = b.dot(q - t.q);  // (9.5)
    hj_corner[std::size_t(k)] = corner;
  }
  // At a reflex corner the patch is the union of its two curves' half-spaces: inside either
  // one is inside (the seed's cells are intersections of half-spaces, so a non-smooth junction
  // had to be convex, seed 9.2.2).
  for (int k : weighted) {
    const int c = hj_corner[std::size_t(k)];
    if (c < 0 || !corners[std::size_t(c)].reflex || !(hjs[std::size_t(k)] < 0.0)) continue;
    const int other = corners[std::size_t(c)].curve[0] == terms[std::size_t(k)].id ? corners[std::size_t(c)].curve[1]
                                                                                  : corners[std::size_t(c)].curve[0];
    for (int m : weighted)
      if (terms[std::size_t(m)].id == other && hjs[std::size_t(m)] >= 0.0)
        hjs[std::size_t(k)] = std::numeric_limits<double>::infinity();
  }
  int fail = -1;
  double fail_dist = std::numeric_limits<double>::infinity();
  double fail_hj = 0.0;
  for (int k : weighted) {
    const double hj = hjs[std::size_t(k)];
    if (hj < 0.0) {
      const double d = (y - terms[std::size_t(k)].q).norm();
      if (d < fail_dist) {
        fail_dist = d;
        fail = k;
        fail_hj = hj;
      }
    }
  }
  if (cell.dim == 1) out.fit_tangent = fit.dir;
  if (fail >= 0) {
    // Outside a half-space the cell has no geometry (9.4): the candidate is q_j. With the
    // smooth blend (9.6) only the reference point handed to the cells bounded by this one
    // is blended [recon: S_M has no fixed points where h_j < 0, so the repeated sweep could
    // not converge on it; the seed uses S_M for the attached cells' geometry].
    landOnBoundary(fail);
    if (opt.boundary_mode == BoundaryMode::SmoothBlend)
      out.reference = smoothBoundaryBlend(q, terms[std::size_t(fail)].q, fail_hj, h);
    return out;
  }
  out.valid = true;
  out.landed = id;
  out.status = PointStatus::Ok;
  if (cell.dim == 1) out.tangent = fit.dir;
  else out.normal = fit.dir;
  out.point = q;
  out.reference = q;
  return out;
}

CellProjection CellComplex::projectImpl(const Eigen::Vector3d& x, int only_cell) const {
  CellProjection res;
  if (!x.allFinite()) {
    res.status = PointStatus::InvalidInput;
    return res;
  }
  std::vector<int> closure_cells;  // onto one cell: it and its closure, in dimension order
  if (only_cell >= 0) {
    std::vector<char> in(cells_.size(), 0);
    std::vector<int> stack{only_cell};
    in[std::size_t(only_cell)] = 1;
    while (!stack.empty()) {
      const int c = stack.back();
      stack.pop_back();
      for (int b : cells_[std::size_t(c)].boundary)
        if (!in[std::size_t(b)]) {
          in[std::size_t(b)] = 1;
          stack.push_back(b);
        }
    }
    for (int id : order_)
      if (in[std::size_t(id)]) closure_cells.push_back(id);
  }
  const std::vector<int>& active = only_cell >= 0 ? closure_cells : order_;

  Query query(*this);
  Eigen::Vector3d y = x;
  Eigen::Vector3d before_last = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  int cycle_cell = -1;  // the cell landed on at the previous sweep
  for (int sweep = 1; sweep <= options_.max_sweeps; ++sweep) {
    query.newSweep(y);
    if (sweep > 1 && res.cell >= 0) {
      // The confirming sweep at P(x): the landed cell's candidate (or, onto one cell, that
      // cell's) comes back to y within the tolerance, so no candidate is nearer than that;
      // accept it without evaluating the rest (an exact tie with another cell's candidate is
      // the only case a full sweep could name another cell, at the same point).
      const int id = only_cell >= 0 ? only_cell : res.cell;
      const CellEval& e = query.eval(id);
      if (e.valid && e.in_support && e.landed == res.cell &&
          (e.point - y).norm() < options_.sweep_tolerance * cells_[std::size_t(res.cell)].h) {
        res.point = e.point;
        res.normal = e.normal;
        res.tangent = e.tangent;
        res.sweeps = sweep;
        res.status = PointStatus::Ok;
        return res;
      }
    }
    // One inductive sweep (9.1): cells in dimension order, boundaries first (memoised).
    int best = -1;
    double best_d = std::numeric_limits<double>::infinity();
    for (int id : active) {
      const Eigen::Vector3d& lo = box_min_[std::size_t(id)];
      const Eigen::Vector3d& hi = box_max_[std::size_t(id)];
      if ((y.array() < lo.array()).any() || (y.array() > hi.array()).any()) continue;
      const CellEval& e = query.eval(id);
      if (only_cell >= 0 && id != only_cell) continue;
      if (!e.valid || !e.in_support) continue;
      const double d = (e.point - y).norm();
      // Nearest candidate; ties to the lower-dimensional landing cell, then the lower id.
      if (best < 0 || d < best_d ||
          (d == best_d && (cells_[std::size_t(e.landed)].dim < res.dim ||
                           (cells_[std::size_t(e.landed)].dim == res.dim && e.landed < res.cell)))) {
        best = id;
        best_d = d;
        res.cell = e.landed;
        res.dim = cells_[std::size_t(e.landed)].dim;
      }
    }
    res.sweeps = sweep;
    if (sweep == 1 && best >= 0) {
      // The nearest candidate outside the winner and its closure (the ray's step bound).
      std::vector<int> closure{best};
      for (std::size_t k = 0; k < closure.size(); ++k)
        for (int b : cells_[std::size_t(closure[k])].boundary)
          if (std::find(closure.begin(), closure.end(), b) == closure.end()) closure.push_back(b);
      for (int id : active) {
        const CellEval& e = query.evals[std::size_t(id)];
        if (!query.done(id) || !e.valid || !e.in_support) continue;
        if (std::find(closure.begin(), closure.end(), id) != closure.end()) continue;
        res.other_distance = std::min(res.other_distance, (e.point - y).norm());
      }
    }
    if (best < 0) {
      // No candidate: say why, if a cell in reach failed numerically.
      CellProjection none;
      none.sweeps = sweep;
      none.status = PointStatus::OutOfDomain;
      for (int id : active) {
        const CellEval& e = query.evals[std::size_t(id)];
        if (query.done(id) && e.status == PointStatus::Degenerate) none.status = PointStatus::Degenerate;
        if (query.done(id) && e.status == PointStatus::NoConvergence && none.status == PointStatus::OutOfDomain)
          none.status = PointStatus::NoConvergence;
      }
      return none;
    }
    const CellEval& e = query.evals[std::size_t(best)];
    res.point = e.point;
    res.normal = e.normal;
    res.tangent = e.tangent;
    const double step = (e.point - y).norm();
    const double h_landed = cells_[std::size_t(res.cell)].h;
    // A two-cycle at the precision of the local solves: the sweep comes back to the point
    // before last, which is less than 1e-7 h away. The fixed point is not unique at that
    // precision there (the local fixed points are found to local_tolerance x h only, and the
    // face's plane moves with the point): either point is the projection to that precision
    // [recon; 2 of the 1538 noisy-cube bench queries cycled 1.1e-9 h apart and failed].
    const bool two_cycle = sweep >= 3 && res.cell == cycle_cell && (e.point - before_last).norm() < options_.sweep_tolerance * h_landed &&
                           step < 1e-7 * h_landed;
    before_last = y;
    cycle_cell = res.cell;
    y = e.point;
    if (step < options_.sweep_tolerance * h_landed || two_cycle) {
      res.status = PointStatus::Ok;
      return res;
    }
  }
  res.status = PointStatus::NoConvergence;
  return res;
}

CellProjection CellComplex::project(const Eigen::Vector3d& x) const {
  requireBuilt("project");
  return projectImpl(x, -1);
}

CellProjection CellComplex::projectOntoCell(int id, const Eigen::Vector3d& x) const {
  requireBuilt("projectOntoCell");
  if (id < 0 || id >= size())
    throw InvalidInputError("CellComplex::projectOntoCell: cell id " + std::to_string(id) + " out of range [0, " +
                            std::to_string(size()) + ")");
  return projectImpl(x, id);
}

std::vector<CellProjection> CellComplex::projectPoints(const Eigen::Ref<const Eigen::Matrix3Xd>& points) const {
  requireBuilt("projectPoints");
  const long n = long(points.cols());
  std::vector<CellProjection> out(static_cast<std::size_t>(n));
  const int threads = detail::threadCount(options_.threads);
  // Every point is independent and written to its own slot: identical for any thread count.
#pragma omp parallel for schedule(dynamic, 64) num_threads(threads)
  for (long i = 0; i < n; ++i) out[std::size_t(i)] = projectImpl(points.col(i), -1);
  return out;
}

}  // namespace pss
