// The particle system of the floaters (seed 8.3.3, math.md section 9): Gaussian repulsion at
// the spacing of the lfs field, tangential Euler steps with a projection step after each,
// energy backtracking, and population control by fission and death.
#include "floaters_internal.h"

#include <pss/common/detail/util.h>
#include <pss/common/exceptions.h>
#include <pss/common/symmetric_eigen.h>
#include <pss/floaters/floater_resampler.h>

#include <omp.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

namespace pss {

const char* toString(FloaterStop s) {
  switch (s) {
    case FloaterStop::Converged: return "converged";
    case FloaterStop::MaxIterations: return "iteration limit";
  }
  return "unknown";
}

namespace {
using detail::formatNumber;

void checkOptions(const FloaterOptions& o) {
  const std::string fn = "pss::resampleFloaters: ";
  auto need = [&](bool ok, const std::string& what) {
    if (!ok) throw InvalidInputError(fn + what);
  };
  need(o.rho > 0.0 && std::isfinite(o.rho), "rho = " + formatNumber(o.rho) + " must be positive");
  need(o.dt > 0.0 && std::isfinite(o.dt), "dt = " + formatNumber(o.dt) + " must be positive");
  need(o.max_iterations >= 1, "max_iterations = " + std::to_string(o.max_iterations) + " must be >= 1");
  need(o.tolerance > 0.0, "tolerance = " + formatNumber(o.tolerance) + " must be positive");
  need(o.energy_tolerance >= 0.0, "energy_tolerance = " + formatNumber(o.energy_tolerance) + " must be >= 0");
  need(o.stable_iterations >= 1, "stable_iterations = " + std::to_string(o.stable_iterations) + " must be >= 1");
  need(o.support_scale >= 1.0, "support_scale = " + formatNumber(o.support_scale) + " must be >= 1");
  need(o.alpha > 0.0, "alpha = " + formatNumber(o.alpha) + " must be positive");
  need(o.fission_energy >= 0.0 && o.fission_energy < o.death_energy,
       "fission_energy = " + formatNumber(o.fission_energy) + " must be >= 0 and below death_energy = " +
           formatNumber(o.death_energy));
  need(o.equilibrium > 0.0, "equilibrium = " + formatNumber(o.equilibrium) + " must be positive");
  need(o.lfs_sites >= 0, "lfs_sites = " + std::to_string(o.lfs_sites) + " must be >= 0");
}

/** The particles (structure of arrays; index order is creation order). */
struct Particles {
  std::vector<Eigen::Vector3d> x, normal, force, last;
  std::vector<double> sigma, step, energy, nearest, drift, gain;
  std::vector<std::uint64_t> id;
  std::vector<char> fixed;
  std::size_t size() const { return x.size(); }
  void push(const Eigen::Vector3d& p, const Eigen::Vector3d& n, double s, double st, std::uint64_t i, char f) {
    x.push_back(p);
    normal.push_back(n);
    force.push_back(Eigen::Vector3d::Zero());
    sigma.push_back(s);
    step.push_back(st);
    energy.push_back(0.0);
    nearest.push_back(std::numeric_limits<double>::infinity());
    drift.push_back(0.0);
    last.push_back(Eigen::Vector3d::Zero());
    gain.push_back(1.0);
    id.push_back(i);
    fixed.push_back(f);
  }
  void pushCopy(const Particles& o, std::size_t i) {
    push(o.x[i], o.normal[i], o.sigma[i], o.step[i], o.id[i], o.fixed[i]);
    force.back() = o.force[i];
    energy.back() = o.energy[i];
    nearest.back() = o.nearest[i];
    drift.back() = o.drift[i];
    last.back() = o.last[i];
    gain.back() = o.gain[i];
  }
};

/** The particles bucketed by sigma: level l holds sigma in [2^l, 2^(l+1)) x sigma_min, in a
 *  grid of cell 8 x its largest sigma. A query of radius 4 sigma_i visits only the levels that
 *  a particle within that radius can be on (sigma follows an L-Lipschitz lfs: over 4 sigma_i
 *  it changes by at most 2 rho L sigma_i), each in a few cells, however widely sigma varies
 *  (cells of twice the largest query radius of their own level: a query from the level above
 *  meets at most 2 x 2 x 2 of them; with cells of 4 sigma the lookups of the empty cells took
 *  half the time of the pair sums at rho = 0.5). */
struct LevelGrids {
  double sigma_min = 1.0;
  std::vector<detail::PointGrid> grid;
  std::vector<std::vector<int>> members;
  std::vector<std::vector<Eigen::Vector3d>> points;
  int level(double sigma) const { return std::max(0, static_cast<int>(std::floor(std::log2(sigma / sigma_min)))); }
  void build(const std::vector<Eigen::Vector3d>& x, const std::vector<double>& sigma, int threads) {
    sigma_min = *std::min_element(sigma.begin(), sigma.end());
    int top = 0;
    for (double s : sigma) top = std::max(top, level(s));
    members.assign(top + 1, {});
    points.assign(top + 1, {});
    for (std::size_t i = 0; i < x.size(); ++i) {
      const int l = level(sigma[i]);
      members[l].push_back(static_cast<int>(i));
      points[l].push_back(x[i]);
    }
    grid.assign(top + 1, detail::PointGrid());
    for (int l = 0; l <= top; ++l)
      if (!points[l].empty()) grid[l].build(points[l], 8.0 * sigma_min * std::ldexp(1.0, l + 1), threads);
  }
  /** f(j) for the particles in the cells that overlap the ball (x, radius), on the levels of
   *  sigma (1 -+ spread). */
  template <typename F>
  void forEachNear(const Eigen::Vector3d& x, double sigma, double radius, double spread, F&& f) const {
    const double lo = sigma * std::max(1e-3, 1.0 - spread), hi = sigma * (1.0 + spread);
    const int l0 = level(lo), l1 = std::min<int>(static_cast<int>(grid.size()) - 1, level(hi));
    for (int l = l0; l <= l1; ++l)
      if (!points[l].empty()) grid[l].forEachNear(x, radius, [&](int k) { f(members[l][k]); });
  }
};

/** E_i and the tangential desired velocity D_i of every particle: the pair energy
 *  E_ij = alpha exp(-|r_ij|^2 / 2 s_ij^2) with s_ij = (sigma_i + sigma_j) / 2 within 3 s_ij
 *  (symmetric, so that sum E is a potential and the steps descend it [recon]; WH94 has
 *  sigma_i in E_ij and sigma_j in E_ji), and D_i = -sigma_i^2 grad_i sum E = sum_j
 *  (sigma_i / s_ij)^2 E_ij r_ij, WH94's scaling. Returns sum E_i (each pair counted twice).
 *  \a spread: the relative change of sigma over 4 sigma. */
double computeForces(Particles& P, double alpha, double spread, LevelGrids& grids, int threads) {
  const long n = static_cast<long>(P.size());
  grids.build(P.x, P.sigma, threads);
#pragma omp parallel for schedule(dynamic, 256) num_threads(threads)
  for (long i = 0; i < n; ++i) {
    const Eigen::Vector3d xi = P.x[i];
    const double si = P.sigma[i];
    double e = 0.0, nearest = std::numeric_limits<double>::infinity();
    Eigen::Vector3d d = Eigen::Vector3d::Zero();
    grids.forEachNear(xi, si, 4.0 * si, spread, [&](int j) {
      if (j == i) return;
      const Eigen::Vector3d r = xi - P.x[j];
      const double r2 = r.squaredNorm(), sij = 0.5 * (si + P.sigma[j]);
      nearest = std::min(nearest, r2);
      if (r2 >= 9.0 * sij * sij) return;
      const double eij = alpha * std::exp(-r2 / (2.0 * sij * sij));
      e += eij;
      d += (eij * (si * si) / (sij * sij)) * r;
    });
    const Eigen::Vector3d& nu = P.normal[i];
    P.energy[i] = e;
    P.nearest[i] = std::sqrt(nearest);
    P.force[i] = d - nu * nu.dot(d);
  }
  double total = 0.0;  // in index order: the same sum for any thread count
  for (double e : P.energy) total += e;
  return total;
}

/** A tangential move shorter than this x sigma (summed since the last projection) is not
 *  projected [recon]: it leaves the surface by at most k (0.05 sigma)^2 / 2 < 1e-4 lfs, and
 *  the final placement projects every particle. Near equilibrium nearly every move is this
 *  short, and an iteration costs the pair sums only. */
constexpr double kLazy = 0.05;

/** Moves every free particle by dt D_i (at most sigma_i / 2), then projects it onto the
 *  surface: almost-orthogonal steps, one and up to two more while a step exceeds sigma / 20
 *  (where the frame turns quickly one step leaves the point well off the surface), unless the
 *  moves since the last projection add up to less than kLazy sigma. A particle whose move
 *  leaves the valid surface, or whose projection jumps by more than sigma (another sheet, a
 *  thin part), stays. With \a update_sigma, sigma_i follows the lfs at the new position. */
void moveParticles(Particles& P, const PointSetSurface& surface, const LocalFeatureSize& lfs, double rho, double dt,
                   bool update_sigma, int threads) {
  const long n = static_cast<long>(P.size());
#pragma omp parallel num_threads(threads)
  {
    PointSetSurface::Neighborhood nb;
#pragma omp for schedule(dynamic, 256)
    for (long i = 0; i < n; ++i) {
      if (P.fixed[i]) {
        P.step[i] = 0.0;
        continue;
      }
      // Per-particle gain [recon]: halved when the force turns against the last move (an
      // oscillation: the step overshoots the particle's own well), grown by 1.2 while it keeps
      // its direction, within [1/256, 4].
      const double turn = P.force[i].dot(P.last[i]);
      if (turn < 0.0) P.gain[i] = std::max(1.0 / 256.0, 0.5 * P.gain[i]);
      else if (turn > 0.0) P.gain[i] = std::min(4.0, 1.2 * P.gain[i]);
      Eigen::Vector3d dx = (dt * P.gain[i]) * P.force[i];
      const double cap = 0.5 * P.sigma[i], len = dx.norm();
      if (len > cap) dx *= cap / len;
      Eigen::Vector3d y = P.x[i] + dx;
      const double drift = P.drift[i] + dx.norm();
      if (drift < kLazy * P.sigma[i]) {
        P.step[i] = dx.norm();
        P.last[i] = dx;
        P.x[i] = y;
        P.drift[i] = drift;
        if (update_sigma) P.sigma[i] = 0.5 * rho * lfs.at(y);
        continue;
      }
      nb.clear();  // a fresh workspace: bit-identical results for any thread count
      SurfaceEvaluation e = surface.evaluate(y, false, nb);
      Eigen::Vector3d q = y - e.normal * e.normal.dot(y - e.centroid);
      for (int extra = 0; extra < 2 && e.ok() && (q - y).norm() > 0.05 * P.sigma[i]; ++extra) {
        y = q;
        // The same workspace: q is within its margin of y, so the supports are the same and the
        // result depends on this particle's own steps only (any thread count).
        e = surface.evaluate(y, false, nb);
        q = y - e.normal * e.normal.dot(y - e.centroid);
      }
      if (!e.ok() || (q - P.x[i]).norm() > P.sigma[i]) {
        P.step[i] = 0.0;
        P.last[i].setZero();
        continue;
      }
      P.step[i] = (q - P.x[i]).norm();
      P.last[i] = q - P.x[i];
      P.x[i] = q;
      P.normal[i] = e.normal;
      P.drift[i] = 0.0;
      if (update_sigma) P.sigma[i] = 0.5 * rho * lfs.at(q);
    }
  }
}

/** Free points projected onto the surface, fixed ones left where they are, each with its
 *  normal: the exact one (-grad f / |grad f|) with \a exact, else the frame normal n(x).
 *  \a ok: a free point's projection succeeded (fixed points always are). */
void placeOnSurface(const PointSetSurface& surface, const std::vector<Eigen::Vector3d>& p,
                    const std::vector<char>& fixed, bool exact, int threads, std::vector<Eigen::Vector3d>& x,
                    std::vector<Eigen::Vector3d>& normal, std::vector<char>& ok) {
  const long n = static_cast<long>(p.size());
  x.assign(p.size(), Eigen::Vector3d::Zero());
  normal.assign(p.size(), Eigen::Vector3d::UnitZ());
  ok.assign(p.size(), 0);
  ProjectionOptions po;
  po.compute_curvature = false;
  po.compute_normal = exact;
#pragma omp parallel num_threads(threads)
  {
    PointSetSurface::Neighborhood nb;
#pragma omp for schedule(dynamic, 64)
    for (long i = 0; i < n; ++i) {
      nb.clear();  // a fresh workspace: bit-identical results for any thread count
      if (fixed[i]) {
        const SurfaceEvaluation e = surface.evaluate(p[i], exact, nb);
        const double g = exact ? e.gradient.norm() : 0.0;
        x[i] = p[i];
        if (e.defined()) normal[i] = g > 0.0 ? Eigen::Vector3d(-e.gradient / g) : e.normal;
        ok[i] = 1;
        continue;
      }
      const ProjectionResult r = surface.project(p[i], po, nb);
      if (!r.ok()) continue;
      x[i] = r.point;
      normal[i] = exact ? r.normal : r.frame_normal;
      ok[i] = 1;
    }
  }
}

/** Newborn particles (id >= \a first_new) are placed in their parent's tangent plane, which is
 *  off the surface by up to ~k d^2 and more where the parent's frame normal turns quickly: they
 *  are projected onto the surface (to convergence, with their own frame normal and sigma);
 *  those whose projection fails are dropped. A newborn left off the surface by more than sigma
 *  could never move (every move would be refused as a jump) and would stay on top of another. */
void settleNewborns(Particles& P, std::uint64_t first_new, const PointSetSurface& surface,
                    const LocalFeatureSize& lfs, double rho, int threads) {
  std::vector<std::size_t> born;
  for (std::size_t i = 0; i < P.size(); ++i)
    if (P.id[i] >= first_new) born.push_back(i);
  if (born.empty()) return;
  std::vector<Eigen::Vector3d> p(born.size()), x, nrm;
  for (std::size_t k = 0; k < born.size(); ++k) p[k] = P.x[born[k]];
  std::vector<char> ok;
  placeOnSurface(surface, p, std::vector<char>(p.size(), 0), false, threads, x, nrm, ok);
  std::vector<char> drop(P.size(), 0);
  for (std::size_t k = 0; k < born.size(); ++k) {
    const std::size_t i = born[k];
    if (!ok[k]) {
      drop[i] = 1;
      continue;
    }
    P.x[i] = x[k];
    P.normal[i] = nrm[k];
    P.sigma[i] = 0.5 * rho * lfs.at(x[k]);
  }
  if (std::none_of(drop.begin(), drop.end(), [](char d) { return d != 0; })) return;
  Particles kept;
  for (std::size_t i = 0; i < P.size(); ++i)
    if (!drop[i]) kept.pushCopy(P, i);
  P = std::move(kept);
}

/** Seeding [recon]: the initial floaters are a random subset, as sparse or as dense as the
 *  caller chose, and WH's fission and death change the population by a few percent per
 *  iteration. Here each free floater i estimates the area it stands for from its k = 8 nearest
 *  floaters, A_i = pi r_8^2 / 8, and the number of floaters hexagonal packing at spacing d_i puts
 *  there, m_i = A_i / (0.866 d_i^2). Below 1 it stays with probability m_i (a hash of seed and
 *  floater); above, m_i - 1 children join it on a Vogel spiral over the disc of area A_i in its
 *  tangent plane (at most 63). The population then starts near its final size and the
 *  relaxation does the rest. */
void seedPopulation(Particles& P, std::uint64_t& next_id, std::uint64_t seed, double rho,
                           const LocalFeatureSize& lfs, const PointSetSurface& surface, int threads) {
  const long n = static_cast<long>(P.size());
  if (n < 9) return;
  std::vector<double> sorted_sigma(P.sigma);
  std::nth_element(sorted_sigma.begin(), sorted_sigma.begin() + n / 2, sorted_sigma.end());
  detail::PointGrid grid;
  grid.build(P.x, 4.0 * sorted_sigma[n / 2], threads);
  std::vector<double> area(P.size(), 0.0);
#pragma omp parallel for schedule(dynamic, 256) num_threads(threads)
  for (long i = 0; i < n; ++i) {
    if (P.fixed[i]) continue;
    std::vector<double> d2;
    for (double r = 2.0 * P.sigma[i]; d2.size() < 8 && r < 1e3 * P.sigma[i]; r *= 2.0) {
      d2.clear();
      grid.forEachNear(P.x[i], r, [&](int j) {
        const double q = (P.x[j] - P.x[i]).squaredNorm();
        if (j != i && q <= r * r) d2.push_back(q);
      });
    }
    if (d2.size() < 8) continue;
    std::nth_element(d2.begin(), d2.begin() + 7, d2.end());
    area[i] = M_PI * d2[7] / 8.0;
  }
  Particles next;
  const std::uint64_t first_new = next_id;
  for (std::size_t i = 0; i < P.size(); ++i) {
    const double d = 0.95 * 2.0 * P.sigma[i], m = area[i] / (0.866 * d * d);
    if (!P.fixed[i] && area[i] > 0.0 && m < 1.0 && detail::unitRandom(seed ^ 0x2545f491ULL, P.id[i]) >= m)
      continue;
    next.pushCopy(P, i);
    const int children = std::min(63, static_cast<int>(std::lround(m)) - 1);
    if (P.fixed[i] || area[i] <= 0.0 || children < 1) continue;
    Eigen::Vector3d t1, t2;
    orthonormalFrame(P.normal[i], t1, t2);
    const double radius = std::sqrt(area[i] / M_PI), phi0 = 2.0 * M_PI * detail::unitRandom(seed ^ 0x68e31da4ULL, P.id[i]);
    for (int k = 1; k <= children; ++k) {
      const double r = radius * std::sqrt((k + 0.5) / (children + 1.0)), phi = phi0 + 2.39996322972865332 * k;
      next.push(P.x[i] + r * (std::cos(phi) * t1 + std::sin(phi) * t2), P.normal[i], P.sigma[i], P.sigma[i], next_id++, 0);
    }
  }
  settleNewborns(next, first_new, surface, lfs, rho, threads);
  P = std::move(next);
}

}  // namespace

FloaterResult resampleFloaters(const PointSetSurface& surface, const FloaterOptions& o) {
  checkOptions(o);
  if (o.initial_count < 1)
    throw InvalidInputError("pss::resampleFloaters: initial_count = " + std::to_string(o.initial_count) +
                            " must be >= 1");
  const PointSetSurface::SampleArrays a = surface.samples();
  const std::size_t m = std::min<std::size_t>(static_cast<std::size_t>(o.initial_count), a.size);
  // A seeded subset of m samples: the m of smallest hash (the same for any thread count).
  std::vector<std::pair<std::uint64_t, std::size_t>> keyed(a.size);
  for (std::size_t k = 0; k < a.size; ++k) keyed[k] = {detail::mixBits(o.seed, 31, k), k};
  std::nth_element(keyed.begin(), keyed.begin() + (m - 1), keyed.end());
  std::sort(keyed.begin(), keyed.begin() + m, [](const auto& p, const auto& q) { return p.second < q.second; });
  std::vector<Eigen::Vector3d> initial(m);
  for (std::size_t q = 0; q < m; ++q) initial[q] = surface.toWorld(a.position(keyed[q].second));
  return resampleFloaters(surface, initial, nullptr, o);
}

FloaterResult resampleFloaters(const PointSetSurface& surface, const std::vector<Eigen::Vector3d>& initial,
                               const std::vector<char>* fixed, const FloaterOptions& o) {
  const double t_start = omp_get_wtime();
  checkOptions(o);
  const std::string fn = "pss::resampleFloaters: ";
  if (initial.empty()) throw InvalidInputError(fn + "no initial floaters");
  if (fixed && fixed->size() != initial.size())
    throw InvalidInputError(fn + "fixed has " + std::to_string(fixed->size()) + " flags for " +
                            std::to_string(initial.size()) + " floaters");
  if (fixed && std::all_of(fixed->begin(), fixed->end(), [](char f) { return f != 0; }))
    throw InvalidInputError(fn + "every floater is fixed: nothing to resample");
  const int threads = detail::threadCount(o.threads);
  const LocalFeatureSize lfs(surface, o);
  FloaterResult res;
  res.lfs_seconds = omp_get_wtime() - t_start;
  res.lfs_sites = lfs.sites().size();

  // Initial floaters: projected onto the surface (fixed ones as given).
  Particles P;
  std::uint64_t next_id = 0;
  {
    std::vector<Eigen::Vector3d> x, nrm;
    std::vector<char> ok;
    placeOnSurface(surface, initial, fixed ? *fixed : std::vector<char>(initial.size(), 0), false, threads, x, nrm, ok);
    for (std::size_t i = 0; i < initial.size(); ++i) {
      const char f = fixed ? (*fixed)[i] : 0;
      if (!ok[i]) continue;
      P.push(x[i], nrm[i], 0.5 * o.rho * lfs.at(x[i]), 1.0, next_id++, f);
      P.step.back() = f ? 0.0 : P.sigma.back();  // free floaters start away from equilibrium
    }
    if (std::none_of(P.fixed.begin(), P.fixed.end(), [](char f) { return f == 0; }))
      throw InvalidInputError(fn + "no initial floater projects onto the surface");
    seedPopulation(P, next_id, o.seed, o.rho, lfs, surface, threads);
  }

  // Hexagonal packing at spacing 2 sigma has E = 6 alpha e^-2 + ... ~ 0.83 alpha: E^ = 0.8 alpha.
  const double e_hat = 0.8 * o.alpha;
  LevelGrids grid;
  // sigma = rho l / 2 with l L-Lipschitz: over 4 sigma_i it changes by at most 2 rho L sigma_i
  // (plus a margin for the envelope of nearby sites only).
  const double spread = 2.0 * o.rho * o.lipschitz * 1.25 + 0.05;
  double dt = o.dt;
  double energy = computeForces(P, o.alpha, spread, grid, threads);
  Particles saved;
  int stable = 0;
  // Population control ends once the population has stayed within 4 % over 6 iterations
  // [recon]: after the seeding it is within a few percent of its final size, and near
  // equilibrium WH's fission and death trade particles back and forth for ever (a death opens
  // a gap, a fission fills it). From then on sigma_i stays as it is: the energy is a function
  // of the positions alone, the forces are its gradient, and the steps descend it (with sigma
  // following the lfs, moving into a smaller sigma lowers the energy too, and near equilibrium
  // no step size lowers it).
  bool frozen = false;
  std::vector<std::size_t> history;
  for (int it = 0; it < o.max_iterations; ++it) {
    saved = P;
    moveParticles(P, surface, lfs, o.rho, dt, !frozen, threads);
    double e = computeForces(P, o.alpha, spread, grid, threads);
    // Backtracking: a step that raises the energy (of the same population: population changes
    // come after, and the energy is recomputed for them) is taken back and tried again at half
    // the step, at most twice per iteration.
    const double dt_before = dt;
    for (int halvings = 0; e > energy * (1.0 + 1e-12) && halvings < 2 && dt > o.dt / 64.0; ++halvings) {
      P = saved;
      dt *= 0.5;
      moveParticles(P, surface, lfs, o.rho, dt, !frozen, threads);
      e = computeForces(P, o.alpha, spread, grid, threads);
    }
    const bool stayed = !(e <= energy * (1.0 + 1e-12));
    std::vector<double> attempted;
    if (!stayed) {
      dt = std::min(o.dt, dt * 1.05);
    } else {
      // No step size lowers it (the projection moves particles too, and before the freeze so
      // does sigma): stay, with zero steps, so that the energy of a stable population never
      // rises; try again at half the step size of this iteration. The steps tried count for
      // the convergence test.
      attempted.swap(P.step);
      P = saved;
      std::fill(P.step.begin(), P.step.end(), 0.0);
      e = energy;
      dt = 0.5 * dt_before;
    }
    energy = e;
    ++res.iterations;

    // Convergence [recon]: the population stable to within 0.1 %, and either the 99th
    // percentile of the free steps below tolerance x sigma (a few particles at thin parts,
    // where the projection rejects their moves, always move) or, once the population is
    // frozen, the energy falling by less than energy_tolerance per iteration (the rest of the
    // relaxation is a slow drift of a few particles into gaps, 150 iterations on the torso of
    // pss_bench floaters: it leaves Delta as it is and the spacing less regular).
    double worst = 0.0;
    {
      std::vector<double> rel;
      rel.reserve(P.size());
      const std::vector<double>& st = stayed ? attempted : P.step;
      for (std::size_t i = 0; i < P.size(); ++i)
        if (!P.fixed[i]) rel.push_back(st[i] / P.sigma[i]);
      const std::size_t q = std::min(rel.size() - 1, rel.size() * 99 / 100);
      std::nth_element(rel.begin(), rel.begin() + q, rel.end());
      worst = rel[q];
    }

    // Population control: decisions per particle from its own state and a hash of (seed,
    // particle, iteration); applied in index order.
    const std::size_t before = P.size();
    const std::uint64_t first_new_id = next_id;
    Particles next;
    for (std::size_t i = 0; i < before && !frozen; ++i) {
      const bool calm = !P.fixed[i] && P.step[i] < o.equilibrium * P.sigma[i];
      const double u = detail::unitRandom(o.seed, P.id[i], static_cast<std::uint64_t>(it));
      // Death (WH94, near equilibrium), or at twice the threshold at once: an overcrowded
      // particle is never calm.
      const bool crowded = P.energy[i] > o.death_energy * e_hat;
      if (!P.fixed[i] && crowded && (calm || P.energy[i] > 2.0 * o.death_energy * e_hat) && u < 0.3) continue;
      next.push(P.x[i], P.normal[i], P.sigma[i], P.step[i], P.id[i], P.fixed[i]);
      next.force.back() = P.force[i];
      next.energy.back() = P.energy[i];
      if (P.fixed[i] || !(P.energy[i] < o.fission_energy * e_hat)) continue;
      Eigen::Vector3d t1, t2;
      orthonormalFrame(P.normal[i], t1, t2);
      const double phi0 = 2.0 * M_PI * detail::unitRandom(o.seed ^ 0x5bd1e995ULL, P.id[i], static_cast<std::uint64_t>(it));
      const double d = 2.0 * P.sigma[i];
      if (P.energy[i] < 0.25 * e_hat) {
        // Isolated (no neighbour nearer than ~1.2 d): a multi-way fission [recon] into about
        // as many particles as its cell holds at spacing d (cell area ~1.3 nn^2, 0.866 d^2 per
        // particle; on the low side, the single fission tops it up), on a Vogel spiral around
        // it; at most 16. Growth from a sparse start in a
        // few iterations instead of one doubling per equilibrium.
        const double nn = std::min(P.nearest[i], 4.0 * P.sigma[i]);
        const int m = std::clamp(static_cast<int>(std::lround(1.5 * nn * nn / (d * d))) - 1, 1, 15);
        next.step.back() = P.sigma[i];
        for (int k = 1; k <= m; ++k) {
          const double r = 0.8 * d * std::sqrt(double(k)), phi = phi0 + 2.39996322972865332 * k;
          next.push(P.x[i] + r * (std::cos(phi) * t1 + std::sin(phi) * t2), P.normal[i], P.sigma[i], P.sigma[i],
                    next_id++, 0);
        }
      } else if (calm) {
        // Fission (WH94): a child sigma_i away in a random tangential direction (projected by
        // the next move); both start away from equilibrium.
        next.step.back() = P.sigma[i];
        next.push(P.x[i] + P.sigma[i] * (std::cos(phi0) * t1 + std::sin(phi0) * t2), P.normal[i], P.sigma[i],
                  P.sigma[i], next_id++, 0);
      }
    }
    const bool changed = !frozen && (next.size() != before || next.id != P.id);
    if (changed) {
      settleNewborns(next, first_new_id, surface, lfs, o.rho, threads);
      P = std::move(next);
      energy = computeForces(P, o.alpha, spread, grid, threads);
    }
    res.population.push_back(P.size());
    history.push_back(P.size());
    if (!frozen && history.size() > 5) {
      const auto [lo, hi] = std::minmax_element(history.end() - 6, history.end());
      frozen = static_cast<double>(*hi - *lo) <= 0.04 * static_cast<double>(*hi);
    }
    res.energy.push_back(energy);
    if (o.progress) o.progress(res.iterations, P.size());
    const double change = std::abs(static_cast<double>(P.size()) - static_cast<double>(before));
    const bool calm_energy =
        frozen && res.energy.size() >= 2 && res.energy[res.energy.size() - 2] - energy <= o.energy_tolerance * energy;
    stable = change <= 1e-3 * static_cast<double>(before) && (worst < o.tolerance || calm_energy) ? stable + 1 : 0;
    if (stable >= o.stable_iterations) {
      res.stop = FloaterStop::Converged;
      break;
    }
  }

  // The result: free floaters projected onto the surface with their exact normals; fixed
  // ones where they were. Fixed first, in their order, then the free ones in creation order.
  const double t_final = omp_get_wtime();
  std::vector<Eigen::Vector3d> x, nrm;
  std::vector<char> ok;
  placeOnSurface(surface, P.x, P.fixed, true, threads, x, nrm, ok);
  res.final_seconds = omp_get_wtime() - t_final;
  for (int pass = 0; pass < 2; ++pass)
    for (std::size_t i = 0; i < P.size(); ++i) {
      if (!ok[i] || (pass == 0) != (P.fixed[i] != 0)) continue;
      const double d = o.rho * lfs.at(x[i]);
      res.positions.push_back(x[i]);
      res.normals.push_back(nrm[i]);
      res.spacing.push_back(d);
      res.radii.push_back(o.support_scale * d);
      res.fixed.push_back(P.fixed[i]);
    }
  if (!res.spacing.empty()) {
    std::vector<double> l(res.spacing);
    for (double& v : l) v /= o.rho;
    std::nth_element(l.begin(), l.begin() + l.size() / 2, l.end());
    res.lfs_median = l[l.size() / 2];
    res.lfs_min = *std::min_element(l.begin(), l.end());
    res.lfs_max = *std::max_element(l.begin(), l.end());
  }
  res.seconds = omp_get_wtime() - t_start;
  return res;
}

}  // namespace pss
