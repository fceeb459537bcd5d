#pragma once
/** \file point_set_surface.h
 *  \brief The point set surface of Adamson and Alexa: f(x) = n(x)^T (c(x) - x)
 *  (seed 8.2, math.md sections 2, 5, 6).
 *
 *  A solver object: construction copies the samples (in local double coordinates, which
 *  keeps far-from-origin scans accurate) and builds the support index; every query is
 *  const and safe to call concurrently from many threads. */
#include <pss/common/status.h>
#include <pss/common/weight_kernels.h>
#include <pss/surface/projection.h>
#include <pss/surface/support_index.h>
#include <pss/surface/surface_samples.h>

#include <Eigen/Core>

#include <cstdint>
#include <limits>
#include <memory>

namespace pss {
namespace detail {
struct NeighborView;
struct LocalSums;
struct GradientFrame;
struct GradientSums;
class CurvatureField;
}  // namespace detail
class RayIntersection;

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

/** \brief Options of the surface definition. */
struct SurfaceOptions {
  Kernel kernel = Kernel::Poly4;                  ///< weight profile theta
  NormalMethod normal_method = NormalMethod::Auto;  ///< normal variant
  CovarianceCenter covariance_center = CovarianceCenter::Centroid;  ///< centre of variant (a)
  int min_neighbors = 4;        ///< fewer samples in support: outside the domain
  double min_weight = 1e-8;     ///< total weight W(x) at or below this: outside the domain
  bool off_center_limit = true;     ///< apply eq. 8.10 to results
  double off_center_epsilon = 0.15;  ///< eps of eq. 8.10: valid iff ||c'(x)|| < 1 - eps
  double eigen_gap = 1e-6;      ///< relative eigen-gap (of the trace) below which the frame is degenerate
  double curvature_step = 1e-3;  ///< central-difference step of the Hessian, times the local support radius
  /** Correct the smoothing bias of projections [recon]: the weighted centroid of a curved
   *  patch lies off the surface by H m2 / 2 along n (H mean curvature, m2 the tangential
   *  second moment of the weights; math.md section 2, r*). With this set the surface builds a
   *  smoothed mean-curvature field once (one gradient evaluation at every eighth sample,
   *  medians over blocks of 3 x 3 x 3 support-sized cells) and project() moves its result by
   *  H m2 / 2 along n. The result is then nearer the sampled surface, and no longer on f = 0. */
  bool bias_correction = false;
  int threads = 0;  ///< OpenMP threads of the construction (the bias-correction field), 0 = all; results do not depend on it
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
  /** \brief Whether projections are bias-corrected (SurfaceOptions::bias_correction). */
  bool biasCorrected() const { return static_cast<bool>(curvature_field_); }
  /** \brief The smoothed mean-curvature vector H n near x (orientation-free; NaN where the
   *  field has no data or bias correction is off). */
  Eigen::Vector3d meanCurvatureVector(const Eigen::Vector3d& x) const;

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

  /** \brief Samples near one point, copied into contiguous arrays; queries within
   *  neighborhoodMargin() of its centre reuse it (defined in the .cpp). */
  struct Neighborhood;

  /** \brief Distance a query may move from where its neighbourhood was gathered (a tenth
   *  of the typical radius); the support index is built with this margin, so reuse is exact. */
  double neighborhoodMargin() const { return margin_; }

private:
  void gather(const Eigen::Vector3d& center, Neighborhood& nb) const;
  SurfaceEvaluation evaluateImpl(const Neighborhood& nb, const Eigen::Vector3d& xl, bool grad) const;
  SurfaceEvaluation evaluateLocal(const Eigen::Vector3d& xl, bool with_gradient, Neighborhood& nb) const;
  SurfaceCurvature curvatureLocal(const Eigen::Vector3d& xl, const SurfaceEvaluation& e, Neighborhood& nb) const;
  ProjectionResult projectLocal(const Eigen::Vector3d& xl, const ProjectionOptions& options, Neighborhood& nb) const;
  static Neighborhood& freshNeighborhood();
  void buildCurvatureField();
  Eigen::Vector3d toWorld(const Eigen::Vector3d& xl) const { return xl + origin_; }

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
  };
  AccumulatorTable accumulators_;
  // Structure of arrays, in index order (cache-friendly along a cell list).
  std::vector<double> px_, py_, pz_;
  std::vector<double> nx_, ny_, nz_;
  std::vector<double> inv_r2_;      ///< PerPoint: 1/h_i^2
  std::vector<double> inv_r_;       ///< PerPoint: 1/h_i
  std::vector<double> radius_;      ///< support radius (largest half-axis)
  std::vector<double> m_;           ///< Ellipsoid: M_i row-major, 9 per sample
  std::vector<double> m_norm_;      ///< Ellipsoid: ||M_i||_2 = 1 / smallest half-axis
  SupportIndex index_;
  std::shared_ptr<const detail::CurvatureField> curvature_field_;  ///< bias correction only

  friend struct SurfaceAccess;
  friend class RayIntersection;  ///< walks rays with one neighbourhood and reads the samples for its volumes
};

}  // namespace pss
