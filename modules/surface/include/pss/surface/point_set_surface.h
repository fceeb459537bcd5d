#pragma once
/** \file point_set_surface.h
 *  \brief The point set surface of Adamson and Alexa: f(x) = n(x)^T (c(x) - x)
 *  (seed 8.2, math.md sections 2, 5, 6).
 *
 *  A solver object: construction copies the samples (in local double coordinates, which
 *  keeps far-from-origin scans accurate) and builds the support index; every query is
 *  const and safe to call concurrently from many threads.
 *
 *  Code built on a surface (ray intersection, floaters, cell complexes) reads it through two
 *  public pieces only: PointSetSurface::samples() with origin(), a read-only view of the
 *  stored sample arrays, and PointSetSurface::Neighborhood, a caller-owned workspace gathered
 *  once and used by the evaluate / project / curvature overloads for every query within
 *  neighborhoodMargin() of where it was gathered. */
#include <pss/common/status.h>
#include <pss/common/weight_kernels.h>
#include <pss/surface/projection.h>
#include <pss/surface/support_index.h>
#include <pss/surface/surface_samples.h>

#include <Eigen/Core>

#include <cstdint>
#include <limits>
#include <memory>
#include <vector>

namespace pss {
namespace detail {
struct NeighborView;
struct LocalSums;
struct GradientFrame;
struct QuadricFrame;
struct QuadricSums;
struct GradientSums;
class CurvatureField;
}  // namespace detail

/** \brief How n(x) is computed (math.md section 2). */
enum class NormalMethod {
  Auto,             ///< InputNormals when the samples carry normals, else Covariance
  Covariance,       ///< (a) smallest eigenvector of the weighted covariance
  InputNormals,     ///< (b1) eq. 8.8: largest eigenvector of sum w_i n_i n_i^T, oriented by sum w_i n_i
  OrientedAverage   ///< (b2) normalised sum w_i n_i (oriented normals required)
};

/** \brief Centre of the covariance of variant (a). */
enum class CovarianceCenter {
  Centroid,  ///< sum w_i (p_i - c)(p_i - c)^T (default)
  Query      ///< sum w_i (p_i - x)(p_i - x)^T (seed eq. 9.7)
};

NormalMethod normalMethodFromString(const std::string& name);
const char* toString(NormalMethod m);

/** \brief The frame of a larger sample set that a surface's samples are part of (a tile and
 *  its halo, cut from a cloud): the whole set's bounding box and support radii. A surface built
 *  in it takes its local origin, neighbourhood margin and support-index grid from the whole set
 *  instead of its own samples, so each of its results that depends only on samples it holds
 *  equals the whole set's result bit for bit (pss::tiles). Global and per-point supports only;
 *  not with the bias-correction field (bias correction without sample normals), whose
 *  subsample is global. */
struct SurfaceFrame {
  bool enabled = false;                          ///< false: the samples' own frame (the default)
  Eigen::Vector3d lo = Eigen::Vector3d::Zero();  ///< smallest sample coordinates of the whole set
  Eigen::Vector3d hi = Eigen::Vector3d::Zero();  ///< largest sample coordinates of the whole set
  double typical_radius = 0.0;  ///< the whole set's median support radius (PointSetSurface::typicalRadius())
  double min_radius = 0.0;      ///< the whole set's smallest support radius
  double max_radius = 0.0;      ///< the whole set's largest support radius
};

/** \brief Options of the surface definition. */
struct SurfaceOptions {
  Kernel kernel = Kernel::Poly4;                  ///< weight profile theta
  NormalMethod normal_method = NormalMethod::Auto;  ///< normal variant
  CovarianceCenter covariance_center = CovarianceCenter::Centroid;  ///< centre of variant (a)
  /** Fewer samples in support: outside the domain. 0 = automatic: 1 for ellipsoidal supports
   *  with sample normals (the union of the supports, T8 8.2, bounded by the off-center limit),
   *  else 4 (spherical supports reach past a boundary; variant (a) needs a plane's worth). */
  int min_neighbors = 0;
  double min_weight = 1e-8;     ///< total weight W(x) at or below this: outside the domain
  /** Covariance normals only (no sample normals): a result whose total weight W(x) is below
   *  this is not valid [recon], with status OffCenter, like one failing eq. 8.10 (f and n are
   *  still defined there). The weights are at most 1 (a sample at x), so W < 0.2 is less than
   *  one sample at 0.57 of its support radius (poly4): the outermost shell of the supports,
   *  where the covariance of a few far samples gives an arbitrary normal and f has isolated
   *  zeros that pass the off-center limit (a halo of false hits around silhouettes: measured
   *  W <= 0.1 at those, W >= 3 on the sampled surfaces of pss_bench render). 0: off. */
  double min_valid_weight = 0.2;
  bool off_center_limit = true;     ///< apply eq. 8.10 to results
  double off_center_epsilon = 0.15;  ///< eps of eq. 8.10: valid iff ||c'(x)|| < 1 - eps
  double eigen_gap = 1e-6;      ///< relative eigen-gap (of the trace) below which the frame is degenerate
  double curvature_step = 1e-3;  ///< central-difference step of the Hessian, times the local support radius
  /** Correct the smoothing bias [recon] (math.md section 2b): the plane through the weighted
   *  centroid of a curved patch lies a = -1/2 tr(II M) off the sampled surface along n (II the
   *  second fundamental form, M the tangential second-moment tensor of the weights, anisotropic
   *  for ellipsoidal supports). With this set, a is estimated at each result from the same
   *  weighted samples: II from their normals when they have them (a slope fit); without
   *  normals, for spherical supports, from a smoothed mean-curvature field built once (one
   *  gradient evaluation at every eighth sample, medians over 3 x 3 x 3 support-sized cells),
   *  else from a height quadric. It is tapered to zero where h kappa is too large for the
   *  quadratic model. project() moves its result by a along n (onto f_c = f + a = 0),
   *  correctedValue() gives f_c, and rays (RayIntersection) end on f_c = 0. The plain f = 0 is
   *  the thesis's surface. */
  bool bias_correction = false;
  int threads = 0;  ///< OpenMP threads of the construction (the bias-correction field), 0 = all; results do not depend on it
  /** The frame of a larger set these samples are part of (see SurfaceFrame); off by default.
   *  With it the checks of the whole set (at least 3 samples, not identical, not collinear)
   *  are the caller's; samples or radii outside the frame are an InvalidInputError. */
  SurfaceFrame frame;
};

/** \brief Everything the surface knows at one point x. */
struct SurfaceEvaluation {
  PointStatus status = PointStatus::OutOfDomain;
  int neighbors = 0;          ///< samples whose support contains x
  double weight_sum = 0.0;    ///< W(x)
  double scale = 0.0;         ///< weight-averaged support radius at x (local h)
  Eigen::Vector3d centroid = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());  ///< c(x), eq. 8.7
  Eigen::Vector3d normal = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());    ///< n(x), unit
  double value = std::numeric_limits<double>::quiet_NaN();  ///< f(x) = n^T (c - x)
  double off_center = std::numeric_limits<double>::quiet_NaN();  ///< ||c'(x)||, eq. 8.9
  Eigen::Vector3d gradient = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());  ///< grad f (when asked)
  double normal_divergence = std::numeric_limits<double>::quiet_NaN();  ///< tangential divergence of n(x) (with the gradient)
  double tangential_moment = std::numeric_limits<double>::quiet_NaN();  ///< m2 = sum w |P_t (p_i - c)|^2 / W, tangential second moment
  /** In the domain with a well-defined frame (the off-center limit is not part of it). */
  bool defined() const { return status == PointStatus::Ok || status == PointStatus::OffCenter; }
  bool ok() const { return status == PointStatus::Ok; }
};

/** \brief The smoothing bias of f at a point and what it was estimated from (math.md 2b). */
struct SurfaceBias {
  PointStatus status = PointStatus::OutOfDomain;  ///< of the evaluation at x (Ok or OffCenter: estimated)
  /** a: the signed distance along n(x) from the centroid's plane to the local second-order fit
   *  of the samples (the correction applied, after the taper; 0 where the fit is unusable). */
  double offset = std::numeric_limits<double>::quiet_NaN();
  /** a before the taper: -tr(II M) / 2 / (1 + 0.06 (h kappa)^2), the factor the next order of
   *  the expansion (measured on spheres and cylinders). */
  double raw_offset = std::numeric_limits<double>::quiet_NaN();
  /** II in the world frame (tangential, II n = 0), signed against n(x): a sphere seen with n
   *  outward has -I/R on its tangent plane. */
  Eigen::Matrix3d shape = Eigen::Matrix3d::Constant(std::numeric_limits<double>::quiet_NaN());
  /** M: the weights' tangential second-moment tensor about the centroid (world frame). */
  Eigen::Matrix3d moments = Eigen::Matrix3d::Constant(std::numeric_limits<double>::quiet_NaN());
  double scale_curvature = std::numeric_limits<double>::quiet_NaN();  ///< h kappa: largest |II| eigenvalue x sqrt(12 x largest M eigenvalue)
  double taper = 0.0;          ///< factor in [0, 1] applied to raw_offset (1 below h kappa 1.2, 0 above 2; h kappa also from the height quadric)
  bool from_normals = false;   ///< II from the sample normals (slope fit)
  bool from_field = false;     ///< II (partly) from the smoothed mean-curvature field (no sample normals, spherical supports, h kappa < 0.8); neither: from the heights (quadric fit)
};

/** \brief Principal curvatures at a point (math.md section 5). */
struct SurfaceCurvature {
  PointStatus status = PointStatus::Degenerate;
  double k1 = std::numeric_limits<double>::quiet_NaN();  ///< larger principal curvature
  double k2 = std::numeric_limits<double>::quiet_NaN();  ///< smaller principal curvature
  Eigen::Vector3d direction1 = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  Eigen::Vector3d direction2 = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  Eigen::Vector3d normal = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());  ///< exact unit normal, oriented like n(x)
};

class PointSetSurface {
public:
  using Ptr = std::shared_ptr<PointSetSurface>;
  using ConstPtr = std::shared_ptr<const PointSetSurface>;

  /** \brief Builds the surface: validates the samples, stores them in local coordinates and
   *  builds the support index. O(n log n).
   *  \throws InvalidInputError on an empty set, non-finite or non-positive supports, too few
   *  samples, all samples identical or collinear, or normals of the wrong count. */
  explicit PointSetSurface(const SurfaceSamples& samples, const SurfaceOptions& options = SurfaceOptions());

  const SurfaceOptions& options() const { return options_; }
  std::size_t size() const { return n_; }
  SupportMode supportMode() const { return mode_; }
  bool hasNormals() const { return has_normals_; }
  /** \brief The normal variant in use (Auto resolved). */
  NormalMethod normalMethod() const { return normal_method_; }
  /** \brief Median support radius (largest half-axis for ellipsoids). */
  double typicalRadius() const { return typical_radius_; }
  const SupportIndex& index() const { return index_; }
  /** \brief Whether results are bias-corrected (SurfaceOptions::bias_correction). */
  bool biasCorrected() const { return options_.bias_correction; }

  /** \brief The smoothing bias at x (math.md section 2b), whether or not the surface corrects
   *  it. Cost: one evaluation and one more pass over the support. */
  SurfaceBias bias(const Eigen::Vector3d& x) const;

  /** \brief f_c(x) = f(x) + a(x): the implicit function of the bias-corrected surface (f(x)
   *  when bias correction is off); NaN outside the domain. */
  double correctedValue(const Eigen::Vector3d& x) const;

  /** \brief c(x), n(x), f(x), W(x), neighbour count and ||c'(x)||; with \a with_gradient
   *  also grad f (math.md section 5). Cost: one pass over the support candidates. */
  SurfaceEvaluation evaluate(const Eigen::Vector3d& x, bool with_gradient = false) const;

  /** \brief f(x) = n(x)^T (c(x) - x); NaN outside the domain (never 0 there). */
  double value(const Eigen::Vector3d& x) const { return evaluate(x).value; }

  /** \brief Signed-distance-like value -f(x) (positive outside when normals point outward). */
  double signedDistanceLike(const Eigen::Vector3d& x) const { return -evaluate(x).value; }

  /** \brief Whether x is in the domain and passes the off-center limit (eq. 8.10). */
  bool isValid(const Eigen::Vector3d& x) const { return evaluate(x).ok(); }

  /** \brief Principal curvatures and directions of the level set of f through x, from the
   *  analytic gradient and its central differences along the tangent plane. */
  SurfaceCurvature curvature(const Eigen::Vector3d& x) const;

  /** \brief Projects x onto the surface with the chosen operator (math.md section 3). */
  ProjectionResult project(const Eigen::Vector3d& x, const ProjectionOptions& options = ProjectionOptions()) const;

  /** \brief Read-only view of the stored samples (structure of arrays).
   *
   *  The samples are stored in the support index's order: entry k is input sample
   *  index().order()[k], and a cell of the index is a contiguous run of entries. Positions
   *  are in local coordinates, p_k - origin(); everything else is as given (normals scaled
   *  to unit length). Arrays a support mode does not use are null. The pointers stay valid,
   *  and the data unchanged, for the lifetime of the surface. Reading it costs nothing: no
   *  copy, no virtual call. */
  struct SampleArrays {
    std::size_t size = 0;                     ///< number of samples n
    SupportMode mode = SupportMode::Global;   ///< how the supports are given
    const double* px = nullptr;               ///< x of p_k - origin()
    const double* py = nullptr;               ///< y of p_k - origin()
    const double* pz = nullptr;               ///< z of p_k - origin()
    const double* nx = nullptr;               ///< unit normal n_k, x (null without normals)
    const double* ny = nullptr;               ///< unit normal n_k, y
    const double* nz = nullptr;               ///< unit normal n_k, z
    const double* radius = nullptr;           ///< support radius h_k (largest half-axis for ellipsoids); all modes
    const double* inv_radius2 = nullptr;      ///< PerPoint: 1 / h_k^2 (eq. 8.5)
    const double* inv_radius = nullptr;       ///< PerPoint: 1 / h_k
    const double* inverse_transform = nullptr;       ///< Ellipsoid: M_k = H_k^{-1}, row-major, 9 per sample (eq. 8.6)
    const double* inverse_transform_norm = nullptr;  ///< Ellipsoid: ||M_k||_2 = 1 / smallest half-axis

    bool hasNormals() const { return nx != nullptr; }
    /** \brief p_k - origin(). */
    Eigen::Vector3d position(std::size_t k) const { return Eigen::Vector3d(px[k], py[k], pz[k]); }
    /** \brief n_k (only with normals). */
    Eigen::Vector3d normal(std::size_t k) const { return Eigen::Vector3d(nx[k], ny[k], nz[k]); }
    /** \brief M_k (only for ellipsoids). */
    Eigen::Matrix3d inverseTransform(std::size_t k) const {
      return Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(inverse_transform + 9 * k);
    }
  };

  /** \brief The stored samples, read-only (see SampleArrays). O(1), inline. */
  SampleArrays samples() const;

  /** \brief Origin of the local coordinates: local = world - origin() (the centre of the
   *  samples' bounding box; keeps the sums well conditioned for far-from-origin scans). */
  const Eigen::Vector3d& origin() const { return origin_; }
  Eigen::Vector3d toLocal(const Eigen::Vector3d& x) const { return x - origin_; }
  Eigen::Vector3d toWorld(const Eigen::Vector3d& xl) const { return xl + origin_; }

  /** \brief A number that identifies this surface instance among all built in the process
   *  (never reused); workspaces use it to tell whose samples they hold. */
  std::uint64_t instanceId() const { return serial_; }

  /** \brief A workspace: the candidate samples near one point, copied into contiguous arrays
   *  (defined below the class). */
  class Neighborhood;

  /** \brief Distance a query may move from where its neighbourhood was gathered (a tenth
   *  of the typical radius); the support index is built with this margin, so a reused
   *  neighbourhood holds every support of the query (see the workspace queries below). */
  double neighborhoodMargin() const { return margin_; }

  /** \name Queries with a caller-owned workspace
   *  The same queries as evaluate(), project() and curvature(), with a Neighborhood that the
   *  caller keeps between calls: a query within neighborhoodMargin() of where \a nb was last
   *  gathered (on this surface) reuses it, anything else gathers anew at the query. Reuse
   *  finds the same supports (the same neighbour count and the same samples with non-zero
   *  weight); the sums can differ in the last bits, because the SIMD lanes split a longer
   *  candidate list differently. With a cleared (or fresh) \a nb every result equals the
   *  call without a workspace bit for bit. A workspace belongs to one thread at a time; the
   *  surface stays const. The ...Local forms take and return local coordinates
   *  (toLocal()/toWorld()): SurfaceEvaluation::centroid and ProjectionResult::point are local. */
  ///@{
  SurfaceEvaluation evaluate(const Eigen::Vector3d& x, bool with_gradient, Neighborhood& nb) const;
  ProjectionResult project(const Eigen::Vector3d& x, const ProjectionOptions& options, Neighborhood& nb) const;
  SurfaceCurvature curvature(const Eigen::Vector3d& x, Neighborhood& nb) const;
  SurfaceEvaluation evaluateLocal(const Eigen::Vector3d& xl, bool with_gradient, Neighborhood& nb) const;
  /** \throws InvalidInputError on a non-positive tolerance or max_iterations < 1 */
  ProjectionResult projectLocal(const Eigen::Vector3d& xl, const ProjectionOptions& options, Neighborhood& nb) const;
  SurfaceCurvature curvatureLocal(const Eigen::Vector3d& xl, Neighborhood& nb) const;
  /** Bias at \a xl from its evaluation \a e there (gathered in \a nb); local coordinates.
   *  Without \a full, where the field serves (no normals, h kappa < 0.15) the offset comes
   *  from the value pass alone and SurfaceBias::moments is its isotropic part (tr M / 2). */
  SurfaceBias biasLocal(const Eigen::Vector3d& xl, const SurfaceEvaluation& e, Neighborhood& nb,
                        bool full = false) const;
  ///@}

private:
  SurfaceEvaluation evaluateImpl(const Neighborhood& nb, const Eigen::Vector3d& xl, bool grad) const;
  /** Curvature from an evaluation \a e with the gradient at \a xl (status not merged with e's). */
  SurfaceCurvature curvatureLocal(const Eigen::Vector3d& xl, const SurfaceEvaluation& e, Neighborhood& nb) const;
  ProjectionResult projectImpl(const Eigen::Vector3d& xl, const ProjectionOptions& options, Neighborhood& nb) const;
  static Neighborhood& freshNeighborhood();
  void storeSupports(const SurfaceSamples& s, std::vector<Eigen::Vector3d>& extents);
  void buildCurvatureField();

  SurfaceOptions options_;
  NormalMethod normal_method_ = NormalMethod::Covariance;
  SupportMode mode_ = SupportMode::Global;
  bool has_normals_ = false;
  std::size_t n_ = 0;
  Eigen::Vector3d origin_ = Eigen::Vector3d::Zero();  ///< local coordinates are world - origin_
  double typical_radius_ = 0.0;
  double global_inv_r2_ = 0.0;
  double global_inv_r_ = 0.0;
  double margin_ = 0.0;
  std::uint64_t serial_ = 0;  ///< identifies this instance to thread-local workspaces
  /// weighted-sum loops for this kernel, support mode and normals (generic or AVX2 build)
  struct AccumulatorTable {
    void (*value)(const detail::NeighborView&, double, double, double, detail::LocalSums&) = nullptr;
    void (*gradient)(const detail::NeighborView&, double, double, double, const detail::GradientFrame&,
                     detail::GradientSums&) = nullptr;
    void (*quadric)(const detail::NeighborView&, double, double, double, const detail::QuadricFrame&,
                    detail::QuadricSums&) = nullptr;
  };
  AccumulatorTable accumulators_;
  // Structure of arrays, in index order (a cell list reads contiguous memory).
  std::vector<double> px_, py_, pz_;
  std::vector<double> nx_, ny_, nz_;
  std::vector<double> inv_r2_;      ///< PerPoint: 1/h_i^2
  std::vector<double> inv_r_;       ///< PerPoint: 1/h_i
  std::vector<double> radius_;      ///< support radius (largest half-axis)
  std::vector<double> m_;           ///< Ellipsoid: M_i row-major, 9 per sample
  std::vector<double> m_norm_;      ///< Ellipsoid: ||M_i||_2 = 1 / smallest half-axis
  SupportIndex index_;
  std::shared_ptr<const detail::CurvatureField> curvature_field_;  ///< bias correction only
};

/** \brief The candidate samples near one point c (local coordinates), gathered once and used
 *  by every query within PointSetSurface::neighborhoodMargin() of c: a projection's
 *  iterates, the steps along a ray, a particle that moves a little, the corners of a small
 *  patch. It holds every sample whose support reaches within the margin of c (a superset
 *  of the support of any covered query), in stored order. Cost of gather(): one support-index
 *  query and a copy of the candidates; the buffers grow once and are reused.
 *
 *  \code
 *  pss::PointSetSurface::Neighborhood nb;
 *  for (const Eigen::Vector3d& x : nearby_points)  // gathers at the first, reuses nearby
 *    values.push_back(surface.evaluate(x, false, nb).value);
 *  \endcode */
class PointSetSurface::Neighborhood {
public:
  /** \brief Read-only arrays of the gathered candidates; null where the surface's support
   *  mode or normals do not use them. Valid until the next gather(). */
  struct Arrays {
    int size = 0;                    ///< candidates gathered
    const double* px = nullptr;      ///< positions, local coordinates
    const double* py = nullptr;
    const double* pz = nullptr;
    const double* nx = nullptr;      ///< unit normals (null without normals)
    const double* ny = nullptr;
    const double* nz = nullptr;
    const double* radius = nullptr;       ///< support radius
    const double* inv_radius2 = nullptr;  ///< PerPoint: 1 / h^2
    const double* inv_radius = nullptr;   ///< PerPoint: 1 / h
    const double* inverse_transform[9] = {};  ///< Ellipsoid: entry (r, c) of M_k in inverse_transform[3 r + c][k]
  };

  /** \brief Gathers the candidates of \a surface around \a center (local coordinates). */
  void gather(const PointSetSurface& surface, const Eigen::Vector3d& center);

  /** \brief Whether a query at \a xl (local coordinates) can use this neighbourhood: gathered
   *  on \a surface and within its neighborhoodMargin() of center(). */
  bool covers(const PointSetSurface& surface, const Eigen::Vector3d& xl) const {
    return serial_ == surface.instanceId() &&
           !((xl - center_).squaredNorm() > surface.neighborhoodMargin() * surface.neighborhoodMargin());
  }

  /** \brief Forgets what was gathered (keeps the buffers): the next query gathers at its point. */
  void clear() { serial_ = 0; }

  /** \brief Whether anything is gathered. */
  bool gathered() const { return serial_ != 0; }
  /** \brief Where it was gathered (local coordinates). */
  const Eigen::Vector3d& center() const { return center_; }
  /** \brief Number of candidates gathered. */
  int size() const { return n_; }
  /** \brief The gathered candidates, read-only. O(1), inline. */
  Arrays arrays() const;

private:
  void ensure(std::size_t k, bool normals, SupportMode mode);

  std::uint64_t serial_ = 0;  ///< instanceId() of the surface the data belongs to; 0 = nothing gathered
  Eigen::Vector3d center_ = Eigen::Vector3d::Zero();
  int n_ = 0;
  bool normals_ = false;
  SupportMode mode_ = SupportMode::Global;
  std::vector<double> dx_, dy_, dz_;  ///< p_i in local coordinates (not relative to the centre: results
                                      ///< must not depend on where the neighbourhood was gathered)
  std::vector<double> nx_, ny_, nz_;  ///< normals
  std::vector<double> ir2_, ir_, rad_;  ///< PerPoint: 1/h^2, 1/h; support radius
  std::vector<double> m_[9];            ///< Ellipsoid: entry (r, c) of M_i in m_[3 r + c]
};

inline PointSetSurface::SampleArrays PointSetSurface::samples() const {
  SampleArrays s;
  s.size = n_;
  s.mode = mode_;
  s.px = px_.data(), s.py = py_.data(), s.pz = pz_.data();
  if (has_normals_) s.nx = nx_.data(), s.ny = ny_.data(), s.nz = nz_.data();
  s.radius = radius_.data();
  if (mode_ == SupportMode::PerPoint) s.inv_radius2 = inv_r2_.data(), s.inv_radius = inv_r_.data();
  if (mode_ == SupportMode::Ellipsoid) s.inverse_transform = m_.data(), s.inverse_transform_norm = m_norm_.data();
  return s;
}

inline PointSetSurface::Neighborhood::Arrays PointSetSurface::Neighborhood::arrays() const {
  Arrays a;
  a.size = n_;
  a.px = dx_.data(), a.py = dy_.data(), a.pz = dz_.data();
  if (normals_) a.nx = nx_.data(), a.ny = ny_.data(), a.nz = nz_.data();
  a.radius = rad_.data();
  if (mode_ == SupportMode::PerPoint) a.inv_radius2 = ir2_.data(), a.inv_radius = ir_.data();
  if (mode_ == SupportMode::Ellipsoid)
    for (int j = 0; j < 9; ++j) a.inverse_transform[j] = m_[j].data();
  return a;
}

}  // namespace pss
