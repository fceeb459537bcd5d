#pragma once
/** \file floater_resampler.h
 *  \brief Floater resampling of a point set surface (seed 8.3.3, math.md section 9): particles
 *  that stay on the surface and repel each other (Witkin-Heckbert), spaced rho times a local
 *  feature size estimated from the exact curvature and limited in its rate of increase.
 *
 *  The math layer works on a built pss::PointSetSurface and plain Eigen arrays:
 *  - LocalFeatureSize: l0 = 1 / k_max at sites on the surface (a seeded subset of the samples,
 *    projected; k_max of the least-squares shape operator of the exact normals of the nearby
 *    sites), clamped to [lfs_min, lfs_max], then l_i = min(l0_i, min_j l_j + L |s_i - s_j|)
 *    over the sites' neighbour graph (Dijkstra); at any x, l(x) = min_j (l_j + L |x - s_j|)
 *    over the nearby sites, so the field is L-Lipschitz.
 *  - resampleFloaters: Gaussian repulsion E_ij = alpha exp(-|r_ij|^2 / (2 sigma_i^2)) with
 *    sigma_i = rho l(x_i) / 2, tangential Euler steps (with a per-particle gain that damps
 *    oscillations), projection steps (the almost-orthogonal operator) after every move that
 *    adds up to sigma / 20 or more, and population control: a seeding that splits or thins the
 *    initial floaters to the count hexagonal packing needs around each, then fission where a
 *    particle near equilibrium has too little energy (too few neighbours), death where it has
 *    too much, until the population settles; then sigma stays fixed and the steps descend the
 *    energy. Each result sample is projected onto the surface and carries its exact normal and
 *    a support radius proportional to its spacing.
 *  Deterministic: the random choices hash (seed, particle, iteration), and every parallel pass
 *  writes per particle; the output is the same for any thread count. */
#include <pss/surface/point_set_surface.h>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cstdint>
#include <functional>
#include <memory>
#include <vector>

namespace pss {
namespace detail {
class PointGrid;
}

/** \brief Options of the floater resampling (math.md section 9; [recon] where noted). */
struct FloaterOptions {
  double rho = 0.3;          ///< target spacing d = rho x lfs, > 0
  int initial_count = 10000;  ///< floaters seeded from a random subset of the samples (when no initial positions are given)
  double dt = 0.2;           ///< Euler step; halved while the energy rises, grown back by 1.05 per good step (> 0)
  double lipschitz = 0.5;    ///< L: the lfs grows by at most L per unit distance, 0 < L <= 1
  double lfs_min = 0.0;      ///< smallest lfs (0 = 2 x the median sample spacing)
  double lfs_max = 0.0;      ///< largest lfs (0 = half the samples' bounding-box diagonal)
  int lfs_sites = 0;         ///< sites of the lfs field (0 = a quarter of the samples, at least 2000)
  int max_iterations = 300;  ///< iteration limit
  double tolerance = 1e-3;   ///< converged: the 99th percentile of the steps below tolerance x sigma_i, and a stable population
  /** ... or, once the population is frozen, the energy falling by less than this fraction per
   *  iteration (>= 0) [recon] */
  double energy_tolerance = 1e-2;
  int stable_iterations = 5;  ///< ... for this many consecutive iterations
  /** Output support radius h_i = support_scale x d_i (>= 1) [recon]: 1.5 covers ~8 samples at
   *  hexagonal spacing d, and fits the input best (on the torso of pss_bench floaters: at 1.25
   *  seven times as many projections fail, 0.4 % at rho = 0.3; at 2 the input samples are 40 %
   *  farther from the surface). */
  double support_scale = 1.5;
  double alpha = 6.0;        ///< energy scale of the repulsion [WH94]
  /** Population control [recon]: relative to the energy of a hexagonal packing at spacing d
   *  (E^ = 0.8 alpha), a particle near equilibrium splits below fission_energy x E^ (spacing
   *  ~10 % above d) and may die above death_energy x E^ (~10 % below). */
  double fission_energy = 0.7;
  double death_energy = 1.5;
  double equilibrium = 0.05;  ///< near equilibrium: the last step below this x sigma_i
  std::uint64_t seed = 1;    ///< seed of the initial subset, the fission offsets and the death lottery
  int threads = 0;           ///< OpenMP threads, 0 = all; results do not depend on it
  /** Called after every iteration with (iteration, population); may be empty. */
  std::function<void(int, std::size_t)> progress;
};

/** \brief Why the resampling stopped. */
enum class FloaterStop {
  Converged,     ///< steps below tolerance and population stable for stable_iterations
  MaxIterations  ///< the iteration limit
};
const char* toString(FloaterStop s);

/** \brief The lfs field l(x) of a surface (see the file comment). */
class LocalFeatureSize {
public:
  /** \brief Sites, curvatures, clamps and the Lipschitz limit.
   *  \throws InvalidInputError on bad options or when no site projects onto the surface */
  LocalFeatureSize(const PointSetSurface& surface, const FloaterOptions& options);
  /** \brief l(x) = min_j (l_j + L |x - s_j|) over the sites near x (world coordinates). */
  double at(const Eigen::Vector3d& x) const;
  const std::vector<Eigen::Vector3d>& sites() const { return sites_; }
  const std::vector<double>& values() const { return values_; }   ///< l_j after the Lipschitz limit
  const std::vector<double>& raw() const { return raw_; }         ///< 1 / k_max, clamped
  double minimum() const { return lfs_min_; }
  double maximum() const { return lfs_max_; }
  double lipschitz() const { return lipschitz_; }

private:
  std::vector<Eigen::Vector3d> sites_;
  std::vector<double> values_, raw_;
  double lfs_min_ = 0.0, lfs_max_ = 0.0, lipschitz_ = 0.5, reach_ = 1.0;
  std::shared_ptr<const detail::PointGrid> grid_;  ///< the sites, bucketed
};

/** \brief Outcome of a resampling. */
struct FloaterResult {
  std::vector<Eigen::Vector3d> positions;  ///< on the surface
  std::vector<Eigen::Vector3d> normals;    ///< exact unit normals (grad f), oriented like n(x)
  std::vector<double> spacing;             ///< target spacing d_i = rho l(x_i)
  std::vector<double> radii;               ///< support radii h_i = support_scale d_i
  std::vector<char> fixed;                 ///< held fixed (local resampling): copied from the input
  int iterations = 0;
  std::vector<std::size_t> population;     ///< particles after every iteration
  std::vector<double> energy;              ///< sum of E_i after every iteration
  FloaterStop stop = FloaterStop::MaxIterations;
  std::size_t lfs_sites = 0;
  double lfs_min = 0.0, lfs_median = 0.0, lfs_max = 0.0;  ///< of l at the result samples
  double seconds = 0.0;      ///< wall time of the whole resampling
  double lfs_seconds = 0.0;  ///< ... of which the lfs field
  double final_seconds = 0.0;  ///< ... and the final projections
};

/** \brief Resamples \a surface from \a options.initial_count floaters at a seeded random
 *  subset of its samples.
 *  \throws InvalidInputError on bad options */
FloaterResult resampleFloaters(const PointSetSurface& surface, const FloaterOptions& options);

/** \brief Resamples from the given floaters (world coordinates, near the surface). With
 *  \a fixed (one flag per floater), flagged floaters are held: they repel the others but do
 *  not move, split or die, and they are returned as given, first, in their order (local
 *  resampling; their normals and radii are recomputed the same way, so a caller that keeps
 *  its own copies can reuse those). New floaters appear only by fission of free ones.
 *  \throws InvalidInputError on bad options, no free floater, or sizes that differ */
FloaterResult resampleFloaters(const PointSetSurface& surface, const std::vector<Eigen::Vector3d>& initial,
                               const std::vector<char>* fixed, const FloaterOptions& options);

}  // namespace pss
