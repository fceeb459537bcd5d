#pragma once
/** \file ray_intersection.h
 *  \brief Ray - point set surface intersection (math.md section 4; [SMI03], [T10]).
 *
 *  Candidate segments [t_in, t_out] of a ray come from a bounding-volume hierarchy over one
 *  volume per sample: with normals the sample's support cut by a slab of half-thickness
 *  tau_i >= max over its support neighbours |n_i^T (p_j - p_i)| + margin (a flat disc that
 *  tightly encloses the surface), without normals the support itself (sphere of the support
 *  radius, or the ellipsoid H_i). The hierarchy is traversed front to back, overlapping
 *  intervals are merged and the merged segments are processed in increasing t_in; the first
 *  segment that yields a valid hit (f = 0, in the domain, off-center limit of eq. 8.10) gives
 *  the frontmost hit.
 *
 *  By default (RayIntersectionOptions::use_grid) intersect() takes its segments from an
 *  occupancy grid instead: cells of edge ~h/2 flagged where a volume may overlap them, walked
 *  front to back by a 3-D DDA; a run of flagged cells holds every volume interval met in it
 *  and is processed like a merged segment, from an estimate taken from surface planes stored
 *  per cell (the frontmost cluster of their crossings). When that start yields no valid hit
 *  (other than by leaving the run), the hierarchy's merged segments inside the run are
 *  processed as above. The walk visits the cells in order along the ray and every query stays
 *  a function of its ray alone. */
#include <pss/common/status.h>
#include <pss/surface/bounding_volume_hierarchy.h>
#include <pss/surface/point_set_surface.h>

#include <Eigen/Core>

#include <limits>
#include <string>
#include <vector>

namespace pss {

/** \brief The root finders along a ray (math.md section 4). */
enum class RayOperator {
  PlaneIteration,  ///< t <- t + f(y) / (n(y)^T d): intersect the ray with the local plane [SGP03, SMI03]
  SphereTracing,   ///< t <- t + kappa |f(y)|: needs consistently oriented normals [T10]
  Marching         ///< fixed fine steps until f changes sign, then bracketed plane iterations / bisection [T10]; the reference
};

/** \brief Parses "plane", "sphere" / "sphere_tracing", "march" / "marching". */
RayOperator rayOperatorFromString(const std::string& name);
const char* toString(RayOperator op);

/** \brief A ray o + t d, t >= 0. The direction need not be unit: it is normalised and t is
 *  measured along the unit direction. */
struct Ray {
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  Eigen::Vector3d direction = Eigen::Vector3d::UnitZ();
};

/** \brief Options of the intersection. Lengths marked "x h" are multiples of the local
 *  support radius (SurfaceEvaluation::scale) or, for the volumes, of the sample's radius. */
struct RayIntersectionOptions {
  RayOperator method = RayOperator::PlaneIteration;  ///< root finder
  double tolerance = 1e-4;       ///< stop when |t_{k+1} - t_k| < tolerance x h (section 4: 1e-4 h)
  int max_iterations = 20;       ///< plane iterations per segment (section 4: 20)
  double min_cosine = 1e-3;      ///< reject a segment when |n(y)^T d| falls below this (grazing)
  double segment_slack = 0.1;    ///< delta: iterates may leave [t_in, t_out] by delta = segment_slack x h
  double slab_margin = 0.1;      ///< tau_i = max |n_i^T (p_j - p_i)| + slab_margin x h_i (covers the sagitta)
  bool use_slabs = true;         ///< with normals cut the supports by the slabs (else plain supports)
  double kappa = 0.8;            ///< sphere tracing step factor, in (0, 1]
  /** Plane iteration: start at the weighted mean of where the ray crosses the tangent planes
   *  (or chord middles) of the segment's samples, weights (1 - (distance of the ray from
   *  p_i / h_i)^2)^2, instead of at t_in as section 4 has it; when that start yields no valid
   *  hit the segment is iterated again from t_in. Same iteration, fixed point and rejection
   *  rules; about one evaluation (and one neighbourhood gather) fewer per hit. */
  bool start_from_estimate = true;
  /** On a bias-corrected surface (SurfaceOptions::bias_correction) end each hit on the
   *  corrected surface f_c = f + a = 0 (math.md 2b): the root of f moved by a / (n^T d) along
   *  the ray (at most 4 a, at grazing angles). The normal stays the exact normal of f. */
  bool bias_correction = true;
  /** Marching (the reference of the plane iteration): step x s, in (0, 0.5], with s the 10 %
   *  quantile of the samples' smallest support half-axes (their radii for spherical supports),
   *  so that the step stays well below the local support everywhere. Marching walks every
   *  merged segment of the hierarchy (never the grid's runs, so no skip_far_runs) to its end. */
  double march_step = 0.05;
  /** Plane iteration over the grid: when the iteration fails in a run from every start (its
   *  estimate, then the hierarchy's segments inside it) although the run reached the domain,
   *  march the run (steps max(safeguard_step x s, |f| / 2), s as for march_step, bracketed
   *  refinement) and take its frontmost valid root. Fixes the pinholes of ellipsoidal supports
   *  (pss_bench render, render_quality: sphere_ellipsoids 1918 of 262 144 pixels missed, 20
   *  with it). Runs that the iteration from the estimate left (rays passing a silhouette) are
   *  not marched (skip_far_runs). */
  bool march_failed_runs = true;
  /** Plane iteration over the grid: march from the run's entry to every hit that ended more
   *  than h / 2 from its start estimate or at |n^T d| < 0.2 (the hits that may have passed a
   *  root in front of them), and take the frontmost valid root. Off by default: on the sphere
   *  of pss_bench render it costs ~50 % more CPU for 40 % fewer differing pixels. */
  bool certify_front = false;
  /** Plane iteration over the grid: when the ray crosses a cell plane of weight >= 0.01 more
   *  than h / 2 in front of the hit (a sheet it passes only off the planes' centres, below the
   *  estimate's weight 0.1), iterate once more from there and keep the nearer valid root. */
  bool front_restart = true;
  double safeguard_step = 0.1;   ///< the smallest step of those marches, x s (as march_step), in (0, 0.5]
  double entry_step = 0.25;      ///< plane iteration / sphere tracing: the step x h that finds the domain at a segment's entry, in (0, 0.5]
  int max_steps = 200;           ///< sphere tracing steps per segment
  int leaf_size = 8;             ///< volumes per leaf of the hierarchy
  /** Candidate segments of intersect() from an occupancy grid instead of the hierarchy: cells
   *  of edge grid_cell x h flagged where some volume may overlap them (box, ball and slab
   *  tests, conservative), walked front to back along the ray (3-D DDA); each run of flagged
   *  cells is one segment, which holds every volume interval met in it. The plane-iteration
   *  start is the weighted mean of where the ray crosses the surface planes (c(x), n(x)) the
   *  grid stores for the cells holding samples (evaluated at their samples' centroid). Same
   *  front-to-back processing and rejection rules; segments() still reports the hierarchy's. */
  bool use_grid = true;
  /** With use_grid, skip a run without a start estimate: no cell plane with weight
   *  (1 - (distance of the ray from c / h_c)^2)^2 |n^T d| >= 0.1 (h_c the local support radius at c). The plane centres are c(x) at
   *  the centroids of the samples of cells of edge grid_cell x h, so a ray that crosses the
   *  surface at a fair angle passes near one; what is skipped are rays through the outer edge
   *  of the flagged cells and rays grazing the surface (|n^T d| < 0.1), which would otherwise
   *  step through the run at march_step x h. Also skips the
   *  hierarchy fallback of a run when the plane iteration from its estimate left the run
   *  (rays passing a silhouette). Never applied to runs through sparse regions (cells flagged
   *  by a support of more than 1.1 times the median radius), where cells holding samples are
   *  too far apart for the estimate to be a safe test. */
  bool skip_far_runs = true;
  double grid_cell = 0.5;        ///< cell edge of the occupancy grid x h (the typical radius); enlarged to keep the grid under 2^25 cells
  double t_min = 0.0;            ///< rays start at t_min
  double t_max = std::numeric_limits<double>::infinity();  ///< and end at t_max
  int threads = 0;               ///< OpenMP threads of the batch call; 0 = all (results do not depend on it)
};

/** \brief The outcome of one ray. A ray that meets no candidate segment is OutOfDomain; one
 *  whose every segment was rejected reports the reason of the last rejection. */
struct RayHit {
  double t = std::numeric_limits<double>::quiet_NaN();  ///< ray parameter of the hit (unit direction)
  Eigen::Vector3d point = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());  ///< o + t d, world
  /** Exact surface normal grad f / |grad f| (section 5), oriented like n(x). */
  Eigen::Vector3d normal = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  Eigen::Vector3d frame_normal = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());  ///< n(x)
  /** ||c'(x)|| of eq. 8.9 at the hit (section 6): 0 amid the samples, rising to the off-center
   *  limit 1 - eps at the boundary of a bounded surface; NaN on a miss. */
  double off_center = std::numeric_limits<double>::quiet_NaN();
  int iterations = 0;  ///< evaluations of f (the one with the gradient included) in the segment that gave the hit; all segments on a miss
  int segments = 0;    ///< candidate segments processed (merged volumes, or runs of grid cells with use_grid)
  PointStatus status = PointStatus::OutOfDomain;
  bool hit() const { return status == PointStatus::Ok; }
};

/** \brief A candidate interval of a ray (one volume, or a merged segment) with an estimate of
 *  where the surface crosses it. Plain data without initialisers: the traversal keeps
 *  uninitialised batches of them on the stack. */
struct RayInterval {
  double t_in;    ///< entry parameter
  double t_out;   ///< exit parameter
  double guess;   ///< estimated crossing in [t_in, t_out]
  double weight;  ///< weight of the estimate (how centrally the ray passes the support)
  bool sparse;    ///< grid run through a sparse region (skip_far_runs does not apply)
  double front;   ///< grid run: the first crossing of a cell plane of weight >= 0.01 (+inf: none; 0 elsewhere)
};

/** \brief Ray intersection with a built point set surface. Construction builds the sample
 *  volumes and their hierarchy (O(n log n) plus one pass over every support); afterwards
 *  every query is const and safe to call from many threads.
 *
 *  \code
 *  pss::PointSetSurface::ConstPtr surface(new pss::PointSetSurface(samples));
 *  pss::RayIntersection rays(surface);
 *  const pss::RayHit hit = rays.intersect(pss::Ray{origin, direction});
 *  \endcode */
class RayIntersection {
public:
  /** \throws InvalidInputError on a null surface or invalid options (sphere tracing needs a
   *  surface with oriented normals, i.e. not the Covariance normal method). */
  explicit RayIntersection(PointSetSurface::ConstPtr surface,
                           const RayIntersectionOptions& options = RayIntersectionOptions());

  const RayIntersectionOptions& options() const { return options_; }
  const PointSetSurface& surface() const { return *surface_; }
  const BoundingVolumeHierarchy& hierarchy() const { return bvh_; }

  /** \brief The frontmost valid hit along \a ray. Cost: the traversal plus, per processed
   *  segment, a few value evaluations (no gradients) and one gradient at the hit. */
  RayHit intersect(const Ray& ray) const;

  /** \brief intersect() for every ray, in parallel (OpenMP). \a hits is resized; entry i is
   *  the result of ray i and does not depend on the thread count. */
  void intersect(const std::vector<Ray>& rays, std::vector<RayHit>& hits) const;

  /** \brief The candidate segments of \a ray after merging, in increasing t_in (for tests
   *  and tools; intersect() stops at the first that yields a hit). */
  std::vector<std::pair<double, double>> segments(const Ray& ray) const;

  /** \brief Half-thickness tau_i of the slab of the sample stored at position i of the
   *  surface (0 without slabs). */
  const std::vector<double>& slabHalfThickness() const { return tau_; }

private:
  template <typename Segment>
  void walkGrid(const Eigen::Vector3d& o, const Eigen::Vector3d& d, Segment&& on_segment) const;
  void buildGrid(const std::vector<Eigen::Vector3d>& lo, const std::vector<Eigen::Vector3d>& hi);
  template <typename Segment>
  void traverse(const Eigen::Vector3d& o, const Eigen::Vector3d& d, Segment&& on_segment) const;
  bool primitiveInterval(std::uint32_t k, const Eigen::Vector3d& o, const Eigen::Vector3d& d,
                         RayInterval& out) const;
  static constexpr std::uint32_t kLeafBatch = 16;
  int leafIntervals(std::uint32_t first, std::uint32_t count, const Eigen::Vector3d& o, const Eigen::Vector3d& d,
                    RayInterval* out) const;
  /** \a entered, when given, is set once an evaluation of the segment lies in the domain. */
  bool processSegment(const Eigen::Vector3d& o, const Eigen::Vector3d& d, const RayInterval& seg, RayHit& hit,
                      PointSetSurface::Neighborhood& nb, bool* entered = nullptr) const;
  bool accept(const Eigen::Vector3d& y, double t, const SurfaceEvaluation& e, RayHit& hit) const;
  bool planeIterate(const Eigen::Vector3d& o, const Eigen::Vector3d& d, double t, SurfaceEvaluation e, double lo,
                    double hi, int& evaluations, RayHit& hit, PointSetSurface::Neighborhood& nb) const;
  /** Marching: the root of the oriented f in the bracket [lo, hi] (g(lo) < 0 <= g(hi)) by plane
   *  steps kept inside the bracket, bisection otherwise; true with a valid hit. */
  bool refineBracket(const Eigen::Vector3d& o, const Eigen::Vector3d& d, double lo, double hi, double t,
                     SurfaceEvaluation e, int& evaluations, RayHit& hit, PointSetSurface::Neighborhood& nb) const;
  /** The fast path's safeguard: the frontmost valid root in [a, b] of the hierarchy's merged
   *  segments by a march with steps max(march_step x s, kappa |f|) and bracketed refinement. */
  bool marchRange(const Eigen::Vector3d& o, const Eigen::Vector3d& d, double a, double b, double step_scale, RayHit& hit,
                  PointSetSurface::Neighborhood& nb, int& evaluations) const;
  bool finish(const Eigen::Vector3d& o, const Eigen::Vector3d& d, double t, RayHit& hit,
              PointSetSurface::Neighborhood& nb) const;

  PointSetSurface::ConstPtr surface_;
  RayIntersectionOptions options_;
  BoundingVolumeHierarchy bvh_;
  double gradient_step_ = 0.01;  ///< sqrt(tolerance): steps below this x h predict convergence
  double march_scale_ = 0.0;     ///< Marching: the 10 % quantile of the samples' smallest half-axes
  bool slabs_ = false;
  bool ellipsoids_ = false;
  // Volumes in hierarchy order (structure of arrays): centre, slab normal, radius^2, slab
  // half-thickness, and for ellipsoids M_i (9 per volume).
  std::vector<double> cx_, cy_, cz_, nx_, ny_, nz_, r2_, slab_;
  std::vector<double> m_;
  std::vector<double> tau_;  ///< per surface sample (surface order)
  // Occupancy grid (use_grid): dense cells, x fastest; 0 empty, 1 flagged, 2 + k flagged with
  // surface plane k (centre, unit normal and local support radius in grid_plane_, 7 per plane).
  Eigen::Vector3d grid_origin_ = Eigen::Vector3d::Zero();
  double grid_cell_ = 0.0;
  std::int64_t grid_dims_[3] = {0, 0, 0};
  std::vector<std::uint32_t> grid_;
  std::vector<double> grid_plane_;
  std::size_t grid_sample_planes_ = 0;  ///< planes 0..this-1 sit in cells holding samples, the rest fill sparse gaps
  std::vector<std::uint8_t> grid_sparse_;  ///< per cell: flagged by a support > 1.1 x the typical (median) radius
};

}  // namespace pss
