#pragma once
/** \file variational_reduction.h
 *  \brief Math layer of the variational proxy reduction of dense, noisy samples to a few
 *  ellipsoids (seed 8.3.2, math.md section 8; Cohen-Steiner et al.'s VSA on point sets).
 *
 *  A proxy P_j is an ellipsoid H_j = [t1 t2 N_j] diag(a1, a2, a3) about x_j. The loop
 *  alternates
 *  - the partition: VSA flooding over the symmetrised kNN graph with one global priority
 *    queue keyed by E(i, j) = A_i ||n_i - N_j||^2 + lambda A_i ||H_j^{-1}(p_i - x_j)||^2
 *    (normal deviation first, elliptical distance second); a point joins proxy j only through
 *    a graph neighbour already in j, so every region is connected;
 *  - the refit: x_j the area-weighted mean of R_j+ = R_j u neighbours(R_j), N_j = normalised
 *    sum_{R_j} A_i n_i (the L^{2,1} optimum of the region, so the refit never raises the
 *    L^{2,1} energy), t1, t2 from the tangential covariance of R_j+, both half-axes scaled so
 *    that every point of R_j+ is inside, then by the overlap factor; a3 from the normal spread
 *    (large enough that every point of R_j+ is inside the whole ellipsoid), at least eta a2.
 *  After the last round, proxies may be enlarged uniformly until each input point lies in at
 *  least min_coverage proxies (default 1: every point is in its own).
 *  Proxies are added in batches until the target count or the target error is reached: each
 *  round's batch is shared out over the regions by their distance error, every point alike
 *  (RankWeight; a region may get several new proxies, placed by farthest-point sampling over
 *  its inliers), regions far above the mean size at the target count first [recon]. The proxies are the samples of an ellipsoid-weighted point set surface
 *  (eq. 8.6); its off-center limit (eq. 8.9, 8.10) removes the spurious zero sets of
 *  isolated eccentric ellipsoid parts (Fig. 8.3).
 *
 *  The kNN graph is the shared one (NeighborGraph, kNearestNeighborGraph,
 *  symmetrizeNeighborGraph); this header is the only place of the module that includes it. */
#include <pss/common/ellipsoid.h>
#include <pss/common/neighbor_graph.h>

#include <Eigen/Core>

#include <cstdint>
#include <string>
#include <vector>

namespace pss {

/** \brief How the first proxies are placed (at least one in every connected component). */
enum class ProxySeeding {
  FarthestPoint,  ///< per component the point farthest from its centroid, then repeatedly the point farthest from all seeds
  Random          ///< per component one random point, then random points (ProxyReductionOptions::seed)
};

/** \brief Which regions get the new proxies of an insertion round, and where (count target;
 *  an error target always ranks by the region's mean distance). [recon] */
enum class ProxyInsertion {
  Distance,  ///< the regions of largest sum w_i |N_j . (p_i - x_j)| (w_i: RankWeight), at their point farthest from the proxy plane: what the reduced surface's distance error feels
  Energy     ///< the regions of largest assignment cost (L^{2,1} + lambda elliptical distance), at their costliest point (VSA)
};

/** \brief What the insertion weighs each point by: in its ranks (ProxyInsertion::Distance) and
 *  in the size of a region (max_region_size). [recon] */
enum class RankWeight {
  Points,  ///< 1 per point: the error every dense point feels. On uneven scans the kNN areas of sparse stray points are largest, and area ranks give them the proxies that the dense parts need
  Area     ///< the per-point areas A_i (math.md section 8), as the fit and the energy
};

/** \brief Options of the proxy reduction (math.md section 8). */
struct ProxyReductionOptions {
  int target_count = 0;        ///< stop at this many proxies (0 = no count target; with target_error an upper bound)
  double target_error = 0.0;   ///< stop when the largest region's mean distance to its proxy plane is at most this (model units; 0 = none)
  int k = 10;                  ///< neighbours per point of the kNN graph (symmetrised), k >= 3
  int normal_k = 16;           ///< neighbours of the PCA normals of inputs without normals, >= 3
  double lambda = 0.05;        ///< weight of the elliptical distance in the assignment cost, >= 0
  /** Tangential half-axes times this once they cover R_j+ (>= 1): neighbouring supports
   *  overlap. The default 1.2 ~ 1 / (1 - eps) of the surface's off-center limit (eps = 0.15),
   *  which then ends a lone support about where its data ends [recon]. */
  double overlap = 1.2;
  /** Least number of proxies containing every input point (0 = off): after the loop, proxies
   *  are enlarged uniformly until each point is inside this many. The default 1 holds by
   *  construction (each proxy covers its region) and is what the surface of ellipsoids with
   *  normals needs (SurfaceOptions::min_neighbors automatic: 1). Set it to 4 for a surface with
   *  min_neighbors = 4; the enlarged supports blend more proxies and smooth more [recon]. */
  int min_coverage = 1;
  double max_coverage_scale = 2.0;  ///< the min_coverage enlargement scales a proxy by at most this (>= 1)
  /** Move each centre along N_j onto the osculating quadric of R_j+ at its tangential centroid
   *  [recon]: the area-weighted mean of a curved region lies below the surface by about half
   *  its sagitta, and so would the surface blended from the proxies. */
  bool osculating_center = true;
  double normal_axis_ratio = 0.5;  ///< eta: a3 >= eta a2 (> 0)
  double normal_margin = 0.1;  ///< a3 >= (1 + margin) x the normal extent that keeps R_j+ inside (>= 0)
  ProxySeeding seeding = ProxySeeding::FarthestPoint;  ///< placement of the first proxies
  int initial_proxies = 32;    ///< proxies of the first round: one per connected component and initial_proxies - 1 more (capped at the target)
  double growth = 4.0;         ///< each insertion round multiplies the proxy count by at most this (> 1)
  int round_iterations = 1;    ///< Lloyd iterations between insertion rounds (>= 1)
  int max_iterations = 30;     ///< Lloyd iterations of the final round (>= 1)
  double min_energy_drop = 5e-3;  ///< a Lloyd round ends when the relative L^{2,1} drop is below this
  ProxyInsertion insertion = ProxyInsertion::Distance;  ///< where new proxies go (count target)
  RankWeight rank_weight = RankWeight::Points;  ///< what the insertion's ranks and region sizes weigh each point by
  /** Count target: regions of more than this times the mean region size at the target count
   *  (by rank_weight) are split first (0 = off) [recon]. One proxy for a whole wall has a
   *  support that bends the surface wherever it reaches. */
  double max_region_size = 4.0;
  int teleport = 0;            ///< per insertion round: proxies of the cheapest regions moved to the worst (VSA teleportation)
  int max_proxies = 0;         ///< error target only: cap on the count (0 = a tenth of the points)
  std::uint64_t seed = 1;      ///< seed of ProxySeeding::Random
  int threads = 0;             ///< OpenMP threads, 0 = all; results do not depend on it
};

/** \brief Why the reduction stopped. */
enum class ReductionStop {
  TargetCount,  ///< the target proxy count was reached
  TargetError,  ///< the largest region error fell to the target
  ProxyLimit    ///< the error target was not reached within the proxy cap (or no region could be split)
};

/** \brief Why the last Lloyd round stopped. */
enum class LloydStop {
  Stable,         ///< the partition did not change
  SmallDrop,      ///< relative energy drop below min_energy_drop
  EnergyRose,     ///< the energy would have risen: the previous partition and proxies were kept
  MaxIterations   ///< the round's iteration limit
};

const char* toString(ReductionStop s);
const char* toString(LloydStop s);

/** \brief Outcome of reduceProxies. */
struct ProxyReductionResult {
  std::vector<Ellipsoid> proxies;  ///< one support per proxy: centre x_j, frame [t1 t2 N_j] (right-handed), a1 >= a2, a3
  std::vector<int> labels;         ///< proxy of every input point (its region)
  int iterations = 0;              ///< Lloyd iterations, all rounds
  int rounds = 0;                  ///< insertion rounds (the first placement counts as one)
  std::vector<double> energy;      ///< L^{2,1} energy after every accepted Lloyd iteration
  std::vector<int> proxy_counts;   ///< proxies during each entry of \a energy
  double l21_error = 0.0;          ///< sum_j sum_{R_j} A_i ||n_i - N_j||^2 (VSA metric)
  double l2_error = 0.0;           ///< sum_j sum_{R_j} A_i (N_j . (p_i - x_j))^2
  double max_region_error = 0.0;   ///< largest region's area-weighted mean |N_j . (p_i - x_j)| (the error target's measure)
  ReductionStop stop = ReductionStop::TargetCount;
  LloydStop last_lloyd = LloydStop::MaxIterations;
  std::size_t components = 0;      ///< connected components of the graph
  bool estimated_normals = false;  ///< normals were PCA estimates oriented by propagateNormalOrientation
  double prepare_seconds = 0.0;    ///< wall time of the graph, areas and normals (prepareReductionPoints)
  double flood_seconds = 0.0;      ///< wall time of the flooding, all iterations
  double refit_seconds = 0.0;      ///< wall time of the refits and region statistics, all iterations
};

/** \brief A proxy with what the assignment cost needs precomputed. */
struct ProxyShape {
  Ellipsoid ellipsoid;
  Eigen::Matrix3d inverse = Eigen::Matrix3d::Identity();  ///< H_j^{-1}
  explicit ProxyShape(const Ellipsoid& e = Ellipsoid()) : ellipsoid(e), inverse(e.inverseTransform()) {}
};

/** \brief The assignment key E(i, j) = A_i ||n_i - N_j||^2 + lambda A_i ||H_j^{-1}(p_i - x_j)||^2
 *  (math.md section 8: L^{2,1} normal deviation, elliptical distance as secondary term). O(1). */
double assignmentCost(const Eigen::Vector3d& p, const Eigen::Vector3d& n, double area, const ProxyShape& proxy,
                      double lambda);

/** \brief Per-point data of the reduction: positions, unit oriented normals, areas
 *  A_i = pi d_k^2 / k (d_k the distance to the k-th neighbour) and the symmetrised graph, in
 *  a working order (Morton order from prepareReductionPoints: graph neighbours are then near
 *  in memory, which makes the flooding several times faster on large clouds). */
struct ReductionPoints {
  std::vector<Eigen::Vector3d> positions;
  std::vector<Eigen::Vector3d> normals;
  std::vector<double> areas;
  NeighborGraph graph;
  std::vector<int> order;  ///< working index -> caller index (empty: the same); labels are returned in caller order
  std::size_t size() const { return positions.size(); }
};

/** \brief VSA flooding (math.md section 8), in rounds that run in parallel: proxy j starts at
 *  seeds[j]; every unlabelled point keeps its best offer (E(i, j) / A_i, j) from the graph
 *  neighbours labelled so far; each round labels all waiting points of the lowest cost level
 *  that has any (levels 2^(l-10), l = 0..13, then unbounded), and their neighbours get new
 *  offers. A point joins proxy j only through a neighbour already in j, so regions are
 *  connected. VSA's single queue takes points one at a time in cost order; the levels keep that
 *  order to within a factor of two, and within a level regions grow a ring of the graph at a
 *  time [recon]: the offers are computed in parallel and the rounds do not depend on the thread
 *  count, so neither does the partition. The key leaves out the area [recon]: it does not
 *  change which proxy is cheapest for a point, but with the area in it the densely sampled
 *  parts of an uneven scan (tiny A_i) would all be taken before any sparse point, by the first
 *  proxy to reach them. Points of components without a seed stay -1. Cost O(E) per level.
 *  \throws InvalidInputError on a seed out of range or the same seed twice */
std::vector<int> floodRegions(const ReductionPoints& points, const std::vector<ProxyShape>& proxies,
                              const std::vector<int>& seeds, double lambda, int threads = 1);

/** \brief Refit of one proxy from its region (math.md section 8): centre from R_j+ (area
 *  weighted), normal normalise(sum_{R_j} A_i n_i), tangent axes from the covariance of the
 *  tangential offsets over R_j+ scaled to cover all of R_j+ and then by options.overlap,
 *  a3 = max((1 + margin) max_i |N . u_i| / sqrt(1 - min(r_i^2, 3/4)), eta a2) with r_i the
 *  tangential elliptical radius of u_i = p_i - x_j, so that R_j+ lies inside the ellipsoid
 *  (for overlap >= 2/sqrt(3)). \a region_plus lists R_j+ (R_j included). O(|R_j+|).
 *  \param[in] previous the proxy before the refit (its normal is kept if sum A_i n_i vanishes) */
Ellipsoid refitProxy(const ReductionPoints& points, const std::vector<int>& region, const std::vector<int>& region_plus,
                     const Ellipsoid& previous, const ProxyReductionOptions& options);

/** \brief Connected components of the graph: component id per point (ids in order of the
 *  smallest point index) and the count. Serial BFS, O(N + E). */
std::vector<int> graphComponents(const NeighborGraph& graph, std::size_t& count);

/** \brief Builds ReductionPoints in the Morton order of mortonOrder: the symmetrised kNN graph
 *  (the given kNN lists, or kNearestNeighborGraph), areas, and normals (the given ones
 *  normalised, or PCA normals of the normal_k nearest neighbours oriented by
 *  propagateNormalOrientation over the graph, as orientNormals would). Without given lists one
 *  grid kNN search of max(k, normal_k) neighbours serves both the graph and the normals.
 *  \throws InvalidInputError on too few or non-finite points, a bad k, or unusable normals */
ReductionPoints prepareReductionPoints(const std::vector<Eigen::Vector3d>& positions,
                                       const std::vector<Eigen::Vector3d>& normals, const ProxyReductionOptions& options,
                                       const NeighborGraph* knn = nullptr);

/** \brief The whole reduction on prepared points: seeding (one proxy per component at least),
 *  Lloyd rounds, batched insertion at the worst regions, optional teleportation, until the
 *  target count or error. Output and labels do not depend on the thread count.
 *  \throws InvalidInputError on bad options (no target, a target of 0 or above the point
 *  count, a negative error, parameters out of range) */
ProxyReductionResult reduceProxies(const ReductionPoints& points, const ProxyReductionOptions& options);

/** \brief prepareReductionPoints + reduceProxies on plain arrays. \a normals may be empty
 *  (then estimated). */
ProxyReductionResult reduceProxies(const std::vector<Eigen::Vector3d>& positions,
                                   const std::vector<Eigen::Vector3d>& normals, const ProxyReductionOptions& options);

}  // namespace pss
